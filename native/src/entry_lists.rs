//! Per-pixel lists of entry points (section 3.1, after Bunyk et al.): the front-facing
//! external faces are projected on the screen, and every pixel they cover gets the point
//! where its ray enters the volume through them, sorted along the ray.
//!
//! Faces are binned into screen tiles once per view; a tile's lists are built just before
//! its rays are marched and dropped after, so the lists never exist for the whole image
//! at once (the memory of EME stays flat as the image grows).

use crate::camera::{Camera, Projection};
use crate::cell_types::{sorted_triangle, CellTriangle, CellTriangles};
use crate::face_neighbors::Facing;
use crate::face_source::FaceSource;
use crate::geometry::{add, cross, dot, scale, sub};
use crate::mesh::Mesh;
use crate::output::{Tile, TILE};
use crate::point_location::StartLocator;
use crate::ray::Ray;
use crate::scene::Scene;
use rayon::prelude::*;

/// A point where a ray enters the volume through an external face (or, for a ray that
/// starts inside the volume, its start, with no entry triangle).
#[derive(Clone, Copy, Debug)]
pub struct Entry {
    pub t: f64,
    /// The field at the entry point.
    pub s: f64,
    pub cell: u32,
    /// The entry triangle among the cell's triangles, or `NO_TRIANGLE`.
    pub local: u8,
    /// The face of the cell the entry triangle belongs to, or `NO_TRIANGLE`.
    pub face: u8,
    /// The ray enters through the inside of the face, not at one of its edges or vertices
    /// (where it may only touch the volume).
    pub through_face: bool,
}

pub const NO_TRIANGLE: u8 = u8::MAX;

/// Where a ray starting inside the volume starts: its clip start (or origin), in the cell
/// that holds it.
pub fn start_entry(locator: &StartLocator<'_>, ray: &Ray) -> Option<Entry> {
    let t = ray.t_min.max(0.0);
    let (cell, s) = locator.locate(add(ray.origin, scale(ray.dir, t)))?;
    Some(Entry {
        t,
        s,
        cell,
        local: NO_TRIANGLE,
        face: NO_TRIANGLE,
        through_face: true,
    })
}

/// A front-facing external triangle and the pixels (region coordinates, inclusive) its
/// projection may cover. It keeps the triangle itself: every pixel of its tiles tests it,
/// and splitting the cell's faces again for each test would cost more than the test.
#[derive(Clone, Copy, Debug)]
struct ProjectedTriangle {
    cell: u32,
    tri: CellTriangle,
    facing: Facing,
    cols: (u32, u32),
    rows: (u32, u32),
}

/// The projected front faces of one view, binned into tiles.
pub struct BoundaryProjection {
    tris: Vec<ProjectedTriangle>,
    /// `bins[bin_offsets[t]..bin_offsets[t + 1]]` are the triangles overlapping tile `t`.
    bin_offsets: Vec<u32>,
    bins: Vec<u32>,
}

impl BoundaryProjection {
    pub fn build(mesh: &Mesh, camera: &Camera) -> BoundaryProjection {
        let (w, h) = camera.region_size();
        let tiles_x = w.div_ceil(TILE);
        let tiles_y = h.div_ceil(TILE);
        let tris: Vec<ProjectedTriangle> = mesh
            .boundary_faces
            .par_iter()
            .flat_map_iter(|b| {
                let cells = &mesh.cells;
                let tris =
                    CellTriangles::of(cells.kind(b.cell as usize), cells.vertices(b.cell as usize));
                tris.as_slice()
                    .iter()
                    .filter(|t| t.face == b.face)
                    .filter_map(|t| project(mesh, camera, b.cell, *t, b.facing))
                    .collect::<Vec<_>>()
            })
            .collect();
        let tile_range = |lo: u32, hi: u32| (lo as usize / TILE, hi as usize / TILE);
        let mut bin_offsets = vec![0u32; tiles_x * tiles_y + 1];
        for t in &tris {
            let (tx0, tx1) = tile_range(t.cols.0, t.cols.1);
            let (ty0, ty1) = tile_range(t.rows.0, t.rows.1);
            for ty in ty0..=ty1 {
                for tx in tx0..=tx1 {
                    bin_offsets[ty * tiles_x + tx + 1] += 1;
                }
            }
        }
        for i in 0..tiles_x * tiles_y {
            bin_offsets[i + 1] += bin_offsets[i];
        }
        let mut fill = bin_offsets.clone();
        let mut bins = vec![0u32; *bin_offsets.last().unwrap_or(&0) as usize];
        for (i, t) in tris.iter().enumerate() {
            let (tx0, tx1) = tile_range(t.cols.0, t.cols.1);
            let (ty0, ty1) = tile_range(t.rows.0, t.rows.1);
            for ty in ty0..=ty1 {
                for tx in tx0..=tx1 {
                    let slot = &mut fill[ty * tiles_x + tx];
                    bins[*slot as usize] = i as u32;
                    *slot += 1;
                }
            }
        }
        BoundaryProjection {
            tris,
            bin_offsets,
            bins,
        }
    }

