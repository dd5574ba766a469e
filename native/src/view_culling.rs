//! View culling (issue #28): before a mesh is built, the cells no ray of the views it is
//! built for can reach are dropped, so a close-up of a large mesh builds the structures of
//! the cells in view only.
//!
//! A view is a camera (in the mesh's space) with its region and how far its render's
//! samples reach (`Reach`, from its `Sampling`): the pixel-centre rays pass through the centres of the region's
//! pixels, from the camera point (perspective) or the camera plane (orthographic) on;
//! anti-aliasing's samples move a ray up to Filter Size pixels (`pixel_filter::offset`),
//! and a thin lens starts it at a lens point p (|p.x| <= radius / ratio, |p.y| <= radius)
//! aimed at the pixel's point in the plane of focus, depth f (`Camera::sample_view`). At
//! depth d such a ray's x is p.x (1 - d/f) + x d for a frame point x, so within
//! radius / ratio (1 + d/f) of the pinhole's: each side plane of the frustum is moved out
//! by that, a plane no longer through the camera point, and the points behind the lens
//! plane are outside as no ray goes there. A cell is dropped when, for every view, all
//! its vertices lie strictly outside one plane of the view's frustum, widened by
//! `PIXEL_MARGIN` pixels (and the samples' reach) beyond the region: the cell (convex hull
//! of its vertices) then lies outside every view, and no ray of theirs meets it or a face
//! it shares with a kept cell (the new external faces a cull makes are faces of dropped
//! cells). Conservative: a kept cell may still be unseen.
//!
//! The clip range culls nothing but what lies behind an orthographic camera's plane: a
//! march starts at the first external face in front of the camera, before the clip start,
//! and takes one step into the cell where the clip end lies or into the first one it enters
//! past it (the Cells pass counts those steps), so cells outside the clip range are visited.
//!
//! The kept cells and the points they use are renumbered in their order, so every
//! order-dependent choice (a quad's split diagonal through its smallest vertex index,
//! ZSweep's sweep of the vertices, ties between entry points and candidate cells) comes
//! out the same; the mesh keeps the bounding box and cell count of the whole grid for its
//! tolerances and typical cell size (`Mesh::cells_given`), so the images are those of the
//! whole mesh, bit for bit.

use crate::camera::{Camera, Projection};
use crate::cell_types::CellType;
use crate::cells::Cells;
use crate::geometry::{l1, Vec3};
use crate::mesh_input::CellInput;
use crate::storage::Storage;
use rayon::prelude::*;
use std::ops::Range;

/// Pixels the frustum reaches beyond its region on every side: pixel-centre rays lie half a
/// pixel inside the region's edge; the rest is room for rounding.
const PIXEL_MARGIN: f64 = 1.0;

/// A view a mesh is built for: a camera in the mesh's space and how far its render's
/// rays reach beyond the pixel centres' (see the module's comment).
#[derive(Clone, Copy, Debug)]
pub struct View {
    pub camera: Camera,
    pub reach: Reach,
}

/// How far a render's rays stray from its pixel-centre rays (`Sampling::reach`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reach {
    /// Pixels a sample's ray is moved at most (the pixel filter's size).
    pub pixels: f64,
    /// A lens's most distance from the camera point in camera-space x and y, and its
    /// focus depth; None for a pinhole.
    pub lens: Option<((f64, f64), f64)>,
}

impl Reach {
    /// The pixel-centre rays only.
    pub const CENTRE: Reach = Reach {
        pixels: 0.0,
        lens: None,
    };
}

impl View {
    /// The view of one ray through each pixel centre.
    pub fn centre(camera: Camera) -> View {
        View {
            camera,
            reach: Reach::CENTRE,
        }
    }
}

/// Relative slack of a plane test (the rounding of a point mapped into camera space is a
/// few ulps of its distance from the camera).
const ROUNDING: f64 = 1e-9;

/// A view's frustum in its camera's space: x and y of the region's rectangle (widened by
/// `PIXEL_MARGIN`) at distance 1 (perspective) or in camera units (orthographic).
struct Frustum {
    camera: Camera,
    x: (f64, f64),
    y: (f64, f64),
    /// The lens's reach (x, y) at depth 0 and its focus depth: (0, 0) and inf for a pinhole.
    lens: (f64, f64),
    focus: f64,
}

impl Frustum {
    fn of(view: &View) -> Frustum {
        let camera = view.camera;
        let [l, r, b, t] = camera.frame;
        let [x0, y0, x1, y1] = camera.region.map(f64::from);
        let px = (r - l) / f64::from(camera.width);
        let py = (t - b) / f64::from(camera.height);
        let margin = PIXEL_MARGIN + view.reach.pixels;
        let (lens, focus) = view.reach.lens.unwrap_or(((0.0, 0.0), f64::INFINITY));
        Frustum {
            camera,
            x: (l + (x0 - margin) * px, l + (x1 + margin) * px),
            y: (t - (y1 + margin) * py, t - (y0 - margin) * py),
            lens,
            focus,
        }
    }

