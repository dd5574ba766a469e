//! A ray in mesh space, with the bounds on rounding that the exact ray/triangle test
//! (`ray_triangle`) needs: every method casts these, the camera makes them.

use crate::geometry::Vec3;

/// One ray in mesh space. `param` is the vector the per-edge face parameters are
/// evaluated against (see `ray_triangle::EdgeParams`): the direction for a perspective camera,
/// the origin's offset from the camera for an orthographic one.
#[derive(Clone, Copy, Debug)]
pub struct Ray {
    pub origin: Vec3,
    pub dir: Vec3,
    pub param: Vec3,
    /// `dir . dir`, to turn projections on `dir` into ray parameters.
    pub dir_len2: f64,
    /// Camera-space depth per unit of ray parameter (cosine to the view axis).
    pub depth_per_t: f64,
    /// The ray parameters between which the volume is seen (the clip range).
    pub t_min: f64,
    pub t_max: f64,
    /// A second point of the ray, `origin + through_scale dir` rounded: the ray is the
    /// exact line through `origin` and `through` for the exact edge tests of
    /// `ray_triangle::intersect` (far along the ray, so that the rounding of `through`
    /// turns that line by a few ulps of `dir` at most: `Camera::clipped`).
    pub through: Vec3,
    /// A power of two: the exact predicate's values, divided by it, are edge values of `dir`'s length.
    pub through_scale: f64,
    /// Largest distance (L1) from the camera to a mesh point, plus the ray origin's offset
    /// from the camera: the scale of the vectors edge values are made of.
    pub reach: f64,
    /// Edge values smaller than this may have the wrong sign in floating point; their
    /// sign is then decided exactly (see `ray_triangle::intersect`).
    pub sign_bound: f64,
    /// Where the ray's kept part starts at a clip plane whose cut face is shaded
    /// (`clip_planes::cut_face`): that ray parameter, or None.
    pub cut_face: Option<f64>,
}

/// Relative rounding of an edge value (a few ulps, with a wide margin): see `Ray::sign_bound`.
pub const PLANE_TOLERANCE: f64 = 1e-14;

#[cfg(test)]
impl Ray {
    /// A ray of the unit tests: from `origin` along the unit vector `dir`, seen everywhere
    /// (no clip range) and with every edge sign taken from floating point (`sign_bound` 0).
    pub(crate) fn for_tests(origin: Vec3, dir: Vec3) -> Ray {
        Ray {
            origin,
            dir,
            param: [0.0; 3],
            dir_len2: 1.0,
            depth_per_t: 1.0,
            t_min: 0.0,
            t_max: f64::INFINITY,
            through: [origin[0] + dir[0], origin[1] + dir[1], origin[2] + dir[2]],
            through_scale: 1.0,
            reach: 1.0,
            sign_bound: 0.0,
            cut_face: None,
        }
    }
}
