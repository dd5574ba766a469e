//! Several volumes along one ray (issue 12): each volume's march hands its segments to a
//! `VolumeSegments` instead of compositing them, and `mix` integrates them together in
//! depth order.
//!
//! Where volumes overlap, extinction adds and emission mixes: per unit length the medium
//! has extinction `sum kappa_i` and emitted radiance density `sum kappa_i c_i` (the exact
//! emission–absorption answer for media that share space). `mix` cuts the ray at every
//! segment end of every volume; a stretch inside one volume only is integrated by that
//! volume's own rule, unchanged (a whole segment keeps the colour its march computed), and
//! a stretch where several overlap is cut into sub-pieces each taken as constant at its
//! midpoint and integrated exactly (Beer–Lambert with the mixed colour). That is exact for
//! piecewise-constant media and second order in the sub-piece length for linear fields:
//! the sub-pieces are made short enough that each has an optical depth of at most 1/8 and
//! the field crosses at most a quarter of a transfer-function entry (at most 256 per
//! stretch).

use crate::clip_planes::cut_face;
use crate::compositing::{clipped_segment, Accumulator, SegmentSink};
use crate::integration::{Integrator, SegmentColor};
use crate::opacity::opacity;
use crate::ray::Ray;
use crate::transfer::TransferFunction;

/// One segment of one volume along the ray: parameters and field at its ends, and its
/// colour by the volume's own rule.
#[derive(Clone, Copy, Debug)]
struct Segment {
    from: (f64, f64),
    to: (f64, f64),
    color: SegmentColor,
}

impl Segment {
    /// The field at ray parameter `t`, linear along the segment.
    fn field_at(&self, t: f64) -> f64 {
        let ((t0, s0), (t1, s1)) = (self.from, self.to);
        if t1 > t0 {
            s0 + (s1 - s0) * ((t - t0) / (t1 - t0))
        } else {
            s0
        }
    }
}

/// One volume's segments along the current ray, in increasing depth, and the volume's own
/// composite of them (for early ray termination: once one volume alone is opaque the mix
/// is too).
#[derive(Default)]
pub struct VolumeSegments {
    segments: Vec<Segment>,
    own: Accumulator,
    /// The first segment `mix` has not passed yet.
    next: usize,
    /// Where the ray meets the volume's shaded cut face, and its colour: opaque, it ends
    /// the volume's segments (`clip_planes::cut_face`).
    cut_face: Option<(f64, [f64; 3])>,
}

impl VolumeSegments {
    pub fn clear(&mut self) {
        self.segments.clear();
        self.own = Accumulator::default();
        self.next = 0;
        self.cut_face = None;
    }

    /// Where the last segment ends, or the cut face that ends them (-inf when there is
    /// neither).
    pub fn end(&self) -> f64 {
        match self.cut_face {
            Some((t, _)) => t,
            None => self.segments.last().map_or(f64::NEG_INFINITY, |s| s.to.0),
        }
    }
}

impl SegmentSink for VolumeSegments {
    fn span(
        &mut self,
        integrator: &Integrator<'_>,
        ray: &Ray,
        from: (f64, f64),
        to: (f64, f64),
    ) -> bool {
        // An opaque cut face hides everything behind it.
        if self.cut_face.is_some() {
            return true;
        }
        // What lies behind the last segment's end was taken already (a march restarted
        // behind it, in pieces that overlap): only what lies beyond is kept.
        let seen = Ray {
            t_min: ray.t_min.max(self.end()),
            ..*ray
        };
        if let Some((a, b)) = clipped_segment(&seen, from, to) {
            let face = self
                .own
                .first_t
                .is_none()
                .then(|| cut_face(ray, integrator.tf(), a))
                .flatten();
            if let Some(face) = face {
                self.own.first_t = Some(a.0);
                self.own.add(face);
                self.cut_face = Some((a.0, face.0));
                return true;
            }
            let color = integrator.segment(a.1, b.1, b.0 - a.0);
            self.own.first_t.get_or_insert(a.0);
            self.own.add(color);
            self.segments.push(Segment {
                from: a,
                to: b,
                color,
            });
        }
        to.0 >= ray.t_max
    }

