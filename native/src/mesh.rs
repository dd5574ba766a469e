//! The grid the ray casters render: `Points_VEC`, `Cells_VEC`, the rendered field, the
//! face-neighbour array and the external faces, built and validated once (the
//! preprocessing phase of section 3.1), and the `Use_Set` of every vertex, built the first
//! time a render needs it.
//!
//! Points, a one-type connectivity and the field are read in place from the caller's
//! arrays where these already have the core's layout (`Adopted`, issue #14); anything
//! else is converted into arrays of the core's own.

use crate::cell_types::{CellTriangles, CellType, ALL_CELL_TYPES};
use crate::cells::Cells;
use crate::error::{InputError, Result};
use crate::face_neighbors::{BoundaryFace, FaceNeighbors, Facing};
use crate::folds;
use crate::geometry::{cross, dot, norm, orient3d, sub, Vec3};
use crate::mesh_input::{CellInput, PointInput};
use crate::storage::{Adopted, Storage};
use crate::use_set::UseSet;
use crate::view_culling::{self, kept_values, Kept, View};
use rayon::prelude::*;
use std::sync::OnceLock;
use std::time::Instant;

/// What to do with cells of zero volume (all vertices on a plane, a line or a point).
/// Real grids have them: structured CFD grids often collapse a row of points onto an axis
/// or a sharp edge, and splitting those hexahedra gives flat tetrahedra.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FlatCells {
    /// Refuse the mesh, naming the first flat cell.
    Error,
    /// Keep them, counted: rays cross them in zero length and go on (section 3.3).
    Keep,
}

/// How a mesh is built.
#[derive(Clone, Debug)]
pub struct MeshOptions {
    pub flat_cells: FlatCells,
    /// Bytes the mesh's structures may take; a larger mesh is refused before anything is
    /// allocated, with what it would need.
    pub memory_budget: u64,
    /// The views (cameras in the mesh's space, and their sampling) the mesh is built for: the cells no ray of
    /// theirs can reach are dropped (`view_culling`). Empty: every cell is built.
    pub views: Vec<View>,
    /// The grid a culled read (vtk_files with views) kept these cells of: its cell count and
    /// bounding box are the mesh's scale, as a mesh built whole for the views keeps them.
    pub whole: Option<Whole>,
}

/// What a culled read came from: the file's cells and the bounding box of all its points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Whole {
    pub cells: usize,
    pub bounds: [Vec3; 2],
}

impl MeshOptions {
    /// Half the machine's physical memory: room for the caller's own arrays and Blender.
    pub fn default_budget() -> u64 {
        let total = std::fs::read_to_string("/proc/meminfo").ok().and_then(|m| {
            m.lines()
                .find(|l| l.starts_with("MemTotal:"))?
                .split_whitespace()
                .nth(1)?
                .parse::<u64>()
                .ok()
        });
        total.map_or(8 << 30, |kib| kib * 1024 / 2)
    }
}

impl Default for MeshOptions {
    fn default() -> MeshOptions {
        MeshOptions {
            flat_cells: FlatCells::Error,
            memory_budget: MeshOptions::default_budget(),
            views: Vec::new(),
            whole: None,
        }
    }
}

