//! The transfer function: colour and extinction over the scalar, the emission–absorption
//! model's medium.
//!
//! A transfer function is an RGBA table over a scalar range. RGB is the emitted colour;
//! alpha times density is the extinction coefficient per unit length of the ray parameter
//! (what Blender's Principled Volume calls density). Each segment between two face
//! intersections takes the average colour and extinction of its end points (the paper's
//! per-pair rule; see `integration` for the others), has opacity `1 - exp(-tau * length)`,
//! and is composited front to back with premultiplied colour (`compositing`).
//!
//! The table's entries are evenly spaced in the scalar or in its logarithm (`scalar_scale`).

use crate::error::{InputError, Result};
use crate::preintegration::PreintegrationCache;
use crate::scalar_scale::ScalarScale;

pub struct TransferFunction {
    /// RGBA entries, evenly spaced over `range` mapped by `scale`.
    table: Vec<[f64; 4]>,
    range: (f64, f64),
    scale: ScalarScale,
    /// `range` mapped by `scale`.
    mapped: (f64, f64),
    density: f64,
    /// Entries where the piecewise-linear function bends (see `kinks`): the only
    /// control points an exact integral must split a segment at.
    kinks: Vec<usize>,
    /// The pre-integration table, built by the first render that asks for it.
    preintegrated: PreintegrationCache,
}

impl TransferFunction {
    /// A transfer function on a linear scale.
    pub fn new(table: &[[f64; 4]], range: (f64, f64), density: f64) -> Result<TransferFunction> {
        TransferFunction::with_scale(table, range, density, ScalarScale::Linear)
    }

    pub fn with_scale(
        table: &[[f64; 4]],
        range: (f64, f64),
        density: f64,
        scale: ScalarScale,
    ) -> Result<TransferFunction> {
        if table.is_empty() {
            return Err(InputError::new("table must have at least one RGBA entry"));
        }
        if let Some(i) = table.iter().position(|e| e.iter().any(|x| !x.is_finite())) {
            return Err(InputError::new(format!("table entry {i} is not finite")));
        }
        if let Some(i) = table.iter().position(|e| e[3] < 0.0) {
            return Err(InputError::new(format!(
                "table entry {i} has negative alpha {}",
                table[i][3]
            )));
        }
        if !(range.0.is_finite() && range.1.is_finite() && range.1 > range.0) {
            return Err(InputError::new(format!(
                "scalar_range must be finite with low < high, got ({}, {})",
                range.0, range.1
            )));
        }
        if scale == ScalarScale::Log && !(range.0 > 0.0) {
            return Err(InputError::new(format!(
                "a logarithmic scale needs a positive scalar_range, got ({}, {})",
                range.0, range.1
            )));
        }
        if !(density.is_finite() && density >= 0.0) {
            return Err(InputError::new(format!(
                "density must be finite and not negative, got {density}"
            )));
        }
        Ok(TransferFunction {
            table: table.to_vec(),
            range,
            scale,
            mapped: (scale.map(range.0), scale.map(range.1)),
            density,
            kinks: kinks(table),
            preintegrated: PreintegrationCache::default(),
        })
    }

    /// The control points strictly between table positions `lo` and `hi` where the
    /// function bends, in increasing order.
    pub fn kinks_between(&self, lo: f64, hi: f64) -> &[usize] {
        &self.kinks[self.kink_span(lo, hi)]
    }

    /// Where `kinks_between(lo, hi)` lies among all the control points where the function
    /// bends (`kinks`).
    pub fn kink_span(&self, lo: f64, hi: f64) -> std::ops::Range<usize> {
        let first = self.kinks.partition_point(|&k| (k as f64) <= lo);
        let end = self.kinks.partition_point(|&k| (k as f64) < hi);
        first..end.max(first)
    }

    /// Every control point where the function bends, both ends among them, in increasing
    /// order.
    pub fn kinks(&self) -> &[usize] {
        &self.kinks
    }

    pub fn len(&self) -> usize {
        self.table.len()
    }

    pub fn is_empty(&self) -> bool {
        self.table.is_empty()
    }

    pub fn range(&self) -> (f64, f64) {
        self.range
    }

    pub fn scale(&self) -> ScalarScale {
        self.scale
    }

    pub fn density(&self) -> f64 {
        self.density
    }

    /// Position of scalar `s` in table entries (0 at the first, len-1 at the last), unclamped.
    pub fn position(&self, s: f64) -> f64 {
        (self.scale.map(s) - self.mapped.0) / (self.mapped.1 - self.mapped.0)
            * (self.table.len() - 1) as f64
    }

    /// The scalar at table position `u` (the inverse of `position`).
    pub fn scalar_at(&self, u: f64) -> f64 {
        let n = (self.table.len() - 1).max(1) as f64;
        self.scale
            .unmap(self.mapped.0 + (self.mapped.1 - self.mapped.0) * u / n)
    }

    /// Where the pre-integration table of this transfer function is kept between renders
    /// (see `integration::preintegrated`).
    pub fn preintegration(&self) -> &PreintegrationCache {
        &self.preintegrated
    }

    /// Emitted colour and extinction at scalar `s`, linear between table entries and
    /// clamped at the ends. A non-finite scalar is transparent.
    #[inline]
    pub fn sample(&self, s: f64) -> [f64; 4] {
        if !s.is_finite() {
            return [0.0; 4];
        }
        let n = self.table.len();
        let u = ((self.scale.map(s) - self.mapped.0) / (self.mapped.1 - self.mapped.0))
            .clamp(0.0, 1.0)
            * (n - 1) as f64;
        let i = (u.floor() as usize).min(n.saturating_sub(2));
        let f = if n == 1 { 0.0 } else { u - i as f64 };
        let a = self.table[i];
        let b = self.table[(i + 1).min(n - 1)];
        let mix = |k: usize| a[k] + (b[k] - a[k]) * f;
        [mix(0), mix(1), mix(2), mix(3) * self.density]
    }