    fn alpha(&self) -> f64 {
        self.own.alpha
    }
}

/// A volume's medium: its transfer function and its own integration rule.
pub type Medium<'a> = (&'a TransferFunction, &'a Integrator<'a>);

/// The colour of the ray through all the volumes, `volumes[v]` being the segments of the
/// volume whose medium is `media[v]`, stopped once its opacity reaches `threshold` (1.0
/// disables early termination).
pub fn mix(volumes: &mut [VolumeSegments], media: &[Medium<'_>], threshold: f64) -> Accumulator {
    let mut out = Accumulator::default();
    // The nearest cut face hides what lies behind it, of every volume.
    let face = volumes
        .iter()
        .filter_map(|v| v.cut_face)
        .min_by(|a, b| a.0.total_cmp(&b.0));
    let end = face.map_or(f64::INFINITY, |(t, _)| t);
    let mut t = volumes
        .iter()
        .filter_map(|v| v.segments.first())
        .map(|s| s.from.0)
        .fold(f64::INFINITY, f64::min);
    let mut active: Vec<usize> = Vec::with_capacity(volumes.len());
    while t < end {
        // The volumes whose current segment covers `t`, and the next break after it.
        active.clear();
        let mut next = end;
        for (v, vol) in volumes.iter_mut().enumerate() {
            while vol.next < vol.segments.len() && vol.segments[vol.next].to.0 <= t {
                vol.next += 1;
            }
            let Some(seg) = vol.segments.get(vol.next) else {
                continue;
            };
            if seg.from.0 <= t {
                active.push(v);
                next = next.min(seg.to.0);
            } else {
                next = next.min(seg.from.0);
            }
        }
        if next == f64::INFINITY {
            break;
        }
        match active.as_slice() {
            [] => {}
            &[v] => {
                let seg = volumes[v].segments[volumes[v].next];
                out.first_t.get_or_insert(t);
                if (t, next) == (seg.from.0, seg.to.0) {
                    out.add(seg.color);
                } else {
                    out.add(
                        media[v]
                            .1
                            .segment(seg.field_at(t), seg.field_at(next), next - t),
                    );
                }
            }
            _ => {
                out.first_t.get_or_insert(t);
                let stretch: Vec<(Segment, &TransferFunction)> = active
                    .iter()
                    .map(|&v| (volumes[v].segments[volumes[v].next], media[v].0))
                    .collect();
                overlap(&mut out, t, next, &stretch);
            }
        }
        if threshold < 1.0 && out.alpha >= threshold {
            return out;
        }
        t = next;
    }
    if let Some((t, rgb)) = face {
        out.first_t.get_or_insert(t);
        out.add((rgb, 1.0));
    }
    out
}

/// Composites the stretch from `t0` to `t1` where the segments of several volumes
/// overlap: midpoint sub-pieces, each constant, integrated exactly.
fn overlap(out: &mut Accumulator, t0: f64, t1: f64, stretch: &[(Segment, &TransferFunction)]) {
    let length = t1 - t0;
    let extinction = |t: f64| {
        stretch
            .iter()
            .map(|(seg, tf)| tf.sample(seg.field_at(t))[3])
            .sum::<f64>()
    };
    let depth = length * extinction(t0).max(extinction(t1));
    let entries: f64 = stretch
        .iter()
        .map(|(seg, tf)| (tf.position(seg.field_at(t1)) - tf.position(seg.field_at(t0))).abs())
        .sum();
    let pieces = (8.0 * depth).max(4.0 * entries).ceil().clamp(1.0, 256.0) as usize;
    let h = length / pieces as f64;
    for k in 0..pieces {
        let m = t0 + (k as f64 + 0.5) * h;
        let (mut kappa, mut emission) = (0.0, [0.0; 3]);
        for (seg, tf) in stretch {
            let c = tf.sample(seg.field_at(m));
            kappa += c[3];
            for i in 0..3 {
                emission[i] += c[3] * c[i];
            }
        }
        let opacity = opacity(kappa * h);
        let color = if kappa > 0.0 {
            emission.map(|e| e / kappa * opacity)
        } else {
            [0.0; 3]
        };
        out.add((color, opacity));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ray() -> Ray {
        Ray::for_tests([0.0; 3], [0.0, 0.0, -1.0])
    }

    #[test]
    fn overlapping_constant_media_add_extinction_and_mix_emission() {
        let red = TransferFunction::new(&[[1.0, 0.0, 0.0, 1.0]], (0.0, 1.0), 1.0).unwrap();
        let blue = TransferFunction::new(&[[0.0, 0.0, 1.0, 1.0]], (0.0, 1.0), 2.0).unwrap();
        let (ir, ib) = (Integrator::Exact(&red), Integrator::Exact(&blue));
        let (mut a, mut b) = (VolumeSegments::default(), VolumeSegments::default());
        a.span(&ir, &ray(), (0.0, 0.5), (2.0, 0.5));
        b.span(&ib, &ray(), (1.0, 0.5), (3.0, 0.5));
        // Closed form: red alone on [0, 1], both on [1, 2] (kappa 3), blue alone on [2, 3].
        let mut expected = Accumulator::default();
        let e1 = -(-1.0f64).exp_m1();
        let e3 = -(-3.0f64).exp_m1();
        let e2 = -(-2.0f64).exp_m1();
        expected.add(([e1, 0.0, 0.0], e1));
        expected.add(([e3 / 3.0, 0.0, 2.0 * e3 / 3.0], e3));
        expected.add(([0.0, 0.0, e2], e2));
        let out = mix(&mut [a, b], &[(&red, &ir), (&blue, &ib)], 1.0);
        for k in 0..3 {
            assert!(
                (out.rgb[k] - expected.rgb[k]).abs() < 1e-12,
                "{:?} {:?}",
                out.rgb,
                expected.rgb
            );
        }
        assert!((out.alpha - expected.alpha).abs() < 1e-12);
    }

    #[test]
    fn a_cut_face_hides_what_lies_behind_it_and_shows_through_what_lies_in_front() {
        let red = TransferFunction::new(&[[1.0, 0.0, 0.0, 1.0]], (0.0, 1.0), 1.0).unwrap();
        let blue = TransferFunction::new(&[[0.0, 0.0, 1.0, 1.0]], (0.0, 1.0), 1.0).unwrap();
        let (ir, ib) = (Integrator::Exact(&red), Integrator::Exact(&blue));
        let (mut a, mut b) = (VolumeSegments::default(), VolumeSegments::default());
        a.span(&ir, &ray(), (0.0, 0.5), (2.0, 0.5));
        // The blue volume's kept part starts at its cut face, t = 0.5, inside its segment:
        // the face ends it, and the red one, there.
        let cut = Ray {
            t_min: 0.5,
            cut_face: Some(0.5),
            ..ray()
        };
        assert!(b.span(&ib, &cut, (0.2, 0.5), (3.0, 0.5)));
        assert_eq!(b.end(), 0.5);
        // Closed form: red alone on [0, 0.5], then the blue face, opaque.
        let e = -(-0.5f64).exp_m1();
        let out = mix(&mut [a, b], &[(&red, &ir), (&blue, &ib)], 1.0);
        let expected = [e, 0.0, 1.0 - e, 1.0];
        for (k, x) in expected.iter().enumerate() {
            let got = [out.rgb[0], out.rgb[1], out.rgb[2], out.alpha][k];
            assert!((got - x).abs() < 1e-12, "{:?} {expected:?}", out.rgb);
        }
        assert_eq!(out.first_t, Some(0.0));
    }
}
