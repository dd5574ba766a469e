//! ME-Raycast (section 3.1) and its `Faces_VEC`: triangular faces created on demand, only
//! when a ray meets them, with their parameters computed once per view.
//!
//! Each cell's `Triangular_Faces` slot holds the index of its triangle in `Faces_VEC`, or
//! `UNSET` until a ray first tests it. The creating thread appends the record and publishes
//! its index in the cell's slot and in the slot of the cell across the face, so a face
//! shared by two cells is usually stored once (two threads racing on the same face may
//! both append; the loser's record is never used and is counted). Records persist across
//! renders; when the view changes only their parameters are recomputed.
//!
//! A record is the face's parameters and nothing else (the paper's face is some 52 bytes:
//! section 3.2 saves "about 52 Mb" per million faces without it): the words of its three
//! edges, 72 bytes in perspective, 96 in orthographic, without the alpha that a
//! perspective view makes 0 for every edge (all rays start at the eye,
//! `ray_triangle::EdgeParams`), and without the face's vertices: a new view finds them
//! through the cells whose slots refer to the record. The parameters stay the f64 values
//! EME computes, which the exact edge signs start from, so ME and EME decide alike.

use crate::camera::{Projection, ViewFrame};
use crate::cell_types::{sorted_triangle, CellTriangle, CellTriangles};
use crate::cells::Cells;
use crate::face_source::{neighbor_across, FaceSource};
use crate::mesh::Mesh;
use crate::output::{Rendered, VolumeRendered};
use crate::ray::Ray;
use crate::ray_triangle::{
    intersect, intersect_sharing, triangle_params, EdgeValues, Hit, TriangleParams,
};
use crate::scene::Scene;
use crate::traversal::cast_rays;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU32, AtomicU64, AtomicUsize, Ordering};
use std::sync::OnceLock;

const UNSET: u32 = u32::MAX;
/// Records per allocation: memory grows with the faces met, a chunk at a time.
const CHUNK: usize = 256;

/// The words of an edge a record stores under `projection`: a perspective edge's alpha is
/// 0 for every ray, so only its gamma is kept.
fn edge_words(projection: Projection) -> usize {
    match projection {
        Projection::Perspective => 3,
        Projection::Orthographic => 4,
    }
}

/// `CHUNK` records of `3 * edge_words` f64 bits each. Atomic words, because a record is
/// written by the thread that creates it and read by others once its index is published
/// in a slot (release then acquire: the reader sees every word). Relaxed atomic loads and
/// stores are plain moves on the targets we build for, and need no per-record lock.
type Chunk = Box<[AtomicU64]>;

fn new_chunk(edge_words: usize) -> Chunk {
    (0..CHUNK * 3 * edge_words)
        .map(|_| AtomicU64::new(0))
        .collect()
}

pub struct FacesVec {
    view: Option<ViewFrame>,
    /// Words per edge in the records (`edge_words` of the view's projection).
    edge_words: usize,
    /// Per cell-local triangle: its index in the records, or UNSET.
    triangular_faces: Vec<AtomicU32>,
    /// First slot of each cell, for mixed meshes (uniform ones compute it).
    tri_offsets: Option<Vec<u32>>,
    tris_per_cell: usize,
    chunks: Vec<OnceLock<Chunk>>,
    len: AtomicUsize,
}

impl FacesVec {
    pub fn new(cells: &Cells) -> FacesVec {
        let (tri_offsets, slots, tris_per_cell) = if cells.is_mixed() {
            let mut offsets = Vec::with_capacity(cells.len() + 1);
            let mut total = 0u32;
            for c in 0..cells.len() {
                offsets.push(total);
                total += cells.kind(c).triangle_count() as u32;
            }
            offsets.push(total);
            (Some(offsets), total as usize, 0)
        } else {
            let per = if cells.is_empty() {
                0
            } else {
                cells.kind(0).triangle_count()
            };
            (None, cells.len() * per, per)
        };
        // Races can append a few records more than there are slots; twice the slots is a
        // bound no render reaches, and past it parameters are simply not cached.
        let chunk_count = (2 * slots).div_ceil(CHUNK) + 1;
        FacesVec {
            view: None,
            edge_words: edge_words(Projection::Perspective),
            triangular_faces: (0..slots).map(|_| AtomicU32::new(UNSET)).collect(),
            tri_offsets,
            tris_per_cell,
            chunks: (0..chunk_count).map(|_| OnceLock::new()).collect(),
            len: AtomicUsize::new(0),
        }
    }

