//! Where the ray casters get their ray/face tests from: the difference between
//! ME-Raycast, EME-Raycast (sections 3.1 and 3.2) and the Bunyk et al. baseline. Each
//! method implements this trait in its own module (`methods::me`, `methods::eme`,
//! `methods::bunyk`); the march of `traversal` and the entry lists are written once
//! against it.

use crate::camera::ViewFrame;
use crate::cell_types::CellTriangle;
use crate::mesh::Mesh;
use crate::ray::Ray;
use crate::ray_triangle::{EdgeValues, Hit};

pub trait FaceSource: Sync {
    /// The ray against `tri`, a triangle of `cell` whose sorted vertices are `sorted`.
    fn hit(&self, ray: &Ray, cell: u32, tri: &CellTriangle, sorted: [u32; 3]) -> Option<Hit>;

    /// `hit`, given the ray's values for the triangle's edges (`bc`, `ac`, `ab` of
    /// `sorted`: those of `values` at `slots`) that other tests of the march computed
    /// (unknown for the others), and keeping in `values` those it computes. The same
    /// answer as `hit`. A source whose faces each round their own edges (Bunyk et al.)
    /// answers `hit` and shares nothing.
    fn hit_sharing<const N: usize>(
        &self,
        ray: &Ray,
        cell: u32,
        tri: &CellTriangle,
        sorted: [u32; 3],
        values: &mut EdgeValues<N>,
        slots: [usize; 3],
    ) -> Option<Hit> {
        let _ = (values, slots);
        self.hit(ray, cell, tri, sorted)
    }

    /// The view every edge value follows from, for a source that recomputes its faces'
    /// edges from the view alone (EME): the tetrahedron step then computes the six edges
    /// itself and finds its exit face from their signs. None for a source that keeps its
    /// faces' parameters (ME's `Faces_VEC`, created as rays meet them) or rounds its own
    /// (Bunyk et al.): their faces are tested one by one.
    fn view_edges(&self) -> Option<&ViewFrame> {
        None
    }

    /// The cell across the face of `tri`, or `cell` itself when the face is external.
    fn across(&self, cell: u32, tri: &CellTriangle) -> u32;

    /// Whether rays through vertices and edges are continued by the Use_Set scan of
    /// section 3.3 (the paper's methods) or not (Bunyk et al.).
    fn handles_degeneracies(&self) -> bool {
        true
    }

    /// Whether a worker keeps several rays in flight over this source, each stepped in
    /// turn (`traversal`'s `RAYS_IN_FLIGHT`), or marches one ray at a time.
    fn interleaves_rays(&self) -> bool {
        true
    }
}

/// The face-neighbour array of section 3.1, shared by ME and EME.
#[inline]
pub fn neighbor_across(mesh: &Mesh, cell: u32, tri: &CellTriangle) -> u32 {
    mesh.face_neighbors
        .across(&mesh.cells, cell as usize, tri.face as usize)
}