    /// How steep the function gets, per unit of its scalar range taken as 1: the
    /// largest change between two entries of an emitted colour channel, or of the
    /// extinction relative to the largest extinction, times the entries per range. A
    /// field error of `d` changes the colour by at most `steepness * d / range`, and the
    /// extinction by at most that fraction of its largest.
    pub fn steepness(&self) -> f64 {
        let max_alpha = self.table.iter().map(|e| e[3]).fold(0.0, f64::max);
        let steps = self.table.windows(2).map(|w| {
            let colour = (0..3)
                .map(|k| (w[1][k] - w[0][k]).abs())
                .fold(0.0, f64::max);
            let alpha = if max_alpha > 0.0 {
                (w[1][3] - w[0][3]).abs() / max_alpha
            } else {
                0.0
            };
            colour.max(alpha)
        });
        steps.fold(0.0, f64::max) * (self.table.len().max(2) - 1) as f64
    }

    pub fn bytes(&self) -> usize {
        self.table.len() * std::mem::size_of::<[f64; 4]>()
    }
}

/// Largest bend, relative to a channel's largest value, still taken as a straight line.
/// Tables sampled from a colour ramp in single precision (Blender's) are straight between
/// the ramp's stops only to float32 rounding (~6e-8 relative); ignoring bends below 1e-6
/// changes an integral by less than that, and lets a 256-entry table of a three-stop ramp
/// cost an exact integral three pieces instead of up to 255.
const KINK_TOLERANCE: f64 = 1e-6;

/// The entries where the function bends: both ends (beyond them it is clamped, flat) and
/// the interior entries whose value is off the line through their two neighbours.
fn kinks(table: &[[f64; 4]]) -> Vec<usize> {
    let last = table.len() - 1;
    let scale: [f64; 4] =
        [0, 1, 2, 3].map(|c| table.iter().map(|e| e[c].abs()).fold(0.0, f64::max));
    let bends = |k: usize| {
        (0..4).any(|c| {
            (table[k - 1][c] + table[k + 1][c] - 2.0 * table[k][c]).abs()
                > KINK_TOLERANCE * scale[c]
        })
    };
    let mut kinks: Vec<usize> = std::iter::once(0)
        .chain((1..last).filter(|&k| bends(k)))
        .collect();
    if last > 0 {
        kinks.push(last);
    }
    kinks
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_interpolates_and_clamps() {
        let tf = TransferFunction::new(
            &[[0.0, 0.0, 0.0, 0.0], [1.0, 1.0, 1.0, 1.0]],
            (10.0, 20.0),
            1.0,
        )
        .unwrap();
        assert!((tf.sample(15.0)[0] - 0.5).abs() < 1e-12);
        assert_eq!(tf.sample(-5.0)[3], 0.0);
        assert_eq!(tf.sample(99.0)[3], 1.0);
        assert_eq!(tf.sample(f64::NAN), [0.0; 4]);
    }

    #[test]
    fn kinks_are_where_the_function_bends() {
        // Up 0..4, flat 4..6, down 6..8.
        let t: Vec<[f64; 4]> = [0.0, 1.0, 2.0, 3.0, 4.0, 4.0, 4.0, 2.0, 0.0]
            .iter()
            .map(|&v| [v, 0.0, 0.0, 1.0])
            .collect();
        let tf = TransferFunction::new(&t, (0.0, 8.0), 1.0).unwrap();
        assert_eq!(tf.kinks, vec![0, 4, 6, 8]);
        assert_eq!(tf.kinks_between(0.5, 7.5), &[4, 6]);
        assert_eq!(tf.kinks_between(4.0, 6.0), &[] as &[usize]);
        assert_eq!(tf.kinks_between(6.5, 2.0), &[] as &[usize]);
    }

    #[test]
    fn a_logarithmic_table_is_even_in_the_decades() {
        let t: Vec<[f64; 4]> = (0..3).map(|v| [v as f64, 0.0, 0.0, 1.0]).collect();
        let tf = TransferFunction::with_scale(&t, (1.0, 100.0), 1.0, ScalarScale::Log).unwrap();
        assert!((tf.sample(10.0)[0] - 1.0).abs() < 1e-12);
        assert!((tf.sample(10f64.powf(1.5))[0] - 1.5).abs() < 1e-12);
        assert!(
            (tf.position(10.0) - 1.0).abs() < 1e-12 && (tf.scalar_at(1.0) - 10.0).abs() < 1e-12
        );
        // Not positive: below the range, the first entry.
        assert_eq!(tf.sample(0.0)[0], 0.0);
        assert_eq!(tf.sample(-5.0)[0], 0.0);
        assert!(TransferFunction::with_scale(&t, (0.0, 100.0), 1.0, ScalarScale::Log).is_err());
        assert_eq!(ScalarScale::parse("log").unwrap(), ScalarScale::Log);
        assert!(ScalarScale::parse("ln").is_err());
    }

    #[test]
    fn bad_tables_are_refused() {
        assert!(TransferFunction::new(&[], (0.0, 1.0), 1.0).is_err());
        assert!(TransferFunction::new(&[[0.0; 4]], (1.0, 1.0), 1.0).is_err());
        assert!(TransferFunction::new(&[[0.0; 4]], (0.0, 1.0), -1.0).is_err());
    }
}
