//! References fitted to Winter's stride table: fit errors recomputed independently,
//! phase-variable geometry and monotonicity on the data, τ̇ and ÿ_d against finite
//! differences along a trajectory.

use proptest::prelude::*;
use stance_gait::data::parse_gait_csv;
use stance_gait::normative::BuildError;
use stance_gait::{
    BuildOptions, DesiredOutput, Domain, Joint, PhaseKind, PhaseVariable, Saturation,
    build_from_gait_csv,
};

const CSV: &str = include_str!("../../../../config/gait/winter_gait_angles.csv");
const LT: f64 = 0.4165;
const LS: f64 = 0.4182;

/// Hip position relative to the ankle by forward kinematics in the sagittal plane
/// (x forward, z up): the thigh hangs from the hip rotated forward by `pitch`, the shank
/// from the knee rotated by `pitch − knee`.
fn hip_minus_ankle_x(pitch: f64, knee: f64) -> f64 {
    let down = |angle: f64, len: f64| (len * angle.sin(), -len * angle.cos());
    let (kx, _) = down(pitch, LT);
    let (sx, _) = down(pitch - knee, LS);
    let ankle_x = kx + sx; // hip at the origin
    -ankle_x
}

/// The thigh offset that levels the foot over mid-stance, from its definition: the foot's
/// angle to the ground is hip + c − knee + ankle, zero on average over 12–40 %.
fn flat_offset(d: &stance_gait::data::GaitData) -> f64 {
    let idx: Vec<usize> = (0..d.percent.len())
        .filter(|&i| d.percent[i] >= 12.0 && d.percent[i] <= 40.0)
        .collect();
    -idx.iter()
        .map(|&i| d.hip[i] - d.knee[i] + d.ankle[i])
        .sum::<f64>()
        / idx.len() as f64
}

/// Winter's samples as q = [0, 0, thigh pitch, knee, ankle], the pitch being the hip angle
/// plus the foot-flat offset (the default fit's).
fn winter() -> (Vec<f64>, Vec<[f64; 5]>) {
    let d = parse_gait_csv(CSV).unwrap();
    let c = flat_offset(&d);
    let q = (0..d.percent.len())
        .map(|i| [0.0, 0.0, d.hip[i] + c, d.knee[i], d.ankle[i]])
        .collect();
    (d.percent, q)
}

#[test]
fn the_thigh_offset_levels_the_foot_through_mid_stance() {
    let d = parse_gait_csv(CSV).unwrap();
    let (_, report) = build_from_gait_csv(CSV, &BuildOptions::default()).unwrap();
    let c = flat_offset(&d);
    assert!((report.thigh_offset - c).abs() < 1e-12);
    // Winter's table: about +4.9°; the foot is then within 2° of level from 12 to 40 %,
    // toe up at heel strike and heel up before toe-off.
    assert!((c.to_degrees() - 4.9).abs() < 0.1, "{}", c.to_degrees());
    let foot = |i: usize| (d.hip[i] + c - d.knee[i] + d.ankle[i]).to_degrees();
    for (i, p) in d.percent.iter().enumerate() {
        if (12.0..=40.0).contains(p) {
            assert!(foot(i).abs() < 2.0, "{p} %: foot at {}°", foot(i));
        }
    }
    assert!(foot(0) > 15.0 && foot(30) < -40.0);
    // An explicit offset is used as given.
    let (_, r0) = build_from_gait_csv(
        CSV,
        &BuildOptions {
            thigh_offset: Some(0.0),
            ..BuildOptions::default()
        },
    )
    .unwrap();
    assert_eq!(r0.thigh_offset, 0.0);
}

fn rows(percent: &[f64], lo: f64, hi: f64) -> Vec<usize> {
    (0..percent.len())
        .filter(|&i| percent[i] >= lo - 1e-9 && percent[i] <= hi + 1e-9)
        .collect()
}

#[test]
fn data_file_matches_the_shared_copy() {
    let d = parse_gait_csv(CSV).unwrap();
    assert_eq!(d.percent.len(), 51);
    // Spot values from the table (degrees): toe-off and peak swing knee flexion.
    assert!((d.knee[30].to_degrees() - 38.74).abs() < 1e-9);
    assert!((d.knee[36].to_degrees() - 64.86).abs() < 1e-9);
    assert!((d.hip[44].to_degrees() - 21.87).abs() < 1e-9);
}

