//! What every method renders from: one render's mesh, camera, transfer function and
//! integration rule, the options of the traversal, and the progress to report to.

use crate::camera::Camera;
use crate::integration::{Integrator, Interpolation};
use crate::mesh::Mesh;
use crate::progress::Progress;
use crate::transfer::TransferFunction;

pub struct Scene<'a> {
    pub mesh: &'a Mesh,
    /// The camera, knowing how far the mesh's points are (`Camera::for_points`).
    pub camera: &'a Camera,
    pub tf: &'a TransferFunction,
    pub integrator: &'a Integrator<'a>,
    /// Stop a ray once its opacity reaches this (1.0 disables early termination).
    pub opacity_threshold: f64,
    pub interpolation: Interpolation,
    pub progress: &'a Progress,
}
