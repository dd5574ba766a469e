//! Pre-integration (Röttger, Kraus and Ertl 2000; Engel et al. 2001): the exact segment
//! integral of `integration` tabulated over (front scalar, back scalar, length), built
//! once per transfer function and cell size and looked up with interpolation, and the
//! slot a transfer function keeps its table in between renders.

use crate::opacity::opacity;
use crate::scalar_scale::ScalarScale;
use rayon::prelude::*;
use std::sync::{Arc, Mutex, PoisonError};

/// What a table tabulates (`integration::preintegrated`: the exact integral of a transfer
/// function): a pair of scalars made ready once, then integrated at every length.
pub trait SegmentIntegral: Sync {
    type Pair: Send + Sync;
    /// The integral of one segment.
    type Segment: Copy + Send + Sync;
    fn pair(&self, s0: f64, s1: f64) -> Self::Pair;
    /// The segment's optical depth per unit length (whatever its length), and the
    /// integrals of segments of `pair` at each of `lengths` (in increasing order): all of a
    /// pair's lengths at once, so that what they share is worked out once.
    fn segments(&self, pair: &Self::Pair, lengths: &[f64]) -> (f64, Vec<Self::Segment>);
    /// The integral over `front` and then `back`, from theirs.
    fn then(&self, front: Self::Segment, back: Self::Segment) -> Self::Segment;
    /// What the table keeps of a segment of `pair`: its colour per unit opacity.
    fn color_per_opacity(&self, pair: &Self::Pair, segment: Self::Segment) -> [f32; 3];
}

/// The exact segment integral tabulated over front scalar, back scalar and length.
///
/// Opacity needs no length axis: the optical depth is the length times the segment's
/// mean extinction, tabulated over the two scalars. Colour is stored as colour per unit
/// opacity, which varies slowly with length, at lengths two to an octave.
pub struct PreintegrationTable {
    /// The scalar range mapped by `scale`: the table is evenly spaced in the coordinate the
    /// transfer function's own table is (on a logarithmic scale, every decade alike).
    mapped: (f64, f64),
    scale: ScalarScale,
    /// Samples per unit of the mapped coordinate, so that a lookup multiplies.
    per_sample: f64,
    /// Lengths are `base * 2^(j / 2)` for j in 0..LENGTHS; `base` is a power of two, so
    /// that multiplying by `1 / base` is exact.
    base: f64,
    inverse_base: f64,
    /// One node per pair of scalar samples (front major): everything a lookup reads at one
    /// corner lies together.
    nodes: Vec<Node>,
}

/// The table at one pair of scalar samples.
#[derive(Clone, Copy)]
struct Node {
    mean_extinction: f32,
    color_per_opacity: [[f32; 3]; LENGTHS],
}

/// Scalar samples per axis, and length nodes (two per octave around the cell size).
const SAMPLES: usize = 96;
const LENGTHS: usize = 24;