#[test]
fn stance_phase_is_hip_over_ankle_and_strictly_increasing() {
    let (percent, q) = winter();
    let (r, _) = build_from_gait_csv(CSV, &BuildOptions::default()).unwrap();
    let ph = r.stance.phase();
    let idx = rows(&percent, 0.0, 60.0);
    // θ⁺ and θ⁻ are the kinematic hip-over-ankle distances at heel strike and toe-off:
    // hip behind the ankle at heel strike, ahead of it at toe-off.
    let th0 = hip_minus_ankle_x(q[idx[0]][2], q[idx[0]][3]);
    let th1 = hip_minus_ankle_x(q[30][2], q[30][3]);
    assert!(th0 < -0.2 && th1 > 0.25, "{th0} {th1}");
    assert!((ph.theta_start() - th0).abs() < 1e-12 && (ph.theta_end() - th1).abs() < 1e-12);
    let mut last = -1.0;
    for &i in &idx {
        let p = ph.evaluate(&q[i], &[0.0; 5]).unwrap();
        let want = (hip_minus_ankle_x(q[i][2], q[i][3]) - th0) / (th1 - th0);
        assert!((p.tau - want).abs() < 1e-12);
        assert!(p.tau > last, "stance τ not increasing at {} %", percent[i]);
        assert_eq!(p.saturation, Saturation::None);
        last = p.tau;
    }
    assert!(last == 1.0);
}

#[test]
fn swing_phase_rises_from_toe_off_then_saturates_until_heel_strike() {
    let (percent, q) = winter();
    let (r, _) = build_from_gait_csv(CSV, &BuildOptions::default()).unwrap();
    let ph = r.swing.phase();
    assert_eq!(ph.kind(), PhaseKind::ThighAngle);
    let (hip_to, hip_hs) = (q[30][2], q[50][2]);
    let mut last = -1.0;
    let mut saturated_from = None;
    for i in rows(&percent, 60.0, 100.0) {
        let p = ph.evaluate(&q[i], &[0.0; 5]).unwrap();
        let raw = (q[i][2] - hip_to) / (hip_hs - hip_to);
        assert!((p.tau_raw - raw).abs() < 1e-12);
        if p.saturation == Saturation::High || p.tau == 1.0 {
            // Saturated, or exactly at θ⁻ (the 100 % sample itself).
            saturated_from.get_or_insert(percent[i]);
            assert_eq!(p.tau, 1.0);
        } else {
            assert!(
                saturated_from.is_none(),
                "τ left saturation at {} %",
                percent[i]
            );
            assert!(p.tau > last, "swing τ not increasing at {} %", percent[i]);
        }
        assert!(p.tau >= last);
        last = p.tau;
    }
    // The thigh first reaches its heel-strike angle at ~80 % of the stride.
    assert_eq!(saturated_from, Some(80.0));
    assert_eq!(last, 1.0);
}

#[test]
fn fit_reproduces_the_data_within_the_reported_error() {
    let (percent, q) = winter();
    let (r, report) = build_from_gait_csv(CSV, &BuildOptions::default()).unwrap();
    let col = |j: Joint| match j {
        Joint::Knee => 3,
        Joint::Ankle => 4,
    };
    for (domain, lo, hi) in [(Domain::Stance, 0.0, 60.0), (Domain::Swing, 60.0, 72.0)] {
        let dr = r.domain(domain);
        let idx = rows(&percent, lo, hi);
        for o in dr.outputs() {
            let rep = report.get(domain, o.joint).unwrap();
            assert_eq!(rep.samples, idx.len());
            let res: Vec<f64> = idx
                .iter()
                .map(|&i| {
                    let tau = dr.phase().evaluate(&q[i], &[0.0; 5]).unwrap().tau;
                    o.curve.eval(tau).unwrap().value - q[i][col(o.joint)]
                })
                .collect();
            let rms = (res.iter().map(|x| x * x).sum::<f64>() / res.len() as f64).sqrt();
            let max = res.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            assert!((rep.rms - rms).abs() < 1e-12, "{domain} {:?}", o.joint);
            assert!((rep.max_abs - max).abs() < 1e-12, "{domain} {:?}", o.joint);
            // Degree 7 reproduces the table to about a degree.
            assert!(
                max < 1.2f64.to_radians(),
                "{domain} {:?}: {}°",
                o.joint,
                max.to_degrees()
            );
        }
    }
}

