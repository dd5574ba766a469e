//! Integrating the emission–absorption model over one segment between two face
//! intersections, where the field varies linearly (section 3.1 composites "every pair of
//! intersections"; how is the choice here).
//!
//! - `Average`: the paper's rule: the mean colour and extinction of the two end points.
//!   Exact for opacity when the transfer function is linear over the segment, not for
//!   colour, and wrong where the segment crosses the transfer function's control points.
//! - `Exact`: the piecewise-linear transfer function integrated along the linearly varying
//!   field (Williams and Max 1992; Moreland and Angel 2004): the segment is split at every
//!   control point the field crosses; on each piece colour and extinction are linear, and
//!   the integral is evaluated in double precision to rounding (sub-intervals of optical
//!   depth at most 1/4, five-point Gauss–Legendre on each), up to optical depth 30, past
//!   which nothing shows (`visible_part`): its steps are bounded whatever the density.
//! - `Preintegrated`: the exact integral tabulated over (front scalar, back scalar, length)
//!   (Röttger, Kraus and Ertl 2000; Engel et al. 2001), built once per transfer function
//!   and cell size and looked up with interpolation: as fast as `Average`, as accurate as
//!   its table.

use crate::error::{parse_name, InputError, Result};
use crate::opacity::opacity;
use crate::preintegration::{sample_scalars, PreintegrationTable, SegmentIntegral, LENGTHS};
use crate::scalar_scale::ScalarScale;
use crate::transfer::TransferFunction;
use std::sync::Arc;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Integration {
    Average,
    Preintegrated,
    Exact,
}

impl Integration {
    /// Pre-integration: the fastest rule whose error stays under 1/255 on the paper's
    /// datasets (docs/BENCHMARKS.md, "Speed against accuracy"); the paper's average
    /// errs up to 8.5e-3 on the Combustion Chamber.
    pub const DEFAULT: Integration = Integration::Preintegrated;

    /// Every rule, in the order callers list them (Python's `cellcast_core.INTEGRATIONS`).
    pub const ALL: [Integration; 3] = [
        Integration::Average,
        Integration::Preintegrated,
        Integration::Exact,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Integration::Average => "average",
            Integration::Preintegrated => "preintegrated",
            Integration::Exact => "exact",
        }
    }

    pub fn parse(name: &str) -> Result<Integration> {
        parse_name("integration", name, &Integration::ALL, Integration::name)
    }
}

/// How the field varies along a segment inside a cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interpolation {
    /// The paper's: linear between the values at the two faces, each interpolated on the
    /// face's triangles (section 3.3).
    Faces,
    /// The cell's own (trilinear in a hexahedron), followed along the segment to within
    /// a tolerance (`cell_segment`); the ray casters' default
    /// (`Method::default_interpolation`).
    Cell,
}

impl Interpolation {
    pub fn parse(name: &str) -> Result<Interpolation> {
        match name {
            "faces" => Ok(Interpolation::Faces),
            "cell" => Ok(Interpolation::Cell),
            _ => Err(InputError::new(format!(
                "unknown interpolation {name:?}: choose \"faces\" or \"cell\""
            ))),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Interpolation::Faces => "faces",
            Interpolation::Cell => "cell",
        }
    }
}

/// Premultiplied colour and opacity of one segment on its own.
pub type SegmentColor = ([f64; 3], f64);

