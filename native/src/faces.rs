//! Where the ray casters get their ray/face tests from: the difference between
//! ME-Raycast, EME-Raycast (sections 3.1 and 3.2) and the Bunyk et al. baseline.

use crate::camera::ViewFrame;
use crate::ray::Ray;
use crate::cell_types::CellTriangle;
use crate::mesh::Mesh;
use crate::ray_triangle::{intersect, triangle_params, Hit};

pub trait FaceSource: Sync {
    /// The ray against `tri`, a triangle of `cell` whose sorted vertices are `sorted`.
    fn hit(&self, ray: &Ray, cell: u32, tri: &CellTriangle, sorted: [u32; 3]) -> Option<Hit>;

    /// The cell across the face of `tri`, or `cell` itself when the face is external.
    fn across(&self, cell: u32, tri: &CellTriangle) -> u32;

    /// Whether rays through vertices and edges are continued by the Use_Set scan of
    /// section 3.3 (the paper's methods) or not (Bunyk et al.).
    fn handles_degeneracies(&self) -> bool {
        true
    }
}

/// The face-neighbour array of section 3.1, shared by ME and EME.
#[inline]
pub fn neighbor_across(mesh: &Mesh, cell: u32, tri: &CellTriangle) -> u32 {
    mesh.face_neighbors.across(&mesh.cells, cell as usize, tri.face as usize)
}

/// EME-Raycast keeps no face array: every face's parameters are recomputed each time a
/// ray tests it (section 3.2).
pub struct RecomputedFaces<'a> {
    pub mesh: &'a Mesh,
    pub view: ViewFrame,
}

impl FaceSource for RecomputedFaces<'_> {
    #[inline]
    fn hit(&self, ray: &Ray, _cell: u32, _tri: &CellTriangle, sorted: [u32; 3]) -> Option<Hit> {
        intersect(ray, &triangle_params(&self.view, &self.mesh.points, sorted), &self.mesh.points, sorted)
    }

    #[inline]
    fn across(&self, cell: u32, tri: &CellTriangle) -> u32 {
        neighbor_across(self.mesh, cell, tri)
    }
}