#[test]
fn references_meet_at_toe_off_and_heel_strike_and_swing_ends_extended() {
    let (_, q) = winter();
    let (r, report) = build_from_gait_csv(CSV, &BuildOptions::default()).unwrap();
    for k in 0..2 {
        let st = r.stance.outputs()[k].curve;
        let sw = r.swing.outputs()[k].curve;
        let j = 3 + k;
        assert!((st.eval(1.0).unwrap().value - sw.eval(0.0).unwrap().value).abs() < 1e-12);
        assert!((sw.eval(1.0).unwrap().value - st.eval(0.0).unwrap().value).abs() < 1e-12);
        assert!((st.eval(0.0).unwrap().value - q[0][j]).abs() < 1e-12);
        assert!((st.eval(1.0).unwrap().value - q[30][j]).abs() < 1e-12);
        assert!(sw.eval(1.0).unwrap().d1.abs() < 1e-12);
    }
    // Between the knee peak and τ = 1 the swing knee extends without overshoot
    // into hyperextension and without a second flexion bump.
    let knee = r.swing.outputs()[0].curve;
    let mut prev = knee.eval(0.75).unwrap().value;
    for i in 76..=100 {
        let y = knee.eval(i as f64 / 100.0).unwrap().value;
        assert!(
            y <= prev + 1e-12 && y > 0.0,
            "knee at τ={}: {}",
            i,
            y.to_degrees()
        );
        prev = y;
    }
    // The documented limit: along the data the swing knee reference leads by tens of
    // degrees in terminal swing.
    let sw = report.get(Domain::Swing, Joint::Knee).unwrap();
    assert!(sw.replay_max_abs > 30f64.to_radians());
}

#[test]
fn fit_error_decreases_with_degree_and_rejects_impossible_degrees() {
    let err = |deg| {
        let (_, rep) = build_from_gait_csv(
            CSV,
            &BuildOptions {
                degree: deg,
                ..Default::default()
            },
        )
        .unwrap();
        rep.get(Domain::Stance, Joint::Knee).unwrap().rms
    };
    assert!(err(5) > err(7) && err(7) > err(8));
    let e = build_from_gait_csv(
        CSV,
        &BuildOptions {
            degree: 10,
            ..Default::default()
        },
    );
    assert!(
        matches!(
            e,
            Err(BuildError::Fit {
                domain: Domain::Swing,
                ..
            })
        ),
        "{e:?}"
    );
    let e = build_from_gait_csv(
        CSV,
        &BuildOptions {
            toe_off_percent: 61.0,
            ..Default::default()
        },
    );
    assert!(matches!(e, Err(BuildError::MissingSample { .. })));
    // A segment length outside the fit options' rule is refused before any fit, naming
    // the `[gait]` field (the phase variable's own check, a length ≤ 0, is behind it).
    let e = build_from_gait_csv(
        CSV,
        &BuildOptions {
            thigh_length: 0.0,
            ..Default::default()
        },
    );
    assert!(
        matches!(
            e,
            Err(BuildError::Option(stance_gait::FitOptionError {
                field: "thigh_length",
                ..
            }))
        ),
        "{e:?}"
    );
    let e = build_from_gait_csv(
        CSV,
        &BuildOptions {
            degree: 13,
            ..Default::default()
        },
    );
    assert!(
        matches!(e, Err(BuildError::Option(ref o)) if o.field == "degree" && o.limit.hi == 12.0),
        "{e:?}"
    );
}

/// A smooth synthetic walking-like trajectory and its exact derivatives.
fn traj(t: f64) -> ([f64; 5], [f64; 5], [f64; 5]) {
    let w = 2.0 * std::f64::consts::PI;
    let q = [
        0.3 * t,
        0.9,
        0.15 + 0.3 * (w * t).sin(),
        0.6 + 0.5 * (w * t + 1.0).sin(),
        0.1 * (w * t).cos(),
    ];
    let qd = [
        0.3,
        0.0,
        0.3 * w * (w * t).cos(),
        0.5 * w * (w * t + 1.0).cos(),
        -0.1 * w * (w * t).sin(),
    ];
    let qdd = [
        0.0,
        0.0,
        -0.3 * w * w * (w * t).sin(),
        -0.5 * w * w * (w * t + 1.0).sin(),
        -0.1 * w * w * (w * t).cos(),
    ];
    (q, qd, qdd)
}

