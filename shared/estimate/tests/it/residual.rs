//! The residual-dynamics estimator against a plant integrated in the test itself:
//! D(q) q̈ + H(q, q̇) = B τ + J_cᵀλ + F_true(t), RK4 with 10 µs steps, sampled at 1 kHz.

use nalgebra::SMatrix;
use stance_estimate::residual::single_estimate;
use stance_estimate::{
    Applied, MAX_WINDOW, ResidualConfig, ResidualError, ResidualEstimator, ResidualSample,
    WindowFit, ramp_weights,
};
use stance_model::{Coords, Model};

type V = Coords<5>;

fn model() -> Model<5> {
    Model::from_urdf_str(include_str!("../../../../config/model/prosthesis.urdf")).unwrap()
}

/// A known, time-varying interaction force: weight support on z plus sinusoids (N, N·m),
/// small on the joints so that the light foot (≈ 0.007 kg·m² about the ankle) swings
/// like a pendulum instead of spinning.
fn f_true(m: &Model<5>, t: f64) -> V {
    V::from([
        15.0 * (2.0 * t).sin(),
        m.total_mass() * 9.81 + 30.0 * (3.0 * t).cos(),
        4.0 * (5.0 * t).sin(),
        0.5 * (4.0 * t).cos(),
        -0.03 * (6.0 * t).sin(),
    ])
}

/// Torque held over each sampling interval (zero-order hold, as the drives apply it).
fn torque_at(t: f64) -> [f64; 2] {
    [1.0 * (3.0 * t).sin(), -0.05 * (5.0 * t).cos()]
}

/// A fixed "constraint wrench" the controller says it used, present in the plant too.
fn constraint() -> V {
    V::from([2.0, -1.0, 0.5, 0.3, -0.02])
}

/// The plant's acceleration. The TEST plant may factorise D; the estimator must not.
fn qdd(m: &Model<5>, q: &V, qd: &V, t: f64, tau: [f64; 2]) -> V {
    let d = m.mass_matrix(q).unwrap();
    let h = m.nonlinear_effects(q, qd).unwrap();
    let mut rhs = f_true(m, t) + constraint() - h;
    rhs[3] += tau[0];
    rhs[4] += tau[1];
    d.cholesky().unwrap().solve(&rhs)
}

struct Trace {
    t: Vec<f64>,
    q: Vec<V>,
    qd: Vec<V>,
    tau: Vec<[f64; 2]>,
}

/// Simulates `samples` intervals of `dt` with `sub` RK4 steps each.
fn simulate(m: &Model<5>, dt: f64, sub: usize, samples: usize) -> Trace {
    let mut q = V::from([0.0, 0.9, 0.2, 0.4, -0.1]);
    let mut qd = V::from([1.0, 0.1, -0.5, 1.5, 0.3]);
    let mut tr = Trace {
        t: vec![],
        q: vec![],
        qd: vec![],
        tau: vec![],
    };
    let h = dt / sub as f64;
    for k in 0..=samples {
        let t0 = k as f64 * dt;
        let tau = torque_at(t0);
        tr.t.push(t0);
        tr.q.push(q);
        tr.qd.push(qd);
        tr.tau.push(tau);
        for s in 0..sub {
            let t = t0 + s as f64 * h;
            let k1v = qdd(m, &q, &qd, t, tau);
            let k1q = qd;
            let k2v = qdd(
                m,
                &(q + k1q * h / 2.0),
                &(qd + k1v * h / 2.0),
                t + h / 2.0,
                tau,
            );
            let k2q = qd + k1v * h / 2.0;
            let k3v = qdd(
                m,
                &(q + k2q * h / 2.0),
                &(qd + k2v * h / 2.0),
                t + h / 2.0,
                tau,
            );
            let k3q = qd + k2v * h / 2.0;
            let k4v = qdd(m, &(q + k3q * h), &(qd + k3v * h), t + h, tau);
            let k4q = qd + k3v * h;
            q += (k1q + 2.0 * k2q + 2.0 * k3q + k4q) * h / 6.0;
            qd += (k1v + 2.0 * k2v + 2.0 * k3v + k4v) * h / 6.0;
        }
    }
    tr
}

