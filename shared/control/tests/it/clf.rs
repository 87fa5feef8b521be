//! RES-CLF against independent references: the double-integrator closed form of P,
//! finite differences of V along the exact flow of η̇ = Fη + Gμ, the analytic
//! identity for the ε-scaled feedback, and a simulated decay.

use approx::assert_relative_eq;
use nalgebra::{Matrix2, Matrix4, SMatrix, Vector2, Vector4};
use proptest::prelude::*;
use stance_control::{ClfError, RateBound, ResClf2, ess_term};

/// Closed-form P of one scalar double integrator with Q = diag(q1, q2), R = 1
/// (derived in `care.rs`): p2 = √q1, p3 = √(q2 + 2 p2), p1 = p2 p3.
fn block(q1: f64, q2: f64) -> Matrix2<f64> {
    let p2 = q1.sqrt();
    let p3 = (q2 + 2.0 * p2).sqrt();
    Matrix2::new(p2 * p3, p2, p2, p3)
}

fn lambda_max(m: &Matrix2<f64>) -> f64 {
    let mean = 0.5 * (m[(0, 0)] + m[(1, 1)]);
    let half = 0.5 * (m[(0, 0)] - m[(1, 1)]);
    mean + (half * half + m[(0, 1)] * m[(0, 1)]).sqrt()
}

const QD: [f64; 4] = [4.0, 9.0, 1.0, 2.0];

fn q() -> Matrix4<f64> {
    Matrix4::from_diagonal(&Vector4::from(QD))
}

fn v_exact(clf: &ResClf2, eta: &Vector4<f64>) -> f64 {
    // P_ε = I_ε P I_ε built here, not taken from the struct.
    let e = clf.epsilon();
    let i_eps = Matrix4::from_diagonal(&Vector4::new(1.0 / e, 1.0 / e, 1.0, 1.0));
    eta.dot(&(i_eps * clf.p() * i_eps * eta))
}

/// Exact flow of the double integrators under constant μ for time t.
fn flow(eta: &Vector4<f64>, mu: &Vector2<f64>, t: f64) -> Vector4<f64> {
    let (y, yd) = (eta.fixed_rows::<2>(0), eta.fixed_rows::<2>(2));
    let y_t = y + yd * t + mu * (0.5 * t * t);
    let yd_t = yd + mu * t;
    Vector4::new(y_t[0], y_t[1], yd_t[0], yd_t[1])
}

fn vdot_fd(clf: &ResClf2, eta: &Vector4<f64>, mu: &Vector2<f64>) -> f64 {
    let h = 1e-6;
    (v_exact(clf, &flow(eta, mu, h)) - v_exact(clf, &flow(eta, mu, -h))) / (2.0 * h)
}

fn split(eta: &Vector4<f64>) -> (Vector2<f64>, Vector2<f64>) {
    (Vector2::new(eta[0], eta[1]), Vector2::new(eta[2], eta[3]))
}

#[test]
fn p_and_rates_match_closed_form() {
    for eps in [1.0, 0.3, 0.05] {
        let ames = ResClf2::new(&q(), eps, RateBound::LambdaMaxP).unwrap();
        let spec = ResClf2::new(&q(), eps, RateBound::LambdaMaxPEps).unwrap();
        let (b0, b1) = (block(QD[0], QD[2]), block(QD[1], QD[3]));
        for (i, b) in [b0, b1].iter().enumerate() {
            assert_relative_eq!(ames.p()[(i, i)], b[(0, 0)], max_relative = 1e-11);
            assert_relative_eq!(ames.p()[(i, i + 2)], b[(0, 1)], max_relative = 1e-11);
            assert_relative_eq!(ames.p()[(i + 2, i + 2)], b[(1, 1)], max_relative = 1e-11);
        }
        let scale = |b: &Matrix2<f64>| {
            Matrix2::new(
                b[(0, 0)] / (eps * eps),
                b[(0, 1)] / eps,
                b[(0, 1)] / eps,
                b[(1, 1)],
            )
        };
        let lmax_p = lambda_max(&b0).max(lambda_max(&b1));
        let lmax_pe = lambda_max(&scale(&b0)).max(lambda_max(&scale(&b1)));
        assert_relative_eq!(ames.lambda_max_p(), lmax_p, max_relative = 1e-11);
        assert_relative_eq!(spec.lambda_max_p_eps(), lmax_pe, max_relative = 1e-11);
        assert_relative_eq!(ames.rate(), 1.0 / (eps * lmax_p), max_relative = 1e-11);
        assert_relative_eq!(spec.rate(), 1.0 / (eps * lmax_pe), max_relative = 1e-11);
        assert_relative_eq!(ames.gamma(), 1.0 / lmax_p, max_relative = 1e-11);
        // The spec form demands less than Ames for ε ≤ 1.
        assert!(spec.rate() <= ames.rate() * (1.0 + 1e-12));
    }
    // The study's eq. 7.5 is the default.
    assert_eq!(RateBound::default(), RateBound::LambdaMaxP);
}

