//! The Bunyk et al. ray caster, the paper's first baseline (section 4.1 and its [1]),
//! reproduced with its weaknesses because the comparison is the point:
//! - every face is created in preprocessing, found through the `referredBy` list of faces
//!   incident on each vertex, and carries the two cells it separates;
//! - the intersection parameters of every face are computed at the start of each render,
//!   in single precision, each face on its own (so two faces sharing an edge may disagree
//!   about a ray through it);
//! - no degenerate-case handling: when no next face passes the Point-Within-Triangle test
//!   the pixel's traversal stops and the pixel counts as failed (the paper's Table 2);
//! - tetrahedra only.

use crate::camera::{Projection, ViewFrame};
use crate::cell_types::{sorted_triangle, CellTriangle, CellType, ALL_CELL_TYPES};
use crate::error::{InputError, Result};
use crate::face_source::FaceSource;
use crate::geometry::{cross, dot, l1, sub, Vec3};
use crate::mesh::Mesh;
use crate::methods::{methods_in_words, Method};
use crate::output::{Rendered, VolumeRendered};
use crate::ray::Ray;
use crate::ray::PLANE_TOLERANCE;
use crate::ray_triangle::Hit;
use crate::scene::Scene;
use crate::traversal::cast_rays;
use rayon::prelude::*;

/// A face of the grid: its vertices, in the order of the first cell that has it, and the
/// cells on either side (the same cell twice for an external face).
#[derive(Clone, Copy)]
struct Face {
    verts: [u32; 3],
    cells: [u32; 2],
}

/// Single-precision face parameters for one view: three edge values `alpha + gamma .
/// ray.param` (as in `ray_triangle::EdgeParams`), the plane normal and its offset.
type FaceParams = [f32; 16];

/// Relative rounding of a single-precision edge value, with a margin (some 13 ulps of f32,
/// on L1 norms of its factors): values within it of zero have no sure sign.
const F32_TOLERANCE: f64 = 8e-7;

pub struct BunykGrid {
    faces: Vec<Face>,
    /// The four faces of every tetrahedron, in its local face order.
    cell_faces: Vec<[u32; 4]>,
    /// `referred_by[referred_offsets[v]..referred_offsets[v + 1]]`: faces incident on `v`.
    referred_offsets: Vec<u32>,
    referred_by: Vec<u32>,
}

impl BunykGrid {
    pub fn build(mesh: &Mesh) -> Result<BunykGrid> {
        let cells = &mesh.cells;
        let others: Vec<String> = mesh
            .cells_by_type()
            .into_iter()
            .filter(|(kind, _)| !Method::Bunyk.capabilities().cell_types.contains(kind))
            .map(|(kind, n)| format!("{n} {}", kind.name()))
            .collect();
        if !others.is_empty() {
            return Err(InputError::new(format!(
                "method \"bunyk\" handles tetrahedral grids only (as the original), but this mesh has {}; use {}",
                others.join(", "),
                methods_in_words(|c| c.robust && c.cell_types == ALL_CELL_TYPES, "or")
            )));
        }
        let mut referred: Vec<Vec<u32>> = vec![Vec::new(); mesh.points.len()];
        let mut faces: Vec<Face> = Vec::new();
        let mut cell_faces = Vec::with_capacity(cells.len());
        for c in 0..cells.len() {
            let verts = cells.vertices(c);
            let mut own = [0u32; 4];
            for (f, local) in CellType::Tetra.faces().iter().enumerate() {
                let tri = [verts[local[0]], verts[local[1]], verts[local[2]]];
                let key = sorted_triangle(tri).0;
                let existing = referred[key[0] as usize]
                    .iter()
                    .copied()
                    .find(|&i| sorted_triangle(faces[i as usize].verts).0 == key);
                own[f] = match existing {
                    Some(i) => {
                        faces[i as usize].cells[1] = c as u32;
                        i
                    }
                    None => {
                        let i = faces.len() as u32;
                        faces.push(Face {
                            verts: tri,
                            cells: [c as u32; 2],
                        });
                        for v in tri {
                            referred[v as usize].push(i);
                        }
                        i
                    }
                };
            }
            cell_faces.push(own);
        }
        let mut referred_offsets = Vec::with_capacity(referred.len() + 1);
        let mut referred_by = Vec::with_capacity(3 * faces.len());
        for list in &referred {
            referred_offsets.push(referred_by.len() as u32);
            referred_by.extend_from_slice(list);
        }
        referred_offsets.push(referred_by.len() as u32);
        Ok(BunykGrid {
            faces,
            cell_faces,
            referred_offsets,
            referred_by,
        })
    }

    /// Parameters of every face for `view`, computed at the start of a render.
    pub fn params(&self, mesh: &Mesh, view: &ViewFrame) -> Vec<FaceParams> {
        self.faces
            .par_iter()
            .map(|f| face_params(mesh, view, f.verts))
            .collect()
    }