    pub fn bytes(&self) -> usize {
        self.tris.len() * std::mem::size_of::<ProjectedTriangle>()
            + (self.bin_offsets.len() + self.bins.len()) * 4
    }

    /// Builds the sorted entry lists of every pixel of `tile` into `lists`, seen by
    /// `scene`'s camera; a pixel that sees nothing (`Scene::sees_nothing`) gets none.
    pub fn tile_entries<S: FaceSource>(
        &self,
        scene: &Scene<'_>,
        faces: &S,
        tile: &Tile,
        lists: &mut TileEntries,
    ) {
        let mesh = scene.mesh;
        lists.clear();
        let candidates = &self.bins
            [self.bin_offsets[tile.index] as usize..self.bin_offsets[tile.index + 1] as usize];
        for (row, col) in tile.pixels() {
            let seen = if scene.sees_nothing(row, col) {
                &[][..]
            } else {
                candidates
            };
            let ray = scene.camera.region_ray(row, col);
            let start = lists.entries.len();
            for &i in seen {
                let p = self.tris[i as usize];
                let (c, r) = (col as u32, row as u32);
                if c < p.cols.0 || c > p.cols.1 || r < p.rows.0 || r > p.rows.1 {
                    continue;
                }
                let (sorted, flipped) = sorted_triangle(p.tri.verts);
                let Some(hit) = faces.hit(&ray, p.cell, &p.tri, sorted) else {
                    continue;
                };
                // Entering: crossing against the outward normal, in front of the camera.
                let against = hit.positive == flipped;
                let entering = match p.facing {
                    Facing::Outward => against,
                    Facing::Inward => !against,
                    Facing::Both => true,
                };
                if !entering || !(hit.t > 0.0) {
                    continue;
                }
                let s = mesh.scalar_at(p.cell, sorted, hit.lambda);
                // On the split diagonal of a quad, the ray enters through the inside of
                // the face all the same (both halves report it; the march takes one).
                let through_face = !hit.on_edge || p.tri.on_diagonal_only(sorted, hit.zeros);
                lists.entries.push(Entry {
                    t: hit.t,
                    s,
                    cell: p.cell,
                    local: p.tri.local,
                    face: p.tri.face,
                    through_face,
                });
            }
            lists.entries[start..].sort_by(|a, b| {
                a.t.total_cmp(&b.t)
                    .then(a.cell.cmp(&b.cell))
                    .then(a.local.cmp(&b.local))
            });
            lists.offsets.push(lists.entries.len() as u32);
        }
    }
}

/// The entry lists of one tile's pixels, in row-major order within the tile.
#[derive(Default)]
pub struct TileEntries {
    offsets: Vec<u32>,
    entries: Vec<Entry>,
}

impl TileEntries {
    fn clear(&mut self) {
        self.offsets.clear();
        self.offsets.push(0);
        self.entries.clear();
    }

    pub fn pixel(&self, i: usize) -> &[Entry] {
        &self.entries[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }

    pub fn bytes(&self) -> usize {
        self.offsets.capacity() * 4 + self.entries.capacity() * std::mem::size_of::<Entry>()
    }
}

/// Projects one external triangle if its outside (`facing`) faces the camera; None when it
/// faces away, lies behind the camera or outside the region.
fn project(
    mesh: &Mesh,
    camera: &Camera,
    cell: u32,
    tri: CellTriangle,
    facing: Facing,
) -> Option<ProjectedTriangle> {
    let view = camera.view_frame();
    let verts = tri.verts;
    let [a, b, c] = verts.map(|v| sub(mesh.points[v as usize], view.eye));
    let outward = cross(sub(b, a), sub(c, a));
    let toward = match view.projection {
        Projection::Perspective => dot(a, outward),
        Projection::Orthographic => dot(view.axis, outward),
    };
    let front = match facing {
        Facing::Outward => toward < 0.0,
        Facing::Inward => toward > 0.0,
        Facing::Both => toward != 0.0,
    };
    if !front {
        return None;
    }
    let (cols, rows) = camera.pixel_bounds(verts.map(|v| mesh.points[v as usize]))?;
    Some(ProjectedTriangle {
        cell,
        tri,
        facing,
        cols,
        rows,
    })
}
