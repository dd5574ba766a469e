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
    type Segment: Copy + Default + Send + Sync;
    fn pair(&self, s0: f64, s1: f64) -> Self::Pair;
    /// The segment's optical depth per unit length (whatever its length), and the
    /// integrals of segments of `pair` at each of `lengths` (in increasing order), written
    /// to `segments` (as many): all of a pair's lengths at once, so that what they share is
    /// worked out once.
    fn segments(&self, pair: &Self::Pair, lengths: &[f64], segments: &mut [Self::Segment]) -> f64;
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
    /// One node per pair of scalar samples (front major), a fixed number of them so that
    /// the index math of `lookup` proves its own bounds (`position` keeps both samples below
    /// `SAMPLES - 1`, `length_position` the node below `LENGTHS - 1`): no bounds checks.
    nodes: Box<[Node; SAMPLES * SAMPLES]>,
}

/// The table at one pair of scalar samples: an entry per length node, each of 16 bytes
/// and aligned to them, so that the two entries a lookup reads at a corner (at the length
/// nodes below and above its length) are 32 bytes together, in one cache line three times
/// in four, and load as whole vectors.
type Node = [Entry; LENGTHS];

/// The colour per unit opacity at one length node, and the pair's mean extinction (the
/// same at every node: it is read beside the colour, not from a line of its own).
#[derive(Clone, Copy, Default)]
#[repr(C, align(16))]
struct Entry {
    color_per_opacity: [f32; 3],
    mean_extinction: f32,
}

/// The sums of a lookup over its four corners: the colours per opacity weighed at both
/// length nodes, the extinction (the same at both) at the nearer one only, by the corner's
/// weight, and at the other by 0 (x + 0 = x: the plain weighted sum to the bit). On x86-64
/// the four channels go as two vectors of two (SSE2, always there), as the compiler does
/// not pair them so on its own; elsewhere one channel at a time, the same operations in
/// the same order.
struct CornerSums {
    #[cfg(target_arch = "x86_64")]
    lanes: [std::arch::x86_64::__m128d; 2],
    #[cfg(not(target_arch = "x86_64"))]
    lanes: [f64; 4],
}

// SAFETY (every `unsafe` below): the SSE2 intrinsics, unsafe only for want of a
// `target_feature` on the caller, run on any x86-64 processor (SSE2 is the architecture's
// baseline) and touch no memory.
#[cfg(target_arch = "x86_64")]
impl CornerSums {
    #[inline]
    fn new() -> CornerSums {
        use std::arch::x86_64::*;
        let zero = unsafe { _mm_setzero_pd() };
        CornerSums { lanes: [zero; 2] }
    }

    /// A corner of weight `w`, its entries at the length nodes below (`near`) and above
    /// (`far`) its length, `f` of the way to the one above.
    #[inline]
    fn add(&mut self, near: &Entry, far: &Entry, w: f64, f: f64) {
        use std::arch::x86_64::*;
        let (by_near, by_far) = (w * (1.0 - f), w * f);
        let widen = |e: &Entry| {
            let [r, g, b] = e.color_per_opacity;
            unsafe {
                let all = _mm_set_ps(e.mean_extinction, b, g, r);
                [_mm_cvtps_pd(all), _mm_cvtps_pd(_mm_movehl_ps(all, all))]
            }
        };
        let (near, far) = (widen(near), widen(far));
        unsafe {
            let by_near = [_mm_set1_pd(by_near), _mm_set_pd(w, by_near)];
            let by_far = [_mm_set1_pd(by_far), _mm_set_pd(0.0, by_far)];
            for h in 0..2 {
                let both = _mm_add_pd(
                    _mm_mul_pd(by_near[h], near[h]),
                    _mm_mul_pd(by_far[h], far[h]),
                );
                self.lanes[h] = _mm_add_pd(self.lanes[h], both);
            }
        }
    }

    /// The colour per opacity's three channels and the extinction.
    #[inline]
    fn get(&self) -> [f64; 4] {
        use std::arch::x86_64::*;
        let [low, high] = self.lanes;
        unsafe {
            [
                _mm_cvtsd_f64(low),
                _mm_cvtsd_f64(_mm_unpackhi_pd(low, low)),
                _mm_cvtsd_f64(high),
                _mm_cvtsd_f64(_mm_unpackhi_pd(high, high)),
            ]
        }
    }
}

#[cfg(not(target_arch = "x86_64"))]
impl CornerSums {
    #[inline]
    fn new() -> CornerSums {
        CornerSums { lanes: [0.0; 4] }
    }

    #[inline]
    fn add(&mut self, near: &Entry, far: &Entry, w: f64, f: f64) {
        let (by_near, by_far) = (w * (1.0 - f), w * f);
        let widen = |e: &Entry| {
            let [r, g, b] = e.color_per_opacity;
            [r, g, b, e.mean_extinction].map(f64::from)
        };
        let (near, far) = (widen(near), widen(far));
        let by_near = [by_near, by_near, by_near, w];
        let by_far = [by_far, by_far, by_far, 0.0];
        for k in 0..4 {
            self.lanes[k] += by_near[k] * near[k] + by_far[k] * far[k];
        }
    }

