//! The opacity of a segment from its optical depth, the one formula every integration
//! rule and the mixing of volumes composite with.

/// The opacity of optical depth `depth` (at least 0): 1 - e^(-depth). A segment's opacity
/// is on the latency chain of the march (each ray composites segment after segment), and
/// libm's `expm1` took 10.6 % of EME's time (issue 27); below 1/8 (a cell of a semi-transparent
/// volume: the benchmark's optical depth 2 across half the box is tens of cells), a short
/// series does it. 1 - e^(-x) = x P(x) with
/// P(x) = sum over k >= 0 of (-x)^k / (k + 1)!, an alternating series of decreasing terms
/// for x < 1: stopped after ten terms, it errs by less than the first one left out,
/// x^10 / 11! <= 8^-10 / 39916800 = 2.4e-17, while P(x) >= 1 - x/2 >= 15/16, so the
/// relative error of the truncation is below 2.6e-17 (an eighth of an ulp); the
/// evaluation (Estrin's scheme: a chain eight operations deep where Horner's is twenty)
/// adds a few ulp, and `opacity_series_is_expm1_to_a_few_ulp` checks the whole against
/// `expm1`.
#[inline]
pub fn opacity(depth: f64) -> f64 {
    if !(depth < 0.125) {
        return -(-depth).exp_m1();
    }
    // (-1)^k / (k + 1)!, k = 0..9.
    const C: [f64; 10] = [
        1.0,
        -1.0 / 2.0,
        1.0 / 6.0,
        -1.0 / 24.0,
        1.0 / 120.0,
        -1.0 / 720.0,
        1.0 / 5040.0,
        -1.0 / 40320.0,
        1.0 / 362880.0,
        -1.0 / 3628800.0,
    ];
    let x = depth;
    let x2 = x * x;
    let x4 = x2 * x2;
    let x8 = x4 * x4;
    let p01 = C[0] + C[1] * x;
    let p23 = C[2] + C[3] * x;
    let p45 = C[4] + C[5] * x;
    let p67 = C[6] + C[7] * x;
    let p89 = C[8] + C[9] * x;
    let low = (p01 + p23 * x2) + (p45 + p67 * x2) * x4;
    x * (low + p89 * x8)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Across [0, 1/8), densely and near its ends, the series is `expm1` to 4 ulp of the
    /// result (the truncation's eighth of an ulp and the rounding of 22 operations);
    /// 0 is 0 and the depths beyond go to `expm1` itself.
    #[test]
    fn opacity_series_is_expm1_to_a_few_ulp() {
        let mut worst = 0.0f64;
        let depths = (0..100_000).map(|i| i as f64 / 100_000.0 * 0.125).chain([
            1e-300,
            1e-17,
            1e-9,
            0.125 - 1e-17,
            0.124_999_999,
        ]);
        for x in depths {
            let want = -(-x).exp_m1();
            let err = (opacity(x) - want).abs() / want.max(f64::MIN_POSITIVE);
            worst = worst.max(err);
        }
        assert!(worst <= 4.0 * f64::EPSILON, "relative error {worst:e}");
        assert_eq!(opacity(0.0), 0.0);
        for x in [0.125, 0.5, 3.0, 40.0, f64::INFINITY] {
            assert_eq!(opacity(x).to_bits(), (-(-x).exp_m1()).to_bits());
        }
        assert!(opacity(f64::NAN).is_nan());
    }
}
