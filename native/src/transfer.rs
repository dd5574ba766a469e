//! Transfer function and front-to-back compositing: the emission–absorption model.
//!
//! A transfer function is an RGBA table over a scalar range. RGB is the emitted colour;
//! alpha times density is the extinction coefficient per unit length of the ray parameter
//! (what Blender's Principled Volume calls density). Each segment between two face
//! intersections takes the average colour and extinction of its end points (the paper's
//! per-pair rule), has opacity `1 - exp(-tau * length)`, and is composited front to back
//! with premultiplied colour.

use crate::camera::Ray;
use crate::error::{InputError, Result};
use crate::integration::{Integrator, PreintegrationTable};
use std::sync::{Arc, Mutex};

pub struct TransferFunction {
    /// RGBA entries, evenly spaced over `range`.
    table: Vec<[f64; 4]>,
    range: (f64, f64),
    density: f64,
    /// Entries where the piecewise-linear function bends (see `kinks`): the only
    /// control points an exact integral must split a segment at.
    kinks: Vec<usize>,
    /// The pre-integration table, built by the first render that asks for it: it changes
    /// only with the transfer function (and the cell size it is tabulated around).
    preintegrated: Mutex<Option<Arc<PreintegrationTable>>>,
}

impl TransferFunction {
    pub fn new(table: &[[f64; 4]], range: (f64, f64), density: f64) -> Result<TransferFunction> {
        if table.is_empty() {
            return Err(InputError::new("table must have at least one RGBA entry"));
        }
        if let Some(i) = table.iter().position(|e| e.iter().any(|x| !x.is_finite())) {
            return Err(InputError::new(format!("table entry {i} is not finite")));
        }
        if let Some(i) = table.iter().position(|e| e[3] < 0.0) {
            return Err(InputError::new(format!("table entry {i} has negative alpha {}", table[i][3])));
        }
        if !(range.0.is_finite() && range.1.is_finite() && range.1 > range.0) {
            return Err(InputError::new(format!(
                "scalar_range must be finite with low < high, got ({}, {})",
                range.0, range.1
            )));
        }
        if !(density.is_finite() && density >= 0.0) {
            return Err(InputError::new(format!("density must be finite and not negative, got {density}")));
        }
        Ok(TransferFunction { table: table.to_vec(), range, density, kinks: kinks(table), preintegrated: Mutex::new(None) })
    }

