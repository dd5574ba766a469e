//! Clip planes and boxes (issue 31): half-spaces that cut chosen volumes exactly, as the
//! camera's clip range cuts every volume: each kept part of a ray is one interval of its
//! parameter, so a plane (or the six planes of a box, the half-spaces whose intersection
//! is the box) moves the ray's start or end to where the ray crosses it, and every method
//! integrates just that interval. Where asked, the face a plane cuts is shaded
//! (`cut_face`): every method's sink draws it where the first segment it composites starts
//! at the plane.

use crate::error::{InputError, Result};
use crate::geometry::{dot, Vec3};
use crate::integration::SegmentColor;
use crate::ray::Ray;
use crate::transfer::TransferFunction;

/// The half-space `a x + b y + c z + d <= 0` of a plane (a, b, c, d): what is kept.
pub type Plane = [f64; 4];

/// Refuses planes that are not finite or have no normal, naming the first.
pub fn check(planes: &[Plane]) -> Result<()> {
    match planes
        .iter()
        .position(|p| p.iter().any(|x| !x.is_finite()) || p[..3].iter().all(|&x| x == 0.0))
    {
        Some(i) => Err(InputError::new(format!(
            "clip plane {i} must be finite with a normal (a, b, c) not zero, got {:?}",
            planes[i]
        ))),
        None => Ok(()),
    }
}

/// World-space `planes` in the space of a mesh placed by the affine `mesh_to_world`
/// (None: the mesh is in world space): at m, the world point M m + c is kept where
/// n . (M m + c) + d <= 0, i.e. (M^T n) . m + (n . c + d) <= 0.
pub fn in_mesh_space(planes: &[Plane], mesh_to_world: Option<[[f64; 4]; 4]>) -> Vec<Plane> {
    let Some(m) = mesh_to_world else {
        return planes.to_vec();
    };
    planes
        .iter()
        .map(|p| {
            let n = [p[0], p[1], p[2]];
            let column = |c: usize| -> Vec3 { [m[0][c], m[1][c], m[2][c]] };
            [
                dot(column(0), n),
                dot(column(1), n),
                dot(column(2), n),
                dot(column(3), n) + p[3],
            ]
        })
        .collect()
}

/// `ray` (in the planes' space) kept inside every half-space of `planes`: along the ray
/// the plane's value is `a t + b`, kept for t up to -b/a when it grows (a > 0), from there
/// when it falls, for all t or none when the ray runs parallel. A ray kept nowhere ends
/// where it starts (an empty interval: nothing integrated). With `shade_cut_face`, a ray
/// whose kept part starts at a plane (later than it started) has that start as its
/// `cut_face`.
pub fn clip(ray: Ray, planes: &[Plane], shade_cut_face: bool) -> Ray {
    let (mut t_min, mut t_max) = (ray.t_min, ray.t_max);
    for p in planes {
        let n = [p[0], p[1], p[2]];
        let (a, b) = (dot(n, ray.dir), dot(n, ray.origin) + p[3]);
        if a > 0.0 {
            t_max = t_max.min(-b / a);
        } else if a < 0.0 {
            t_min = t_min.max(-b / a);
        } else if b > 0.0 {
            t_max = t_min;
        }
    }
    let cut = shade_cut_face && t_min > ray.t_min && t_max > t_min;
    Ray {
        t_min,
        t_max: t_max.max(t_min),
        cut_face: cut.then_some(t_min),
        ..ray
    }
}

/// The cut face's colour where the segment composited first along `ray` starts at `(t,
/// s)` (ray parameter, field): the ray enters the kept part of the volume through its
/// clip plane inside the mesh, so the face is drawn there, opaque (as ParaView draws the
/// cut surface of its Clip filter), in the transfer function's colour at the field there,
/// hiding the volume behind it. None where the ray has no shaded cut face, where the
/// volume starts beyond the plane (the plane lies outside the mesh there; a mesh face on
/// the plane, within rounding, counts as cut), or where the field is not finite (a
/// transparent medium, as the integrators take it).
pub fn cut_face(ray: &Ray, tf: &TransferFunction, (t, s): (f64, f64)) -> Option<SegmentColor> {
    let at = ray.cut_face?;
    // The rounding of a face's hit against the plane's: relative to the ray's reach, as
    // traversal's tolerances are to the mesh's size.
    let tolerance = 1e-10 * (at.abs() + ray.reach / ray.dir_len2.sqrt());
    if !(t <= at + tolerance && s.is_finite()) {
        return None;
    }
    let c = tf.sample(s);
    Some(([c[0], c[1], c[2]], 1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ray_along_x() -> Ray {
        Ray::for_tests([-5.0, 0.0, 0.0], [1.0, 0.0, 0.0])
    }

    #[test]
    fn planes_move_the_start_or_the_end_and_a_box_keeps_its_chord() {
        // x <= 1 ends the ray at t = 6; -x - 2 <= 0 (x >= -2) starts it at t = 3.
        let r = clip(
            ray_along_x(),
            &[[1.0, 0.0, 0.0, -1.0], [-1.0, 0.0, 0.0, -2.0]],
            false,
        );
        assert_eq!((r.t_min, r.t_max, r.cut_face), (3.0, 6.0, None));
        // Parallel: all or nothing.
        let r = clip(ray_along_x(), &[[0.0, 1.0, 0.0, 1.0]], true);
        assert_eq!((r.t_min, r.t_max, r.cut_face), (0.0, 0.0, None));
        let r = clip(ray_along_x(), &[[0.0, 1.0, 0.0, -1.0]], true);
        assert_eq!((r.t_max, r.cut_face), (f64::INFINITY, None));
        // Scaled twice along x and moved by 1: the world plane x <= 1 is the mesh's x <= 0.
        let m = [
            [2.0, 0.0, 0.0, 1.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ];
        assert_eq!(
            in_mesh_space(&[[1.0, 0.0, 0.0, -1.0]], Some(m)),
            vec![[2.0, 0.0, 0.0, 0.0]]
        );
        assert!(
            check(&[[0.0, 0.0, 0.0, 1.0]]).is_err() && check(&[[f64::NAN, 1.0, 0.0, 0.0]]).is_err()
        );
    }

    #[test]
    fn a_shaded_cut_face_is_where_the_kept_part_starts_at_a_plane_inside_the_mesh() {
        // x >= -2 starts the ray at t = 3 (a cut face); x <= 1 only ends it (none).
        let r = clip(ray_along_x(), &[[-1.0, 0.0, 0.0, -2.0]], true);
        assert_eq!(r.cut_face, Some(3.0));
        assert_eq!(
            clip(ray_along_x(), &[[1.0, 0.0, 0.0, -1.0]], true).cut_face,
            None
        );
        // A ramp from red at 0 to blue at 1: the face at field 0.25 is 3/4 red, opaque.
        let tf = TransferFunction::new(
            &[[1.0, 0.0, 0.0, 0.1], [0.0, 0.0, 1.0, 0.1]],
            (0.0, 1.0),
            1.0,
        )
        .unwrap();
        assert_eq!(
            cut_face(&r, &tf, (3.0, 0.25)),
            Some(([0.75, 0.0, 0.25], 1.0))
        );
        // The volume starting beyond the plane (it lies outside the mesh there), a field
        // that is not finite, or no cut face: nothing drawn.
        assert_eq!(cut_face(&r, &tf, (3.5, 0.25)), None);
        assert_eq!(cut_face(&r, &tf, (3.0, f64::NAN)), None);
        assert_eq!(cut_face(&ray_along_x(), &tf, (0.0, 0.25)), None);
    }
}