/// The field rendered: one value per point (interpolated) or per cell (constant).
/// Values in double precision are rounded to the single precision the core stores; values
/// already in single precision are read in place.
pub enum ScalarInput<'a> {
    None,
    Point(&'a [f64]),
    Cell(&'a [f64]),
    AdoptedPoint(Adopted<f32>),
    AdoptedCell(Adopted<f32>),
}

/// The rendered field, stored in single precision: it is the data, not a ray parameter.
pub enum Scalars {
    Constant,
    Point(Storage<f32>),
    Cell(Storage<f32>),
}

impl Scalars {
    pub fn bytes(&self) -> usize {
        match self {
            Scalars::Constant => 0,
            Scalars::Point(v) | Scalars::Cell(v) => v.len() * 4,
        }
    }
}

pub struct Mesh {
    pub points: Storage<Vec3>,
    pub cells: Cells,
    pub scalars: Scalars,
    /// Read only by ZSweep and by rays through a vertex or along an edge (section 3.3), so
    /// a mesh whose renders meet neither never pays for it; see `use_set()`.
    use_set: OnceLock<UseSet>,
    pub face_neighbors: FaceNeighbors,
    pub boundary_faces: Vec<BoundaryFace>,
    /// Cells given with negative orientation, mirrored on input.
    pub inverted_cells: usize,
    /// Tetrahedra that fold over a neighbour (`folds`): rays through them are marked failed.
    pub folded_cells: usize,
    /// Which cells fold, a bit a cell as `flat_bits`.
    folded_bits: Vec<u64>,
    /// Cells of zero volume kept (see `FlatCells`).
    pub flat_cells: usize,
    /// Which cells are flat, a bit a cell (`cell_bit`), empty when none is: the march asks
    /// `is_flat` on every step, so the answer is one load, not a search of their indices.
    flat_bits: Vec<u64>,
    /// Scalars that were NaN or infinite; they render as transparent.
    pub nonfinite_scalars: usize,
    /// Lowest and highest corners of the points' bounding box.
    pub bounds: [Vec3; 2],
    /// Length of the bounding-box diagonal: the scale of the tolerances.
    pub diagonal: f64,
    /// Cells given, before view culling dropped those no view reaches: with `bounds` (of
    /// every point given) the scale of a typical cell, the same culled or not.
    pub cells_given: usize,
    pub build_s: f64,
}

impl Mesh {
    /// A mesh of points given as a flat list of coordinates.
    pub fn new(
        points: &[f64],
        cells: CellInput<'_>,
        scalars: ScalarInput<'_>,
        options: &MeshOptions,
    ) -> Result<Mesh> {
        Mesh::build(PointInput::Flat(points), cells, scalars, options)
    }

    pub fn build(
        points: PointInput<'_>,
        cells: CellInput<'_>,
        scalars: ScalarInput<'_>,
        options: &MeshOptions,
    ) -> Result<Mesh> {
        let start = Instant::now();
        let n_points = match &points {
            PointInput::Flat(flat) => flat.len() / 3,
            PointInput::Adopted(p) => p.len(),
        };
        // Refused before anything is allocated where even the face neighbours' compact
        // form would not fit; checked again once they are built, for a mesh whose cells
        // need the plain array. A mesh built for views is checked once culled.
        let needed = Needed::of(n_points, &cells);
        if options.views.is_empty() {
            needed.check(
                FaceNeighbors::compact_bytes(needed.face_slots),
                options.memory_budget,
            )?;
        }
        let points = read_points(points)?;
        check_cells(&cells, points.len())?;
        let scalars = read_scalars(scalars, points.len(), needed.n_cells)?;
        let (cells_given, bounds) = given(&points, needed.n_cells, options.whole)?;
        // Culled from the input itself: the cells dropped are never converted.
        let (points, mut cells, kept) = match view_culling::cull(&points, &cells, &options.views) {
            Some((kept_points, culled, kept)) => (kept_points, culled, Some(kept)),
            None => (points, all_cells(cells), None),
        };
        let needed = match &kept {
            Some(_) => Needed::of_cells(points.len(), &cells),
            None => needed,
        };
        if kept.is_some() {
            needed.check(
                FaceNeighbors::compact_bytes(needed.face_slots),
                options.memory_budget,
            )?;
        }
        let (scalars, nonfinite_scalars) = kept_scalars(scalars, kept.as_ref());
        let (inverted_cells, inverted_bits, flat_ids) =
            orient_cells(&points, &mut cells, options.flat_cells, kept.as_ref())?;
        let flat_cells = flat_ids.len();
        let flat_bits = cell_bits(&flat_ids, cells.len());
        let face_neighbors = FaceNeighbors::build(&cells, points.len());
        needed.check(face_neighbors.bytes() as u64, options.memory_budget)?;
        let folded = folds::folded_cells(
            &points,
            &cells,
            &face_neighbors,
            (inverted_cells, |c| cell_bit(&inverted_bits, c)),
            |c| cell_bit(&flat_bits, c),
        );
        drop(inverted_bits);
        let folded_bits = cell_bits(&folded, cells.len());
        let mut boundary_faces = face_neighbors.boundary_faces(&cells);
        orient_flat_boundary(
            &points,
            &cells,
            &face_neighbors,
            &flat_bits,
            &mut boundary_faces,
        );
        let diagonal = norm(sub(bounds[1], bounds[0]));
        Ok(Mesh {
            points,
            cells,
            scalars,
            use_set: OnceLock::new(),
            face_neighbors,
            boundary_faces,
            inverted_cells,
            folded_cells: folded.len(),
            folded_bits,
            flat_cells,
            flat_bits,
            nonfinite_scalars,
            bounds,
            diagonal,
            cells_given,
            build_s: start.elapsed().as_secs_f64(),
        })
    }

    /// The `Use_Set` of every vertex (section 3.1), built on the first call. Its build is
    /// serial: a first call may come from a rayon worker mid-render, and a parallel build
    /// there could steal a task that calls this again on the same thread while it waits.
    pub fn use_set(&self) -> &UseSet {
        self.use_set
            .get_or_init(|| UseSet::build(self.points.len(), &self.cells))
    }

    /// Whether cell `c` has zero volume (kept with `FlatCells::Keep`).
    #[inline]
    pub fn is_flat(&self, c: u32) -> bool {
        cell_bit(&self.flat_bits, c)
    }

    /// Whether cell `c` folds over a neighbour (`folds`).
    #[inline]
    pub fn is_folded(&self, c: u32) -> bool {
        cell_bit(&self.folded_bits, c)
    }

    /// Number of distinct faces, a face shared by two cells counted once (Table 1).
    pub fn face_count(&self) -> usize {
        (self.cells.face_slots() + self.boundary_faces.len()) / 2
    }

    /// Number of distinct triangles once every quad is split.
    pub fn triangle_count(&self) -> usize {
        let slots: usize = (0..self.cells.len())
            .map(|c| self.cells.kind(c).triangle_count())
            .sum();
        let boundary: usize = self
            .boundary_faces
            .iter()
            .map(|b| self.cells.kind(b.cell as usize).faces()[b.face as usize].len() - 2)
            .sum();
        (slots + boundary) / 2
    }

    pub fn cells_by_type(&self) -> Vec<(CellType, usize)> {
        let mut counts = [0usize; 4];
        for c in 0..self.cells.len() {
            let k = self.cells.kind(c);
            counts[ALL_CELL_TYPES.iter().position(|&t| t == k).unwrap_or(0)] += 1;
        }
        ALL_CELL_TYPES
            .iter()
            .copied()
            .zip(counts)
            .filter(|&(_, n)| n > 0)
            .collect()
    }

    /// The structures read in place from the caller's arrays (counted in `bytes()` all the
    /// same: the mesh reads them, only the caller allocated them).
    pub fn adopted(&self) -> Vec<&'static str> {
        let scalars =
            matches!(&self.scalars, Scalars::Point(v) | Scalars::Cell(v) if v.is_adopted());
        [
            ("points_vec", self.points.is_adopted()),
            ("cells_vec", self.cells.is_adopted()),
            ("scalars", scalars),
        ]
        .into_iter()
        .filter_map(|(name, adopted)| adopted.then_some(name))
        .collect()
    }

    /// Exact bytes of every structure the mesh keeps, with the paper's names.
    pub fn bytes(&self) -> Vec<(&'static str, usize)> {
        let [points_vec, cells_vec, scalars, boundary_faces] = self.common_bytes();
        let [use_set, face_neighbors] = self.adjacency_bytes();
        vec![
            points_vec,
            cells_vec,
            scalars,
            use_set,
            face_neighbors,
            boundary_faces,
        ]
    }

    /// Bytes of what every method reads: `Points_VEC`, `Cells_VEC`, the field and the
    /// external faces.
    pub fn common_bytes(&self) -> [(&'static str, usize); 4] {
        [
            (
                "points_vec",
                self.points.len() * std::mem::size_of::<Vec3>(),
            ),
            // The flat and folded cells' bits are a property of the cells, kept beside them.
            (
                "cells_vec",
                self.cells.bytes() + (self.flat_bits.len() + self.folded_bits.len()) * 8,
            ),
            ("scalars", self.scalars.bytes()),
            (
                "boundary_faces",
                self.boundary_faces.len() * std::mem::size_of::<BoundaryFace>(),
            ),
        ]
    }

    /// Bytes of the `Use_Set` and the face-neighbour array: what ME, EME and ZSweep read
    /// besides (Bunyk et al. keep faces of their own). The `Use_Set` counts 0 until a
    /// render has needed it.
    pub fn adjacency_bytes(&self) -> [(&'static str, usize); 2] {
        [
            ("use_set", self.use_set.get().map_or(0, UseSet::bytes)),
            ("face_neighbors", self.face_neighbors.bytes()),
        ]
    }

    /// The edge of a cube of the mesh's mean cell volume within its bounding box: the
    /// length of a typical segment.
    pub fn typical_cell_size(&self) -> f64 {
        self.diagonal / 3f64.sqrt() / (self.cells_given.max(1) as f64).cbrt()
    }

    /// The eight corners of the bounding box of every point given (culled or not): every
    /// mesh point lies within their farthest from a camera (`Camera::for_points`).
    pub fn box_corners(&self) -> [Vec3; 8] {
        let [lo, hi] = self.bounds;
        std::array::from_fn(|i| [0, 1, 2].map(|k| if i >> k & 1 == 0 { lo[k] } else { hi[k] }))
    }

    /// Asks the memory system for what a step in cell `c` reads: its vertex indices, its
    /// face-neighbour slots, its vertices' points and field values (or its own value, of a
    /// field one a cell). In a mesh far larger than the caches each of these misses, and
    /// each address waits on the read before it (neighbour, vertices, points): issued as
    /// soon as the march knows `c`, before the segment of the cell it leaves is composited,
    /// they arrive while that work runs.
    #[inline(always)]
    pub fn prefetch_cell(&self, c: u32) {
        self.prefetch_cell_own(c);
        self.prefetch_cell_points(c);
    }

    /// The part of `prefetch_cell` whose addresses need no read of the mesh: `c`'s vertex
    /// indices, its face-neighbour slots, its value of a field one a cell.
    #[inline(always)]
    pub fn prefetch_cell_own(&self, c: u32) {
        let c = c as usize;
        prefetch(self.face_neighbors.slots_address(&self.cells, c));
        prefetch(self.cells.vertices(c).as_ptr());
        if let Scalars::Cell(values) = &self.scalars {
            prefetch(values.as_ptr().wrapping_add(c));
        }
    }

    /// The rest of `prefetch_cell`: the points and field values of `c`'s vertices, whose
    /// addresses are read from its vertex indices (a miss of its own where they are not
    /// in the caches yet).
    #[inline(always)]
    pub fn prefetch_cell_points(&self, c: u32) {
        // Addresses by pointer arithmetic, not indexing: a hint needs no bounds check.
        let points = self.points.as_ptr();
        let values = match &self.scalars {
            Scalars::Point(values) => Some(values.as_ptr()),
            _ => None,
        };
        for &v in self.cells.vertices(c as usize) {
            prefetch(points.wrapping_add(v as usize));
            if let Some(values) = values {
                prefetch(values.wrapping_add(v as usize));
            }
        }
    }

    /// The value of cell `c` when the field is one per cell (constant inside it).
    #[inline]
    pub fn cell_value(&self, c: u32) -> Option<f64> {
        match &self.scalars {
            Scalars::Cell(v) => Some(v[c as usize] as f64),
            _ => None,
        }
    }

    /// The field at a point of cell `c` given by barycentric weights on three vertices.
    #[inline]
    pub fn scalar_at(&self, c: u32, verts: [u32; 3], lambda: [f64; 3]) -> f64 {
        match &self.scalars {
            Scalars::Constant => 0.0,
            Scalars::Cell(v) => v[c as usize] as f64,
            Scalars::Point(v) => {
                lambda[0] * v[verts[0] as usize] as f64
                    + lambda[1] * v[verts[1] as usize] as f64
                    + lambda[2] * v[verts[2] as usize] as f64
            }
        }
    }
}

/// The bytes a mesh's structures need, from its counts alone, the face neighbours apart:
/// their size is known only once they are matched (`FaceNeighbors`' compact form, or the
/// plain array for cells in no grid order).
struct Needed {
    n_points: usize,
    n_cells: usize,
    face_slots: usize,
    others: u64,
}

impl Needed {
    fn of(n_points: usize, cells: &CellInput<'_>) -> Needed {
        let uniform = |kind: &CellType, len: usize| {
            let m = len / kind.vertex_count();
            (len, m, m * kind.face_count(), 0)
        };
        let (conn, n_cells, face_slots, mixed) = match cells {
            CellInput::Uniform { kind, conn } => uniform(kind, conn.len()),
            CellInput::Adopted { kind, conn } => uniform(kind, conn.len()),
            // At most six faces a cell; per cell a type byte and two offsets.
            CellInput::Mixed { conn, types, .. } => {
                (conn.len(), types.len(), 6 * types.len(), 9 * types.len())
            }
        };
        Needed::counted(n_points, n_cells, conn, face_slots, mixed)
    }

    /// The same of cells already read (a culled mesh).
    fn of_cells(n_points: usize, cells: &Cells) -> Needed {
        let n_cells = cells.len();
        let mixed = if cells.is_mixed() { 9 * n_cells } else { 0 };
        let conn = cells.connectivity().len();
        Needed::counted(n_points, n_cells, conn, cells.face_slots(), mixed)
    }

    fn counted(
        n_points: usize,
        n_cells: usize,
        conn: usize,
        face_slots: usize,
        mixed: usize,
    ) -> Needed {
        let others = 24 * n_points as u64      // Points_VEC
            + 4 * conn as u64 + mixed as u64   // Cells_VEC
            + 4 * n_points as u64              // the field
            + 4 * (n_points + 1 + conn) as u64; // Use_Set (built on first use, but any render may need it)
        Needed {
            n_points,
            n_cells,
            face_slots,
            others,
        }
    }

    /// Refuses the mesh if its structures, with `face_bytes` of face neighbours, exceed
    /// `budget`.
    fn check(&self, face_bytes: u64, budget: u64) -> Result<()> {
        let needed = self.others + face_bytes;
        if needed > budget {
            const GIB: f64 = (1u64 << 30) as f64;
            return Err(InputError::new(format!(
                "the mesh ({} points, {} cells) needs about {:.2} GiB for its structures, more than the memory budget of {:.2} GiB; raise memory_budget if the machine has the memory",
                self.n_points,
                self.n_cells,
                needed as f64 / GIB,
                budget as f64 / GIB
            )));
        }
        Ok(())
    }
}

fn read_points(input: PointInput<'_>) -> Result<Storage<Vec3>> {
    match input {
        PointInput::Flat(flat) => {
            let (points, rest) = flat.as_chunks::<3>();
            if !rest.is_empty() {
                return Err(InputError::new("points must have shape (N, 3)"));
            }
            check_points(points)?;
            Ok(Storage::owned(points.par_iter().copied().collect()))
        }
        PointInput::Adopted(points) => {
            check_points(&points)?;
            Ok(Storage::adopted(points))
        }
    }
}

fn check_points(points: &[Vec3]) -> Result<()> {
    let n = points.len();
    if n < 4 {
        return Err(InputError::new(format!(
            "points: a volume needs at least 4 points, got {n}"
        )));
    }
    if n > u32::MAX as usize - 1 {
        return Err(InputError::new(format!(
            "points: {n} points is more than the core indexes (2^32 - 1)"
        )));
    }
    if let Some(i) = points
        .par_iter()
        .position_first(|p| !p.iter().all(|x| x.is_finite()))
    {
        let p = points[i];
        return Err(InputError::new(format!(
            "points[{i}] is not finite: ({}, {}, {})",
            p[0], p[1], p[2]
        )));
    }
    Ok(())
}

fn vertex_index(value: i64, cell: usize, n_points: usize) -> Result<u32> {
    if value < 0 || value as u64 >= n_points as u64 {
        return Err(InputError::new(format!(
            "cell {cell} refers to vertex {value}, but vertex indices run from 0 to {}",
            n_points - 1
        )));
    }
    Ok(value as u32)
}

fn check_distinct(verts: &[u32], cell: usize) -> Result<()> {
    for (i, v) in verts.iter().enumerate() {
        if verts[..i].contains(v) {
            return Err(InputError::new(format!(
                "cell {cell} uses vertex {v} twice (a collapsed cell has no volume)"
            )));
        }
    }
    Ok(())
}

/// The first problem of cell `c`'s vertex list, in the order a reader meets them: an
/// index out of range, then a vertex used twice.
fn check_cell_vertices<T: Copy + Into<i64>>(cell: &[T], c: usize, n_points: usize) -> Result<()> {
    let mut verts = [0u32; 8]; // a hexahedron's eight vertices at most
    for (k, &v) in cell.iter().enumerate() {
        verts[k] = vertex_index(v.into(), c, n_points)?;
    }
    check_distinct(&verts[..cell.len()], c)
}

/// Cell `c` of a mixed list: its type, checked against its range of the connectivity.
fn check_mixed_cell(
    c: usize,
    conn: &[i64],
    types: &[i64],
    offsets: &[i64],
    n_points: usize,
) -> Result<CellType> {
    let kind = CellType::from_vtk(types[c]).ok_or_else(|| {
        InputError::new(format!(
            "cell {c} has unsupported VTK cell type {} (supported: 10 tetra, 12 hexahedron, 13 wedge, 14 pyramid)",
            types[c]
        ))
    })?;
    let (a, b) = (offsets[c], offsets[c + 1]);
    if !(0 <= a && a <= b && b <= conn.len() as i64) {
        return Err(InputError::new(format!(
            "offsets of cell {c} ({a}, {b}) are not an increasing range within the connectivity (length {})",
            conn.len()
        )));
    }
    if b - a != kind.vertex_count() as i64 {
        return Err(InputError::new(format!(
            "cell {c} is a {} with {} vertices in offsets (expected {})",
            kind.name(),
            b - a,
            kind.vertex_count()
        )));
    }
    check_cell_vertices(&conn[a as usize..b as usize], c, n_points)?;
    Ok(kind)
}

/// Checks every cell in parallel and reports the first bad one, as a serial reader would.
fn check_cells(input: &CellInput<'_>, n_points: usize) -> Result<()> {
    match input {
        CellInput::Uniform { kind, conn } => check_uniform(*kind, conn, n_points),
        CellInput::Adopted { kind, conn } => check_uniform(*kind, conn, n_points),
        CellInput::Mixed {
            conn,
            types,
            offsets,
        } => {
            let m = types.len();
            if m == 0 {
                return Err(InputError::new("cells: the mesh has no cells"));
            }
            if offsets.len() != m + 1 {
                return Err(InputError::new(format!(
                    "offsets must have one entry more than cell_types ({}), got {}",
                    m + 1,
                    offsets.len()
                )));
            }
            if offsets[0] != 0 || offsets[m] != conn.len() as i64 {
                return Err(InputError::new(format!(
                    "offsets must start at 0 and end at the connectivity length {}, got {} and {}",
                    conn.len(),
                    offsets[0],
                    offsets[m]
                )));
            }
            let check = |c: usize| check_mixed_cell(c, conn, types, offsets, n_points);
            match (0..m).into_par_iter().find_map_first(|c| check(c).err()) {
                Some(e) => Err(e),
                None => Ok(()),
            }
        }
    }
}

/// Every cell of a checked input, in the core's layout.
fn all_cells(input: CellInput<'_>) -> Cells {
    match input {
        CellInput::Uniform { kind, conn } => Cells::uniform(
            kind,
            Storage::owned(conn.par_iter().map(|&v| v as u32).collect()),
        ),
        CellInput::Adopted { kind, conn } => Cells::uniform(kind, Storage::adopted(conn)),
        CellInput::Mixed { conn, types, .. } => {
            let kinds = types
                .par_iter()
                .map(|&t| CellType::from_vtk(t).expect("types checked"))
                .collect();
            // The cells' ranges follow one another from 0 to the end (checked), so their
            // vertices are the connectivity itself.
            Cells::mixed(kinds, conn.par_iter().map(|&v| v as u32).collect())
        }
    }
}

/// Checks a one-type connectivity: whole cells, at least one, every cell's vertices.
fn check_uniform<T: Copy + Into<i64> + Sync>(
    kind: CellType,
    conn: &[T],
    n_points: usize,
) -> Result<()> {
    let n = kind.vertex_count();
    if !conn.len().is_multiple_of(n) {
        return Err(InputError::new(format!(
            "cells of type {} need {n} vertices each",
            kind.name()
        )));
    }
    if conn.is_empty() {
        return Err(InputError::new("cells: the mesh has no cells"));
    }
    match conn
        .par_chunks_exact(n)
        .enumerate()
        .find_map_first(|(c, cell)| check_cell_vertices(cell, c, n_points).err())
    {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// Signed volume of a cell (times six), from its outward faces fanned around the centroid.
/// Returns the volume (times six) and its permanent: the same sum with every product taken
/// in absolute value, the scale of its rounding error whatever the cell's shape.
fn signed_volume(points: &[Vec3], kind: CellType, verts: &[u32]) -> (f64, f64) {
    let n = verts.len() as f64;
    let mut centroid = [0.0; 3];
    for &v in verts {
        for k in 0..3 {
            centroid[k] += points[v as usize][k] / n;
        }
    }
    let (mut vol, mut permanent) = (0.0, 0.0);
    for face in kind.faces() {
        let p = |i: usize| points[verts[face[i]] as usize];
        for i in 1..face.len() - 1 {
            vol += orient3d(centroid, p(0), p(i), p(i + 1));
            let [a, b, c] = [p(0), p(i), p(i + 1)].map(|q| sub(q, centroid).map(f64::abs));
            permanent += a[0] * (b[1] * c[2] + b[2] * c[1])
                + a[1] * (b[2] * c[0] + b[0] * c[2])
                + a[2] * (b[0] * c[1] + b[1] * c[0]);
        }
    }
    (vol, permanent)
}

/// What `orient_cells` makes of a cell.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Orientation {
    Positive,
    Inverted,
    Flat,
}

fn orientation(points: &[Vec3], cells: &Cells, c: usize) -> Orientation {
    let (vol, permanent) = signed_volume(points, cells.kind(c), cells.vertices(c));
    // Flat when the volume is lost in its own rounding: relative to the permanent, so
    // the test means the same at any scale and for needles and plates alike.
    if !(vol.abs() > 1e-12 * permanent) {
        Orientation::Flat
    } else if vol < 0.0 {
        Orientation::Inverted
    } else {
        Orientation::Positive
    }
}

/// Mirrors inverted cells so every cell's faces point out, and counts them and sets their
/// bits (as `cell_bits`); lists (or refuses) flat ones.
/// An adopted connectivity is copied on the first mirrored cell (`Cells::vertices_mut`)
/// rather than keeping the fix-up beside it: every step of every method reads a cell's
/// vertices, and a second place to look would cost each of them a branch, while a mesh
/// given with inverted cells then pays the copy the caller's layout would have saved.
/// The volumes are computed in parallel, once; the cells that are not positive are
/// listed in order, so the first flat one is the one a serial pass would name.
fn orient_cells(
    points: &[Vec3],
    cells: &mut Cells,
    flat: FlatCells,
    kept: Option<&Kept>,
) -> Result<(usize, Vec<u64>, Vec<u32>)> {
    let shared: &Cells = cells;
    let odd: Vec<(u32, Orientation)> = (0..shared.len())
        .into_par_iter()
        .map(|c| (c as u32, orientation(points, shared, c)))
        .filter(|&(_, o)| o != Orientation::Positive)
        .collect();
    let (mut inverted, mut inverted_bits) = (0, Vec::new());
    let mut flat_ids = Vec::new();
    for (c, o) in odd {
        let c = c as usize;
        let kind = cells.kind(c);
        let verts = cells.vertices(c);
        if o == Orientation::Flat {
            if flat == FlatCells::Error {
                // Named as given, before a cull renumbered them.
                let (given, verts): (usize, Vec<u32>) = match kept {
                    Some(k) => (
                        k.cells[c] as usize,
                        verts.iter().map(|&v| k.points[v as usize]).collect(),
                    ),
                    None => (c, verts.to_vec()),
                };
                return Err(InputError::new(format!(
                    "cell {given} ({}, vertices {verts:?}) has zero volume; pass flat_cells=\"keep\" to render such cells as empty",
                    kind.name()
                )));
            }
            flat_ids.push(c as u32);
        } else {
            let mirrored: Vec<u32> = kind.mirror().iter().map(|&i| verts[i]).collect();
            cells.vertices_mut(c).copy_from_slice(&mirrored);
            inverted += 1;
            if inverted_bits.is_empty() {
                inverted_bits = vec![0u64; cells.len().div_ceil(64)];
            }
            inverted_bits[c / 64] |= 1 << (c % 64);
        }
    }
    Ok((inverted, inverted_bits, flat_ids))
}

/// A bit for each of `n_cells` cells, set for `ids`; no words at all when there are none,
/// so a mesh without such cells pays nothing.
fn cell_bits(ids: &[u32], n_cells: usize) -> Vec<u64> {
    if ids.is_empty() {
        return Vec::new();
    }
    let mut bits = vec![0u64; n_cells.div_ceil(64)];
    for &c in ids {
        bits[c as usize / 64] |= 1 << (c % 64);
    }
    bits
}

/// Whether cell `c`'s bit is set in `cell_bits`'s words (none set when there are none).
#[inline]
fn cell_bit(bits: &[u64], c: u32) -> bool {
    bits.get(c as usize / 64)
        .is_some_and(|w| w >> (c % 64) & 1 != 0)
}

/// Gives each external face of a flat cell the side that looks out of the volume: a flat
/// cell's vertex order says nothing of it, so the face would let rays in from the side of
/// the real cells behind it (and none from outside). The real cells across the flat
/// cell's other faces lie behind its outside; where they lie on both sides, or there are
/// none, either side may be the way in.
fn orient_flat_boundary(
    points: &[Vec3],
    cells: &Cells,
    neighbors: &FaceNeighbors,
    flat_bits: &[u64],
    boundary: &mut [BoundaryFace],
) {
    if flat_bits.is_empty() {
        return;
    }
    let is_flat = |c: u32| cell_bit(flat_bits, c);
    for b in boundary.iter_mut().filter(|b| is_flat(b.cell)) {
        let c = b.cell as usize;
        let tris = CellTriangles::of(cells.kind(c), cells.vertices(c));
        let p = |v: u32| points[v as usize];
        // The face's plane, from its triangle of largest area.
        let Some((a, normal)) = tris
            .as_slice()
            .iter()
            .filter(|t| t.face == b.face)
            .map(|t| {
                (
                    p(t.verts[0]),
                    cross(
                        sub(p(t.verts[1]), p(t.verts[0])),
                        sub(p(t.verts[2]), p(t.verts[0])),
                    ),
                )
            })
            .max_by(|x, y| dot(x.1, x.1).total_cmp(&dot(y.1, y.1)))
        else {
            continue;
        };
        let (mut behind, mut ahead) = (false, false);
        for f in 0..cells.kind(c).face_count() {
            let d = neighbors.across(cells, c, f);
            if d as usize == c || is_flat(d) {
                continue;
            }
            let verts = cells.vertices(d as usize);
            let mut centroid = [0.0; 3];
            for &v in verts {
                for (sum, x) in centroid.iter_mut().zip(p(v)) {
                    *sum += x / verts.len() as f64;
                }
            }
            let side = dot(normal, sub(centroid, a));
            behind |= side < 0.0;
            ahead |= side > 0.0;
        }
        b.facing = match (behind, ahead) {
            (true, false) => Facing::Outward,
            (false, true) => Facing::Inward,
            _ => Facing::Both,
        };
    }
}

fn read_scalars(input: ScalarInput<'_>, n_points: usize, n_cells: usize) -> Result<Scalars> {
    let (stored, per_point) = match input {
        ScalarInput::None => return Ok(Scalars::Constant),
        ScalarInput::Point(v) => (rounded(v), true),
        ScalarInput::Cell(v) => (rounded(v), false),
        ScalarInput::AdoptedPoint(v) => (Storage::adopted(v), true),
        ScalarInput::AdoptedCell(v) => (Storage::adopted(v), false),
    };
    let (name, expected, what) = if per_point {
        ("point_scalars", n_points, "points")
    } else {
        ("cell_scalars", n_cells, "cells")
    };
    if stored.len() != expected {
        return Err(InputError::new(format!(
            "{name} has {} values but the mesh has {expected} {what}",
            stored.len()
        )));
    }
    Ok(if per_point {
        Scalars::Point(stored)
    } else {
        Scalars::Cell(stored)
    })
}

/// The field of the cells and points a cull kept (all of it without a cull), and how many
/// of its values are NaN or infinite: counted after rounding to f32, where a finite double
/// beyond f32's range becomes infinite.
fn kept_scalars(scalars: Scalars, kept: Option<&Kept>) -> (Scalars, usize) {
    let scalars = match (scalars, kept) {
        (Scalars::Point(v), Some(k)) => Scalars::Point(kept_values(&k.points, &v)),
        (Scalars::Cell(v), Some(k)) => Scalars::Cell(kept_values(&k.cells, &v)),
        (scalars, _) => scalars,
    };
    let nonfinite = match &scalars {
        Scalars::Constant => 0,
        Scalars::Point(v) | Scalars::Cell(v) => v.par_iter().filter(|v| !v.is_finite()).count(),
    };
    (scalars, nonfinite)
}

fn rounded(values: &[f64]) -> Storage<f32> {
    Storage::owned(values.par_iter().map(|&v| v as f32).collect())
}

/// The cells given and the bounding box of every point given: the mesh's own, or those of
/// the grid a culled read kept it of (which must hold it).
fn given(points: &[Vec3], n_cells: usize, whole: Option<Whole>) -> Result<(usize, [Vec3; 2])> {
    let bounds = bounding_box(points);
    let Some(whole) = whole else {
        return Ok((n_cells, bounds));
    };
    let [lo, hi] = whole.bounds;
    let inside = (0..3).all(|k| lo[k] <= bounds[0][k] && bounds[1][k] <= hi[k]);
    if whole.cells < n_cells || (!points.is_empty() && !inside) {
        return Err(InputError::new(format!(
            "whole ({} cells, bounds {:?}) does not hold the mesh ({n_cells} cells, bounds {bounds:?}): not the grid it was read from",
            whole.cells, whole.bounds
        )));
    }
    Ok((whole.cells, whole.bounds))
}

pub(crate) fn bounding_box(points: &[Vec3]) -> [Vec3; 2] {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    [lo, hi]
}

/// A hint that the cache line at `address` will be read soon (no effect on what is computed; on
/// targets without a prefetch instruction, none at all).
#[inline(always)]
fn prefetch<T>(address: *const T) {
    // SAFETY: SSE is part of x86_64 (the intrinsic is unsafe only for want of a
    // `target_feature` on this function), and a prefetch reads nothing: any address is sound.
    #[cfg(target_arch = "x86_64")]
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(address.cast())
    };
    #[cfg(not(target_arch = "x86_64"))]
    let _ = address;
}