#[test]
fn tau_rates_match_finite_differences_along_a_trajectory() {
    let (r, _) = build_from_gait_csv(CSV, &BuildOptions::default()).unwrap();
    let stance = *r.stance.phase();
    let swing = *r.swing.phase();
    let wide = PhaseVariable::new(PhaseKind::ThighAngle, -1.0, 1.0).unwrap();
    let h = 1e-5;
    for ph in [stance, swing, wide] {
        for i in 0..200 {
            let t = i as f64 / 200.0;
            let (q, qd, qdd) = traj(t);
            let p = ph.evaluate(&q, &qd).unwrap();
            let tau_at = |s: f64| ph.evaluate(&traj(s).0, &[0.0; 5]).unwrap().tau_raw;
            let fd1 = (tau_at(t + h) - tau_at(t - h)) / (2.0 * h);
            let fd2 = (tau_at(t + h) - 2.0 * tau_at(t) + tau_at(t - h)) / (h * h);
            assert!(
                (p.tau_dot_raw - fd1).abs() < 1e-6 * (1.0 + fd1.abs()),
                "t={t}"
            );
            if p.saturation == Saturation::None {
                assert_eq!(p.tau_dot, p.tau_dot_raw);
                let tau_ddot: f64 =
                    p.dtau_dq.iter().zip(&qdd).map(|(a, b)| a * b).sum::<f64>() + p.tau_ddot_bias;
                assert!(
                    (tau_ddot - fd2).abs() < 1e-3 * (1.0 + fd2.abs()),
                    "t={t}: {tau_ddot} vs {fd2}"
                );
            } else {
                assert_eq!((p.tau_dot, p.tau_ddot_bias), (0.0, 0.0));
            }
        }
    }
}

#[test]
fn desired_output_rates_match_finite_differences() {
    let (r, _) = build_from_gait_csv(CSV, &BuildOptions::default()).unwrap();
    let h = 1e-5;
    let mut checked = 0;
    for dr in [&r.stance, &r.swing] {
        let y_at = |s: f64| {
            let mut out = [DesiredOutput::default(); 2];
            let (q, qd, _) = traj(s);
            let p = dr.evaluate(&q, &qd, &mut out).unwrap();
            (p, out)
        };
        for i in 0..400 {
            let t = i as f64 / 400.0;
            let (p, out) = y_at(t);
            let (pm, om) = y_at(t - h);
            let (pp, op) = y_at(t + h);
            let all_free = [p, pm, pp].iter().all(|x| x.saturation == Saturation::None);
            if !all_free {
                continue;
            }
            let qdd = traj(t).2;
            for k in 0..2 {
                let fd1 = (op[k].y - om[k].y) / (2.0 * h);
                let fd2 = (op[k].y - 2.0 * out[k].y + om[k].y) / (h * h);
                let jq: f64 = p.dtau_dq.iter().zip(&qdd).map(|(a, b)| a * b).sum();
                let ydd = out[k].y_ddot_bias + out[k].dy_dtau * jq;
                assert!((out[k].y_dot - fd1).abs() < 1e-5 * (1.0 + fd1.abs()));
                assert!(
                    (ydd - fd2).abs() < 2e-3 * (1.0 + fd2.abs()),
                    "{ydd} vs {fd2}"
                );
                checked += 1;
            }
        }
    }
    assert!(checked > 200, "only {checked} unsaturated points");
}

proptest! {
    /// τ̇ equals the directional derivative of τ along q̇ (central difference), for random
    /// states and both kinds of phase variable.
    #[test]
    fn tau_dot_is_the_directional_derivative(
        q in prop::array::uniform5(-1.2f64..1.2),
        qd in prop::array::uniform5(-5.0f64..5.0),
        hip_over_ankle in any::<bool>(),
    ) {
        let kind = if hip_over_ankle {
            PhaseKind::HipOverAnkle { thigh_length: LT, shank_length: LS }
        } else {
            PhaseKind::ThighAngle
        };
        let ph = PhaseVariable::new(kind, -3.0, 3.0).unwrap();
        let h = 1e-6;
        let shifted = |sign: f64| {
            let qs: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + sign * h * b).collect();
            ph.evaluate(&qs, &[0.0; 5]).unwrap().tau_raw
        };
        let fd = (shifted(1.0) - shifted(-1.0)) / (2.0 * h);
        let p = ph.evaluate(&q, &qd).unwrap();
        prop_assert!((p.tau_dot_raw - fd).abs() < 1e-7, "{} vs {}", p.tau_dot_raw, fd);
        // The gradient gives the same rate.
        let g: f64 = p.dtau_dq.iter().zip(&qd).map(|(a, b)| a * b).sum();
        prop_assert!((g - p.tau_dot).abs() < 1e-12);
    }
}