    /// Makes the stored parameters those of `view`, recomputing every existing record
    /// when the view changed ("only the faces parameters must be recomputed"). A record's
    /// face is found from a cell whose slot refers to it (a record does not keep its
    /// vertices, to stay small). Race losers, referred to by no slot, are never read again.
    pub fn prepare(&mut self, view: ViewFrame, mesh: &Mesh) {
        if self.view == Some(view) {
            return;
        }
        let words = edge_words(view.projection);
        if words != self.edge_words {
            // Another projection stores another number of words: the chunks are remade
            // at the new size and every referred record written below.
            for chunk in self.chunks.iter_mut().filter_map(|c| c.get_mut()) {
                *chunk = new_chunk(words);
            }
            self.edge_words = words;
        }
        self.view = Some(view);
        let len = *self.len.get_mut();
        if len == 0 {
            return; // a new FacesVec: nothing to recompute
        }
        // One bit per record, for this pass only: the first of its cells to reach a record
        // recomputes it, the other skips it (half the work on a mesh of shared faces).
        let recomputed: Vec<AtomicU64> = (0..len.div_ceil(64)).map(|_| AtomicU64::new(0)).collect();
        let this = &*self;
        let cells = &mesh.cells;
        (0..cells.len()).into_par_iter().for_each(|c| {
            let first = this.slot(c as u32, 0);
            let kind = cells.kind(c);
            let slots = &this.triangular_faces[first..first + kind.triangle_count()];
            if slots.iter().all(|s| s.load(Ordering::Relaxed) == UNSET) {
                return;
            }
            for t in CellTriangles::of(kind, cells.vertices(c)).as_slice() {
                let index = slots[t.local as usize].load(Ordering::Relaxed);
                let bit = 1u64 << (index % 64);
                if index != UNSET
                    && recomputed[index as usize / 64].fetch_or(bit, Ordering::Relaxed) & bit == 0
                {
                    this.write(
                        index,
                        &triangle_params(&view, &mesh.points, sorted_triangle(t.verts).0),
                    );
                }
            }
        });
    }

    /// Faces created so far (records appended, including race losers).
    pub fn created(&self) -> usize {
        self.len
            .load(Ordering::Relaxed)
            .min(self.chunks.len() * CHUNK)
    }

    /// Bytes of the cells' `Triangular_Faces` slots and of the records allocated so far.
    pub fn bytes(&self) -> [(&'static str, usize); 2] {
        let triangular_faces =
            self.triangular_faces.len() * 4 + self.tri_offsets.as_ref().map_or(0, |o| o.len() * 4);
        let allocated = self.chunks.iter().filter(|c| c.get().is_some()).count();
        let faces_vec = allocated * CHUNK * 3 * self.edge_words * 8
            + self.chunks.len() * std::mem::size_of::<OnceLock<Chunk>>();
        [
            ("triangular_faces", triangular_faces),
            ("faces_vec", faces_vec),
        ]
    }

    fn slot(&self, cell: u32, local: u8) -> usize {
        match &self.tri_offsets {
            Some(offsets) => offsets[cell as usize] as usize + local as usize,
            None => cell as usize * self.tris_per_cell + local as usize,
        }
    }

    /// The words of record `index`, if its chunk exists.
    #[inline]
    fn words(&self, index: u32) -> Option<&[AtomicU64]> {
        let i = index as usize;
        let size = 3 * self.edge_words;
        Some(&self.chunks.get(i / CHUNK)?.get()?[(i % CHUNK) * size..][..size])
    }

    /// The parameters of record `index`. Each projection reads its record as an array of
    /// known length, so that the reads need no bounds checks (this is ME's hot path).
    #[inline]
    fn record(&self, index: u32) -> Option<TriangleParams> {
        let words = self.words(index)?;
        let f = |w: &AtomicU64| f64::from_bits(w.load(Ordering::Relaxed));
        let edges = if self.edge_words == 3 {
            let w: &[AtomicU64; 9] = words.try_into().ok()?;
            let edge = |k: usize| [0.0, f(&w[k]), f(&w[k + 1]), f(&w[k + 2])];
            [edge(0), edge(3), edge(6)]
        } else {
            let w: &[AtomicU64; 12] = words.try_into().ok()?;
            let edge = |k: usize| [f(&w[k]), f(&w[k + 1]), f(&w[k + 2]), f(&w[k + 3])];
            [edge(0), edge(4), edge(8)]
        };
        Some(TriangleParams { edges })
    }

    /// Stores `params` in record `index`, as `record` reads it back.
    #[inline]
    fn write(&self, index: u32, params: &TriangleParams) {
        let Some(words) = self.words(index) else {
            return;
        };
        let e = &params.edges;
        if self.edge_words == 3 {
            let Ok(w) = <&[AtomicU64; 9]>::try_from(words) else {
                return;
            };
            // A perspective record drops each edge's alpha, the first of its four words.
            for i in 0..3 {
                for k in 0..3 {
                    w[3 * i + k].store(e[i][k + 1].to_bits(), Ordering::Relaxed);
                }
            }
        } else {
            let Ok(w) = <&[AtomicU64; 12]>::try_from(words) else {
                return;
            };
            for i in 0..3 {
                for k in 0..4 {
                    w[4 * i + k].store(e[i][k].to_bits(), Ordering::Relaxed);
                }
            }
        }
    }

    /// Appends a record; None once the (never reached) capacity is exhausted.
    fn append(&self, params: &TriangleParams) -> Option<u32> {
        let i = self.len.fetch_add(1, Ordering::Relaxed);
        self.chunks
            .get(i / CHUNK)?
            .get_or_init(|| new_chunk(self.edge_words));
        let index = u32::try_from(i).ok().filter(|&i| i != UNSET)?;
        self.write(index, params);
        Some(index)
    }
}

/// `Faces_VEC` of one render: the records and the mesh they index.
pub struct StoredFaces<'a> {
    pub faces: &'a FacesVec,
    pub mesh: &'a Mesh,
    pub view: ViewFrame,
}

