//! EME-Raycast (section 3.2): ME-Raycast without `Faces_VEC`. Every face's parameters are
//! recomputed each time a ray tests it, with the same function ME stores them with, so
//! the two methods make the same decisions and give the same image, and EME's memory is
//! that of the mesh and one tile's entry lists per worker.

use crate::camera::ViewFrame;
use crate::cell_types::CellTriangle;
use crate::face_source::{neighbor_across, FaceSource};
use crate::mesh::Mesh;
use crate::output::{Rendered, VolumeRendered};
use crate::ray::Ray;
use crate::ray_triangle::{
    intersect, intersect_sharing, triangle_edge_params, triangle_params, EdgeValues, Hit,
};
use crate::scene::Scene;
use crate::traversal::cast_rays;

/// EME-Raycast keeps no face array: every face's parameters are recomputed each time a
/// ray tests it (section 3.2); within one step of the march, the edges a tetrahedron's
/// faces share are computed once (`FaceSource::hit_sharing`).
pub struct RecomputedFaces<'a> {
    pub mesh: &'a Mesh,
    pub view: ViewFrame,
}

impl FaceSource for RecomputedFaces<'_> {
    #[inline]
    fn hit(&self, ray: &Ray, _cell: u32, _tri: &CellTriangle, sorted: [u32; 3]) -> Option<Hit> {
        intersect(
            ray,
            &triangle_params(&self.view, &self.mesh.points, sorted),
            &self.mesh.points,
            sorted,
        )
    }

    /// Only the parameters of the edges not known yet are computed.
    #[inline]
    fn hit_sharing<const N: usize>(
        &self,
        ray: &Ray,
        _cell: u32,
        _tri: &CellTriangle,
        sorted: [u32; 3],
        values: &mut EdgeValues<N>,
        slots: [usize; 3],
    ) -> Option<Hit> {
        let points = &self.mesh.points;
        intersect_sharing(ray, points, sorted, values, slots, |i| {
            triangle_edge_params(&self.view, points, sorted, i)
        })
    }

    #[inline]
    fn view_edges(&self) -> Option<&ViewFrame> {
        Some(&self.view)
    }

    #[inline]
    fn across(&self, cell: u32, tri: &CellTriangle) -> u32 {
        neighbor_across(self.mesh, cell, tri)
    }
}

/// An EME render: the shared march with faces recomputed; reads the mesh's `Use_Set` and
/// face neighbours.
/// Several volumes (`scenes`) are marched together.
pub fn render(scenes: &[Scene<'_>]) -> Rendered {
    let faces: Vec<RecomputedFaces<'_>> = scenes
        .iter()
        .map(|s| RecomputedFaces {
            mesh: s.mesh,
            view: s.camera.view_frame(),
        })
        .collect();
    let (tiles, entry_lists) = cast_rays(scenes, &faces);
    let volumes = scenes
        .iter()
        .zip(entry_lists)
        .map(|(scene, lists)| {
            let [use_set, face_neighbors] = scene.mesh.adjacency_bytes();
            VolumeRendered {
                bytes: vec![use_set, face_neighbors, lists],
                faces_created: None,
            }
        })
        .collect();
    Rendered { tiles, volumes }
}

#[cfg(test)]
mod tests {
    use super::RecomputedFaces;
    use crate::traversal::tests::{
        assert_rays_in_flight_are_each_ray_alone, assert_tetra_step_is_the_chord,
        lattice_tetrahedra,
    };

    #[test]
    fn the_tetrahedron_step_decides_as_the_chord_through_vertices_and_edges() {
        let mesh = lattice_tetrahedra();
        assert_tetra_step_is_the_chord(&mesh, |camera| RecomputedFaces {
            mesh: &mesh,
            view: camera.view_frame(),
        });
    }

    #[test]
    fn rays_in_flight_render_each_pixel_as_its_ray_alone() {
        let mesh = lattice_tetrahedra();
        assert_rays_in_flight_are_each_ray_alone(&mesh, |camera| RecomputedFaces {
            mesh: &mesh,
            view: camera.view_frame(),
        });
    }
}