/// Runs the estimator over a trace; returns (t_{k−1}, averaged, single) per step.
fn run(m: &Model<5>, tr: &Trace, window: usize) -> Vec<(f64, V, V, usize)> {
    run_fit(m, tr, window, WindowFit::Mean)
}

/// [`run`] with the window's estimates combined by `fit`.
fn run_fit(m: &Model<5>, tr: &Trace, window: usize, fit: WindowFit) -> Vec<(f64, V, V, usize)> {
    let mut est = ResidualEstimator::new(ResidualConfig {
        window,
        fit,
        ..ResidualConfig::default()
    })
    .unwrap();
    let mut out = vec![];
    for k in 0..tr.t.len() {
        let applied_prev = Applied {
            torque: if k == 0 { [0.0; 2] } else { tr.tau[k - 1] },
            constraint: constraint(),
        };
        let s = ResidualSample {
            t: tr.t[k],
            q: tr.q[k],
            qd: tr.qd[k],
        };
        if let Some(e) = est.step(m, &s, &applied_prev).unwrap() {
            out.push((e.t, e.force, e.single, e.count));
        } else {
            assert_eq!(k, 0, "only the first sample has no estimate");
        }
    }
    out
}

fn max_error(m: &Model<5>, est: &[(f64, V, V, usize)]) -> f64 {
    est.iter()
        .map(|(t, f, _, _)| (f - f_true(m, *t)).amax())
        .fold(0.0, f64::max)
}

/// With N = 1 the estimate at t_k−1 differs from the truth only by the finite difference:
/// (q̇_k − q̇_k−1)/dt = q̈(t_k−1) + (dt/2) q⃛ + O(dt²), so F̂ − F = D (dt/2) q⃛ + O(dt²);
/// the RK4 error (10 µs steps, O(h⁴) ≈ 1e-20 relative) is far below that. The test checks
/// both the size (≤ 0.5 % of the largest force component at 1 kHz) and the order (halving
/// dt halves the error).
#[test]
fn equals_the_true_force_to_first_order_in_dt() {
    let m = model();
    let coarse = run(&m, &simulate(&m, 1e-3, 100, 300), 1);
    let fine = run(&m, &simulate(&m, 5e-4, 50, 600), 1);
    let e1 = max_error(&m, &coarse);
    let e2 = max_error(&m, &fine);
    let scale = m.total_mass() * 9.81 + 30.0;
    assert!(e1 < 5e-3 * scale, "error {e1} N at 1 kHz (scale {scale} N)");
    let ratio = e1 / e2;
    assert!(
        (1.8..2.2).contains(&ratio),
        "error should be O(dt): {e1} at 1 ms, {e2} at 0.5 ms, ratio {ratio}"
    );
}

/// The moving average of N equals the mean of the last N single estimates (fewer while
/// warming up).
#[test]
fn moving_average_is_the_mean_of_the_last_n_singles() {
    let m = model();
    let tr = simulate(&m, 1e-3, 20, 120);
    let singles = run(&m, &tr, 1);
    for n in [3, 10, 64] {
        let avg = run(&m, &tr, n);
        for (i, (_, f, single, count)) in avg.iter().enumerate() {
            assert_eq!(*count, (i + 1).min(n));
            assert!((single - singles[i].2).amax() < 1e-12);
            let lo = (i + 1).saturating_sub(n);
            let mean = singles[lo..=i].iter().map(|s| s.2).sum::<V>() / (i + 1 - lo) as f64;
            assert!((f - mean).amax() < 1e-9, "N = {n}, step {i}");
        }
    }
}

/// An independent construction of the ramp weights for an even N: the means of the N/2
/// pairs (newest first, pair i centred at −(2i + ½) cycles), a least-squares line through
/// them, evaluated at 0 (the newest estimate's time); each pair's line weight split evenly
/// between its two samples.
fn pair_line_weights(n: usize) -> Vec<f64> {
    let m = n / 2;
    let ts: Vec<f64> = (0..m).map(|i| -(2.0 * i as f64 + 0.5)).collect();
    let mean_t = ts.iter().sum::<f64>() / m as f64;
    let stt: f64 = ts.iter().map(|t| (t - mean_t).powi(2)).sum();
    let line: Vec<f64> = ts
        .iter()
        .map(|t| 1.0 / m as f64 + (t - mean_t) * (0.0 - mean_t) / stt)
        .collect();
    (0..n).map(|j| line[j / 2] / 2.0).collect()
}

