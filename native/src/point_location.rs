//! Point location: which cell holds a point. The reference renderer samples the field
//! this way all along its rays; the other methods need it only where a ray starts inside
//! the volume (a camera inside the mesh, or a clip start inside it), since their entry
//! lists know only where rays come in from the outside.

use crate::cell_interpolation::{field_at, inside, local_coordinates};
use crate::cell_types::{CellTriangles, CellType};
use crate::geometry::{cross, dot, norm, sub, Vec3};
use crate::mesh::Mesh;

/// A uniform grid over the mesh's bounding box; each voxel lists the cells whose bounding
/// boxes overlap it.
pub struct CellGrid {
    lo: Vec3,
    size: Vec3,
    dims: [usize; 3],
    offsets: Vec<u32>,
    cells: Vec<u32>,
}

impl CellGrid {
    pub fn build(mesh: &Mesh) -> CellGrid {
        let [lo, hi] = mesh.bounds;
        // Sized by the cells given, not those a view cull kept: the same bins either way,
        // so a point near a face finds the same cell first.
        let per_axis = ((mesh.cells_given as f64).cbrt().ceil() as usize).clamp(1, 256);
        let dims = [per_axis; 3];
        let size = [0, 1, 2].map(|k| ((hi[k] - lo[k]) / per_axis as f64).max(1e-300));
        let voxel_range = |c: usize| {
            let (mut a, mut b) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
            for &v in mesh.cells.vertices(c) {
                let p = mesh.points[v as usize];
                for k in 0..3 {
                    a[k] = a[k].min(p[k]);
                    b[k] = b[k].max(p[k]);
                }
            }
            let index = |x: f64, k: usize| {
                (((x - lo[k]) / size[k]).floor().max(0.0) as usize).min(dims[k] - 1)
            };
            (
                [0, 1, 2].map(|k| index(a[k], k)),
                [0, 1, 2].map(|k| index(b[k], k)),
            )
        };
        let mut counts = vec![0u32; dims[0] * dims[1] * dims[2] + 1];
        let visit = |c: usize, f: &mut dyn FnMut(usize)| {
            let (a, b) = voxel_range(c);
            for z in a[2]..=b[2] {
                for y in a[1]..=b[1] {
                    for x in a[0]..=b[0] {
                        f(x + dims[0] * (y + dims[1] * z));
                    }
                }
            }
        };
        for c in 0..mesh.cells.len() {
            visit(c, &mut |v| counts[v + 1] += 1);
        }
        for i in 0..counts.len() - 1 {
            counts[i + 1] += counts[i];
        }
        let mut fill = counts.clone();
        let mut cells = vec![0u32; *counts.last().unwrap_or(&0) as usize];
        for c in 0..mesh.cells.len() {
            visit(c, &mut |v| {
                cells[fill[v] as usize] = c as u32;
                fill[v] += 1;
            });
        }
        CellGrid {
            lo,
            size,
            dims,
            offsets: counts,
            cells,
        }
    }

    /// The cells whose bounding boxes overlap the voxel of `p`.
    pub fn candidates(&self, p: Vec3) -> &[u32] {
        let mut index = [0usize; 3];
        for k in 0..3 {
            let x = ((p[k] - self.lo[k]) / self.size[k]).floor();
            if !(x >= 0.0 && x < self.dims[k] as f64) {
                return &[];
            }
            index[k] = x as usize;
        }
        let v = index[0] + self.dims[0] * (index[1] + self.dims[1] * index[2]);
        &self.cells[self.offsets[v] as usize..self.offsets[v + 1] as usize]
    }

    /// The corners of the box the voxels cover (the mesh's bounding box, up to rounding).
    pub fn bounds(&self) -> [Vec3; 2] {
        [
            self.lo,
            [0, 1, 2].map(|k| self.lo[k] + self.size[k] * self.dims[k] as f64),
        ]
    }

    pub fn bytes(&self) -> usize {
        (self.offsets.len() + self.cells.len()) * 4
    }
}

/// Whether point `p` lies in cell `c` (on its boundary included): on the inner side of
/// every one of its outward triangles, within rounding. A hexahedron, wedge or pyramid
/// with non-planar faces is not convex, so for those a point the planes reject is also
/// tried against the cell's own map.
pub fn contains(mesh: &Mesh, c: u32, p: Vec3) -> bool {
    let cells = &mesh.cells;
    let kind = cells.kind(c as usize);
    let convex_inside = CellTriangles::of(kind, cells.vertices(c as usize))
        .as_slice()
        .iter()
        .all(|t| {
            let [a, b, q] = t.verts.map(|v| mesh.points[v as usize]);
            let (ab, aq, ap) = (sub(b, a), sub(q, a), sub(p, a));
            let side = dot(cross(ab, aq), ap);
            side <= 1e-12 * norm(ab) * norm(aq) * norm(ap)
        });
    convex_inside
        || (kind != CellType::Tetra
            && local_coordinates(mesh, c as usize, p).is_some_and(|u| inside(kind, u)))
}

/// Finds the cell holding the start of rays that begin inside the volume (a camera inside
/// the mesh, or a clip start inside it): the entry lists only know where rays come in
/// through the outside.
pub struct StartLocator<'a> {
    mesh: &'a Mesh,
    grid: CellGrid,
}

impl<'a> StartLocator<'a> {
    /// A locator when the camera (`eye`) is within the mesh's bounding box, else None:
    /// rays from outside it start outside the volume.
    pub fn near(mesh: &'a Mesh, eye: Vec3) -> Option<StartLocator<'a>> {
        let [lo, hi] = mesh.bounds;
        let inside_box = (0..3).all(|k| eye[k] >= lo[k] && eye[k] <= hi[k]);
        inside_box.then(|| StartLocator {
            mesh,
            grid: CellGrid::build(mesh),
        })
    }

    /// The cell holding `p` and the field there.
    pub fn locate(&self, p: Vec3) -> Option<(u32, f64)> {
        let c = self
            .grid
            .candidates(p)
            .iter()
            .copied()
            .find(|&c| contains(self.mesh, c, p))?;
        let u = local_coordinates(self.mesh, c as usize, p)?;
        Some((c, field_at(self.mesh, c as usize, u)))
    }
}