    #[inline]
    fn get(&self) -> [f64; 4] {
        self.lanes
    }
}

/// Scalar samples per axis, and length nodes (two per octave around the cell size).
const SAMPLES: usize = 96;
pub const LENGTHS: usize = 24;

impl PreintegrationTable {
    /// The table of `integral` around segments of about `typical_length` (lengths from 1/64
    /// to 64 times the nearest power of two to it) over the scalar `range` on `scale`: the
    /// pairs in parallel, each integrated at all its lengths at once
    /// (`SegmentIntegral::segments`), on a linear scale then each length's compositions
    /// from halves (`halved_nodes`).
    pub fn tabulate<I: SegmentIntegral>(
        range: (f64, f64),
        scale: ScalarScale,
        typical_length: f64,
        integral: &I,
    ) -> PreintegrationTable {
        let base = 2f64.powf(typical_length.max(1e-300).log2().round() - 6.0);
        let mapped = (scale.map(range.0), scale.map(range.1));
        let samples = sample_scalars(range, scale);
        let scalar = |i: usize| samples[i];
        let pairs: Vec<_> = (0..SAMPLES * SAMPLES)
            .into_par_iter()
            .map(|i| integral.pair(scalar(i / SAMPLES), scalar(i % SAMPLES)))
            .collect();
        let lengths: [f64; LENGTHS] = std::array::from_fn(|j| base * 2f64.powf(j as f64 / 2.0));
        let nodes: Vec<Node> = match scale {
            ScalarScale::Linear => halved_nodes(&pairs, &lengths, integral),
            // No halves to composite: each pair's segments go into its node at once.
            ScalarScale::Log => pairs
                .par_iter()
                .map(|pair| {
                    let mut segments = [I::Segment::default(); LENGTHS];
                    let mean_extinction = integral.segments(pair, &lengths, &mut segments);
                    node(integral, pair, mean_extinction, &segments)
                })
                .collect(),
        };
        let nodes = nodes
            .into_boxed_slice()
            .try_into()
            .unwrap_or_else(|_| unreachable!("a node per pair of samples"));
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
        std::mem::size_of_val(&*self.nodes)
    }

    /// Where scalar `s` falls between the table's samples: the lower sample's index and
    /// the fraction of the way to the next (clamped to the table).
    #[inline]
    fn position(&self, s: f64) -> (usize, f64) {
        let u = ((self.scale.map(s) - self.mapped.0) * self.per_sample)
            .clamp(0.0, (SAMPLES - 1) as f64);
        // u is in [0, SAMPLES - 1] (or NaN, which is 0 as any integer): its conversion to
        // i32 needs no saturation, as one to usize does (two conversions and a fix-up).
        let i = (u as i32 as usize).min(SAMPLES - 2);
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
        let weights = [
            (1.0 - f0) * (1.0 - f1),
            (1.0 - f0) * f1,
            f0 * (1.0 - f1),
            f0 * f1,
        ];
        // Both samples below SAMPLES - 1 and the length node below LENGTHS - 1 (`position`,
        // `length_position`): every index is in bounds, and the compiler sees it. The sums
        // before the opacity, so that nothing is kept across its call of libm.
        let mut sums = CornerSums::new();
        for (corner, w) in [(0, 0), (0, 1), (1, 0), (1, 1)].into_iter().zip(weights) {
            let node = &self.nodes[(i0 + corner.0) * SAMPLES + i1 + corner.1];
            sums.add(&node[j], &node[j + 1], w, f);
        }
        let [r, g, b, tau] = sums.get();
        let color = [r, g, b];
        let opacity = opacity(tau * length);
        Some((color.map(|c| opacity * c), opacity))
    }
}

/// The nodes of a table on a linear scale of the pairs `pairs` (front major) at `lengths`.
///
/// A segment between samples `a` and `b` with `a + b` even is the segment from `a` to the
/// sample `(a + b) / 2` halfway, at half the length (two length nodes down), then
/// (`SegmentIntegral::then`) the one from there to `b`: the exact integral is additive so
/// (the incremental construction of Lum, Wilson and Ma 2004, along the length axis), and
/// about half the table costs one composition each. (On a logarithmic scale the samples
/// are spaced geometrically: the halfway scalar is none.)
fn halved_nodes<I: SegmentIntegral>(
    pairs: &[I::Pair],
    lengths: &[f64; LENGTHS],
    integral: &I,
) -> Vec<Node> {
    let halved = |i: usize| (i / SAMPLES + i % SAMPLES).is_multiple_of(2);
    // segments[i][j]: the segment of pair i (from sample i / SAMPLES to i % SAMPLES) at
    // length node j, first at every node not composited from halves (a prefix of them)...
    // (Filled in place: a pair's 24 segments handed through rayon's unzip by value were
    // copied a dozen times.)
    let mut segments = vec![[I::Segment::default(); LENGTHS]; SAMPLES * SAMPLES];
    let mean_extinctions: Vec<f64> = segments
        .par_iter_mut()
        .zip(pairs)
        .enumerate()
        .map(|(i, (segments, pair))| {
            let own = if halved(i) { 2 } else { LENGTHS };
            integral.segments(pair, &lengths[..own], &mut segments[..own])
        })
        .collect();
    // ...then the halved pairs' other nodes, a length node at a time.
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
            segments[i][j] = segment;
        }
    }
    pairs
        .par_iter()
        .zip(&mean_extinctions)
        .zip(&segments)
        .map(|((pair, &mean_extinction), segments)| node(integral, pair, mean_extinction, segments))
        .collect()
}