    /// The control points strictly between table positions `lo` and `hi` where the
    /// function bends, in increasing order.
    pub fn kinks_between(&self, lo: f64, hi: f64) -> &[usize] {
        let first = self.kinks.partition_point(|&k| (k as f64) <= lo);
        let end = self.kinks.partition_point(|&k| (k as f64) < hi);
        &self.kinks[first..end.max(first)]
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

    /// Position of scalar `s` in table entries (0 at the first, len-1 at the last), unclamped.
    pub fn position(&self, s: f64) -> f64 {
        (s - self.range.0) / (self.range.1 - self.range.0) * (self.table.len() - 1) as f64
    }

    /// The pre-integration table around segments of about `typical_length`.
    pub fn preintegrated(&self, typical_length: f64) -> Arc<PreintegrationTable> {
        let mut cached = self.preintegrated.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        let wanted = 2f64.powf(typical_length.max(1e-300).log2().round());
        match cached.as_ref() {
            Some(table) if table.typical_length() == wanted => table.clone(),
            _ => {
                let table = Arc::new(PreintegrationTable::build(self, typical_length));
                *cached = Some(table.clone());
                table
            }
        }
    }

    /// Emitted colour and extinction at scalar `s`, linear between table entries and
    /// clamped at the ends. A non-finite scalar is transparent.
    #[inline]
    pub fn sample(&self, s: f64) -> [f64; 4] {
        if !s.is_finite() {
            return [0.0; 4];
        }
        let n = self.table.len();
        let u = ((s - self.range.0) / (self.range.1 - self.range.0)).clamp(0.0, 1.0) * (n - 1) as f64;
        let i = (u.floor() as usize).min(n.saturating_sub(2));
        let f = if n == 1 { 0.0 } else { u - i as f64 };
        let a = self.table[i];
        let b = self.table[(i + 1).min(n - 1)];
        let mix = |k: usize| a[k] + (b[k] - a[k]) * f;
        [mix(0), mix(1), mix(2), mix(3) * self.density]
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
    let scale: [f64; 4] = [0, 1, 2, 3].map(|c| table.iter().map(|e| e[c].abs()).fold(0.0, f64::max));
    let bends = |k: usize| {
        (0..4).any(|c| (table[k - 1][c] + table[k + 1][c] - 2.0 * table[k][c]).abs() > KINK_TOLERANCE * scale[c])
    };
    let mut kinks: Vec<usize> = std::iter::once(0).chain((1..last).filter(|&k| bends(k))).collect();
    if last > 0 {
        kinks.push(last);
    }
    kinks
}

/// Front-to-back accumulation of premultiplied colour along one ray, in double precision.
#[derive(Clone, Copy, Debug, Default)]
pub struct Accumulator {
    pub rgb: [f64; 3],
    pub alpha: f64,
    /// Ray parameter of the first point composited (the Depth pass).
    pub first_t: Option<f64>,
}

impl Accumulator {
    /// Adds the part of the segment from (t0, s0) to (t1, s1) that lies inside the ray's
    /// clip range, the field linear in between. Returns whether the ray has reached the
    /// end of its range (nothing beyond `t1` can be seen).
    #[inline]
    pub fn span(&mut self, integrator: &Integrator<'_>, ray: &Ray, (t0, s0): (f64, f64), (t1, s1): (f64, f64)) -> bool {
        let (a, b) = (t0.max(ray.t_min), t1.min(ray.t_max));
        if b > a {
            let at = |t: f64| if t1 > t0 { s0 + (s1 - s0) * ((t - t0) / (t1 - t0)) } else { s0 };
            let (sa, sb) = if (a, b) == (t0, t1) { (s0, s1) } else { (at(a), at(b)) };
            self.first_t.get_or_insert(a);
            let (color, opacity) = integrator.segment(sa, sb, b - a);
            let t = 1.0 - self.alpha;
            for k in 0..3 {
                self.rgb[k] += t * color[k];
            }
            self.alpha += t * opacity;
        }
        t1 >= ray.t_max
    }

    pub fn rgba(&self) -> [f32; 4] {
        [self.rgb[0] as f32, self.rgb[1] as f32, self.rgb[2] as f32, self.alpha as f32]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_medium_composites_to_beer_lambert() {
        let tf = TransferFunction::new(&[[1.0, 0.5, 0.25, 2.0]], (0.0, 1.0), 0.5).unwrap();
        let integrator = Integrator::Average(&tf);
        let ray = Ray { origin: [0.0; 3], dir: [0.0, 0.0, -1.0], param: [0.0; 3], dir_len2: 1.0, depth_per_t: 1.0, t_min: 0.0, t_max: f64::INFINITY, through: [0.0, 0.0, -1.0], reach: 1.0, sign_bound: 0.0 };
        let mut acc = Accumulator::default();
        for i in 0..10 {
            acc.span(&integrator, &ray, (0.1 * i as f64, 0.3), (0.1 * (i + 1) as f64, 0.7));
        }
        let expected = 1.0 - (-1.0f64 * 1.0).exp();
        assert!((acc.alpha - expected).abs() < 1e-12);
        assert!((acc.rgb[1] - 0.5 * expected).abs() < 1e-12);
    }

    #[test]
    fn table_interpolates_and_clamps() {
        let tf = TransferFunction::new(&[[0.0, 0.0, 0.0, 0.0], [1.0, 1.0, 1.0, 1.0]], (10.0, 20.0), 1.0).unwrap();
        assert!((tf.sample(15.0)[0] - 0.5).abs() < 1e-12);
        assert_eq!(tf.sample(-5.0)[3], 0.0);
        assert_eq!(tf.sample(99.0)[3], 1.0);
        assert_eq!(tf.sample(f64::NAN), [0.0; 4]);
    }

    #[test]
    fn kinks_are_where_the_function_bends() {
        // Up 0..4, flat 4..6, down 6..8.
        let t: Vec<[f64; 4]> = [0.0, 1.0, 2.0, 3.0, 4.0, 4.0, 4.0, 2.0, 0.0].iter().map(|&v| [v, 0.0, 0.0, 1.0]).collect();
        let tf = TransferFunction::new(&t, (0.0, 8.0), 1.0).unwrap();
        assert_eq!(tf.kinks, vec![0, 4, 6, 8]);
        assert_eq!(tf.kinks_between(0.5, 7.5), &[4, 6]);
        assert_eq!(tf.kinks_between(4.0, 6.0), &[] as &[usize]);
        assert_eq!(tf.kinks_between(6.5, 2.0), &[] as &[usize]);
    }

    #[test]
    fn bad_tables_are_refused() {
        assert!(TransferFunction::new(&[], (0.0, 1.0), 1.0).is_err());
        assert!(TransferFunction::new(&[[0.0; 4]], (1.0, 1.0), 1.0).is_err());
        assert!(TransferFunction::new(&[[0.0; 4]], (0.0, 1.0), -1.0).is_err());
    }
}