impl PreintegrationTable {
    /// The table of `integral` around segments of about `typical_length` (lengths from 1/64
    /// to 64 times the nearest power of two to it) over the scalar `range` on `scale`: the
    /// pairs in parallel, each integrated at all its lengths at once
    /// (`SegmentIntegral::segments`), then each length's compositions from halves.
    ///
    /// On a linear scale a segment between samples `a` and `b` with `a + b` even is the
    /// segment from `a` to the sample `(a + b) / 2` halfway, at half the length (two length
    /// nodes down), then (`SegmentIntegral::then`) the one from there to `b`: the exact integral is
    /// additive so (the incremental construction of Lum, Wilson and Ma 2004, along the
    /// length axis), and about half the table costs one composition each. On a
    /// logarithmic scale the samples are spaced geometrically: the halfway scalar is none.
    pub fn tabulate<I: SegmentIntegral>(
        range: (f64, f64),
        scale: ScalarScale,
        typical_length: f64,
        integral: &I,
    ) -> PreintegrationTable {
        let base = 2f64.powf(typical_length.max(1e-300).log2().round() - 6.0);
        let mapped = (scale.map(range.0), scale.map(range.1));
        let step = (mapped.1 - mapped.0) / (SAMPLES - 1) as f64;
        let scalar = |i: usize| scale.unmap(mapped.0 + i as f64 * step);
        let pairs: Vec<_> = (0..SAMPLES * SAMPLES)
            .into_par_iter()
            .map(|i| integral.pair(scalar(i / SAMPLES), scalar(i % SAMPLES)))
            .collect();
        let lengths: [f64; LENGTHS] = std::array::from_fn(|j| base * 2f64.powf(j as f64 / 2.0));
        let halved = |i: usize| {
            scale == ScalarScale::Linear && (i / SAMPLES + i % SAMPLES).is_multiple_of(2)
        };
        // segments[i][j]: the segment of pair i (from sample i / SAMPLES to i % SAMPLES) at
        // length node j, first at every node not composited from halves (a prefix of them)...
        let (mean_extinctions, mut segments): (Vec<f64>, Vec<Vec<_>>) = pairs
            .par_iter()
            .enumerate()
            .map(|(i, pair)| {
                let (mean_extinction, mut all) =
                    integral.segments(pair, &lengths[..if halved(i) { 2 } else { LENGTHS }]);
                all.reserve_exact(LENGTHS - all.len());
                (mean_extinction, all)
            })
            .unzip();
        // ...then the halved pairs' other nodes (a linear scale's), a length node at a time.
        if scale == ScalarScale::Linear {
            for j in 2..LENGTHS {
                let level: Vec<_> = (0..SAMPLES * SAMPLES)
                    .into_par_iter()
                    .filter(|&i| halved(i))
                    .map(|i| {
                        let (a, b) = (i / SAMPLES, i % SAMPLES);
                        let m = (a + b) / 2;
                        integral.then(
                            segments[a * SAMPLES + m][j - 2],
                            segments[m * SAMPLES + b][j - 2],
                        )
                    })
                    .collect();
                for (i, segment) in (0..SAMPLES * SAMPLES).filter(|&i| halved(i)).zip(level) {
                    segments[i].push(segment);
                }
            }
        }
        let nodes = pairs
            .par_iter()
            .enumerate()
            .map(|(i, pair)| Node {
                mean_extinction: mean_extinctions[i] as f32,
                color_per_opacity: std::array::from_fn(|j| {
                    integral.color_per_opacity(pair, segments[i][j])
                }),
            })
            .collect();
        let per_sample = (SAMPLES - 1) as f64 / (mapped.1 - mapped.0);
        PreintegrationTable {
            mapped,
            scale,
            per_sample,
            base,
            inverse_base: 1.0 / base,
            nodes,
        }
    }

    pub fn typical_length(&self) -> f64 {
        self.base * 64.0
    }

    pub fn bytes(&self) -> usize {
        self.nodes.len() * std::mem::size_of::<Node>()
    }

    /// Where scalar `s` falls between the table's samples: the lower sample's index and
    /// the fraction of the way to the next (clamped to the table).
    #[inline]
    fn position(&self, s: f64) -> (usize, f64) {
        let u = ((self.scale.map(s) - self.mapped.0) * self.per_sample)
            .clamp(0.0, (SAMPLES - 1) as f64);
        let i = (u as usize).min(SAMPLES - 2);
        (i, u - i as f64)
    }

    /// Premultiplied colour and opacity of a segment (as `integration::SegmentColor`):
    /// bilinear over the two scalars, and linear between the two nearest length nodes (the
    /// end nodes beyond the table's lengths). The corners' weights are worked out once for
    /// the extinction and the six colours (three at each length node) they weigh. None
    /// where both scalars fall at one place of the table (one value all along, or both
    /// beyond one end of its range): a constant medium, whose closed form the caller takes.
    pub fn lookup(&self, s0: f64, s1: f64, length: f64) -> Option<([f64; 3], f64)> {
        if !(s0.is_finite() && s1.is_finite() && length > 0.0) {
            return Some(([0.0; 3], 0.0));
        }
        let ((i0, f0), (i1, f1)) = (self.position(s0), self.position(s1));
        if (i0, f0) == (i1, f1) {
            return None;
        }
        let (j, f) = length_position(length * self.inverse_base);
        let at = |a: usize, b: usize| &self.nodes[(i0 + a) * SAMPLES + i1 + b];
        let corners = [at(0, 0), at(0, 1), at(1, 0), at(1, 1)];
        let weights = [
            (1.0 - f0) * (1.0 - f1),
            (1.0 - f0) * f1,
            f0 * (1.0 - f1),
            f0 * f1,
        ];
        let tau: f64 = corners
            .iter()
            .zip(weights)
            .map(|(n, w)| w * n.mean_extinction as f64)
            .sum();
        let opacity = opacity(tau * length);
        let mut color = [0.0; 3];
        for (n, w) in corners.iter().zip(weights) {
            let (near, far) = (w * (1.0 - f), w * f);
            for (k, c) in color.iter_mut().enumerate() {
                *c += near * n.color_per_opacity[j][k] as f64
                    + far * n.color_per_opacity[j + 1][k] as f64;
            }
        }
        Some((color.map(|c| opacity * c), opacity))
    }
}

