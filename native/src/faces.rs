//! Where the ray casters get a triangle's face parameters from: the one difference
//! between ME-Raycast and EME-Raycast (sections 3.1 and 3.2).

use crate::camera::ViewFrame;
use crate::cell_types::CellTriangle;
use crate::geometry::Vec3;
use crate::ray::{triangle_params, TriangleParams};

pub trait FaceSource: Sync {
    /// Parameters of `tri`, a triangle of `cell` whose sorted vertices are `sorted`.
    fn params(&self, cell: u32, tri: &CellTriangle, sorted: [u32; 3]) -> TriangleParams;
}

/// EME-Raycast keeps no face array: every face's parameters are recomputed each time a
/// ray tests it (section 3.2).
pub struct RecomputedFaces<'a> {
    pub points: &'a [Vec3],
    pub view: ViewFrame,
}

impl FaceSource for RecomputedFaces<'_> {
    #[inline]
    fn params(&self, _cell: u32, _tri: &CellTriangle, sorted: [u32; 3]) -> TriangleParams {
        triangle_params(&self.view, self.points, sorted)
    }
}
