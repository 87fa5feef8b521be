//! Bézier evaluation and fitting against independent references: de Casteljau, the
//! power-basis expansion, finite differences, and exact recovery of known coefficients.

use proptest::prelude::*;
use stance_gait::fit::fit_errors;
use stance_gait::{Bezier, Endpoint, MAX_DEGREE, fit_bezier};

/// de Casteljau's algorithm: repeated linear interpolation of the control points.
fn de_casteljau(coeffs: &[f64], s: f64) -> f64 {
    let mut b = coeffs.to_vec();
    for r in 1..b.len() {
        for k in 0..b.len() - r {
            b[k] = (1.0 - s) * b[k] + s * b[k + 1];
        }
    }
    b[0]
}

/// Expands Σ α_k C(M,k) s^k (1−s)^(M−k) into power-basis coefficients c_j of s^j, by
/// multiplying out (1−s)^(M−k) with its own binomial sum.
fn power_basis(coeffs: &[f64]) -> Vec<f64> {
    let m = coeffs.len() - 1;
    let choose = |n: usize, k: usize| -> f64 {
        (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
    };
    let mut c = vec![0.0; m + 1];
    for (k, a) in coeffs.iter().enumerate() {
        for i in 0..=(m - k) {
            let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
            c[k + i] += a * choose(m, k) * choose(m - k, i) * sign;
        }
    }
    c
}

/// Value, first and second derivative of a power-basis polynomial.
fn power_eval(c: &[f64], s: f64) -> (f64, f64, f64) {
    let mut v = (0.0, 0.0, 0.0);
    for (j, cj) in c.iter().enumerate() {
        let j_f = j as f64;
        v.0 += cj * s.powi(j as i32);
        if j >= 1 {
            v.1 += cj * j_f * s.powi(j as i32 - 1);
        }
        if j >= 2 {
            v.2 += cj * j_f * (j_f - 1.0) * s.powi(j as i32 - 2);
        }
    }
    v
}

fn coeffs_strategy() -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(-2.0f64..2.0, 1..=MAX_DEGREE + 1)
}