    /// A bit for each plane `p` lies strictly outside of (0 inside the frustum).
    fn outcode(&self, p: Vec3) -> u8 {
        let q = self.camera.to_camera(p);
        let depth = -q[2];
        let slack = ROUNDING * l1(q);
        // Perspective: the planes through the camera point, x = x0 depth...; together
        // they also hold every point behind it outside (a pinhole's). A lens moves
        // them out by its reach at that depth.
        let lensed = self.lens != (0.0, 0.0);
        let (scale, behind) = match self.camera.projection {
            Projection::Perspective => (depth, lensed && depth < -slack),
            Projection::Orthographic => (1.0, depth < -slack),
        };
        let spread = 1.0 + depth.max(0.0) / self.focus;
        let (rx, ry) = (self.lens.0 * spread + slack, self.lens.1 * spread + slack);
        u8::from(q[0] < self.x.0 * scale - rx)
            | u8::from(q[0] > self.x.1 * scale + rx) << 1
            | u8::from(q[1] < self.y.0 * scale - ry) << 2
            | u8::from(q[1] > self.y.1 * scale + ry) << 3
            | u8::from(behind) << 4
    }
}

/// A checked cell input's cells, read in place.
struct InputCells<'a, 'b>(&'a CellInput<'b>);

impl InputCells<'_, '_> {
    fn len(&self) -> usize {
        match self.0 {
            CellInput::Uniform { kind, conn } => conn.len() / kind.vertex_count(),
            CellInput::Adopted { kind, conn } => conn.len() / kind.vertex_count(),
            CellInput::Mixed { types, .. } => types.len(),
        }
    }

    fn kind(&self, c: usize) -> CellType {
        match self.0 {
            CellInput::Uniform { kind, .. } | CellInput::Adopted { kind, .. } => *kind,
            CellInput::Mixed { types, .. } => CellType::from_vtk(types[c]).expect("types checked"),
        }
    }

    /// Cell `c`'s vertices into `out`; how many.
    fn vertices(&self, c: usize, out: &mut [u32; 8]) -> usize {
        let wide = |conn: &[i64], out: &mut [u32; 8]| {
            for (o, &v) in out.iter_mut().zip(conn) {
                *o = v as u32;
            }
            conn.len()
        };
        match self.0 {
            CellInput::Uniform { kind, conn } => {
                let n = kind.vertex_count();
                wide(&conn[c * n..(c + 1) * n], out)
            }
            CellInput::Adopted { kind, conn } => {
                let n = kind.vertex_count();
                out[..n].copy_from_slice(&conn[c * n..(c + 1) * n]);
                n
            }
            CellInput::Mixed { conn, offsets, .. } => {
                wide(&conn[offsets[c] as usize..offsets[c + 1] as usize], out)
            }
        }
    }
}

/// Each point's outcode in each view's frustum: what `may_see` tests a cell with. The
/// reader (vtk_files) culls with it too, while it reads the cells.
pub struct Outcodes(Vec<Vec<u8>>);

impl Outcodes {
    pub fn of(points: &[Vec3], views: &[View]) -> Outcodes {
        Outcodes(
            views
                .iter()
                .map(|view| {
                    let frustum = Frustum::of(view);
                    points.par_iter().map(|&p| frustum.outcode(p)).collect()
                })
                .collect(),
        )
    }

    /// Whether a cell of vertices `verts` may be met by a ray of one of the views: in none
    /// of them do all its vertices lie outside one plane (see the module's comment).
    pub fn may_see(&self, verts: &[u32]) -> bool {
        self.0
            .iter()
            .any(|codes| within(verts.iter().map(|&v| codes[v as usize])))
    }

    /// `may_see` of a cell whose vertices are the points `corners` these codes were made of
    /// (a reader codes each cell's corners in order: vtk_files/culling.rs), with no list of
    /// their indices.
    pub fn may_see_corners(&self, corners: Range<usize>) -> bool {
        self.0
            .iter()
            .any(|codes| within(codes[corners.clone()].iter().copied()))
    }
}

/// Whether a cell of vertex outcodes `codes` lies outside no plane of a frustum: not all
/// its vertices outside the same one.
fn within(codes: impl Iterator<Item = u8>) -> bool {
    codes.fold(u8::MAX, |all, c| all & c) == 0
}