/// The node of `pair` from its segments at the table's lengths.
fn node<I: SegmentIntegral>(
    integral: &I,
    pair: &I::Pair,
    mean_extinction: f64,
    segments: &[I::Segment; LENGTHS],
) -> Node {
    std::array::from_fn(|j| Entry {
        color_per_opacity: integral.color_per_opacity(pair, segments[j]),
        mean_extinction: mean_extinction as f32,
    })
}

/// The scalars a table over `range` on `scale` samples (increasing): evenly spaced in the
/// coordinate `scale` maps them to. A table's pairs are of these (`SegmentIntegral::pair`).
pub fn sample_scalars(range: (f64, f64), scale: ScalarScale) -> Vec<f64> {
    let mapped = (scale.map(range.0), scale.map(range.1));
    let step = (mapped.1 - mapped.0) / (SAMPLES - 1) as f64;
    (0..SAMPLES)
        .map(|i| scale.unmap(mapped.0 + i as f64 * step))
        .collect()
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

    /// A made-up segment integral whose table bends in every entry: what a lookup sums need
    /// not be a transfer function's (and integration, which tabulates those, depends on
    /// this module, not the other way round).
    struct Bending;

    impl SegmentIntegral for Bending {
        type Pair = (f64, f64);
        type Segment = (f64, f64);
        fn pair(&self, s0: f64, s1: f64) -> (f64, f64) {
            (s0, s1)
        }
        fn segments(&self, &(s0, s1): &(f64, f64), lengths: &[f64], out: &mut [(f64, f64)]) -> f64 {
            for (segment, &l) in out.iter_mut().zip(lengths) {
                *segment = (l, s0 * l + s1);
            }
            0.2 + (1.7 * s0).sin().abs() + 0.3 * s1
        }
        fn then(&self, front: (f64, f64), back: (f64, f64)) -> (f64, f64) {
            (front.0 + back.0, front.1 + back.1)
        }
        fn color_per_opacity(&self, &(s0, s1): &(f64, f64), (l, m): (f64, f64)) -> [f32; 3] {
            [
                (s0 * l).sin().abs(),
                (s1 + m).cos().abs(),
                (3.0 * l + s1).fract(),
            ]
            .map(|c| c as f32)
        }
    }

    /// The lookup's sums, two channels to a vector, are the plain ones to the bit: the
    /// bilinear extinction of the corners and each colour channel weighed at both length
    /// nodes, corner after corner, as written out here, on a bending table at scalars across
    /// and beyond its range and lengths across and beyond its nodes.
    #[test]
    fn lookup_is_the_plain_weighted_sum() {
        let table = PreintegrationTable::tabulate((1.0, 3.0), ScalarScale::Linear, 0.05, &Bending);
        let plain = |s0: f64, s1: f64, length: f64| {
            let ((i0, f0), (i1, f1)) = (table.position(s0), table.position(s1));
            let (j, f) = length_position(length * table.inverse_base);
            let (mut tau, mut color) = (0.0, [0.0; 3]);
            for (a, b, w) in [
                (0, 0, (1.0 - f0) * (1.0 - f1)),
                (0, 1, (1.0 - f0) * f1),
                (1, 0, f0 * (1.0 - f1)),
                (1, 1, f0 * f1),
            ] {
                let node = &table.nodes[(i0 + a) * SAMPLES + i1 + b];
                tau += w * node[j].mean_extinction as f64;
                for (k, c) in color.iter_mut().enumerate() {
                    *c += w * (1.0 - f) * node[j].color_per_opacity[k] as f64
                        + w * f * node[j + 1].color_per_opacity[k] as f64;
                }
            }
            let opacity = opacity(tau * length);
            (color.map(|c| opacity * c), opacity)
        };
        let mut checked = 0;
        for s0 in (0..41).map(|i| 0.8 + i as f64 * 0.06) {
            for s1 in (0..37).map(|i| 0.7 + i as f64 * 0.071) {
                for length in [1e-4, 3e-3, 0.011, 0.05, 0.3, 2.9, 40.0] {
                    let Some((color, opacity)) = table.lookup(s0, s1, length) else {
                        continue;
                    };
                    let (want_color, want_opacity) = plain(s0, s1, length);
                    assert_eq!(
                        opacity.to_bits(),
                        want_opacity.to_bits(),
                        "{s0} {s1} {length}"
                    );
                    assert_eq!(color.map(f64::to_bits), want_color.map(f64::to_bits));
                    checked += 1;
                }
            }
        }
        assert!(checked > 10_000, "{checked}");
    }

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