#[test]
fn bad_epsilon_is_rejected() {
    for eps in [0.0, -0.1, 1.5, f64::NAN] {
        assert!(ResClf2::new(&q(), eps, RateBound::default()).is_err());
    }
}

#[test]
fn non_finite_input_is_an_error() {
    let clf = ResClf2::new(&q(), 0.2, RateBound::default()).unwrap();
    let bad = Vector2::new(f64::NAN, 0.0);
    assert_eq!(
        clf.evaluate(&bad, &Vector2::zeros()),
        Err(ClfError::NonFiniteInput)
    );
    assert_eq!(
        clf.evaluate(&Vector2::zeros(), &bad),
        Err(ClfError::NonFiniteInput)
    );
    let e = clf
        .evaluate(&Vector2::new(0.1, 0.0), &Vector2::zeros())
        .unwrap();
    assert_eq!(e.vdot(&bad), Err(ClfError::NonFiniteInput));
    assert_eq!(
        clf.evaluate(&Vector2::new(1e200, 0.0), &Vector2::zeros()),
        Err(ClfError::NonFiniteOutput)
    );
    assert_eq!(
        ess_term(&e.lg_v, &Matrix2::identity(), 0.0),
        Err(ClfError::BadParameter)
    );
}

#[test]
fn min_norm_drives_v_down_at_the_promised_rate() {
    // Simulate η̇ = Fη + Gμ*(η) with RK4; V must stay below V(0) e^{−ct}.
    for bound in [RateBound::LambdaMaxP, RateBound::LambdaMaxPEps] {
        let clf = ResClf2::new(&q(), 0.2, bound).unwrap();
        let mut eta = Vector4::new(0.3, -0.2, 1.0, 0.5);
        let v0 = v_exact(&clf, &eta);
        let dt = 1e-4;
        let rhs = |eta: &Vector4<f64>| {
            let (y, yd) = split(eta);
            let mu = clf.evaluate(&y, &yd).unwrap().min_norm_mu(0.0).unwrap();
            Vector4::new(eta[2], eta[3], mu[0], mu[1])
        };
        for k in 1..=5000 {
            let k1 = rhs(&eta);
            let k2 = rhs(&(eta + k1 * (dt / 2.0)));
            let k3 = rhs(&(eta + k2 * (dt / 2.0)));
            let k4 = rhs(&(eta + k3 * dt));
            eta += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0);
            let t = k as f64 * dt;
            let v = v_exact(&clf, &eta);
            assert!(
                v <= v0 * (-clf.rate() * t).exp() * (1.0 + 1e-6),
                "t {t}: V {v}"
            );
        }
    }
}