/// Whether each cell may be met by a ray of one of `views` (cameras in the mesh's space).
fn visible_cells(points: &[Vec3], cells: &InputCells<'_, '_>, views: &[View]) -> Vec<bool> {
    let codes = Outcodes::of(points, views);
    (0..cells.len())
        .into_par_iter()
        .map(|c| {
            let mut verts = [0u32; 8];
            let n = cells.vertices(c, &mut verts);
            codes.may_see(&verts[..n])
        })
        .collect()
}

/// What a cull kept: the original index of every kept cell and point, in order.
pub struct Kept {
    pub cells: Vec<u32>,
    pub points: Vec<u32>,
}

/// The entries `ids` of a per-point or per-cell array.
pub fn kept_values<T: Copy + Send + Sync + 'static>(ids: &[u32], values: &[T]) -> Storage<T> {
    Storage::owned(ids.par_iter().map(|&i| values[i as usize]).collect())
}

/// The points and cells (of a checked input) that `views` may see (see the module's
/// comment), renumbered in order, and what was kept; None when there are no views or
/// every cell is kept. Only the kept cells are converted.
pub fn cull(
    points: &[Vec3],
    input: &CellInput<'_>,
    views: &[View],
) -> Option<(Storage<Vec3>, Cells, Kept)> {
    if views.is_empty() {
        return None;
    }
    let cells = InputCells(input);
    let keep = visible_cells(points, &cells, views);
    if keep.iter().all(|&k| k) {
        return None;
    }
    let kept_cells: Vec<u32> = (0..cells.len() as u32)
        .into_par_iter()
        .filter(|&c| keep[c as usize])
        .collect();
    let mut renumbered = vec![u32::MAX; points.len()];
    let mut verts = [0u32; 8];
    for &c in &kept_cells {
        let n = cells.vertices(c as usize, &mut verts);
        for &v in &verts[..n] {
            renumbered[v as usize] = 0;
        }
    }
    let mut kept_points = Vec::new();
    for (v, new) in renumbered.iter_mut().enumerate() {
        if *new == 0 {
            *new = kept_points.len() as u32;
            kept_points.push(v as u32);
        }
    }
    let renumbered = &renumbered;
    let conn: Vec<u32> = kept_cells
        .par_iter()
        .flat_map_iter(|&c| {
            let mut verts = [0u32; 8];
            let n = cells.vertices(c as usize, &mut verts);
            (0..n).map(move |k| renumbered[verts[k] as usize])
        })
        .collect();
    let culled = match input {
        CellInput::Mixed { .. } => Cells::mixed(
            kept_cells.iter().map(|&c| cells.kind(c as usize)).collect(),
            conn,
        ),
        _ => Cells::uniform(cells.kind(0), Storage::owned(conn)),
    };
    Some((
        kept_values(&kept_points, points),
        culled,
        Kept {
            cells: kept_cells,
            points: kept_points,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cell's corners coded in order and tested as a range are seen as its vertices are.
    #[test]
    fn a_range_of_corners_is_seen_as_the_cells_vertices() {
        let pose = [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 3.0],
            [0.0, 0.0, 0.0, 1.0],
        ];
        let camera = Camera::new(
            pose,
            Projection::Perspective,
            16,
            16,
            [-0.2, 0.2, -0.2, 0.2],
            None,
            None,
        )
        .unwrap();
        let views = [View::centre(camera)];
        // A 5 x 5 x 5 lattice over [-2, 2]^2 x [-1, 1], the view's frustum through part of it.
        let points: Vec<Vec3> = (0..125)
            .map(|i| {
                let (x, y, z) = (i % 5, i / 5 % 5, i / 25);
                [x as f64 - 2.0, y as f64 - 2.0, z as f64 * 0.5 - 1.0]
            })
            .collect();
        let cells: Vec<[u32; 4]> = (0..100u32)
            .map(|c| {
                [
                    c,
                    (c * 7 + 3) % 125,
                    (c * 13 + 5) % 125,
                    (c * 31 + 11) % 125,
                ]
            })
            .collect();
        let codes = Outcodes::of(&points, &views);
        let seen: Vec<bool> = cells.iter().map(|cell| codes.may_see(cell)).collect();
        assert!(seen.contains(&true) && seen.contains(&false), "{seen:?}");
        let corners: Vec<Vec3> = cells
            .iter()
            .flatten()
            .map(|&v| points[v as usize])
            .collect();
        let corner_codes = Outcodes::of(&corners, &views);
        for (c, &seen) in seen.iter().enumerate() {
            assert_eq!(
                corner_codes.may_see_corners(4 * c..4 * c + 4),
                seen,
                "cell {c}"
            );
        }
    }
}