proptest! {
    #[test]
    fn value_matches_de_casteljau(coeffs in coeffs_strategy(), s in 0.0f64..=1.0) {
        let b = Bezier::new(&coeffs).unwrap();
        let want = de_casteljau(&coeffs, s);
        prop_assert!((b.eval(s).unwrap().value - want).abs() < 1e-12, "{} vs {}", b.eval(s).unwrap().value, want);
    }

    #[test]
    fn value_and_derivatives_match_power_basis(coeffs in coeffs_strategy(), s in 0.0f64..=1.0) {
        let b = Bezier::new(&coeffs).unwrap();
        let (v, d1, d2) = power_eval(&power_basis(&coeffs), s);
        let p = b.eval(s).unwrap();
        // Power-basis coefficients grow like 2^M C(M, M/2); scale the tolerance with them.
        let scale = power_basis(&coeffs).iter().map(|c| c.abs()).sum::<f64>().max(1.0);
        let m = (coeffs.len() - 1) as f64;
        prop_assert!((p.value - v).abs() < 1e-13 * scale);
        prop_assert!((p.d1 - d1).abs() < 1e-12 * scale * (m + 1.0));
        prop_assert!((p.d2 - d2).abs() < 1e-12 * scale * (m + 1.0) * (m + 1.0));
    }

    #[test]
    fn derivatives_match_finite_differences(coeffs in coeffs_strategy(), s in 0.01f64..0.99) {
        let b = Bezier::new(&coeffs).unwrap();
        let h = 1e-5;
        let (lo, mid, hi) = (b.eval(s - h).unwrap(), b.eval(s).unwrap(), b.eval(s + h).unwrap());
        let fd1 = (hi.value - lo.value) / (2.0 * h);
        let fd2 = (hi.value - 2.0 * mid.value + lo.value) / (h * h);
        let fd2_from_d1 = (hi.d1 - lo.d1) / (2.0 * h);
        // Derivative magnitudes scale with M and M² times the coefficient spread.
        let m = (coeffs.len() - 1) as f64;
        prop_assert!((mid.d1 - fd1).abs() < 1e-6 * (1.0 + m * m), "d1 {} fd {}", mid.d1, fd1);
        prop_assert!((mid.d2 - fd2_from_d1).abs() < 1e-5 * (1.0 + m.powi(4)), "d2 {} fd {}", mid.d2, fd2_from_d1);
        prop_assert!((mid.d2 - fd2).abs() < 2e-3 * (1.0 + m * m), "d2 {} fd2 {}", mid.d2, fd2);
    }

    #[test]
    fn fit_recovers_generating_coefficients(
        coeffs in prop::collection::vec(-2.0f64..2.0, 1..=10),
        n_extra in 5usize..40,
    ) {
        let m = coeffs.len() - 1;
        let n = m + 1 + n_extra;
        let taus: Vec<f64> = (0..n).map(|i| i as f64 / (n - 1) as f64).collect();
        let ys: Vec<f64> = taus.iter().map(|&t| de_casteljau(&coeffs, t)).collect();
        let f = fit_bezier(&taus, &ys, m, Endpoint::Free, Endpoint::Free).unwrap();
        for (got, want) in f.curve.coefficients().iter().zip(&coeffs) {
            prop_assert!((got - want).abs() < 1e-7, "{got} vs {want}");
        }
        prop_assert!(f.rms < 1e-10 && f.max_abs < 1e-10);
    }

    #[test]
    fn constrained_fit_recovers_coefficients_and_meets_constraints(
        coeffs in prop::collection::vec(-2.0f64..2.0, 4..=10),
    ) {
        let m = coeffs.len() - 1;
        let n = 3 * (m + 1);
        let taus: Vec<f64> = (0..n).map(|i| (i as f64 + 0.5) / n as f64).collect();
        let ys: Vec<f64> = taus.iter().map(|&t| de_casteljau(&coeffs, t)).collect();
        // The true end values and slopes, from the control polygon.
        let start = Endpoint::ValueSlope(coeffs[0], m as f64 * (coeffs[1] - coeffs[0]));
        let end = Endpoint::ValueSlope(coeffs[m], m as f64 * (coeffs[m] - coeffs[m - 1]));
        let f = fit_bezier(&taus, &ys, m, start, end).unwrap();
        for (got, want) in f.curve.coefficients().iter().zip(&coeffs) {
            prop_assert!((got - want).abs() < 1e-7);
        }
    }

    #[test]
    fn reported_fit_error_is_the_true_rms_and_max(
        ys in prop::collection::vec(-1.0f64..1.0, 12..30),
        degree in 0usize..6,
    ) {
        let n = ys.len();
        let taus: Vec<f64> = (0..n).map(|i| i as f64 / (n - 1) as f64).collect();
        let f = fit_bezier(&taus, &ys, degree, Endpoint::Value(ys[0]), Endpoint::Free).unwrap();
        let res: Vec<f64> = taus.iter().zip(&ys)
            .map(|(&t, y)| de_casteljau(f.curve.coefficients(), t) - y).collect();
        let rms = (res.iter().map(|r| r * r).sum::<f64>() / n as f64).sqrt();
        let max = res.iter().fold(0.0f64, |a, r| a.max(r.abs()));
        prop_assert!((f.rms - rms).abs() < 1e-12);
        prop_assert!((f.max_abs - max).abs() < 1e-12);
        prop_assert_eq!(f.curve.eval(0.0).unwrap().value, ys[0]);
        // Least squares: no perturbation of a free coefficient lowers the residual.
        if degree >= 1 {
            let mut c = f.curve.coefficients().to_vec();
            c[degree] += 1e-3;
            let (rms2, _) = fit_errors(&Bezier::new(&c).unwrap(), &taus, &ys);
            prop_assert!(rms2 >= f.rms - 1e-15);
        }
    }
}