fn eta_strategy() -> impl Strategy<Value = Vector4<f64>> {
    proptest::collection::vec(-2.0..2.0f64, 4).prop_map(|v| Vector4::from_column_slice(&v))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn lie_derivatives_match_finite_differences(
        eta in eta_strategy(), eps in 0.05..1.0f64, mu in proptest::array::uniform2(-5.0..5.0f64)
    ) {
        let clf = ResClf2::new(&q(), eps, RateBound::default()).unwrap();
        let (y, yd) = split(&eta);
        let e = clf.evaluate(&y, &yd).unwrap();
        let mu = Vector2::from(mu);
        let tol = 1e-5 * (1.0 + v_exact(&clf, &eta)) / eps;
        prop_assert!((e.v - v_exact(&clf, &eta)).abs() <= 1e-12 * (1.0 + e.v));
        prop_assert!((e.lf_v - vdot_fd(&clf, &eta, &Vector2::zeros())).abs() <= tol);
        for i in 0..2 {
            let unit = if i == 0 { Vector2::x() } else { Vector2::y() };
            let lg_fd = vdot_fd(&clf, &eta, &unit) - vdot_fd(&clf, &eta, &Vector2::zeros());
            prop_assert!((e.lg_v[i] - lg_fd).abs() <= tol, "L_G V[{i}] {} vs {lg_fd}", e.lg_v[i]);
        }
        prop_assert!((e.vdot(&mu).unwrap() - vdot_fd(&clf, &eta, &mu)).abs() <= 10.0 * tol);
        prop_assert!((e.bound + clf.rate() * e.v).abs() <= 1e-12 * (1.0 + e.v));
    }

    #[test]
    fn scaled_care_feedback_meets_both_bounds(eta in eta_strategy(), eps in 0.05..1.0f64) {
        // μ = −(1/2ε) Gᵀ P_ε η gives V̇ = −(1/ε)(I_ε η)ᵀ Q (I_ε η) exactly (module docs).
        for bound in [RateBound::LambdaMaxP, RateBound::LambdaMaxPEps] {
            let clf = ResClf2::new(&q(), eps, bound).unwrap();
            let (y, yd) = split(&eta);
            let e = clf.evaluate(&y, &yd).unwrap();
            let pe = clf.p_eps();
            let g: SMatrix<f64, 4, 2> = SMatrix::from_row_slice(&[0., 0., 0., 0., 1., 0., 0., 1.]);
            let mu = -(g.transpose() * pe * eta) / (2.0 * eps);
            let ie = Vector4::new(eta[0] / eps, eta[1] / eps, eta[2], eta[3]);
            let expect = -ie.dot(&(q() * ie)) / eps;
            let vdot = e.vdot(&mu).unwrap();
            prop_assert!((vdot - expect).abs() <= 1e-9 * (1.0 + expect.abs()));
            prop_assert!(e.slack(&mu).unwrap() >= -1e-9 * (1.0 + e.v));
        }
    }

    #[test]
    fn min_norm_meets_condition_minimally(eta in eta_strategy(), eps in 0.05..1.0f64) {
        let clf = ResClf2::new(&q(), eps, RateBound::default()).unwrap();
        let (y, yd) = split(&eta);
        let e = clf.evaluate(&y, &yd).unwrap();
        let mu = e.min_norm_mu(0.0).unwrap();
        let scale = 1e-9 * (1.0 + e.v + e.lf_v.abs());
        let slack = e.slack(&mu).unwrap();
        prop_assert!(slack >= -scale);
        if mu.norm() > 0.0 {
            // Active: equality, and any shorter μ along the same line violates it.
            prop_assert!(slack.abs() <= scale);
            prop_assert!(e.slack(&(mu * 0.99)).unwrap() < 0.0);
        } else {
            prop_assert!(e.lf_v <= e.bound + scale);
        }
    }

    #[test]
    fn ess_condition_bounds_vdot_under_disturbance(
        eta in eta_strategy(), eps in 0.05..1.0f64, eps_bar in 0.01..10.0f64,
        m in proptest::collection::vec(-2.0..2.0f64, 6),
        d in proptest::collection::vec(-3.0..3.0f64, 3),
    ) {
        let clf = ResClf2::new(&q(), eps, RateBound::default()).unwrap();
        let (y, yd) = split(&eta);
        let e = clf.evaluate(&y, &yd).unwrap();
        let m = SMatrix::<f64, 2, 3>::from_column_slice(&m);
        let d = nalgebra::Vector3::from_column_slice(&d);
        let term = ess_term(&e.lg_v, &m, eps_bar).unwrap();
        prop_assert!((term - (e.lg_v * m).norm_squared() / eps_bar).abs() <= 1e-12 * (1.0 + term));
        let mu = e.min_norm_mu(term).unwrap();
        // V̇ with the disturbance entering as G M d.
        let vdot = e.vdot(&(mu + m * d)).unwrap();
        let iss = e.bound + eps_bar / 4.0 * d.norm_squared();
        prop_assert!(vdot <= iss + 1e-8 * (1.0 + iss.abs() + e.lf_v.abs()), "{vdot} > {iss}");
    }
}
