//! What every method renders from: one volume's mesh, camera, transfer function and
//! integration rule, the options of the traversal, the opaque surfaces that end the rays,
//! and the progress to report to. A render of several volumes has one `Scene` per volume,
//! each with the camera in that volume's mesh space; they share everything else.

use crate::camera::Camera;
use crate::clip_planes::{clip, Plane};
use crate::integration::{Integrator, Interpolation};
use crate::mesh::Mesh;
use crate::progress::Progress;
use crate::ray::Ray;
use crate::stop_depth::StopDepth;
use crate::transfer::TransferFunction;

pub struct Scene<'a> {
    pub mesh: &'a Mesh,
    /// The camera in the mesh's space, knowing how far the mesh's points are
    /// (`Camera::for_points`). Ray parameters measure camera-space length, so the same
    /// parameter is the same point of a pixel's ray in every volume.
    pub camera: &'a Camera,
    pub tf: &'a TransferFunction,
    pub integrator: &'a Integrator<'a>,
    /// Stop a ray once its opacity reaches this (1.0 disables early termination).
    pub opacity_threshold: f64,
    pub interpolation: Interpolation,
    /// Where opaque surfaces end each pixel's ray, if anywhere.
    pub stop: Option<&'a StopDepth>,
    /// The half-spaces that keep this volume, in the mesh's space (`clip_planes`).
    pub clip: &'a [Plane],
    /// Whether the faces `clip` cuts are shaded (`clip_planes::cut_face`).
    pub shade_cut_face: bool,
    pub progress: &'a Progress,
}

impl Scene<'_> {
    /// Whether region pixel (row, col) sees nothing: its surface is at the eye
    /// (`StopDepth::sees_nothing`).
    #[inline]
    pub fn sees_nothing(&self, row: usize, col: usize) -> bool {
        self.stop.is_some_and(|s| s.sees_nothing(row, col))
    }

    /// The ray of region pixel (row, col), ended at the pixel's opaque surface and kept
    /// within the volume's clip planes (with its cut face, if they shade it).
    #[inline]
    pub fn region_ray(&self, row: usize, col: usize) -> Ray {
        let ray = self.camera.region_ray(row, col);
        let ray = match self.stop {
            Some(stop) => stop.limit(ray, row, col),
            None => ray,
        };
        if self.clip.is_empty() {
            ray
        } else {
            clip(ray, self.clip, self.shade_cut_face)
        }
    }
}