/// The terminal clock's fit, against Winter's samples in time: up to the knee peak at the
/// thigh's τ, after it at the clock's τ (linear in the stride from the peak to 100 %). The
/// reference follows the data's knee through terminal swing (the thigh-only fit leads it by
/// ~50°), starts at toe-off with the data's slope, and its knee rate at Winter's cadence
/// stays near the data's (which peaks at ~6 rad/s) rather than twice it.
#[test]
fn the_terminal_clock_fit_follows_the_data_in_time_through_terminal_swing() {
    let (percent, q) = winter();
    let opts = BuildOptions {
        terminal_clock: true,
        ..BuildOptions::default()
    };
    let (r, _) = build_from_gait_csv(CSV, &opts).unwrap();
    let clock = *r.swing.terminal_clock().expect("the clock is on");
    let thigh = *r.swing.phase();
    let at = |p: f64| percent.iter().position(|&x| (x - p).abs() < 1e-9).unwrap();
    let (i_to, i_pk) = (at(60.0), at(72.0));
    // The handover is the knee peak's thigh τ.
    let tau_pk = thigh.evaluate(&q[i_pk], &[0.0; 5]).unwrap().tau;
    assert!((clock.from_tau() - tau_pk).abs() < 1e-12);
    let tau_of = |i: usize| {
        if i <= i_pk {
            thigh.evaluate(&q[i], &[0.0; 5]).unwrap().tau
        } else {
            tau_pk + (1.0 - tau_pk) * (percent[i] - 72.0) / 28.0
        }
    };
    let knee = r.swing.outputs()[0].curve;
    for i in i_to..=at(94.0) {
        let err = knee.eval(tau_of(i)).unwrap().value - q[i][3];
        assert!(
            err.abs() < 2f64.to_radians(),
            "{} %: {:.2}°",
            percent[i],
            err.to_degrees()
        );
    }
    // Ends at the heel-strike posture, flat, never below it by more than 0.5°.
    let end = knee.eval(1.0).unwrap();
    assert!((end.value - q[0][3]).abs() < 1e-12 && end.d1.abs() < 1e-12);
    for k in 0..=100 {
        let y = knee
            .eval(tau_pk + (1.0 - tau_pk) * k as f64 / 100.0)
            .unwrap()
            .value;
        assert!(y > q[0][3] - 0.5f64.to_radians(), "{}", y.to_degrees());
    }
    // Knee rate on the clock at Winter's cadence (stride 1.2 s: the clock part lasts
    // 28 % of it): dy/dτ · (1 − τ_pk)/T, against the data's central differences.
    let t_clock = 0.28 * 1.2;
    let rate = |tau: f64| knee.eval(tau).unwrap().d1 * (1.0 - tau_pk) / t_clock;
    let peak_ref = (0..=100)
        .map(|k| rate(tau_pk + (1.0 - tau_pk) * k as f64 / 100.0).abs())
        .fold(0.0, f64::max);
    let peak_data = (i_pk + 1..at(98.0))
        .map(|i| ((q[i + 1][3] - q[i - 1][3]) / (0.04 * 1.2)).abs())
        .fold(0.0, f64::max);
    assert!(
        (peak_ref - peak_data).abs() < 0.15 * peak_data,
        "reference {peak_ref:.2} rad/s, data {peak_data:.2} rad/s"
    );
    // Starts at toe-off with the data's slope in τ (free, it came out 45 times steeper).
    let start = knee.eval(0.0).unwrap();
    let data_slope = (q[i_to + 1][3] - q[i_to][3]) / (tau_of(i_to + 1) - tau_of(i_to));
    assert!((start.value - q[i_to][3]).abs() < 1e-12);
    assert!((start.d1 - data_slope).abs() < 1e-9 * data_slope.abs().max(1.0));
    // The default is the thigh-only phase, without a clock.
    let (plain, _) = build_from_gait_csv(CSV, &BuildOptions::default()).unwrap();
    assert!(plain.swing.terminal_clock().is_none());
}
