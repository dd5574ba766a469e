//! Blender's pixel filter (Film > Filter Size), as Cycles applies it: the Blackman-Harris
//! window, separable in x and y, reaching `size` pixels either side of the pixel centre
//! (Cycles' `filter_table` widens this filter's width twice before building its table),
//! importance sampled: a sample's offset inside its pixel is drawn from the filter's
//! distribution, and every sample weighs the same, so a pixel is the mean of its samples.

use std::f64::consts::PI;

/// The window's cosine coefficients (Cycles' `filter_func_blackman_harris`).
const A: [f64; 4] = [0.35875, -0.48829, 0.14128, -0.01168];

/// The fraction of the filter's weight left of `x` (the cumulative distribution): the
/// window's integral in closed form, over its total `A[0]`.
pub fn cdf(x: f64, size: f64) -> f64 {
    let s = (x / (2.0 * size) + 0.5).clamp(0.0, 1.0);
    let integral: f64 = A[0] * s
        + (1..4)
            .map(|k| A[k] * (2.0 * PI * k as f64 * s).sin() / (2.0 * PI * k as f64))
            .sum::<f64>();
    integral / A[0]
}

/// The offset (pixels) whose `cdf` is `u` in [0, 1]: where a sample of quantile `u` lies.
/// The distribution is increasing, so bisection converges to the last bit; a filter of
/// size 0 puts every sample at the centre.
pub fn offset(u: f64, size: f64) -> f64 {
    if !(size > 0.0) {
        return 0.0;
    }
    let (mut lo, mut hi) = (-size, size);
    for _ in 0..64 {
        let mid = 0.5 * (lo + hi);
        if cdf(mid, size) < u {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The filter's weight at `x` pixels from the centre (unnormalised, 0 beyond `size`).
    pub fn weight(x: f64, size: f64) -> f64 {
        if !(x.abs() <= size) {
            return 0.0;
        }
        let v = 2.0 * PI * (x / (2.0 * size) + 0.5);
        (0..4).map(|k| A[k] * (k as f64 * v).cos()).sum()
    }

    #[test]
    fn the_window_is_a_symmetric_distribution_over_twice_the_size() {
        let size = 1.5;
        assert!(weight(0.0, size) > 0.99 && weight(0.0, size) <= 1.0);
        assert!(weight(size, size).abs() < 1e-4 && weight(1.6, size) == 0.0);
        assert!((cdf(-size, size)).abs() < 1e-15 && (cdf(size, size) - 1.0).abs() < 1e-15);
        assert!((cdf(0.0, size) - 0.5).abs() < 1e-15);
        // The closed-form integral against a midpoint sum of the window.
        let n = 20000;
        let dx = 2.0 * size / n as f64;
        let sum: f64 = (0..n / 4)
            .map(|i| weight(-size + (i as f64 + 0.5) * dx, size) * dx)
            .sum();
        let total: f64 = (0..n)
            .map(|i| weight(-size + (i as f64 + 0.5) * dx, size) * dx)
            .sum();
        assert!((sum / total - cdf(-size / 2.0, size)).abs() < 1e-7);
    }

    #[test]
    fn offsets_invert_the_distribution() {
        for u in [0.01, 0.25, 0.5, 0.8, 0.999] {
            let x = offset(u, 1.5);
            assert!((cdf(x, 1.5) - u).abs() < 1e-12, "{u} {x}");
        }
        assert!(offset(0.5, 1.5).abs() < 1e-12);
        assert_eq!(offset(0.3, 0.0), 0.0);
    }
}