impl FaceSource for StoredFaces<'_> {
    fn hit(&self, ray: &Ray, cell: u32, tri: &CellTriangle, sorted: [u32; 3]) -> Option<Hit> {
        intersect(
            ray,
            &self.params(cell, tri, sorted),
            &self.mesh.points,
            sorted,
        )
    }

    /// The face's record is read (created on its first test) only when one of its edges
    /// is not known yet: a face whose edges the march knows needs no parameters.
    fn hit_sharing<const N: usize>(
        &self,
        ray: &Ray,
        cell: u32,
        tri: &CellTriangle,
        sorted: [u32; 3],
        values: &mut EdgeValues<N>,
        slots: [usize; 3],
    ) -> Option<Hit> {
        let mut params = None;
        intersect_sharing(ray, &self.mesh.points, sorted, values, slots, |i| {
            params
                .get_or_insert_with(|| self.params(cell, tri, sorted))
                .edges[i]
        })
    }

    #[inline]
    fn across(&self, cell: u32, tri: &CellTriangle) -> u32 {
        neighbor_across(self.mesh, cell, tri)
    }

    /// One ray at a time: a step reads the records of the faces its ray met last, which
    /// five other rays' steps between would push out of the caches (six in flight made a
    /// step 13-25 % slower on Blunt Fin and Oxygen Post at 256², one thread, CPU time).
    fn interleaves_rays(&self) -> bool {
        false
    }
}

impl StoredFaces<'_> {
    /// The stored parameters of a face, created on the first test of it.
    fn params(&self, cell: u32, tri: &CellTriangle, sorted: [u32; 3]) -> TriangleParams {
        let faces = self.faces;
        let slot = &faces.triangular_faces[faces.slot(cell, tri.local)];
        let index = slot.load(Ordering::Acquire);
        if index != UNSET {
            if let Some(params) = faces.record(index) {
                return params;
            }
        }
        let params = triangle_params(&self.view, &self.mesh.points, sorted);
        let Some(index) = faces.append(&params) else {
            return params;
        };
        if slot
            .compare_exchange(UNSET, index, Ordering::Release, Ordering::Relaxed)
            .is_ok()
        {
            self.share_with_neighbor(cell, tri, sorted, index);
        }
        params
    }

    /// Publishes a new face in the slot of the cell across it, so it is created once.
    fn share_with_neighbor(&self, cell: u32, tri: &CellTriangle, sorted: [u32; 3], index: u32) {
        let cells = &self.mesh.cells;
        let other = self
            .mesh
            .face_neighbors
            .across(cells, cell as usize, tri.face as usize);
        if other == cell {
            return;
        }
        let theirs = CellTriangles::of(cells.kind(other as usize), cells.vertices(other as usize));
        if let Some(t) = theirs
            .as_slice()
            .iter()
            .find(|t| sorted_triangle(t.verts).0 == sorted)
        {
            let slot = &self.faces.triangular_faces[self.faces.slot(other, t.local)];
            let _ = slot.compare_exchange(UNSET, index, Ordering::Release, Ordering::Relaxed);
        }
    }
}

