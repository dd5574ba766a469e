//! Front-to-back compositing of the emission–absorption model along a ray: each
//! segment's colour and opacity (from `integration`) composited behind what is already
//! there, with premultiplied colour.

use crate::clip_planes::cut_face;
use crate::integration::{Integrator, SegmentColor};
use crate::ray::Ray;

/// Front-to-back accumulation of premultiplied colour along one ray, in double precision.
#[derive(Clone, Copy, Debug, Default)]
pub struct Accumulator {
    pub rgb: [f64; 3],
    pub alpha: f64,
    /// Ray parameter of the first point composited (the Depth pass).
    pub first_t: Option<f64>,
}

/// The part of the segment from (t0, s0) to (t1, s1) that lies inside the ray's clip
/// range, as ((a, sa), (b, sb)) with the field linear in between; None when empty.
#[inline]
pub fn clipped_segment(
    ray: &Ray,
    (t0, s0): (f64, f64),
    (t1, s1): (f64, f64),
) -> Option<((f64, f64), (f64, f64))> {
    let (a, b) = (t0.max(ray.t_min), t1.min(ray.t_max));
    if b > a {
        let at = |t: f64| {
            if t1 > t0 {
                s0 + (s1 - s0) * ((t - t0) / (t1 - t0))
            } else {
                s0
            }
        };
        let (sa, sb) = if (a, b) == (t0, t1) {
            (s0, s1)
        } else {
            (at(a), at(b))
        };
        Some(((a, sa), (b, sb)))
    } else {
        None
    }
}

/// Where a ray's march puts the segments it composites: an `Accumulator` composites them
/// at once (one volume); `mixing::VolumeSegments` keeps them to be merged with those of
/// the other volumes the ray crosses.
pub trait SegmentSink: Default {
    /// Takes the segment from `from` to `to` (see `Accumulator::span`); true once nothing
    /// beyond `to` can be seen.
    fn span(
        &mut self,
        integrator: &Integrator<'_>,
        ray: &Ray,
        from: (f64, f64),
        to: (f64, f64),
    ) -> bool;

    /// The opacity of what the sink took so far, for early ray termination.
    fn alpha(&self) -> f64;
}

impl SegmentSink for Accumulator {
    #[inline]
    fn span(
        &mut self,
        integrator: &Integrator<'_>,
        ray: &Ray,
        from: (f64, f64),
        to: (f64, f64),
    ) -> bool {
        Accumulator::span(self, integrator, ray, from, to)
    }

    #[inline]
    fn alpha(&self) -> f64 {
        self.alpha
    }
}

impl Accumulator {
    /// Adds the part of the segment from (t0, s0) to (t1, s1) that lies inside the ray's
    /// clip range, the field linear in between, or, first along a ray that starts at a
    /// shaded cut face there, the face (`clip_planes::cut_face`). Returns whether the ray
    /// has reached the end of its range (nothing beyond `t1` can be seen).
    #[inline]
    pub fn span(
        &mut self,
        integrator: &Integrator<'_>,
        ray: &Ray,
        from: (f64, f64),
        to: (f64, f64),
    ) -> bool {
        if let Some(((a, sa), (b, sb))) = clipped_segment(ray, from, to) {
            let first = self.first_t.is_none();
            self.first_t.get_or_insert(a);
            // An opaque cut face hides everything behind it: the ray is done.
            if let Some(face) = first
                .then(|| cut_face(ray, integrator.tf(), (a, sa)))
                .flatten()
            {
                self.add(face);
                return true;
            }
            self.add(integrator.segment(sa, sb, b - a));
        }
        to.0 >= ray.t_max
    }

    /// Composites a segment's own colour and opacity behind what is already there.
    #[inline]
    pub fn add(&mut self, (color, opacity): SegmentColor) {
        let t = 1.0 - self.alpha;
        for (sum, c) in self.rgb.iter_mut().zip(color) {
            *sum += t * c;
        }
        self.alpha += t * opacity;
    }

    pub fn rgba(&self) -> [f32; 4] {
        [
            self.rgb[0] as f32,
            self.rgb[1] as f32,
            self.rgb[2] as f32,
            self.alpha as f32,
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::transfer::TransferFunction;

    #[test]
    fn constant_medium_composites_to_beer_lambert() {
        let tf = TransferFunction::new(&[[1.0, 0.5, 0.25, 2.0]], (0.0, 1.0), 0.5).unwrap();
        let integrator = Integrator::Average(&tf);
        let ray = Ray::for_tests([0.0; 3], [0.0, 0.0, -1.0]);
        let mut acc = Accumulator::default();
        for i in 0..10 {
            acc.span(
                &integrator,
                &ray,
                (0.1 * i as f64, 0.3),
                (0.1 * (i + 1) as f64, 0.7),
            );
        }
        let expected = 1.0 - (-1.0f64).exp();
        assert!((acc.alpha - expected).abs() < 1e-12);
        assert!((acc.rgb[1] - 0.5 * expected).abs() < 1e-12);
    }
}