    pub fn bytes(&self) -> [(&'static str, usize); 3] {
        [
            ("faces", self.faces.len() * std::mem::size_of::<Face>()),
            (
                "cell_faces",
                self.cell_faces.len() * std::mem::size_of::<[u32; 4]>(),
            ),
            (
                "referred_by",
                (self.referred_offsets.len() + self.referred_by.len()) * 4,
            ),
        ]
    }
}

fn face_params(mesh: &Mesh, view: &ViewFrame, verts: [u32; 3]) -> FaceParams {
    // Single precision, as the original: each vertex relative to the eye and each edge
    // vector rounded to f32 once, then every product in f32. Each face computes its own
    // edges, so two faces sharing an edge round it differently.
    let f32x3 = |v: [f64; 3]| [v[0] as f32, v[1] as f32, v[2] as f32];
    let q = verts.map(|v| mesh.points[v as usize]);
    let rel = q.map(|p| f32x3(sub(p, view.eye)));
    let edge = [0, 1, 2].map(|i| f32x3(sub(q[(i + 1) % 3], q[i])));
    let axis = f32x3(view.axis);
    let mut out = [0.0f32; 16];
    for i in 0..3 {
        let (a, e) = (rel[i], edge[i]);
        // The edge value d . (a x b) with b = a + e, written d . (a x e) to avoid the
        // cancellation of two long, nearly parallel vectors.
        let k = match view.projection {
            Projection::Perspective => {
                let g = cross32(a, e);
                [0.0, g[0], g[1], g[2]]
            }
            Projection::Orthographic => {
                let g = cross32(axis, e);
                [dot32(axis, cross32(a, e)), g[0], g[1], g[2]]
            }
        };
        out[4 * i..4 * i + 4].copy_from_slice(&k);
    }
    let normal = cross32(edge[0], [-edge[2][0], -edge[2][1], -edge[2][2]]);
    out[12..15].copy_from_slice(&normal);
    out[15] = dot32(normal, rel[0]);
    out
}

fn dot32(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross32(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// The faces of one render: the grid and this view's parameters.
pub struct BunykFaces<'a> {
    pub grid: &'a BunykGrid,
    pub mesh: &'a Mesh,
    pub params: &'a [FaceParams],
    pub projection: Projection,
}

impl BunykFaces<'_> {
    fn face(&self, cell: u32, tri: &CellTriangle) -> u32 {
        self.grid.cell_faces[cell as usize][tri.face as usize]
    }
}

impl FaceSource for BunykFaces<'_> {
    /// Point-Within-Triangle in single precision, then the line/plane intersection.
    fn hit(&self, ray: &Ray, cell: u32, tri: &CellTriangle, _sorted: [u32; 3]) -> Option<Hit> {
        let f = self.face(cell, tri) as usize;
        let k = &self.params[f];
        let v = ray.param.map(|x| x as f32);
        let w: [f32; 3] = [0, 1, 2]
            .map(|i| k[4 * i] + k[4 * i + 1] * v[0] + k[4 * i + 2] * v[1] + k[4 * i + 3] * v[2]);
        // Where single precision may have got a side wrong (an edge value within its
        // rounding of zero; the value is a product of the direction, a vertex offset from
        // the camera and the edge, each rounded to f32), the same value in f64 says which
        // side the ray passes: a decision it contradicts, or a ray through the edge itself
        // (zero within f64's rounding), makes the hit one at an edge, where the march
        // counts the ray as lost instead of sending it the wrong way. Bunyk's own answer
        // is kept, so only its wrong or undecidable tests change anything.
        let verts = self.grid.faces[f].verts;
        let points = &self.mesh.points;
        let eye_offset = match self.projection {
            Projection::Perspective => (ray.origin, 0.0),
            Projection::Orthographic => (sub(ray.origin, ray.param), l1(ray.param)),
        };
        let magnitude = |p: Vec3, q: Vec3| {
            l1(ray.dir) * (l1(sub(p, eye_offset.0)) + eye_offset.1) * l1(sub(q, p))
        };
        let exact = |p: Vec3, q: Vec3| dot(ray.dir, cross(sub(p, ray.origin), sub(q, p)));
        let mut doubtful = false;
        let mut side = [0.0f64; 3];
        let mut magnitudes = [0.0f64; 3];
        for i in 0..3 {
            let (p, q) = (
                points[verts[i] as usize],
                points[verts[(i + 1) % 3] as usize],
            );
            magnitudes[i] = magnitude(p, q);
            if (w[i] as f64).abs() > F32_TOLERANCE * magnitudes[i] {
                side[i] = w[i].signum() as f64;
                continue;
            }
            let w64 = exact(p, q);
            if w64.abs() <= PLANE_TOLERANCE * magnitudes[i] {
                doubtful = true;
            } else {
                side[i] = w64.signum();
                doubtful |= (w[i] as f64).signum() != side[i] || w[i] == 0.0;
            }
        }
        let inside = w.iter().all(|&x| x >= 0.0) || w.iter().all(|&x| x <= 0.0);
        let truly_inside = side.iter().all(|&x| x >= 0.0) || side.iter().all(|&x| x <= 0.0);
        if !inside && !truly_inside {
            return None;
        }
        // Which way the ray crosses (the entry lists keep the crossings into the volume):
        // the sum of the edge values, checked the same way.
        let mut sum = w[0] + w[1] + w[2];
        let sum_bound: f64 = magnitudes.iter().sum();
        if !((sum as f64).abs() > F32_TOLERANCE * sum_bound) || !sum.is_finite() {
            let sum64: f64 = (0..3)
                .map(|i| {
                    exact(
                        points[verts[i] as usize],
                        points[verts[(i + 1) % 3] as usize],
                    )
                })
                .sum();
            if sum64.abs() <= PLANE_TOLERANCE * sum_bound {
                // The ray lies in the face's plane: no crossing, whatever Bunyk made of it.
                if !inside || sum == 0.0 || !sum.is_finite() {
                    return None;
                }
                doubtful = true;
            } else {
                doubtful |= (sum as f64).signum() != sum64.signum() || !sum.is_finite();
                sum = sum64 as f32;
            }
        }
        if sum == 0.0 || !sum.is_finite() {
            return None;
        }
        let doubtful = doubtful || !inside;
        let normal = [k[12], k[13], k[14]];
        let dir = ray.dir.map(|x| x as f32);
        let offset = match self.projection {
            Projection::Perspective => k[15],
            Projection::Orthographic => k[15] - dot32(normal, v),
        };
        let t = offset / dot32(normal, dir);
        // A crossing lies between the depths of the face's vertices: a parameter outside
        // them (a ray nearly in the face's plane) is rounding, not a crossing.
        let ts = verts.map(|v| dot(sub(points[v as usize], ray.origin), ray.dir) / ray.dir_len2);
        let (lo, hi) = (ts[0].min(ts[1]).min(ts[2]), ts[0].max(ts[1]).max(ts[2]));
        let slack = F32_TOLERANCE * ray.reach / ray.dir_len2.sqrt();
        let wild = !((t as f64) >= lo - slack && (t as f64) <= hi + slack);
        // Edge i runs from vertex i to i+1; its value weighs the opposite vertex i+2.
        let (sorted, flipped) = sorted_triangle(verts);
        let mut lambda = [0.0; 3];
        for i in 0..3 {
            let opposite = verts[(i + 2) % 3];
            let slot = sorted.iter().position(|&s| s == opposite).unwrap_or(0);
            lambda[slot] = (w[i] / sum) as f64;
        }
        Some(Hit {
            t: t as f64,
            lambda,
            on_edge: doubtful || wild,
            zeros: 0,
            positive: (sum > 0.0) != flipped,
        })
    }