/// The ramp weights pass a constant and a ramp unchanged and without lag, cancel a
/// cycle-to-cycle alternation, are zero past N, equal the pair-mean line fit for every even
/// N, and no other weights meeting the three conditions have less noise gain Σw²
/// (checked along random directions that keep the conditions).
#[test]
fn ramp_weights_follow_a_ramp_cancel_an_alternation_with_the_least_noise() {
    for n in 3..=MAX_WINDOW {
        let w = ramp_weights(n).unwrap();
        let sum: f64 = w.iter().sum();
        let lag: f64 = w.iter().enumerate().map(|(j, x)| j as f64 * x).sum();
        let alt: f64 = w
            .iter()
            .enumerate()
            .map(|(j, x)| if j % 2 == 0 { *x } else { -x })
            .sum();
        assert!((sum - 1.0).abs() < 1e-12, "N = {n}: Σw = {sum}");
        assert!(lag.abs() < 1e-10, "N = {n}: Σ j w = {lag}");
        assert!(alt.abs() < 1e-12, "N = {n}: Σ (−1)^j w = {alt}");
        assert!(w[n..].iter().all(|x| *x == 0.0));
        if n % 2 == 0 {
            for (a, b) in w.iter().zip(pair_line_weights(n)) {
                assert!(
                    (a - b).abs() < 1e-12,
                    "N = {n}: {a} against the pair-line {b}"
                );
            }
        }
        if n == 3 {
            continue; // three conditions, three weights: nothing else meets them
        }
        // Least norm: w is orthogonal to every direction that keeps the three conditions
        // (random directions, projected onto {v: Σv = Σ j v = Σ (−1)^j v = 0} through an
        // orthonormal basis of the three rows, made by Gram–Schmidt).
        let mut basis: Vec<Vec<f64>> = vec![];
        for mut row in [
            (0..n).map(|_| 1.0).collect::<Vec<f64>>(),
            (0..n).map(|j| j as f64).collect(),
            (0..n)
                .map(|j| if j % 2 == 0 { 1.0 } else { -1.0 })
                .collect(),
        ] {
            for b in &basis {
                let br: f64 = b.iter().zip(&row).map(|(p, x)| p * x).sum();
                for (x, p) in row.iter_mut().zip(b) {
                    *x -= br * p;
                }
            }
            let len = row.iter().map(|x| x * x).sum::<f64>().sqrt();
            basis.push(row.iter().map(|x| x / len).collect());
        }
        let mut seed = 0x9e37_79b9_7f4a_7c15u64 ^ n as u64;
        for _ in 0..20 {
            let mut v: Vec<f64> = (0..n)
                .map(|_| {
                    seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
                    (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
                })
                .collect();
            for b in &basis {
                let bv: f64 = b.iter().zip(&v).map(|(r, x)| r * x).sum();
                for (x, r) in v.iter_mut().zip(b) {
                    *x -= bv * r;
                }
            }
            let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            let along: f64 = w.iter().zip(&v).map(|(a, b)| a * b).sum();
            assert!(norm > 1e-6, "N = {n}: the projection left nothing ({norm})");
            assert!(
                along.abs() < 1e-12 * norm,
                "N = {n}: w·v = {along}, ‖v‖ = {norm}"
            );
        }
    }
    assert!(ramp_weights(2).is_none() && ramp_weights(MAX_WINDOW + 1).is_none());
}

/// The estimator's output with the ramp fit: the mean of the single estimates while it holds
/// fewer than 3, then Σ w_j F̂_single,k−1−j with the ramp weights of as many as it holds (so
/// F̂ does not step when the window fills); the same again after a gap restarts it. On the
/// smooth test force it follows the truth closer than the mean of the same N, which lags
/// (N − 1)/2 cycles.
#[test]
fn the_ramp_fit_weights_the_singles_and_does_not_lag() {
    let m = model();
    let n = 10;
    let check = |est: &[(f64, V, V, usize)], singles: &[V]| {
        for (i, (_, f, _, count)) in est.iter().enumerate() {
            assert_eq!(*count, (i + 1).min(n));
            let want = if *count < 3 {
                singles[..=i].iter().sum::<V>() / (i + 1) as f64
            } else {
                let w = ramp_weights(*count).unwrap();
                (0..*count).map(|j| singles[i - j] * w[j]).sum::<V>()
            };
            assert!((f - want).amax() < 1e-9, "step {i} (count {count})");
        }
    };
    let tr = simulate(&m, 1e-3, 20, 200);
    let ramp = run_fit(&m, &tr, n, WindowFit::Ramp);
    let singles: Vec<V> = run(&m, &tr, 1).iter().map(|s| s.2).collect();
    check(&ramp, &singles);
    // A gap of 30 ms (past max_dt) in the middle: the history restarts from the sample after
    // it, and the fit builds up again from 3 estimates.
    let mut est = ResidualEstimator::new(ResidualConfig {
        window: n,
        fit: WindowFit::Ramp,
        ..ResidualConfig::default()
    })
    .unwrap();
    let (mut after, mut gap_seen) = (vec![], false);
    for k in 0..tr.t.len() {
        let t = if k >= 100 { tr.t[k] + 0.03 } else { tr.t[k] };
        let s = ResidualSample {
            t,
            q: tr.q[k],
            qd: tr.qd[k],
        };
        let applied_prev = Applied {
            torque: if k == 0 { [0.0; 2] } else { tr.tau[k - 1] },
            constraint: constraint(),
        };
        match est.step(&m, &s, &applied_prev) {
            Err(ResidualError::Gap) => gap_seen = true,
            Ok(Some(e)) if gap_seen => after.push((e.t, e.force, e.single, e.count)),
            r => assert!(r.is_ok(), "step {k}: {r:?}"),
        }
    }
    assert!(gap_seen && after.len() > n);
    let after_singles: Vec<V> = after.iter().map(|s| s.2).collect();
    check(&after, &after_singles);
    // Past the warm-up, against the true force at the estimate's time (the x row's 15 N
    // sinusoid changes 0.03 N per cycle: the mean's 4.5 cycles of lag are visible).
    let err = |est: &[(f64, V, V, usize)]| {
        est[n..]
            .iter()
            .map(|(t, f, _, _)| (f[0] - f_true(&m, *t)[0]).abs())
            .fold(0.0, f64::max)
    };
    let (e_mean, e_ramp) = (err(&run(&m, &tr, n)), err(&ramp));
    assert!(e_ramp < 0.5 * e_mean, "ramp {e_ramp} N, mean {e_mean} N");
}

/// The D-free form equals the textbook D(q̈_est − q̈_exp) with q̈_exp = D⁻¹(Bτ + J_cᵀλ − H)
/// computed here by LU (the reference may invert; the estimator must not).
#[test]
fn equals_the_d_inverse_reference() {
    let m = model();
    let q = V::from([0.3, 0.85, -0.3, 1.1, 0.2]);
    let qd = V::from([1.2, -0.2, 2.0, -3.0, 1.0]);
    let qd_next = qd + V::from([0.01, -0.02, 0.03, 0.05, -0.04]);
    let applied = Applied {
        torque: [12.0, -40.0],
        constraint: V::from([5.0, 300.0, -2.0, 1.0, 3.0]),
    };
    let prev = ResidualSample { t: 0.0, q, qd };
    let f = single_estimate(&m, &prev, qd_next, 1e-3, &applied).unwrap();
    let d: SMatrix<f64, 5, 5> = m.mass_matrix(&q).unwrap();
    let h = m.nonlinear_effects(&q, &qd).unwrap();
    let qdd_exp = d.lu().solve(&(applied.generalized() - h)).unwrap();
    let reference = d * ((qd_next - qd) / 1e-3 - qdd_exp);
    assert!((f - reference).amax() < 1e-9 * reference.amax().max(1.0));
}

/// A structural guard: the estimator source must not call an inverse or a factorisation
/// (an implementation that did would still pass the equality test above within its
/// tolerance, so the test reads the source).
#[test]
fn residual_source_never_factorises_d() {
    let src = include_str!("../../src/residual.rs");
    let code: String = src
        .lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .collect();
    for banned in [
        "inverse", ".lu(", "cholesky", ".solve", "qr(", "svd(", "pseudo",
    ] {
        assert!(!code.contains(banned), "residual.rs uses `{banned}`");
    }
}

#[test]
fn bad_inputs_are_errors_and_counted() {
    let m = model();
    let mut est = ResidualEstimator::new(ResidualConfig::default()).unwrap();
    let good = ResidualSample {
        t: 1.0,
        q: V::from([0.0, 0.9, 0.1, 0.2, 0.0]),
        qd: V::zeros(),
    };
    let z = Applied::zero();
    assert_eq!(est.step(&m, &good, &z), Ok(None));
    let mut nan = good;
    nan.t = 1.001;
    nan.qd[3] = f64::NAN;
    assert_eq!(est.step(&m, &nan, &z), Err(ResidualError::NonFinite));
    let mut back = good;
    back.t = 0.999;
    assert_eq!(
        est.step(&m, &back, &z),
        Err(ResidualError::TimeNotIncreasing)
    );
    let bad_tau = Applied {
        torque: [f64::INFINITY, 0.0],
        ..z
    };
    let mut next = good;
    next.t = 1.001;
    assert_eq!(est.step(&m, &next, &bad_tau), Err(ResidualError::NonFinite));
    // 1 µs after the previous sample, with a velocity jump that over 1 µs would be a
    // force of ~10⁴ N: refused, the previous sample kept.
    let mut soon = good;
    soon.t = 1.000_001;
    soon.qd[1] = 0.01;
    assert_eq!(est.step(&m, &soon, &z), Err(ResidualError::TooSoon));
    assert!(est.step(&m, &next, &z).unwrap().is_some());
    let mut late = next;
    late.t = 2.0;
    assert_eq!(est.step(&m, &late, &z), Err(ResidualError::Gap));
    assert_eq!(est.rejected(), 5);
    // After the gap the history restarts from the late sample.
    late.t = 2.001;
    let e = est.step(&m, &late, &z).unwrap().unwrap();
    assert_eq!(e.count, 1);
    assert!(e.force.iter().all(|v| v.is_finite()));
}

#[test]
fn config_is_validated() {
    for (window, max_dt, min_dt) in [
        (0, 0.02, 0.000_25),
        (65, 0.02, 0.000_25),
        (10, 0.0, 0.000_25),
        (10, f64::NAN, 0.000_25),
        (10, 0.02, 0.0),
        (10, 0.02, 0.02),
    ] {
        let e = ResidualEstimator::new(ResidualConfig {
            window,
            max_dt,
            min_dt,
            applied_cutoff_hz: None,
            ..ResidualConfig::default()
        })
        .unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("residual."), "{msg}");
    }
    for window in [1, 2] {
        let e = ResidualEstimator::new(ResidualConfig {
            window,
            fit: WindowFit::Ramp,
            ..ResidualConfig::default()
        })
        .unwrap_err();
        assert!(e.to_string().contains("residual.window"), "{e}");
    }
}

#[test]
fn sample_from_state_needs_the_control_bits() {
    use stance_msgs::{State, state_valid};
    let mut st = State {
        q: [0.1, 0.9, 0.2, 0.3, -0.1],
        qd: [1.0, 0.0, -0.5, 2.0, 0.4],
        ..State::default()
    };
    st.header.origin_ns = 9_000_000_000; // the wall clock: must not be used
    st.header.stamp_ns = 1_500_000_000;
    st.valid = state_valid::FOR_CONTROL & !state_valid::PHASE;
    assert!(ResidualSample::from_state(&st).is_none());
    st.valid = state_valid::FOR_CONTROL;
    let s = ResidualSample::from_state(&st).unwrap();
    assert_eq!((s.t, s.q[2], s.qd[3]), (1.5, 0.2, 2.0));
}
