//! Opaque surfaces in front of and inside the volume (issue 12): per pixel, the
//! camera-space depth at which the pixel's ray meets a surface, in the convention of
//! Blender's Z pass (distance along the camera's -Z axis, perspective and orthographic
//! alike). Nothing behind it can be seen, so it shortens the pixel's ray like a per-pixel
//! far clip: every method integrates up to it and stops there, and the Depth pass, being
//! where the first composited point is, can never lie behind it.

use crate::error::{InputError, Result};
use crate::ray::Ray;

/// The stop depth of every pixel of the camera's region, rows top to bottom.
pub struct StopDepth {
    width: usize,
    height: usize,
    depth: Vec<f32>,
}

impl StopDepth {
    /// A `width` x `height` map of depths, each not negative (+inf where no surface is).
    pub fn new(width: usize, height: usize, depth: Vec<f32>) -> Result<StopDepth> {
        if depth.len() != width * height {
            return Err(InputError::new(format!(
                "stop_depth has {} values, the {width}x{height} region needs {}",
                depth.len(),
                width * height
            )));
        }
        if let Some(i) = depth.iter().position(|d| !(*d >= 0.0)) {
            return Err(InputError::new(format!(
                "stop_depth must be a depth >= 0 or +inf at every pixel, got {} at row {}, column {}",
                depth[i],
                i / width,
                i % width
            )));
        }
        Ok(StopDepth {
            width,
            height,
            depth,
        })
    }

    /// The depths, rows top to bottom.
    pub fn depths(&self) -> &[f32] {
        &self.depth
    }

    /// (width, height) of the map.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// Whether the ray of region pixel (row, col) ends at the eye (depth 0): it sees
    /// nothing, and every method leaves the pixel empty without tracing it, a tile of such
    /// pixels without visiting it (`output::render_tiles`). A sample pass so ends the
    /// pixels it does not refine (`sampling`).
    #[inline]
    pub fn sees_nothing(&self, row: usize, col: usize) -> bool {
        self.depth[row * self.width + col] == 0.0
    }

    /// `ray`, the ray of region pixel (row, col), ended at the pixel's surface. An
    /// infinite depth leaves the ray as it is.
    #[inline]
    pub fn limit(&self, ray: Ray, row: usize, col: usize) -> Ray {
        let d = self.depth[row * self.width + col];
        if d == f32::INFINITY {
            return ray;
        }
        Ray {
            t_max: ray.t_max.min(f64::from(d) / ray.depth_per_t),
            ..ray
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_nan_negative_and_wrong_sizes() {
        assert!(StopDepth::new(2, 1, vec![1.0, f32::INFINITY]).is_ok());
        assert!(StopDepth::new(2, 1, vec![1.0]).is_err());
        assert!(StopDepth::new(2, 1, vec![1.0, f32::NAN]).is_err());
        assert!(StopDepth::new(2, 1, vec![-1.0, 0.0]).is_err());
    }
}
