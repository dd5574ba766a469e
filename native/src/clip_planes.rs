//! Clip planes and boxes (issue 31): half-spaces that cut chosen volumes exactly, as the
//! camera's clip range cuts every volume: each kept part of a ray is one interval of its
//! parameter, so a plane (or the six planes of a box, the half-spaces whose intersection
//! is the box) moves the ray's start or end to where the ray crosses it, and every method
//! integrates just that interval.

use crate::error::{InputError, Result};
use crate::geometry::{dot, Vec3};
use crate::ray::Ray;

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
/// where it starts (an empty interval: nothing integrated).
pub fn clip(ray: Ray, planes: &[Plane]) -> Ray {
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
    Ray {
        t_min,
        t_max: t_max.max(t_min),
        ..ray
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ray_along_x() -> Ray {
        Ray {
            origin: [-5.0, 0.0, 0.0],
            dir: [1.0, 0.0, 0.0],
            param: [1.0, 0.0, 0.0],
            dir_len2: 1.0,
            depth_per_t: 1.0,
            t_min: 0.0,
            t_max: f64::INFINITY,
            through: [-4.0, 0.0, 0.0],
            reach: 10.0,
            sign_bound: 0.0,
        }
    }

    #[test]
    fn planes_move_the_start_or_the_end_and_a_box_keeps_its_chord() {
        // x <= 1 ends the ray at t = 6; -x - 2 <= 0 (x >= -2) starts it at t = 3.
        let r = clip(
            ray_along_x(),
            &[[1.0, 0.0, 0.0, -1.0], [-1.0, 0.0, 0.0, -2.0]],
        );
        assert_eq!((r.t_min, r.t_max), (3.0, 6.0));
        // Parallel: all or nothing.
        let r = clip(ray_along_x(), &[[0.0, 1.0, 0.0, 1.0]]);
        assert_eq!((r.t_min, r.t_max), (0.0, 0.0));
        let r = clip(ray_along_x(), &[[0.0, 1.0, 0.0, -1.0]]);
        assert_eq!(r.t_max, f64::INFINITY);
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
}
