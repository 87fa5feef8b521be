//! Unit tests of the truth metrics (beside the module: kept out of mod.rs, which had grown past
//! 600 lines).

use super::*;

pub(super) fn truth(seq: u64, domain: Domain, qd_ankle: f64, torque: [f64; 2]) -> SimTruth {
    let mut t = SimTruth {
        domain: domain.to_raw(),
        applied_torque: torque,
        ..SimTruth::default()
    };
    t.header.seq = seq;
    t.header.stamp_ns = seq * 1_000_000;
    t.qd[4] = qd_ankle;
    t.q[3] = 0.1;
    t
}

#[test]
fn heel_strikes_stance_share_and_limits_from_the_truth() {
    let settings = WalkSettings {
        cadence_spm: Some(120.0),
        ..WalkSettings::default()
    };
    let mut m = TruthMetrics::new(settings, 0);
    // swing ×2, stance ×3, swing, stance ×4: two heel strikes, 7 of 10 in stance.
    let doms = [2, 2, 1, 1, 1, 2, 1, 1, 1, 1];
    for (k, d) in doms.iter().enumerate() {
        let domain = Domain::from_raw(*d).unwrap();
        let torque = if k == 3 { [80.0, 0.0] } else { [10.0, -20.0] };
        m.push_truth(&truth(k as u64, domain, 0.0, torque));
    }
    let s = m.summary();
    assert_eq!(s.heel_strikes, 2);
    assert!((s.stance_share - 0.7).abs() < 1e-12);
    assert_eq!(s.torque_at_limit, 1);
    // 10 ms at 120 steps/min: one stride per second, 0.01 expected.
    assert!((s.expected_heel_strikes.unwrap() - 0.01).abs() < 1e-12);
    // Torque steps within stance only: 2→3 (+70, +20), 3→4 (−70, −20), then 6→7, 7→8,
    // 8→9 (0, 0); none across swing.
    let rms = s.stance_torque_step_rms;
    assert!(
        (rms[0] - (2.0 * 4900.0 / 5.0f64).sqrt()).abs() < 1e-9,
        "{rms:?}"
    );
    assert!(
        (rms[1] - (2.0 * 400.0 / 5.0f64).sqrt()).abs() < 1e-9,
        "{rms:?}"
    );
}

/// State and diagnostics pair with the truth of their cycle whichever arrives first.
#[test]
fn fused_errors_and_true_tracking_pair_by_seq_in_any_order() {
    let mut m = TruthMetrics::new(WalkSettings::default(), 0);
    for k in 0..4u64 {
        let t = truth(k, Domain::Stance, 1.0, [0.0; 2]);
        let mut s = State {
            valid: state_valid::JOINTS | state_valid::PITCH,
            ..State::default()
        };
        s.header.seq = k;
        s.header.stamp_ns = k * 1_000_000;
        s.qd[4] = 1.5; // 0.5 rad/s too fast
        s.q[2] = 0.02; // 0.02 rad pitch error
        let d = ControllerDiag {
            header: s.header,
            desired: [0.0, 0.0], // true knee 0.1 rad off
            ..ControllerDiag::default()
        };
        if k % 2 == 0 {
            m.push_truth(&t);
            m.push_state(&s);
            m.push_diag(&d);
        } else {
            m.push_state(&s);
            m.push_diag(&d);
            m.push_truth(&t);
        }
    }
    let s = m.summary();
    assert_eq!(s.fused_cycles, 4);
    assert!((s.fused_velocity_rms[1] - 0.5).abs() < 1e-12);
    assert!((s.fused_pitch_max - 0.02).abs() < 1e-12);
    assert_eq!(s.stance.cycles, 4);
    assert!((s.stance.knee_rms - 0.1).abs() < 1e-12);
}