/// The integration rule of a render, with what it needs.
pub enum Integrator<'a> {
    Average(&'a TransferFunction),
    Exact(&'a TransferFunction),
    Preintegrated(&'a TransferFunction, Arc<PreintegrationTable>),
}

impl<'a> Integrator<'a> {
    /// The integrator of `rule` for `tf`; a pre-integration table is tabulated around
    /// `typical_length`, the length of most segments (the mesh's typical cell size).
    pub fn new(rule: Integration, tf: &'a TransferFunction, typical_length: f64) -> Integrator<'a> {
        match rule {
            Integration::Average => Integrator::Average(tf),
            Integration::Exact => Integrator::Exact(tf),
            Integration::Preintegrated => {
                Integrator::Preintegrated(tf, preintegrated(tf, typical_length))
            }
        }
    }

    #[inline]
    pub fn segment(&self, s0: f64, s1: f64, length: f64) -> SegmentColor {
        match self {
            // One value all along (every segment of a cell field, constant inside its
            // cell): a constant medium, whose closed form `average` is then, bit for bit,
            // under every rule; the table would only approximate it (it says so for both
            // ends at one place of it, rounding or the range's ends aside).
            Integrator::Exact(tf) if s0 == s1 => average(tf, s0, s1, length),
            Integrator::Average(tf) => average(tf, s0, s1, length),
            Integrator::Exact(tf) => exact(tf, s0, s1, length),
            Integrator::Preintegrated(tf, table) => table
                .lookup(s0, s1, length)
                .unwrap_or_else(|| average(tf, s0, s0, length)),
        }
    }

    /// The transfer function it integrates.
    pub fn tf(&self) -> &'a TransferFunction {
        match self {
            Integrator::Average(tf) | Integrator::Exact(tf) | Integrator::Preintegrated(tf, _) => {
                tf
            }
        }
    }

    pub fn bytes(&self) -> usize {
        match self {
            Integrator::Preintegrated(_, table) => table.bytes(),
            _ => 0,
        }
    }
}

fn average(tf: &TransferFunction, s0: f64, s1: f64, length: f64) -> SegmentColor {
    // A segment with a NaN or infinite end is transparent, as under the other rules.
    if !(s0.is_finite() && s1.is_finite()) {
        return ([0.0; 3], 0.0);
    }
    let a = tf.sample(s0);
    let b = tf.sample(s1);
    let tau = 0.5 * (a[3] + b[3]);
    let opacity = opacity(tau * length);
    ([0, 1, 2].map(|k| opacity * 0.5 * (a[k] + b[k])), opacity)
}

/// Front-to-back composition of `back` behind `front`.
#[inline]
fn over(front: SegmentColor, back: SegmentColor) -> SegmentColor {
    let t = 1.0 - front.1;
    (
        [0, 1, 2].map(|k| front.0[k] + t * back.0[k]),
        front.1 + t * back.1,
    )
}

/// Gauss–Legendre nodes and weights on [0, 1], five points.
const GL_NODES: [f64; 5] = [
    0.046910077030668,
    0.230765344947158,
    0.5,
    0.769234655052842,
    0.953089922969332,
];
const GL_WEIGHTS: [f64; 5] = [
    0.118463442528095,
    0.239314335249683,
    0.284444444444444,
    0.239314335249683,
    0.118463442528095,
];

/// The cuts of the segment into its pieces (as fractions of it, in increasing order, 0 and
/// 1 among them; some may repeat): at the control points where the transfer function bends
/// that the field crosses. On each piece colour and extinction are linear (on a
/// logarithmic scale, linear to within `LOG_PIECE_TOLERANCE`).
fn cuts(tf: &TransferFunction, s0: f64, s1: f64) -> Vec<f64> {
    let (u0, u1) = (tf.position(s0), tf.position(s1));
    let kinks = tf.kinks_between(u0.min(u1), u0.max(u1));
    // Room for a few log cuts a piece too: one allocation, not one and then some more for
    // each piece (a new table cuts 9,216 pairs).
    let mut cuts: Vec<f64> = Vec::with_capacity(4 * (kinks.len() + 2));
    cuts.extend([0.0, 1.0]);
    match tf.scale() {
        ScalarScale::Linear => cuts.extend(kinks.iter().map(|&k| (k as f64 - u0) / (u1 - u0))),
        ScalarScale::Log => {
            cuts.extend(
                kinks
                    .iter()
                    .map(|&k| (tf.scalar_at(k as f64) - s0) / (s1 - s0)),
            );
            cuts.sort_by(f64::total_cmp);
            for i in 1..cuts.len() {
                log_cuts(tf, s0, s1, cuts[i - 1], cuts[i], &mut cuts);
            }
        }
    }
    cuts.sort_by(f64::total_cmp);
    cuts
}

/// How far (in colour and table opacity) the transfer function may stray, on a logarithmic
/// scale, from the straight line each piece is integrated as: a quarter of 1/255 at the
/// worst, on a segment across the whole range of a straight ramp (the cuts make a new
/// table several times a linear one's work, the core_targets part of bench/: fewer would
/// show).
const LOG_PIECE_TOLERANCE: f64 = 1e-3;

/// On a logarithmic scale the table goes linearly in ln(s), not along a segment where the
/// field goes linearly: cuts (fractions of the segment) splitting the piece from fractions
/// `fa` to `fb` (between two bends of the table) at `log_steps`. Pushed onto `cuts`.
fn log_cuts(tf: &TransferFunction, s0: f64, s1: f64, fa: f64, fb: f64, cuts: &mut Vec<f64>) {
    let (lo, hi) = tf.range();
    let at = |f: f64| (s0 + (s1 - s0) * f).clamp(lo, hi);
    cuts.extend(log_steps(tf, at(fa), at(fb)).map(|s| (s - s0) / (s1 - s0)));
}

/// The scalars splitting the field from `a` to `b` (between two bends of a table on a
/// logarithmic scale, in its range) at geometric steps, so few that the chord of each step
/// errs by at most `LOG_PIECE_TOLERANCE`: on [a, a r] the chord of ln errs at most
/// (ln r)^2 / 8, times the table's slope dc / d(ln s) on the piece.
fn log_steps(tf: &TransferFunction, a: f64, b: f64) -> impl Iterator<Item = f64> {
    let (ca, cb) = (tf.sample(a), tf.sample(b));
    let density = tf.density().max(f64::MIN_POSITIVE);
    let change = (0..3)
        .map(|k| (cb[k] - ca[k]).abs())
        .fold((cb[3] - ca[3]).abs() / density, f64::max);
    // Steps so that (ln r / n)^2 / 8 * change / ln r <= tolerance.
    let n = ((b / a).ln().abs() * change / (8.0 * LOG_PIECE_TOLERANCE))
        .sqrt()
        .ceil();
    // NaN (a and b both 0 or alike) and at most 1: no step inside.
    let n = if n > 1.0 { n.min(4096.0) as usize } else { 1 };
    (1..n).map(move |j| a * (b / a).powf(j as f64 / n as f64))
}

/// A piece of a segment (between two of its `cuts`): its share of the segment's length and
/// the transfer function at its two ends.
type Piece = (f64, [f64; 4], [f64; 4]);

/// The pieces of the segment from `s0` to `s1`: what `exact` integrates, worked out once
/// for all the lengths of a pre-integration table.
fn sampled_pieces(tf: &TransferFunction, s0: f64, s1: f64) -> Vec<Piece> {
    let at = |f: f64| tf.sample(s0 + (s1 - s0) * f);
    let cuts = cuts(tf, s0, s1);
    // A piece starts where the one before it ended: the transfer function sampled once at
    // each cut, from the first.
    let mut start = at(cuts[0]);
    let mut pieces = Vec::with_capacity(cuts.len() - 1);
    pieces.extend(cuts.windows(2).filter(|w| w[1] > w[0]).map(|w| {
        let end = at(w[1]);
        (w[1] - w[0], std::mem::replace(&mut start, end), end)
    }));
    pieces
}

fn exact(tf: &TransferFunction, s0: f64, s1: f64, length: f64) -> SegmentColor {
    if !(s0.is_finite() && s1.is_finite() && length > 0.0) {
        return ([0.0; 3], 0.0);
    }
    let mut total: SegmentColor = ([0.0; 3], 0.0);
    for (share, a, b) in sampled_pieces(tf, s0, s1) {
        total = over(total, linear_piece(a, b, share * length));
        if opaque(total) {
            break;
        }
    }
    total
}

/// Mean extinction along the segment: its optical depth is this times its length,
/// whatever the length.
fn mean_extinction(pieces: &[(f64, &PieceSeries)]) -> f64 {
    pieces
        .iter()
        .map(|(share, s)| share * 0.5 * (s.a[3] + s.b[3]))
        .sum()
}

/// A piece of length `l` over which colour and extinction go linearly from `a` to `b`:
/// five-point Gauss–Legendre on steps of optical depth at most 1/4, over its `visible_part`.
fn linear_piece(a: [f64; 4], b: [f64; 4], l: f64) -> SegmentColor {
    let (b, l) = visible_part(a, b, l);
    let steps = ((a[3].max(b[3]) * l) / 0.25).ceil().clamp(1.0, 65536.0) as usize;
    let h = l / steps as f64;
    let slope = (b[3] - a[3]) / l;
    let mut out: SegmentColor = ([0.0; 3], 0.0);
    for i in 0..steps {
        let x0 = i as f64 * h;
        let tau0 = a[3] + slope * x0;
        // Optical depth from x0 to x0 + d: tau0 d + slope d^2 / 2 (extinction is linear).
        let depth = |d: f64| tau0 * d + 0.5 * slope * d * d;
        let mut color = [0.0; 3];
        for (node, weight) in GL_NODES.iter().zip(GL_WEIGHTS) {
            let d = node * h;
            let f = (x0 + d) / l;
            let emission = (tau0 + slope * d) * (-depth(d)).exp() * weight * h;
            for k in 0..3 {
                color[k] += emission * (a[k] + (b[k] - a[k]) * f);
            }
        }
        out = over(out, (color, opacity(depth(h))));
    }
    out
}

/// The optical depth past which a piece is not integrated (`visible_part`): what lies
/// behind it shows through at most e^-30 = 9.4e-14 of its colour, below the
/// double-precision rounding of a colour over the 8-bit levels and far below a table's
/// single precision (6e-8).
const OPAQUE_DEPTH: f64 = 30.0;

/// Whether a composite lets through no more than a piece cut at `OPAQUE_DEPTH` does (a
/// little above e^-30, so that such a piece counts whatever the rounding): nothing behind
/// it is integrated.
#[inline]
fn opaque((_, opacity): SegmentColor) -> bool {
    opacity >= 1.0 - 1e-13
}

/// The front of a piece over which colour and extinction go linearly from `a` to `b` over
/// length `l`, as its end and length: up to where its optical depth reaches `OPAQUE_DEPTH`
/// (all of it when it is thinner). Its steps of bounded depth are then bounded in number
/// whatever the density: the front's optical depth is 30 and its extinction, linear and
/// not negative, at most twice its mean, so its largest extinction times its length is at
/// most 60 (stepping the whole piece, they grew with its depth).
fn visible_part(a: [f64; 4], b: [f64; 4], l: f64) -> ([f64; 4], f64) {
    let (k0, k1) = (a[3] * l, b[3] * l);
    if !(0.5 * (k0 + k1) > OPAQUE_DEPTH) {
        return (b, l);
    }
    // Where the depth k0 f + (k1 - k0) f^2 / 2 reaches it: the positive root, in the form
    // that does not cancel (k0 + the root is positive: k1 > 60 where k0 is 0).
    let f = (2.0 * OPAQUE_DEPTH
        / (k0 + (k0 * k0 + 2.0 * (k1 - k0) * OPAQUE_DEPTH).max(0.0).sqrt()))
    .min(1.0);
    ([0, 1, 2, 3].map(|k| a[k] + (b[k] - a[k]) * f), l * f)
}

/// Optical depth at most this per step of `series_piece`: the Taylor series of a step's
/// transmittance then has terms below 1.5^k / k!, under 1e-13 from the 20th on.
const SERIES_STEP_DEPTH: f64 = 1.0;
const SERIES_TERMS: usize = 32;
/// Where `transmittance_weights` stops: the terms left are below this fraction of the
/// opacity, far below the table's single precision (6e-8).
const SERIES_TOLERANCE: f64 = 1e-13;
/// 1 / (k + 1) for the series' k-th term and for the moments of `scaled_weights` (up to
/// twice as many), so that summing them does not divide.
const RECIPROCALS: [f64; 2 * SERIES_TERMS] = {
    let mut r = [0.0; 2 * SERIES_TERMS];
    let mut k = 0;
    while k < 2 * SERIES_TERMS {
        r[k] = 1.0 / (k + 1) as f64;
        k += 1;
    }
    r
};

/// The integral of `linear_piece`, to rounding, without an exponential: what the
/// pre-integration table integrates its 24 x 96 x 96 segments with (five exponentials per
/// Gauss–Legendre step were nearly all of a new table's time).
///
/// On a step of length h where extinction goes linearly from k0 to k1 and colour from c0
/// to c1, the transmittance from the step's start is e^-K(t), K(t) = A t + B t^2 for t in
/// [0, 1], A = k0 h, B = (k1 - k0) h / 2. Its Taylor coefficients follow from
/// y' = -(A + 2 B t) y: a_0 = 1, a_1 = -A, (k + 1) a_(k+1) = -(A a_k + 2 B a_(k-1)).
/// Integrating by parts (the colour is linear in t), the step's colour is w0 c0 + w1 c1 with
/// w0 = 1 - ∫ e^-K dt = -Σ a_k / (k + 1) and w1 = ∫ e^-K dt - e^-K(1) = -Σ a_k k / (k + 1)
/// (sums over k >= 1), and its opacity is w0 + w1 = 1 - e^-K(1): sums of terms of the
/// result's own size, free of the cancellation 1 - e^-K has on thin steps.
#[cfg(test)]
fn series_piece(a: [f64; 4], b: [f64; 4], l: f64) -> SegmentColor {
    series_segments(&[(1.0, a, b)], &[l])[0]
}

/// The segment cut into its pieces (`sampled_pieces`) at each of `lengths` (increasing),
/// each piece integrated as `series_piece` is and composited behind the ones before it
/// (`composed`, each piece's series its own).
#[cfg(test)]
fn series_segments(pieces: &[Piece], lengths: &[f64]) -> Vec<SegmentColor> {
    let series: Vec<_> = pieces
        .iter()
        .map(|&(share, a, b)| {
            (
                share,
                PieceSeries::new(a, b, share * lengths[lengths.len() - 1]),
            )
        })
        .collect();
    let shared: Vec<_> = series.iter().map(|(share, s)| (*share, s)).collect();
    let mut segments = vec![SegmentColor::default(); lengths.len()];
    composed(&shared, lengths, &mut segments);
    segments
}

/// A segment at each of `lengths` (increasing), written to `segments` (as many): its pieces
/// (each a share of its length, with the piece's `PieceSeries`, some of them shared with
/// other segments) each integrated as `series_piece` is and composited behind the ones
/// before it.
///
/// At nearly all of a table's lengths a piece is a single step (of optical depth at most
/// `SERIES_STEP_DEPTH`; 95% of a new table's steps on the paper's transfer functions), and
/// a single step's K at length h is that at the piece's reference length H times
/// r = h / H: its opacity and w0 are power series in r whose coefficients are worked out
/// once per piece (`PieceSeries`), then evaluated at every such length, in place of a
/// series summed per length. Its longer lengths are stepped (`StepBatch`). A new table
/// (bluntfin, one thread, CPU time) on a log scale 54 -> 37 ms, Viridis 36 -> 30 ms (log
/// 73 -> 49 ms), with `PreintegrationTable::tabulate` keeping a pair's lengths together.
fn composed(pieces: &[(f64, &PieceSeries)], lengths: &[f64], segments: &mut [SegmentColor]) {
    assert!(lengths.len() <= LENGTHS, "at most a table's lengths");
    let mut totals = Composites::default();
    for &(share, series) in pieces {
        let (a, b) = (series.a, series.b);
        let steps_over = |a: [f64; 4], b: [f64; 4], l: f64| {
            ((a[3].max(b[3]) * l) / SERIES_STEP_DEPTH)
                .ceil()
                .clamp(1.0, 65536.0) as usize
        };
        // The lengths are increasing, and so are their steps: the single steps come first
        // (`steps_over` is 1 where the depth over the step is at most 1, without its `ceil`).
        let single = lengths.partition_point(|&length| {
            (a[3].max(b[3]) * (share * length)) / SERIES_STEP_DEPTH <= 1.0
        });
        series.composite_single_steps(share, &lengths[..single], &mut totals);
        for (j, &length) in lengths.iter().enumerate().skip(single) {
            let total = totals.get(j);
            if opaque(total) {
                continue;
            }
            let (end, l) = visible_part(a, b, share * length);
            let mut batch = StepBatch::default();
            batch.push_piece(a, end, l, steps_over(a, end, l));
            batch.flush();
            totals.set(j, over(total, batch.total));
        }
    }
    for (j, segment) in segments.iter_mut().enumerate().take(lengths.len()) {
        *segment = totals.get(j);
    }
}

/// A segment's composites so far at each of a table's lengths (`composed`), channel by
/// channel (the three colours, then the opacity): `LANES` lengths side by side are then
/// whole vectors, composited as `over` does one at a time (the same operations in the
/// same order, the same bits).
#[derive(Default)]
struct Composites {
    channels: [[f64; LENGTHS]; 4],
}

const _: () = assert!(
    LENGTHS.is_multiple_of(LANES),
    "a table's lengths are whole vectors of lanes"
);

impl Composites {
    fn get(&self, j: usize) -> SegmentColor {
        ([0, 1, 2].map(|k| self.channels[k][j]), self.channels[3][j])
    }

    fn set(&mut self, j: usize, (color, opacity): SegmentColor) {
        for (k, c) in color.into_iter().enumerate() {
            self.channels[k][j] = c;
        }
        self.channels[3][j] = opacity;
    }

    /// `over` at the `n` lengths from `first` (a multiple of `LANES`; `n` at most `LANES`):
    /// behind each a single step of weights w0 and w1 (opacity - w0, as `series_piece`) on
    /// the colours `a` and `b` at its ends.
    fn over_steps(
        &mut self,
        (first, n): (usize, usize),
        (a, b): ([f64; 4], [f64; 4]),
        w0: [f64; LANES],
        opacity: [f64; LANES],
    ) {
        let w1: [f64; LANES] = std::array::from_fn(|i| opacity[i] - w0[i]);
        let lanes = first..first + LANES;
        let t: [f64; LANES] = std::array::from_fn(|i| 1.0 - self.channels[3][first + i]);
        let composite = |channel: &mut [f64], back: [f64; LANES]| {
            let new: [f64; LANES] = std::array::from_fn(|i| channel[i] + t[i] * back[i]);
            // Whole vectors but for the last lengths (a copy of `n` lanes is a call of memcpy).
            if n == LANES {
                channel.copy_from_slice(&new);
            } else {
                channel[..n]
                    .iter_mut()
                    .zip(new)
                    .for_each(|(c, new)| *c = new);
            }
        };
        for k in 0..3 {
            let back = std::array::from_fn(|i| w0[i] * a[k] + w1[i] * b[k]);
            composite(&mut self.channels[k][lanes.clone()], back);
        }
        composite(
            &mut self.channels[3][lanes],
            std::array::from_fn(|i| w0[i] + w1[i]),
        );
    }
}

/// The steps of one piece of `series_segments` waiting for their series, and the
/// composite of those already summed (`total`).
#[derive(Default)]
struct StepBatch {
    /// Each step's colours at its two ends (extinction last)...
    ends: [([f64; 4], [f64; 4]); LANES],
    /// ...and its A and B (see `series_piece`).
    big_a: [f64; LANES],
    big_b: [f64; LANES],
    len: usize,
    total: SegmentColor,
}

/// Series summed side by side: enough independent chains to keep the processor's
/// multipliers busy while each waits on its own, two vectors of two on any x86-64 (eight
/// spill registers and wait longer on their slowest lane; two leave the chains' latency).
const LANES: usize = 4;

impl StepBatch {
    /// The `steps` steps of a piece of length `l` from `a` to `b`.
    fn push_piece(&mut self, a: [f64; 4], b: [f64; 4], l: f64, steps: usize) {
        let h = l / steps as f64;
        let at = |i: usize| {
            let f = i as f64 / steps as f64;
            [0, 1, 2, 3].map(|k| a[k] + (b[k] - a[k]) * f)
        };
        let mut start = a;
        for i in 1..=steps {
            let end = if i == steps { b } else { at(i) };
            self.push(start, end, h);
            start = end;
        }
    }

    fn push(&mut self, start: [f64; 4], end: [f64; 4], h: f64) {
        let i = self.len;
        self.ends[i] = (start, end);
        self.big_a[i] = start[3] * h;
        self.big_b[i] = 0.5 * (end[3] - start[3]) * h;
        self.len += 1;
        if self.len == LANES {
            self.flush();
        }
    }

    /// Sums the waiting steps' series and composites them in order.
    fn flush(&mut self) {
        let (w0, w1) = transmittance_weights(&self.big_a, &self.big_b, self.len);
        for i in 0..self.len {
            let (start, end) = self.ends[i];
            self.total = over(
                self.total,
                (
                    [0, 1, 2].map(|k| w0[i] * start[k] + w1[i] * end[k]),
                    w0[i] + w1[i],
                ),
            );
        }
        self.len = 0;
    }
}

/// (w0, w1) of `series_piece` for K(t) = A t + B t^2 in each of the first `len` lanes,
/// summed in step until two terms in a row are below `SERIES_TOLERANCE` of the opacity so
/// far in every lane (the terms then fall faster than geometrically: a lane that got there
/// first only gains the smaller terms after); w1 is the opacity less w0 (on a step of depth
/// at most 1, w1 is at least a quarter of the opacity: no cancellation to speak of). The
/// lanes' sums are alike, without a branch, so that they go side by side.
fn transmittance_weights(
    big_a: &[f64; LANES],
    big_b: &[f64; LANES],
    len: usize,
) -> ([f64; LANES], [f64; LANES]) {
    let (mut previous, mut term) = ([1.0f64; LANES], big_a.map(|a| -a));
    let (mut opacity, mut w0) = ([0.0; LANES], [0.0; LANES]);
    for per in &RECIPROCALS[1..SERIES_TERMS] {
        let mut converged = true;
        for i in 0..LANES {
            opacity[i] -= term[i];
            w0[i] -= term[i] * per;
            // `|`, not `||`: no branch per lane (the lanes past `len` hold an earlier batch's steps).
            converged &=
                (term[i].abs() + previous[i].abs() <= SERIES_TOLERANCE * opacity[i]) | (i >= len);
            (previous[i], term[i]) = (
                term[i],
                -(big_a[i] * term[i] + 2.0 * big_b[i] * previous[i]) * per,
            );
        }
        if converged {
            break;
        }
    }
    (w0, std::array::from_fn(|i| opacity[i] - w0[i]))
}

/// A piece's (w0, w1) of `series_piece` as power series in its length: for
/// K(t) = A t + B t^2 at the `reference` length, where A and B are those of the longest
/// single step asked of the piece (its depth there at most `SERIES_STEP_DEPTH`), shortened to
/// r times it (K then r K). The opacity is 1 - e^(-r K(1)) = Σ (-1)^(n+1) r^n K(1)^n / n!,
/// and w0 = 1 - ∫ e^(-r K) dt = Σ (-1)^(n+1) r^n M_n / n! with the moments
/// M_n = ∫ K^n dt = Σ_j C(n, j) A^(n-j) B^j / (n + j + 1) over t in [0, 1]. On a step of
/// depth at most `SERIES_STEP_DEPTH` the terms fall faster than |A| + |B| to the n over n!:
/// enough of them to reach `SERIES_TOLERANCE` of the first (the binomial sum cancels at most
/// 3^n-fold, B >= -A / 2, on terms too small to matter). The coefficients depend on the
/// piece's ends alone, not on the segment it is a share of: a piece between two bends of the
/// transfer function works them out once for every pair of a table that crosses it
/// (`TableIntegral`).
struct PieceSeries {
    /// The transfer function at the piece's two ends (extinction last).
    a: [f64; 4],
    b: [f64; 4],
    reference: f64,
    /// |A| + |B| at `reference`.
    depth: f64,
    terms: usize,
    /// opacity_series[n], w0_series[n]: the coefficients of r^n.
    opacity_series: [f64; PIECE_TERMS],
    w0_series: [f64; PIECE_TERMS],
}

/// The coefficients a `PieceSeries` keeps, r^0 to r^16: at depth at most
/// `SERIES_STEP_DEPTH` = 1 the series stops by its 16th term, 1 / 16! = 4.8e-14 being below
/// `SERIES_TOLERANCE` (`piece_series_fit_their_coefficients`).
const PIECE_TERMS: usize = 17;

/// The binomial coefficients C(n, j) for n up to `PIECE_TERMS - 1` (`PieceSeries::new`'s
/// moments), Pascal's triangle worked out at compile time: integers far below 2^53, exact
/// (a row added up for each term of each piece was 6% of a new table's instructions).
const BINOMIALS: [[f64; PIECE_TERMS]; PIECE_TERMS] = {
    let mut rows = [[0.0; PIECE_TERMS]; PIECE_TERMS];
    let mut n = 0;
    while n < PIECE_TERMS {
        rows[n][0] = 1.0;
        let mut j = 1;
        while j <= n {
            rows[n][j] = rows[n - 1][j - 1] + rows[n - 1][j];
            j += 1;
        }
        n += 1;
    }
    rows
};

/// How many terms the series of a step of depth |A| + |B| = `depth` takes at ratio r: the
/// first whose bound (r depth)^n / n! is below the tolerance.
fn terms_at(depth: f64, r: f64) -> usize {
    let (mut terms, mut bound) = (1, r * depth);
    while bound > SERIES_TOLERANCE * r * depth && terms < SERIES_TERMS - 1 {
        terms += 1;
        bound *= r * depth * RECIPROCALS[terms - 1];
    }
    terms
}

impl PieceSeries {
    /// The series of the piece from `a` to `b` for single steps up to `longest` (the
    /// fewer terms the shorter: a piece's own to one segment takes that segment's longest).
    fn new(a: [f64; 4], b: [f64; 4], longest: f64) -> PieceSeries {
        let extinction = a[3].max(b[3]);
        // At most the longest single step (bounded: a denormal extinction's is infinite).
        let reference = if extinction > 0.0 {
            (SERIES_STEP_DEPTH / extinction).min(f64::MAX).min(longest)
        } else {
            longest.min(f64::MAX)
        };
        let (big_a, big_b) = (a[3] * reference, 0.5 * (b[3] - a[3]) * reference);
        let depth = big_a.abs() + big_b.abs();
        let terms = terms_at(depth, 1.0).min(PIECE_TERMS - 1);
        let (mut opacity_series, mut w0_series) = ([0.0; PIECE_TERMS], [0.0; PIECE_TERMS]);
        let (mut a_powers, mut b_powers) = ([1.0; PIECE_TERMS], [1.0; PIECE_TERMS]);
        // factorial and sign times (A + B)^n: a product carried along, not a call to powi per term.
        let (mut factorial, mut sign, mut depth_power) = (1.0, 1.0, 1.0);
        for n in 1..=terms {
            (a_powers[n], b_powers[n]) = (a_powers[n - 1] * big_a, b_powers[n - 1] * big_b);
            let binomial = &BINOMIALS[n];
            factorial *= RECIPROCALS[n - 1];
            let moment: f64 = (0..=n)
                .map(|j| binomial[j] * a_powers[n - j] * b_powers[j] * RECIPROCALS[n + j])
                .sum();
            depth_power *= big_a + big_b;
            opacity_series[n] = sign * factorial * depth_power;
            w0_series[n] = sign * factorial * moment;
            sign = -sign;
        }
        PieceSeries {
            a,
            b,
            reference,
            depth,
            terms,
            opacity_series,
            w0_series,
        }
    }

    /// The piece as `share` of a segment at each of `lengths` (increasing, each a single
    /// step of the piece: `share` times it at most `reference`), composited behind
    /// `totals` there: w0 and the opacity by Horner's rule, four lengths side by side.
    fn composite_single_steps(&self, share: f64, lengths: &[f64], totals: &mut Composites) {
        let per_length = share / self.reference;
        for (c, chunk) in lengths.chunks(LANES).enumerate() {
            let r: [f64; LANES] =
                std::array::from_fn(|i| chunk.get(i).map_or(0.0, |length| length * per_length));
            let (mut opacity, mut w0) = ([0.0; LANES], [0.0; LANES]);
            let longest = r.iter().fold(0.0, |m: f64, &r| m.max(r));
            let terms = terms_at(self.depth, longest).min(self.terms);
            let series = self.opacity_series[1..=terms]
                .iter()
                .zip(&self.w0_series[1..=terms]);
            for (&opacity_n, &w0_n) in series.rev() {
                for i in 0..LANES {
                    opacity[i] = (opacity[i] + opacity_n) * r[i];
                    w0[i] = (w0[i] + w0_n) * r[i];
                }
            }
            totals.over_steps((c * LANES, chunk.len()), (self.a, self.b), w0, opacity);
        }
    }
}

/// The pre-integration table of `tf` around segments of about `typical_length`, kept
/// with `tf` between renders: the exact integral of every segment, stored as its mean
/// extinction and its colour per unit opacity.
pub fn preintegrated(tf: &TransferFunction, typical_length: f64) -> Arc<PreintegrationTable> {
    tf.preintegration().get_or_build(typical_length, || {
        let integral = TableIntegral::new(tf);
        PreintegrationTable::tabulate(tf.range(), tf.scale(), typical_length, &integral)
    })
}

/// The exact rule's integral as the table takes it: a pair of scalars is cut into its
/// pieces once for all the table's lengths, and integrated by `series_piece`. The pieces
/// between two bends of the transfer function (on a logarithmic scale, its steps there:
/// `log_steps`) are the same in every pair that crosses them, only a different share of
/// it, and so are those from a sample of the table to the bend next to it: their series are
/// worked out once (`Between`); only a pair that meets no bend is cut on its own. A piece's
/// series depend on its ends alone (`PieceSeries`), so the pairs' integrals are `exact`'s
/// still (not to the bit in double precision: a shared piece's ends are the bends' own
/// scalars, where a pair found them as fractions of itself, and its lengths are scaled from
/// a reference of the piece's, not the pair's).
struct TableIntegral<'a> {
    tf: &'a TransferFunction,
    /// between[m]: the pieces between bends m and m + 1 (`TransferFunction::kinks`).
    between: Vec<Between>,
    /// The table's scalars (`sample_scalars`)...
    samples: Vec<f64>,
    /// ...and at each, the pieces from the bend below it up to it and from it up to the
    /// bend above (empty where there is none: no pair meets one there).
    sides: Vec<[Between; 2]>,
}

/// The pieces between two consecutive bends of a transfer function: the scalars cutting
/// them (increasing, the bends' first and last), and each piece's series going up the
/// scalar (`up[i]`: from `scalars[i]` to `scalars[i + 1]`) and down (`down[i]`: the other way).
struct Between {
    scalars: Vec<f64>,
    up: Vec<PieceSeries>,
    down: Vec<PieceSeries>,
}

impl Between {
    fn new(tf: &TransferFunction, a: f64, b: f64) -> Between {
        let (lo, hi) = tf.range();
        let mut scalars = vec![a];
        if tf.scale() == ScalarScale::Log {
            scalars.extend(log_steps(tf, a.clamp(lo, hi), b.clamp(lo, hi)));
        }
        scalars.push(b);
        // As `sampled_pieces` drops its empty pieces.
        scalars.dedup();
        let ends: Vec<_> = scalars.iter().map(|&s| tf.sample(s)).collect();
        Between {
            up: ends
                .windows(2)
                .map(|e| PieceSeries::new(e[0], e[1], f64::INFINITY))
                .collect(),
            down: ends
                .windows(2)
                .map(|e| PieceSeries::new(e[1], e[0], f64::INFINITY))
                .collect(),
            scalars,
        }
    }

    /// The pieces as shares of a segment `width` long in the scalar, in the order a
    /// segment going up (or down) meets them.
    fn pieces(&self, width: f64, up: bool) -> impl Iterator<Item = (f64, &PieceSeries)> {
        let shares = self.scalars.windows(2).map(move |w| (w[1] - w[0]) / width);
        let (ups, downs) = (shares.clone().zip(&self.up), shares.zip(&self.down));
        let (ups, downs) = (ups.filter(move |_| up), downs.rev().filter(move |_| !up));
        ups.chain(downs)
    }
}

impl<'a> TableIntegral<'a> {
    fn new(tf: &'a TransferFunction) -> TableIntegral<'a> {
        let (kinks, at) = (tf.kinks(), |k: usize| tf.scalar_at(k as f64));
        let between = kinks
            .windows(2)
            .map(|k| Between::new(tf, at(k[0]), at(k[1])))
            .collect();
        let samples = sample_scalars(tf.range(), tf.scale());
        // The bends strictly below and above a sample, as `kink_span` takes them.
        let sides = samples
            .iter()
            .map(|&s| {
                let u = tf.position(s);
                let (below, above) = (
                    kinks.partition_point(|&k| (k as f64) < u),
                    kinks.partition_point(|&k| (k as f64) <= u),
                );
                let below = below.checked_sub(1).map_or(s, |m| at(kinks[m]));
                let above = kinks.get(above).map_or(s, |&k| at(k));
                [Between::new(tf, below, s), Between::new(tf, s, above)]
            })
            .collect();
        TableIntegral {
            tf,
            between,
            samples,
            sides,
        }
    }

    /// The index of a sample of the table's.
    fn sample(&self, s: f64) -> usize {
        self.samples
            .binary_search_by(|x| x.total_cmp(&s))
            .unwrap_or_else(|_| unreachable!("a table's pairs are of its samples"))
    }

    /// The pieces of the segment from sample `i0` to sample `i1` (as shares of it, with their
    /// series) at lengths up to `longest`; where it meets no bend, cut here into `own`, which
    /// they then borrow.
    fn pieces<'s>(
        &'s self,
        (i0, i1): (usize, usize),
        longest: f64,
        own: &'s mut Vec<(f64, PieceSeries)>,
    ) -> Vec<(f64, &'s PieceSeries)> {
        let tf = self.tf;
        let (s0, s1) = (self.samples[i0], self.samples[i1]);
        let (u0, u1) = (tf.position(s0), tf.position(s1));
        let span = tf.kink_span(u0.min(u1), u0.max(u1));
        if span.is_empty() {
            own.extend(
                sampled_pieces(tf, s0, s1)
                    .into_iter()
                    .map(|(share, a, b)| (share, PieceSeries::new(a, b, share * longest))),
            );
            return own.iter().map(|(share, s)| (*share, s)).collect();
        }
        let up = s1 > s0;
        // From `s0` to the first bend it meets, the bends between (`span`, increasing in
        // the scalar) in the order it meets them, and from the last bend to `s1`.
        let middle = &self.between[span.start..span.end - 1];
        let (front, back) = match up {
            true => (&self.sides[i0][1], &self.sides[i1][0]),
            false => (&self.sides[i0][0], &self.sides[i1][1]),
        };
        let met = (0..middle.len()).map(|i| match up {
            true => &middle[i],
            false => &middle[middle.len() - 1 - i],
        });
        let width = (s1 - s0).abs();
        std::iter::once(front)
            .chain(met)
            .chain(std::iter::once(back))
            .flat_map(|b| b.pieces(width, up))
            .collect()
    }
}

/// Below this opacity a segment's colour per opacity is taken as the mean colour of its
/// ends: its colour and opacity are too small to divide.
const TRANSPARENT: f64 = 1e-12;

impl SegmentIntegral for TableIntegral<'_> {
    /// The two samples' indices, and the mean colour of the two ends.
    type Pair = ((usize, usize), [f64; 3]);
    type Segment = SegmentColor;

    fn pair(&self, s0: f64, s1: f64) -> Self::Pair {
        let (m0, m1) = (self.tf.sample(s0), self.tf.sample(s1));
        (
            (self.sample(s0), self.sample(s1)),
            [0, 1, 2].map(|k| 0.5 * (m0[k] + m1[k])),
        )
    }

    /// A pair's own pieces (where it meets no bend) cut here, not kept with the pair: a
    /// table's pairs all held theirs at once (56 MB for Viridis on a log scale), more time
    /// in the allocator than in them.
    fn segments(
        &self,
        &(samples, _): &Self::Pair,
        lengths: &[f64],
        segments: &mut [SegmentColor],
    ) -> f64 {
        let mut own = Vec::new();
        let pieces = self.pieces(samples, lengths[lengths.len() - 1], &mut own);
        composed(&pieces, lengths, segments);
        mean_extinction(&pieces)
    }

    fn then(&self, front: SegmentColor, back: SegmentColor) -> SegmentColor {
        over(front, back)
    }

    fn color_per_opacity(
        &self,
        (_, mean_color): &Self::Pair,
        (color, opacity): SegmentColor,
    ) -> [f32; 3] {
        let per_opacity = if opacity > TRANSPARENT {
            color.map(|c| c / opacity)
        } else {
            *mean_color
        };
        per_opacity.map(|c| c as f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The table's series and the exact rule's Gauss–Legendre steps integrate the same
    /// linear piece: thin and thick, extinction rising, falling, constant and starting at
    /// zero, a piece of no extinction at all.
    #[test]
    fn series_piece_agrees_with_gauss_legendre() {
        let ends = [
            ([1.0, 0.5, 0.0, 2.0], [0.0, 0.5, 1.0, 3.0]),
            ([0.2, 0.9, 0.4, 5.0], [0.7, 0.1, 0.3, 0.0]),
            ([0.3, 0.3, 0.3, 0.0], [0.9, 0.0, 0.6, 4.0]),
            ([0.5, 0.25, 0.125, 1.5], [0.5, 0.25, 0.125, 1.5]),
            ([0.5, 0.25, 0.125, 0.0], [1.0, 0.0, 0.5, 0.0]),
        ];
        for (a, b) in ends {
            for l in [1e-9, 1e-4, 0.01, 0.3, 1.0, 7.0, 40.0] {
                let (c0, o0) = linear_piece(a, b, l);
                let (c1, o1) = series_piece(a, b, l);
                assert!(
                    (o0 - o1).abs() <= 1e-13 * o0.max(1e-300),
                    "opacity {o0} {o1} at {a:?} {b:?} {l}"
                );
                for k in 0..3 {
                    assert!(
                        (c0[k] - c1[k]).abs() <= 1e-12 * o0 + 1e-300,
                        "colour {c0:?} {c1:?} at {a:?} {b:?} {l}"
                    );
                }
            }
        }
    }

    /// Past full opacity a piece is integrated only up to `OPAQUE_DEPTH`, by both the exact
    /// rule's Gauss–Legendre steps and the table's series: at optical depths from 30 to
    /// 10^12 (the steps of the whole piece would have grown with it) both are the closed
    /// forms. Constant extinction k over length l, colour linear from c0 to c1: colour
    /// c0 (1 - e^-D) + (c1 - c0) (1 - e^-D (1 + D)) / D with D = k l; extinction rising from
    /// 0, one colour c: opacity 1 - e^(-D/2), colour c times it.
    #[test]
    fn opaque_pieces_are_their_closed_forms_at_any_depth() {
        for depth in [30.0f64, 100.0, 1e4, 1e6, 1e9, 1e12] {
            let (a, b) = ([0.9, 0.2, 0.1, depth], [0.1, 0.4, 1.0, depth]);
            let t = (-depth).exp();
            let colour = [0, 1, 2]
                .map(|k| a[k] * (1.0 - t) + (b[k] - a[k]) * (1.0 - t * (1.0 + depth)) / depth);
            let (c, r) = ([0.8, 0.3, 0.55, 0.0], [0.8, 0.3, 0.55, depth]);
            let opacity = -(-0.5 * depth).exp_m1();
            for rule in [linear_piece, series_piece] {
                let (c0, o0) = rule(a, b, 1.0);
                assert!(
                    (o0 - (1.0 - t)).abs() <= 1e-13,
                    "opacity {o0} at depth {depth}"
                );
                for k in 0..3 {
                    assert!(
                        (c0[k] - colour[k]).abs() <= 1e-13,
                        "colour {c0:?} {colour:?} at depth {depth}"
                    );
                }
                let (c1, o1) = rule(c, r, 1.0);
                assert!(
                    (o1 - opacity).abs() <= 1e-13,
                    "rising opacity {o1} at depth {depth}"
                );
                for k in 0..3 {
                    assert!(
                        (c1[k] - c[k] * opacity).abs() <= 1e-13,
                        "rising colour {c1:?} at depth {depth}"
                    );
                }
            }
        }
    }

    /// A table's pairs, their pieces shared (`TableIntegral`), integrate as each pair cut on
    /// its own does (`sampled_pieces`, `series_segments`), to 1e-13 of the opacity: on both
    /// scales, a table bending at every entry (a pair crosses many bends, or none, its ends
    /// on them or between) and one bending twice (most pairs meet no bend), both directions,
    /// at a table's 24 lengths.
    #[test]
    fn shared_pieces_integrate_as_each_pairs_own() {
        let bending: Vec<[f64; 4]> = (0..64)
            .map(|i| i as f64 / 63.0)
            .map(|t| [(7.0 * t).sin().abs(), t * t, 1.0 - t, 0.05 + 0.95 * t])
            .collect();
        let tent: Vec<[f64; 4]> = (0..64)
            .map(|i| i as f64 / 63.0)
            .map(|t| {
                [
                    t,
                    0.2 + 0.6 * (1.0 - (2.0 * t - 1.0).abs()),
                    1.0 - t,
                    0.05 + 0.95 * t,
                ]
            })
            .collect();
        let lengths: Vec<f64> = (0..24).map(|j| 2f64.powf(-8.0 + j as f64 / 2.0)).collect();
        for (table, scale) in [&bending, &tent]
            .into_iter()
            .flat_map(|t| ScalarScale::ALL.map(|s| (t, s)))
        {
            let tf = TransferFunction::with_scale(table, (0.19, 4.98), 0.68, scale).unwrap();
            let integral = TableIntegral::new(&tf);
            for (i0, i1) in (0..96)
                .step_by(5)
                .flat_map(|i| (0..96).step_by(3).map(move |j| (i, j)))
            {
                let (s0, s1) = (integral.samples[i0], integral.samples[i1]);
                let mut shared = vec![SegmentColor::default(); lengths.len()];
                integral.segments(&integral.pair(s0, s1), &lengths, &mut shared);
                let own = series_segments(&sampled_pieces(&tf, s0, s1), &lengths);
                for (l, ((c0, o0), (c1, o1))) in lengths.iter().zip(own.iter().zip(&shared)) {
                    let near = |x: f64, y: f64| (x - y).abs() <= 1e-13 * o0.max(1e-300);
                    assert!(near(*o0, *o1), "{scale:?} {s0} {s1} {l}: opacity {o0} {o1}");
                    for k in 0..3 {
                        assert!(near(c0[k], c1[k]), "{scale:?} {s0} {s1} {l}: {c0:?} {c1:?}");
                    }
                }
            }
        }
    }

    /// A single step's series (depth at most `SERIES_STEP_DEPTH`, rounding over) stops
    /// within the coefficients a `PieceSeries` keeps.
    #[test]
    fn piece_series_fit_their_coefficients() {
        let depth = SERIES_STEP_DEPTH * (1.0 + 1e-12);
        assert!(
            terms_at(depth, 1.0) < PIECE_TERMS,
            "{}",
            terms_at(depth, 1.0)
        );
    }

    /// `Composites::over_steps` is `over` at each of its lengths, to the bit, and leaves the
    /// lengths past its `n` as they were: composites of several pieces in a row behind
    /// fronts from transparent to nearly opaque, every count of lanes at every place.
    #[test]
    fn composites_over_steps_is_over() {
        let value = |i: usize, k: usize| ((i * 7 + k * 13) % 17) as f64 / 17.0;
        let (a, b) = ([0.9, 0.25, 0.1, 2.0], [0.05, 0.6, 0.95, 0.5]);
        for n in 1..=LANES {
            let mut totals = Composites::default();
            let mut plain: Vec<SegmentColor> = (0..LENGTHS)
                .map(|j| ([0, 1, 2].map(|k| 0.1 * value(j, k)), value(j, 3)))
                .collect();
            for (j, &total) in plain.iter().enumerate() {
                totals.set(j, total);
            }
            for piece in 0..3 {
                for first in (0..LENGTHS).step_by(LANES) {
                    let w0 = std::array::from_fn(|i| 0.3 * value(first + i, piece));
                    let opacity =
                        std::array::from_fn(|i| w0[i] + 0.5 * value(first + i, piece + 1));
                    totals.over_steps((first, n), (a, b), w0, opacity);
                    for i in 0..n {
                        let w1 = opacity[i] - w0[i];
                        let back = ([0, 1, 2].map(|k| w0[i] * a[k] + w1 * b[k]), w0[i] + w1);
                        plain[first + i] = over(plain[first + i], back);
                    }
                }
            }
            for (j, want) in plain.iter().enumerate() {
                let (color, opacity) = totals.get(j);
                assert_eq!(opacity.to_bits(), want.1.to_bits(), "{n} {j}");
                assert_eq!(color.map(f64::to_bits), want.0.map(f64::to_bits), "{n} {j}");
            }
        }
    }

    /// A table's lengths integrated at once (`series_segments`: the single steps by power
    /// series in the length, the longer lengths stepped) agree with each length summed on
    /// its own (`series_piece`, its agreement with Gauss–Legendre tested above), across the
    /// lengths where the pieces turn from one step to several and on pieces of rising and
    /// falling extinction (at a length of 0.045 both are within 1e-16 of a 40-digit
    /// quadrature, Gauss–Legendre within 4e-12).
    #[test]
    fn series_segments_agree_with_series_piece() {
        let (a, m, b) = (
            [1.0, 0.5, 0.0, 2.0],
            [0.2, 0.9, 0.4, 5.0],
            [0.3, 0.3, 0.3, 0.0],
        );
        let pieces = [(0.25, a, m), (0.75, m, b)];
        let lengths: Vec<f64> = (0..24).map(|j| 1e-3 * 2f64.powf(j as f64 / 2.0)).collect();
        let all = series_segments(&pieces, &lengths);
        for (&l, (c1, o1)) in lengths.iter().zip(all) {
            let (c0, o0) = over(series_piece(a, m, 0.25 * l), series_piece(m, b, 0.75 * l));
            assert!((o0 - o1).abs() <= 1e-14 * o0, "opacity {o0} {o1} at {l}");
            for k in 0..3 {
                assert!(
                    (c0[k] - c1[k]).abs() <= 1e-14 * o0,
                    "colour {c0:?} {c1:?} at {l}"
                );
            }
        }
    }
}