/// An ME render: `Faces_VEC` kept in `cached` between renders of the mesh (made by the
/// first, its parameters recomputed when the view changed), then the shared march.
/// Several volumes (`scenes[v]`, its `Faces_VEC` kept in `cached[v]`) are marched together.
pub fn render(scenes: &[Scene<'_>], cached: Vec<&mut Option<FacesVec>>) -> Rendered {
    let mut faces: Vec<StoredFaces<'_>> = Vec::with_capacity(scenes.len());
    for (scene, slot) in scenes.iter().zip(cached) {
        let (mesh, view) = (scene.mesh, scene.camera.view_frame());
        let stored = slot.get_or_insert_with(|| FacesVec::new(&mesh.cells));
        stored.prepare(view, mesh);
        faces.push(StoredFaces {
            faces: stored,
            mesh,
            view,
        });
    }
    let (tiles, entry_lists) = cast_rays(scenes, &faces);
    let volumes = faces
        .iter()
        .zip(entry_lists)
        .map(|(f, lists)| {
            let mut bytes = f.mesh.adjacency_bytes().to_vec();
            // After the march: the records are those the rays created.
            bytes.extend(f.faces.bytes());
            bytes.push(lists);
            VolumeRendered {
                bytes,
                faces_created: Some(f.faces.created()),
            }
        })
        .collect();
    Rendered { tiles, volumes }
}

#[cfg(test)]
mod tests {
    use super::{FacesVec, StoredFaces, UNSET};
    use crate::cell_types::{sorted_triangle, CellTriangle, CellTriangles};
    use crate::ray_triangle::triangle_params;
    use crate::traversal::tests::{assert_tetra_step_is_the_chord, lattice_tetrahedra};
    use std::sync::atomic::Ordering;

    #[test]
    fn the_tetrahedron_step_decides_as_the_chord_through_vertices_and_edges() {
        let mesh = lattice_tetrahedra();
        let cameras = crate::traversal::tests::cameras(&mesh);
        let stored: Vec<FacesVec> = cameras
            .iter()
            .map(|camera| {
                let mut faces = FacesVec::new(&mesh.cells);
                faces.prepare(camera.view_frame(), &mesh);
                faces
            })
            .collect();
        let index = |camera: &crate::camera::Camera| {
            cameras
                .iter()
                .position(|c| c.view_frame() == camera.view_frame())
                .unwrap()
        };
        assert_tetra_step_is_the_chord(&mesh, |camera| StoredFaces {
            faces: &stored[index(camera)],
            mesh: &mesh,
            view: camera.view_frame(),
        });
    }

    /// One `Faces_VEC` through views of both projections in turn: after each new view the
    /// records created under the earlier ones hold exactly the parameters EME computes
    /// for it, though a record keeps neither its vertices nor a perspective alpha.
    #[test]
    fn a_new_view_recomputes_every_record_as_eme_computes_it() {
        let mesh = lattice_tetrahedra();
        let cameras = crate::traversal::tests::cameras(&mesh);
        let mut faces = FacesVec::new(&mesh.cells);
        let triangles: Vec<(u32, CellTriangle)> = (0..mesh.cells.len())
            .flat_map(|c| {
                CellTriangles::of(mesh.cells.kind(c), mesh.cells.vertices(c))
                    .as_slice()
                    .iter()
                    .map(|t| (c as u32, *t))
                    .collect::<Vec<_>>()
            })
            .collect();
        for (k, camera) in cameras.iter().chain(cameras.iter().rev()).enumerate() {
            let view = camera.view_frame();
            faces.prepare(view, &mesh);
            // Half the views create records, on every other cell, so that the records
            // recomputed were made under another view, perhaps another projection.
            if k % 2 == 0 {
                let source = StoredFaces {
                    faces: &faces,
                    mesh: &mesh,
                    view,
                };
                for (c, t) in triangles.iter().filter(|(c, _)| c % 2 == k as u32 / 2 % 2) {
                    source.params(*c, t, sorted_triangle(t.verts).0);
                }
            }
            let mut checked = 0;
            for (c, t) in &triangles {
                let index = faces.triangular_faces[faces.slot(*c, t.local)].load(Ordering::Relaxed);
                if index == UNSET {
                    continue;
                }
                assert_eq!(
                    faces.record(index),
                    Some(triangle_params(
                        &view,
                        &mesh.points,
                        sorted_triangle(t.verts).0
                    ))
                );
                checked += 1;
            }
            assert!(checked > 0);
        }
    }
}