/// The longest length node, over `base`: 2^((LENGTHS - 1) / 2).
const LONGEST: f64 = (1u64 << ((LENGTHS - 1) / 2)) as f64 * std::f64::consts::SQRT_2;
const _: () = assert!(
    LENGTHS.is_multiple_of(2),
    "LONGEST takes the last node half an octave above a power of two"
);

/// Where a length of `q` times `base` falls between the length nodes (`base * 2^(j / 2)`):
/// the lower node and the fraction of the way to the next in log2 (the end nodes beyond
/// them), that is 2 log2(q) split into its integer and fractional parts, without a log2
/// (a call to libm's `__log2_fma` per segment, 2.6% of EME's instructions).
///
/// The octave is the exponent of `q`'s bits and the half octave whether its mantissa `m`
/// (in [1, 2)) reaches sqrt(2); what is left, `r` (m or m / sqrt(2), in [1, sqrt(2)]),
/// gives the fraction 2 log2(r) by the series ln r = 2 atanh(z) = 2 (z + z^3/3 + z^5/5 ...),
/// z = (r - 1) / (r + 1) <= 0.172 (Abramowitz and Stegun 4.1.27): six terms leave the
/// fraction within 5e-11 of the logarithm's, far below the table's single precision.
#[inline]
fn length_position(q: f64) -> (usize, f64) {
    if !(q > 1.0) {
        return (0, 0.0);
    }
    if !(q < LONGEST) {
        return (LENGTHS - 2, 1.0);
    }
    const MANTISSA: u64 = (1 << 52) - 1;
    let bits = q.to_bits();
    // q > 1 is normal and its exponent is at least 1023.
    let octave = ((bits >> 52) - 1023) as usize;
    let m = f64::from_bits((bits & MANTISSA) | 1f64.to_bits());
    let (j, r) = if m < std::f64::consts::SQRT_2 {
        (2 * octave, m)
    } else {
        (2 * octave + 1, m * std::f64::consts::FRAC_1_SQRT_2)
    };
    let z = (r - 1.0) / (r + 1.0);
    let z2 = z * z;
    let series = 1.0
        + z2 * (1.0 / 3.0
            + z2 * (1.0 / 5.0 + z2 * (1.0 / 7.0 + z2 * (1.0 / 9.0 + z2 * (1.0 / 11.0)))));
    // 2 log2(r) = 2 ln(r) / ln 2 = 4 z series / ln 2.
    let f = 4.0 / std::f64::consts::LN_2 * z * series;
    (j.min(LENGTHS - 2), f.clamp(0.0, 1.0))
}

/// The table a transfer function keeps, built by the first render that asks for it: it
/// changes only with the transfer function (and the cell size it is tabulated around).
#[derive(Default)]
pub struct PreintegrationCache(Mutex<Option<Arc<PreintegrationTable>>>);

impl PreintegrationCache {
    /// The table around segments of about `typical_length`: the one kept if it was
    /// tabulated around the same power of two, else a new one from `build`, then kept.
    pub fn get_or_build(
        &self,
        typical_length: f64,
        build: impl FnOnce() -> PreintegrationTable,
    ) -> Arc<PreintegrationTable> {
        // Poisoned, carried on (the policy: error.rs): the kept table is replaced whole,
        // only once `build` has returned.
        let mut cached = self.0.lock().unwrap_or_else(PoisonError::into_inner);
        let wanted = 2f64.powf(typical_length.max(1e-300).log2().round());
        match cached.as_ref() {
            Some(table) if table.typical_length() == wanted => table.clone(),
            _ => {
                let table = Arc::new(build());
                *cached = Some(table.clone());
                table
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `length_position` is 2 log2(q) clamped to the nodes, split at its integer part: to
    /// 1e-10 from below the shortest node to beyond the longest, across every half octave.
    #[test]
    fn length_position_is_twice_log2() {
        let mut q = 0.25f64;
        while q < 4.0 * LONGEST {
            let (j, f) = length_position(q);
            let x = (2.0 * q.log2()).clamp(0.0, (LENGTHS - 1) as f64);
            assert!(j <= LENGTHS - 2 && (0.0..=1.0).contains(&f), "{q}: {j} {f}");
            assert!(
                (j as f64 + f - x).abs() <= 1e-10,
                "{q}: {j} + {f} against {x}"
            );
            q *= 1.000_37;
        }
        for q in [
            1.0,
            std::f64::consts::SQRT_2,
            2.0,
            LONGEST,
            f64::INFINITY,
            f64::MIN_POSITIVE,
            0.0,
        ] {
            let (j, f) = length_position(q);
            let x = (2.0 * q.log2()).clamp(0.0, (LENGTHS - 1) as f64);
            assert!(
                (j as f64 + f - x).abs() <= 1e-10,
                "{q}: {j} + {f} against {x}"
            );
        }
    }
}