/// Over the emulated bus the plant's steps between two of can-io's cycles repeat the
/// cycle's number: only the first truth of a seq is paired, whichever topic came first.
#[test]
fn a_repeated_truth_seq_is_paired_once_with_its_first_sample() {
    let mut m = TruthMetrics::new(WalkSettings::default(), 0);
    for k in 0..4u64 {
        let mut s = State {
            valid: state_valid::JOINTS | state_valid::PITCH,
            ..State::default()
        };
        s.header.seq = k;
        s.header.stamp_ns = k * 1_000_000;
        s.qd[4] = 1.0; // equal to the first truth's
        let first = truth(k, Domain::Stance, 1.0, [0.0; 2]);
        // Later steps under the same number: 3 rad/s, pitch 0.5 rad off.
        let mut later = truth(k, Domain::Stance, 4.0, [0.0; 2]);
        later.q[2] = 0.5;
        if k % 2 == 0 {
            m.push_state(&s);
            m.push_truth(&first);
            m.push_truth(&later);
            m.push_truth(&later);
        } else {
            m.push_truth(&first);
            m.push_truth(&later);
            m.push_state(&s);
            m.push_truth(&later);
        }
    }
    let s = m.summary();
    assert_eq!(s.fused_cycles, 4);
    assert!(
        s.fused_velocity_rms[1].abs() < 1e-12,
        "{:?}",
        s.fused_velocity_rms
    );
    assert!(s.fused_pitch_max.abs() < 1e-12, "{}", s.fused_pitch_max);
}

/// Fig. 7.3b: the QP's J_cᵀλ + F against the truth's contact + interaction force, in
/// true stance only, only where the QP ran (not NaN). An estimate off by a constant c
/// has RMSE c and R² = 1 − c² / var(truth).
#[test]
fn the_external_force_pairs_in_true_stance_where_the_qp_ran() {
    let mut m = TruthMetrics::new(WalkSettings::default(), 0);
    let n = 200u64;
    for k in 0..n {
        let stance = k % 4 != 3;
        let mut t = truth(
            k,
            if stance {
                Domain::Stance
            } else {
                Domain::Swing
            },
            0.0,
            [0.0; 2],
        );
        let z = 600.0 + 100.0 * (k as f64 * 0.1).sin();
        t.contact_joint[1] = z - 50.0;
        t.interaction_joint[1] = 50.0;
        let mut d = ControllerDiag {
            header: t.header,
            external_force: [f64::NAN; N_DOF],
            ..ControllerDiag::default()
        };
        if k % 8 != 0 {
            // The QP ran: z off by 10 N; in swing it would be far off (never counted).
            d.external_force = [0.0; N_DOF];
            d.external_force[1] = if stance { z + 10.0 } else { -1e4 };
        }
        m.push_diag(&d);
        m.push_truth(&t);
    }
    let f = m.summary().stance_external_force;
    // Stance cycles (3 of 4) minus those without a QP (k % 8 == 0, all in stance).
    let expected = (0..n).filter(|k| k % 4 != 3 && k % 8 != 0).count() as u64;
    assert_eq!(f.samples, expected);
    assert!((f.rmse[1] - 10.0).abs() < 1e-9, "{}", f.rmse[1]);
    let zs: Vec<f64> = (0..n)
        .filter(|k| k % 4 != 3 && k % 8 != 0)
        .map(|k| 600.0 + 100.0 * (k as f64 * 0.1).sin())
        .collect();
    let mean = zs.iter().sum::<f64>() / zs.len() as f64;
    let var = zs.iter().map(|z| (z - mean).powi(2)).sum::<f64>() / zs.len() as f64;
    assert!((f.r2[1] - (1.0 - 100.0 / var)).abs() < 1e-9, "{}", f.r2[1]);
    // The x row: truth and estimate both 0: constant truth, R² undefined.
    assert!(f.r2[0].is_nan());
}

#[test]
fn the_knee_past_full_extension_is_counted_once_per_cycle_after_the_warm_up() {
    // 2 ms of warm-up: the entry at cycle 1 is left out; then in at cycle 4 (−4 rad/s),
    // out at 6; the repeated truth of cycle 5 (emulated bus) is not a second cycle.
    let mut m = TruthMetrics::new(WalkSettings::default(), 2_000_000);
    for (k, q, qd) in [
        (0, 0.05, -1.0),
        (1, -0.01, -2.0),
        (2, 0.02, 1.0),
        (3, 0.01, -3.0),
        (4, -0.003, -4.0),
        (5, -0.008, -1.0),
        (5, -0.008, -1.0),
        (6, 0.004, 0.5),
    ] {
        let mut t = truth(k, Domain::Swing, 0.0, [0.0; 2]);
        t.q[3] = q;
        t.qd[3] = qd;
        m.push_truth(&t);
    }
    let h = m.summary().knee_past_extension;
    assert_eq!(h.entries, 1);
    assert_eq!(h.cycles, 2);
    assert_eq!(h.peak_entry_speed, 4.0);
    assert!((h.deepest - 0.008).abs() < 1e-15);
}
