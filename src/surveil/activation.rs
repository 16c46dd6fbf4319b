//! The networks' activation: a rational approximation of `tanh`, used in training and in
//! inference alike so the shipped weights see the function they were fitted with. libm's
//! `tanh` (an `expm1` and a division per call, not vectorised) was 43 % of a replan.

/// Inputs are clamped to `[-CLAMP, CLAMP]`; beyond it `tanh` differs from 1 by < 1.9e-13.
const CLAMP: f64 = 15.0;
/// `1 / CLAMP²`: the rational is in `s = (x / CLAMP)² ∈ [0, 1]`.
const INV_CLAMP2: f64 = 1.0 / (CLAMP * CLAMP);
/// Numerator `P(s)`, lowest degree first.
const P: [f64; 8] = [
    0.999_999_999_999_144_9,
    33.218_276_998_569_4,
    271.335_787_940_577_1,
    812.328_749_907_759,
    991.087_881_764_719_4,
    470.818_149_576_005_74,
    68.874_914_713_782_57,
    1.333_501_842_553_258,
];
/// Denominator `Q(s)`, lowest degree first.
const Q: [f64; 8] = [
    1.0,
    108.218_276_997_618_89,
    1_637.706_563_069_242_7,
    7_899.094_052_678_404,
    15_050.019_129_995_637,
    11_629.979_561_629_068,
    3_214.962_236_564_008,
    208.979_120_226_939_56,
];

/// Largest `|tanh_approx(x) - tanh(x)|` over all finite `x`, stated and checked by a dense
/// scan in the tests (the scan measures 1.55e-13).
pub const TANH_MAX_ERROR: f64 = 2e-13;

/// `tanh(x)` as `x P(s) / Q(s)` with `s = (x / 15)²`, the input clamped to `[-15, 15]`: a
/// degree (15, 14) odd rational fitted near-minimax (linearised least squares with Lawson
/// weights) on `[0, 15]`. Absolute error at most [`TANH_MAX_ERROR`] (2e-13) for every `x`,
/// infinities give ±1 and NaN stays NaN. Its derivative differs from `1 - tanh_approx(x)²`
/// by under 1e-10, so the networks' Jacobians may use the latter. Branch-free (a clamp, two
/// Horner chains, one division), so loops over hidden units vectorise.
#[inline]
pub fn tanh_approx(x: f64) -> f64 {
    let x = x.clamp(-CLAMP, CLAMP);
    let s = x * x * INV_CLAMP2;
    let mut p = P[7];
    let mut q = Q[7];
    for k in (0..7).rev() {
        p = p * s + P[k];
        q = q * s + Q[k];
    }
    x * p / q
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tanh_approx_is_within_its_stated_bound_on_a_dense_scan() {
        // 4 million points over [-20, 20] (spacing 1e-5: far finer than the fit's ripples)
        // and the far tail.
        let n = 4_000_000;
        let mut worst = (0.0f64, 0.0f64);
        for i in 0..=n {
            let x = -20.0 + 40.0 * i as f64 / n as f64;
            let e = (tanh_approx(x) - x.tanh()).abs();
            if e > worst.0 {
                worst = (e, x);
            }
        }
        for x in [25.0, 100.0, 1e6, f64::MAX] {
            worst.0 = worst.0.max((tanh_approx(x) - 1.0).abs());
            worst.0 = worst.0.max((tanh_approx(-x) + 1.0).abs());
        }
        assert!(
            worst.0 <= TANH_MAX_ERROR,
            "max error {:e} at {}",
            worst.0,
            worst.1
        );
    }

    #[test]
    fn tanh_approx_is_odd_and_handles_infinities_and_nan() {
        for x in [0.0, 1e-300, 0.3, 2.5, 14.9, 15.0, 40.0] {
            assert_eq!(tanh_approx(-x), -tanh_approx(x));
        }
        assert_eq!(tanh_approx(0.0), 0.0);
        assert!((tanh_approx(f64::INFINITY) - 1.0).abs() <= TANH_MAX_ERROR);
        assert!((tanh_approx(f64::NEG_INFINITY) + 1.0).abs() <= TANH_MAX_ERROR);
        assert!(tanh_approx(f64::NAN).is_nan());
    }

    #[test]
    fn one_minus_square_is_the_derivative_within_1e_10() {
        // Central differences of the approximation against 1 - t²: the networks' Jacobians
        // and training gradients use the latter.
        let h = 1e-5;
        for i in 0..=60_000 {
            let x = -15.0 + 30.0 * i as f64 / 60_000.0;
            let d = (tanh_approx(x + h) - tanh_approx(x - h)) / (2.0 * h);
            let t = tanh_approx(x);
            assert!(
                (d - (1.0 - t * t)).abs() < 1e-10,
                "x {x}: {d} vs {}",
                1.0 - t * t
            );
        }
    }
}
