//! Pre-integration (Röttger, Kraus and Ertl 2000; Engel et al. 2001): the exact segment
//! integral of `integration` tabulated over (front scalar, back scalar, length), built
//! once per transfer function and cell size and looked up with interpolation, and the
//! slot a transfer function keeps its table in between renders.

use crate::scalar_scale::ScalarScale;
use rayon::prelude::*;
use std::sync::{Arc, Mutex};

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
    /// Lengths are `base * 2^(j / 2)` for j in 0..LENGTHS.
    base: f64,
    mean_extinction: Vec<f32>,
    color_per_opacity: Vec<[f32; 3]>,
}

/// Scalar samples per axis, and length nodes (two per octave around the cell size).
const SAMPLES: usize = 96;
const LENGTHS: usize = 24;

impl PreintegrationTable {
    /// The table around segments of about `typical_length` (lengths from 1/64 to 64 times
    /// the nearest power of two to it) over the scalar `range` on `scale`, from the
    /// segment's mean extinction and its colour per unit opacity (see
    /// `integration::preintegrated`).
    pub fn tabulate(
        range: (f64, f64),
        scale: ScalarScale,
        typical_length: f64,
        mean_extinction: impl Fn(f64, f64) -> f64 + Sync,
        color_per_opacity: impl Fn(f64, f64, f64) -> [f32; 3] + Sync,
    ) -> PreintegrationTable {
        let base = 2f64.powf(typical_length.max(1e-300).log2().round() - 6.0);
        let mapped = (scale.map(range.0), scale.map(range.1));
        let step = (mapped.1 - mapped.0) / (SAMPLES - 1) as f64;
        let scalar = |i: usize| scale.unmap(mapped.0 + i as f64 * step);
        let mean_extinction = (0..SAMPLES * SAMPLES)
            .into_par_iter()
            .map(|i| mean_extinction(scalar(i / SAMPLES), scalar(i % SAMPLES)) as f32)
            .collect();
        let color_per_opacity = (0..LENGTHS * SAMPLES * SAMPLES)
            .into_par_iter()
            .map(|i| {
                let (j, rest) = (i / (SAMPLES * SAMPLES), i % (SAMPLES * SAMPLES));
                let length = base * 2f64.powf(j as f64 / 2.0);
                color_per_opacity(scalar(rest / SAMPLES), scalar(rest % SAMPLES), length)
            })
            .collect();
        PreintegrationTable { mapped, scale, base, mean_extinction, color_per_opacity }
    }

    pub fn typical_length(&self) -> f64 {
        self.base * 64.0
    }

    pub fn bytes(&self) -> usize {
        self.mean_extinction.len() * 4 + self.color_per_opacity.len() * 12
    }

    /// Bilinear interpolation over the two scalars of a table of `n`-vectors.
    fn bilinear<const N: usize>(u0: f64, u1: f64, at: impl Fn(usize, usize) -> [f32; N]) -> [f64; N] {
        let last = (SAMPLES - 1) as f64;
        let (u0, u1) = (u0.clamp(0.0, last), u1.clamp(0.0, last));
        let (i0, i1) = ((u0 as usize).min(SAMPLES - 2), (u1 as usize).min(SAMPLES - 2));
        let (f0, f1) = (u0 - i0 as f64, u1 - i1 as f64);
        let mut out = [0.0; N];
        for (k, o) in out.iter_mut().enumerate() {
            let top = at(i0, i1)[k] as f64 * (1.0 - f1) + at(i0, i1 + 1)[k] as f64 * f1;
            let bottom = at(i0 + 1, i1)[k] as f64 * (1.0 - f1) + at(i0 + 1, i1 + 1)[k] as f64 * f1;
            *o = top * (1.0 - f0) + bottom * f0;
        }
        out
    }

    /// Premultiplied colour and opacity of a segment (as `integration::SegmentColor`).
    pub fn lookup(&self, s0: f64, s1: f64, length: f64) -> ([f64; 3], f64) {
        if !(s0.is_finite() && s1.is_finite() && length > 0.0) {
            return ([0.0; 3], 0.0);
        }
        let per_sample = (SAMPLES - 1) as f64 / (self.mapped.1 - self.mapped.0);
        let at = |s: f64| (self.scale.map(s) - self.mapped.0) * per_sample;
        let (u0, u1) = (at(s0), at(s1));
        let [tau] = Self::bilinear(u0, u1, |a, b| [self.mean_extinction[a * SAMPLES + b]]);
        let opacity = -(-tau * length).exp_m1();
        // Between the two nearest length nodes (the end nodes beyond the table's lengths).
        let x = (2.0 * (length / self.base).log2()).clamp(0.0, (LENGTHS - 1) as f64);
        let j = (x as usize).min(LENGTHS - 2);
        let f = x - j as f64;
        let node = |j: usize| Self::bilinear(u0, u1, |a, b| self.color_per_opacity[(j * SAMPLES + a) * SAMPLES + b]);
        let (lo, hi) = (node(j), node(j + 1));
        ([0, 1, 2].map(|k| opacity * (lo[k] * (1.0 - f) + hi[k] * f)), opacity)
    }
}

/// The table a transfer function keeps, built by the first render that asks for it: it
/// changes only with the transfer function (and the cell size it is tabulated around).
#[derive(Default)]
pub struct PreintegrationCache(Mutex<Option<Arc<PreintegrationTable>>>);

impl PreintegrationCache {
    /// The table around segments of about `typical_length`: the one kept if it was
    /// tabulated around the same power of two, else a new one from `build`, then kept.
    pub fn get_or_build(&self, typical_length: f64, build: impl FnOnce() -> PreintegrationTable) -> Arc<PreintegrationTable> {
        let mut cached = self.0.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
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