    fn across(&self, cell: u32, tri: &CellTriangle) -> u32 {
        let [a, b] = self.grid.faces[self.face(cell, tri) as usize].cells;
        if a == cell {
            b
        } else {
            a
        }
    }

    fn handles_degeneracies(&self) -> bool {
        false
    }
}

/// A Bunyk render: the face array kept in `cached` between renders of the mesh (built by
/// the first; an error for a mesh of other cells than tetrahedra), every face's
/// parameters computed for this view, then the shared march without the degenerate-case
/// handling.
/// Several volumes (`scenes[v]` with the grid kept in `cached[v]`) are marched together.
pub fn render(scenes: &[Scene<'_>], cached: Vec<&mut Option<BunykGrid>>) -> Result<Rendered> {
    let mut grids: Vec<&BunykGrid> = Vec::with_capacity(scenes.len());
    for (scene, slot) in scenes.iter().zip(cached) {
        let grid = match slot {
            Some(grid) => grid,
            None => slot.insert(BunykGrid::build(scene.mesh)?),
        };
        grids.push(grid);
    }
    let views: Vec<ViewFrame> = scenes.iter().map(|s| s.camera.view_frame()).collect();
    let params: Vec<Vec<FaceParams>> = scenes
        .iter()
        .zip(&grids)
        .zip(&views)
        .map(|((s, g), view)| g.params(s.mesh, view))
        .collect();
    let faces: Vec<BunykFaces<'_>> = grids
        .iter()
        .zip(scenes)
        .zip(&params)
        .zip(&views)
        .map(|(((grid, s), params), view)| BunykFaces {
            grid,
            mesh: s.mesh,
            params,
            projection: view.projection,
        })
        .collect();
    let (tiles, entry_lists) = cast_rays(scenes, &faces);
    let volumes = grids
        .iter()
        .zip(&params)
        .zip(entry_lists)
        .map(|((grid, params), lists)| {
            let mut bytes = grid.bytes().to_vec();
            bytes.push(("face_params", std::mem::size_of_val(params.as_slice())));
            bytes.push(lists);
            VolumeRendered {
                bytes,
                faces_created: None,
            }
        })
        .collect();
    Ok(Rendered { tiles, volumes })
}
