//! The control law's answers to bad input, and its allocation-free cycle.

use stance_control::law::{ControlLaw, LawConfig};
use stance_gait::{BuildOptions, build_from_gait_csv};
use stance_model::Model;
use stance_msgs::{
    CommandMode, ControllerKind, Domain, Force, ForceSource, QpStatus, State, state_valid,
};
use stance_testkit::allocations_in;

const URDF: &str = include_str!("../../../../config/model/prosthesis.urdf");
const GAIT: &str = include_str!("../../../../config/gait/winter_gait_angles.csv");

fn law(kind: ControllerKind) -> (Model<5>, ControlLaw) {
    law_solved_by(kind, stance_control::idclf::QpMethod::default())
}

fn law_solved_by(
    kind: ControllerKind,
    method: stance_control::idclf::QpMethod,
) -> (Model<5>, ControlLaw) {
    let model = Model::<5>::from_urdf_str(URDF).unwrap();
    let (reference, _) = build_from_gait_csv(GAIT, &BuildOptions::default()).unwrap();
    let mut cfg = LawConfig {
        kind,
        qp_after_cycles: 0,
        ..LawConfig::default()
    };
    // No wall-clock limit in tests: the outcome must not depend on the machine's load.
    cfg.idclf.settings = stance_qp::QpSettings::Tuned {
        max_iter: 50,
        time_limit_s: f64::INFINITY,
    };
    cfg.idclf.method = method;
    let law = ControlLaw::new(&model, reference, cfg).unwrap();
    (model, law)
}

/// Mid-stance: foot flat under the hip, joints near the reference, loaded.
fn stance_state(seq: u64) -> State {
    let mut s = State {
        q: [0.0, 0.86, 0.05, 0.15, 0.05],
        qd: [0.9, 0.0, -0.5, 0.2, 0.3],
        tau: 0.5,
        domain: Domain::Stance.to_raw(),
        domain_cycles: 100,
        valid: state_valid::FOR_CONTROL,
        ..State::default()
    };
    s.header.seq = seq;
    s
}

fn force(seq: u64, f: [f64; 5]) -> Force {
    let mut out = Force {
        joint_force: f,
        source: ForceSource::Estimated.to_raw(),
        valid: 1,
        ..Force::default()
    };
    out.header.seq = seq;
    out
}

#[test]
fn a_valid_stance_state_runs_the_qp_with_the_force_term() {
    let (model, mut law) = law(ControllerKind::IdClfQpEstimated);
    let (cmd, diag) = law.step(
        &model,
        &stance_state(1),
        Some(&force(1, [0.0, -400.0, 5.0, 0.0, 0.0])),
    );
    assert_eq!(cmd.mode(), Some(CommandMode::Torque));
    assert_eq!(diag.qp_status, QpStatus::Solved.to_raw(), "{diag:?}");
    assert_eq!(diag.force_source, ForceSource::Estimated.to_raw());
    assert_eq!(diag.fallback, 0);
    assert!(cmd.is_finite());
    // The constraint force the QP assumed is passed on for the next residual estimate.
    assert!(cmd.constraint_force.iter().any(|v| v.abs() > 1.0));
}

#[test]
fn non_finite_or_invalid_states_give_the_safe_command() {
    for kind in [ControllerKind::Pd, ControllerKind::IdClfQpEstimated] {
        let (model, mut law) = law(kind);
        let mut bad = stance_state(1);
        bad.q[3] = f64::NAN;
        let (cmd, diag) = law.step(&model, &bad, None);
        assert_eq!(cmd.mode(), Some(CommandMode::Damping), "{kind}");
        assert!(cmd.is_finite() && cmd.torque == [0.0; 2]);
        assert_eq!(
            (diag.fallback, diag.qp_status),
            (1, QpStatus::InvalidInput.to_raw())
        );
        let mut invalid = stance_state(2);
        invalid.valid &= !state_valid::JOINTS;
        assert_eq!(
            law.step(&model, &invalid, None).0.mode(),
            Some(CommandMode::Damping)
        );
        let mut unknown = stance_state(3);
        unknown.domain = Domain::Unknown.to_raw();
        assert_eq!(
            law.step(&model, &unknown, None).0.mode(),
            Some(CommandMode::Damping)
        );
        // A ground angle fusion cannot publish (its tilt is bounded by ±0.5 rad).
        for ground in [f64::NAN, f64::INFINITY, 0.6, -3.0] {
            let mut forged = stance_state(4);
            forged.ground_angle = ground;
            assert_eq!(
                law.step(&model, &forged, None).0.mode(),
                Some(CommandMode::Damping),
                "{kind} ground angle {ground}"
            );
        }
        // A NaN where no output reads it (the ankle's rate, the base), with every bit set:
        // fusion never publishes one, so the state is broken or forged; it used to reach the
        // QP, fail there and be answered with the held torque.
        for i in [0, 4] {
            let mut forged = stance_state(5);
            forged.qd[i] = f64::NAN;
            let (cmd, diag) = law.step(&model, &forged, None);
            assert_eq!(cmd.mode(), Some(CommandMode::Damping), "{kind} q̇[{i}] NaN");
            assert_eq!(
                diag.safe_reason,
                stance_msgs::SafeReason::StateInvalid.to_raw()
            );
        }
        assert_eq!(law.counters().rejected_states, 9);
    }
}

#[test]
fn a_missing_or_non_finite_force_runs_without_the_term_and_says_so() {
    let (model, mut law) = law(ControllerKind::IdClfQpEstimated);
    let (cmd, diag) = law.step(&model, &stance_state(1), Some(&force(1, [f64::NAN; 5])));
    assert!(cmd.is_finite());
    assert_eq!(cmd.mode(), Some(CommandMode::Torque));
    assert_eq!(diag.force_source, ForceSource::None.to_raw());
    let mut wrong_source = force(2, [0.0; 5]);
    wrong_source.source = ForceSource::Sensed.to_raw();
    let (_, diag) = law.step(&model, &stance_state(2), Some(&wrong_source));
    assert_eq!(diag.force_source, ForceSource::None.to_raw());
    assert_eq!(law.counters().force_missing, 2);
}

/// `fallback = "hold"` holds the last torque for one cycle: a QP that keeps failing gets
/// the PD from the second cycle, not the same torque through the rest of the stance.
#[test]
fn the_held_fallback_holds_one_cycle_then_gives_the_pd() {
    let model = Model::<5>::from_urdf_str(URDF).unwrap();
    let (reference, _) = build_from_gait_csv(GAIT, &BuildOptions::default()).unwrap();
    let cfg = LawConfig {
        kind: ControllerKind::IdClfQpEstimated,
        qp_after_cycles: 0,
        fallback: stance_control::law::Fallback::Hold,
        ..LawConfig::default()
    };
    let mut law = ControlLaw::new(&model, reference, cfg).unwrap();
    let (good, _) = law.step(&model, &stance_state(1), Some(&force(1, [0.0; 5])));
    assert_eq!(good.controller, ControllerKind::IdClfQpEstimated.to_raw());
    let failing = |seq: u64| {
        let mut s = stance_state(seq);
        s.valid &= !state_valid::BASE_POSITION;
        s
    };
    let (held, _) = law.step(&model, &failing(2), None);
    assert_eq!(held.torque, good.torque, "held for one cycle");
    // The PD of the stance gains on the outputs the diagnostics report.
    for seq in 3..6 {
        let (cmd, diag) = law.step(&model, &failing(seq), None);
        let want: [f64; 2] = core::array::from_fn(|i| {
            (-cfg.stance_pd.kp[i] * diag.y[i] - cfg.stance_pd.kd[i] * diag.y_dot[i])
                .clamp(-cfg.idclf.torque_limit[i], cfg.idclf.torque_limit[i])
        });
        assert_eq!(cmd.torque, want, "cycle {seq}: the PD, not the held torque");
        assert_eq!(diag.fallback, 1);
    }
    // A good cycle between failures arms the hold again.
    let (good, _) = law.step(&model, &stance_state(6), Some(&force(6, [0.0; 5])));
    let (held, _) = law.step(&model, &failing(7), None);
    assert_eq!(held.torque, good.torque);
}

#[test]
fn without_the_base_the_qp_falls_back_to_pd() {
    let (model, mut law) = law(ControllerKind::IdClfQpEstimated);
    let mut s = stance_state(1);
    s.valid &= !state_valid::BASE_POSITION;
    let (cmd, diag) = law.step(&model, &s, None);
    assert_eq!(cmd.mode(), Some(CommandMode::Torque));
    assert_eq!(cmd.controller, ControllerKind::Fallback.to_raw());
    assert_eq!(diag.fallback, 1);
}

#[test]
fn the_cycle_allocates_nothing_and_clarabel_its_one_allocation_per_solve() {
    // The shipped solver (the condensed problem's active set) allocates nothing.
    use stance_control::idclf::QpMethod;
    let (model, mut qp) = law_solved_by(ControllerKind::IdClfQpEstimated, QpMethod::ActiveSet);
    let f = force(0, [0.0, -300.0, 2.0, 0.0, 0.0]);
    for k in 0..5 {
        let (_, d) = qp.step(&model, &stance_state(k), Some(&f));
        assert_eq!(d.fallback, 0, "warm-up {k}: {d:?}");
    }
    let n = allocations_in(|| {
        for k in 5..105 {
            let (_, d) = qp.step(&model, &stance_state(k), Some(&f));
            assert_eq!(d.fallback, 0, "cycle {k}: {d:?}");
        }
    });
    assert_eq!(n, 0, "QP cycle allocated (active-set solver)");
    assert_eq!(
        qp.qp().map(|q| q.active_set_fallbacks()),
        Some(0),
        "every cycle was the active-set solver's"
    );

    // Clarabel (the reference and the fallback): one allocation per solve, none more.
    // Each law's frame handles belong to the model it was built with.
    let (pd_model, mut pd) = law(ControllerKind::Pd);
    let (model, mut qp) = law_solved_by(ControllerKind::IdClfQpEstimated, QpMethod::Clarabel);
    let f = force(0, [0.0, -300.0, 2.0, 0.0, 0.0]);
    // Warm-up.
    for k in 0..5 {
        pd.step(&pd_model, &stance_state(k), None);
        let (_, d) = qp.step(&model, &stance_state(k), Some(&f));
        assert_eq!(d.fallback, 0, "warm-up {k}: {d:?}");
    }
    let n = allocations_in(|| {
        for k in 5..105 {
            pd.step(&pd_model, &stance_state(k), None);
        }
    });
    assert_eq!(n, 0, "PD cycle allocated");
    let n = allocations_in(|| {
        for k in 5..105 {
            let (_, d) = qp.step(&model, &stance_state(k), Some(&f));
            assert_eq!(d.fallback, 0, "cycle {k}: {d:?}");
        }
    });
    // shared/qp/tests/it/no_alloc.rs pins Clarabel 0.11 at exactly one allocation per solve
    // (its timers); the law adds none.
    assert_eq!(
        n, 100,
        "QP cycle allocations beyond Clarabel's one per solve"
    );
}

/// The stance phase is measured in the frame of the ground under the foot: a leg pitched
/// p on ground standing at ψ (soft ground under a loaded heel) is as far through its stance
/// as a leg pitched p − ψ on level ground — the same τ and the same desired joint angles
/// (the reference's, independently evaluated at the level-ground state) — while in swing
/// the ground angle plays no part.
#[test]
fn the_stance_phase_is_measured_against_the_ground_under_the_foot() {
    let (model, mut law) = law(ControllerKind::Pd);
    let psi = 0.02;
    let mut tilted = stance_state(1);
    tilted.q[2] += psi;
    tilted.ground_angle = psi;
    let level = stance_state(2);
    let (_, d_tilted) = law.step(&model, &tilted, None);
    let (_, d_level) = law.step(&model, &level, None);
    let (reference, _) = build_from_gait_csv(GAIT, &BuildOptions::default()).unwrap();
    let mut want = [stance_gait::DesiredOutput::default(); 2];
    let phase = reference
        .stance
        .evaluate(&level.q, &level.qd, &mut want)
        .unwrap();
    for d in [&d_tilted, &d_level] {
        assert!(
            (d.tau - phase.tau).abs() < 1e-12,
            "τ {} vs {}",
            d.tau,
            phase.tau
        );
        assert!((d.desired[0] - want[0].y).abs() < 1e-12);
        assert!((d.desired[1] - want[1].y).abs() < 1e-12);
    }
    // Without the ground angle the tilted leg is further on.
    let mut world = tilted;
    world.ground_angle = 0.0;
    world.header.seq = 3;
    assert!(law.step(&model, &world, None).1.tau != phase.tau);
    // Swing: the thigh's angle to the vertical, whatever the ground did.
    let mut swing = tilted;
    swing.domain = Domain::Swing.to_raw();
    swing.header.seq = 4;
    let mut swing_level = swing;
    swing_level.ground_angle = 0.0;
    swing_level.header.seq = 5;
    let a = law.step(&model, &swing, None).1;
    let b = law.step(&model, &swing_level, None).1;
    assert_eq!((a.tau, a.desired), (b.tau, b.desired));
}

/// With the experimental terminal clock ([gait] terminal_clock), the swing law tracks the
/// thigh's phase until the knee's peak and then the clock: τ grows linearly with the state's
/// stamp whatever the thigh does, at the rate the rhythm of the last stride leaves (heel
/// strikes 1.2 s apart), and the desired angles are the reference's at that τ.
#[test]
fn in_swing_the_terminal_clock_takes_over_from_the_thigh_at_the_knee_peak() {
    let model = Model::<5>::from_urdf_str(URDF).unwrap();
    let opts = BuildOptions {
        terminal_clock: true,
        ..BuildOptions::default()
    };
    let (reference, _) = build_from_gait_csv(GAIT, &opts).unwrap();
    let clock = *reference.swing.terminal_clock().unwrap();
    let thigh = *reference.swing.phase();
    let cfg = LawConfig {
        kind: ControllerKind::Pd,
        ..LawConfig::default()
    };
    let mut law = ControlLaw::new(&model, reference.clone(), cfg).unwrap();
    let at = |t_s: f64, seq: u64, domain: Domain, cycles: u32, pitch: f64| {
        let mut s = stance_state(seq);
        s.header.stamp_ns = (t_s * 1e9).round() as u64;
        s.domain = domain.to_raw();
        s.domain_cycles = cycles;
        s.q[2] = pitch;
        s.qd[2] = 2.0;
        s
    };
    let pitch_at = |tau: f64| thigh.theta_start() + tau * (thigh.theta_end() - thigh.theta_start());
    // Heel strikes at 10.0 and 11.2 s, a swing between; toe-off at 11.9 s.
    law.step(&model, &at(10.0, 1, Domain::Stance, 0, 0.4), None);
    law.step(&model, &at(10.7, 2, Domain::Swing, 0, pitch_at(0.1)), None);
    law.step(&model, &at(11.2, 3, Domain::Stance, 0, 0.4), None);
    let early = law
        .step(&model, &at(11.9, 4, Domain::Swing, 0, pitch_at(0.3)), None)
        .1;
    assert!(
        (early.tau - 0.3).abs() < 1e-12,
        "the thigh's τ: {}",
        early.tau
    );
    let tau_h = clock.from_tau() + 0.01;
    let h = law
        .step(
            &model,
            &at(12.0, 5, Domain::Swing, 100, pitch_at(tau_h)),
            None,
        )
        .1;
    assert!((h.tau - tau_h).abs() < 1e-12);
    // T = 11.2 + 1.2 − 12.0 = 0.4 s. 0.1 s later, with the thigh saturated far beyond its
    // end, τ is a quarter of the way from τ_h to 1.
    let later = law
        .step(&model, &at(12.1, 6, Domain::Swing, 200, 0.9), None)
        .1;
    let want_tau = tau_h + (1.0 - tau_h) * 0.25;
    assert!(
        (later.tau - want_tau).abs() < 1e-9,
        "{} vs {want_tau}",
        later.tau
    );
    let phase = stance_gait::Phase {
        tau: want_tau,
        tau_raw: want_tau,
        tau_dot: (1.0 - tau_h) / 0.4,
        ..stance_gait::Phase::default()
    };
    let mut want = [stance_gait::DesiredOutput::default(); 2];
    reference.swing.evaluate_at(&phase, &mut want).unwrap();
    assert!((later.desired[0] - want[0].y).abs() < 1e-12);
    assert!((later.desired_dot[0] - want[0].y_dot).abs() < 1e-9);
    // A new swing (the fused domain's cycle count starts over) starts on the thigh again.
    let fresh = law
        .step(&model, &at(13.0, 7, Domain::Swing, 0, pitch_at(0.2)), None)
        .1;
    assert!((fresh.tau - 0.2).abs() < 1e-12);
}

/// A swing phase that jumps to its end (the thigh thrown forward, or a forged pitch) moves
/// the desired knee angle the swing PD tracks by at most v_max·dt per cycle: the torque is
/// that of tracking the landing follower (computed here from the rule of
/// `stance_control::swing_landing`), not of the reference's jump to full extension. With
/// the landing off, the same states ask for the reference's full jump.
#[test]
fn in_swing_the_knee_lands_at_a_bounded_rate_whatever_the_phase_does() {
    let model = Model::<5>::from_urdf_str(URDF).unwrap();
    let (reference, _) = build_from_gait_csv(GAIT, &BuildOptions::default()).unwrap();
    let thigh = *reference.swing.phase();
    let pitch_at = |tau: f64| thigh.theta_start() + tau * (thigh.theta_end() - thigh.theta_start());
    let cfg = LawConfig {
        kind: ControllerKind::Pd,
        ..LawConfig::default()
    };
    let landing = cfg.swing_landing.expect("the landing is on by default");
    let (kp, kd) = (cfg.swing_pd.kp[0], cfg.swing_pd.kd[0]);
    let limit = cfg.idclf.torque_limit[0];
    let swing = |seq: u64, cycles: u32, pitch: f64, knee: f64| {
        let mut s = stance_state(seq);
        s.header.stamp_ns = 5_000_000_000 + seq * 1_000_000;
        s.domain = Domain::Swing.to_raw();
        s.domain_cycles = cycles;
        s.q[2] = pitch;
        s.qd[2] = 0.0;
        s.q[3] = knee;
        s.qd[3] = 0.0;
        s
    };
    let off = LawConfig {
        swing_landing: None,
        ..cfg
    };
    for law_cfg in [cfg, off] {
        let on = law_cfg.swing_landing.is_some();
        // Mid-swing (τ = 0.5), the knee on its reference (read from a first law).
        let mut probe = ControlLaw::new(&model, reference.clone(), law_cfg).unwrap();
        let knee = probe
            .step(&model, &swing(1, 1, pitch_at(0.5), 0.0), None)
            .1
            .desired[0];
        let mut law = ControlLaw::new(&model, reference.clone(), law_cfg).unwrap();
        let (c0, _) = law.step(&model, &swing(1, 1, pitch_at(0.5), knee), None);
        assert!(
            c0.torque[0].abs() < 1e-9,
            "on the reference: {:?}",
            c0.torque
        );
        // Then the thigh is at its end and beyond: τ = 1, the reference at the heel-strike
        // posture, far below the knee.
        let mut r = knee;
        for k in 2..12u64 {
            let (c, d) = law.step(&model, &swing(k, k as u32, pitch_at(1.2), knee), None);
            assert_eq!(d.tau, 1.0);
            let want = if on {
                // The rule: at v_max, or at the braking bound towards the end posture (the
                // reference at τ = 1), whichever is slower; not binding this far up.
                let end = d.desired[0];
                let rate = (-(2.0 * landing.max_deceleration * (r - end)).sqrt())
                    .max(-landing.max_extension_rate);
                r += rate * 0.001;
                -kp * (knee - r) + kd * rate
            } else {
                -kp * (knee - d.desired[0]) + kd * d.desired_dot[0]
            };
            assert!(
                (c.torque[0] - want.clamp(-limit, limit)).abs() < 1e-6,
                "landing {on}, cycle {k}: {} N·m, want {want}",
                c.torque[0]
            );
            if on {
                let v = landing.max_extension_rate;
                assert!(c.torque[0].abs() <= kp * v * 0.001 * (k - 1) as f64 + kd * v + 1e-9);
            } else {
                assert_eq!(
                    c.torque[0], -limit,
                    "the reference's jump, at the torque limit"
                );
            }
        }
    }
}

/// With the knee as the only stance output the ankle torque is the ankle PD's, a known input
/// of the QP's dynamics. The drive gets it clamped to the ankle's limit, so the QP must plan
/// the knee for the clamped torque: however far past the limit the PD asks, the knee command
/// is the same.
#[test]
fn the_knee_only_qp_plans_for_the_ankle_torque_the_drive_gets() {
    let (a, fa, limit) = knee_only_torque_with_ankle_kp(5.0e3);
    let (b, fb, _) = knee_only_torque_with_ankle_kp(1.0e4);
    assert_eq!(a[1].abs(), limit, "the ankle PD asks past its limit: {a:?}");
    assert_eq!(a[1], b[1]);
    // Planned for the unclamped PD torque, the constraint force came out 22.6 kN against
    // 68.4 kN on the first row with K_p 1e5 and 3e5 (2026-12-24); with these, the largest
    // [controller.stance_pd] allows, 0.78 kN against 1.93 kN; the knee sat at its own
    // limit in both.
    for (x, y) in a.iter().chain(&fa).zip(b.iter().chain(&fb)) {
        assert!(
            (x - y).abs() <= 1e-6 * (1.0 + x.abs()),
            "torque {a:?} vs {b:?}, constraint force {fa:?} vs {fb:?}: the QP planned for an ankle torque the drive never gets"
        );
    }
}

/// One mid-stance cycle of the knee-only exact-force QP with the stance ankle PD's K_p set
/// to `ankle_kp`: the commanded torques, the constraint force the QP assumed (passed on to
/// the next residual estimate) and the ankle's limit.
fn knee_only_torque_with_ankle_kp(ankle_kp: f64) -> ([f64; 2], [f64; 5], f64) {
    let model = Model::<5>::from_urdf_str(URDF).unwrap();
    let (reference, _) = build_from_gait_csv(GAIT, &BuildOptions::default()).unwrap();
    let mut cfg = LawConfig {
        kind: ControllerKind::IdClfQpExact,
        qp_after_cycles: 0,
        ..LawConfig::default()
    };
    cfg.idclf.outputs = stance_control::idclf::StanceOutputs::Knee;
    cfg.stance_pd.kp[1] = ankle_kp;
    let limit = cfg.idclf.torque_limit[1];
    let mut law = ControlLaw::new(&model, reference, cfg).unwrap();
    let mut f = force(1, [0.0, -400.0, 5.0, 0.0, 0.0]);
    f.source = ForceSource::Exact.to_raw();
    let (cmd, diag) = law.step(&model, &stance_state(1), Some(&f));
    assert_eq!(diag.qp_status, QpStatus::Solved.to_raw(), "{diag:?}");
    (cmd.torque, cmd.constraint_force, limit)
}

/// A law built in code is held to the rules a file is held to (`stance_control::limits`):
/// ε = 2 passed the QP's old "positive" check and broke the RES-CLF's ε ∈ (0, 1]; a stance
/// K_p past its limit passed "finite and ≥ 0". Both are refused, naming the field.
#[test]
fn a_law_built_in_code_is_held_to_the_files_limits() {
    let model = Model::<5>::from_urdf_str(URDF).unwrap();
    let (reference, _) = build_from_gait_csv(GAIT, &BuildOptions::default()).unwrap();
    let build = |cfg: LawConfig| match ControlLaw::new(&model, reference.clone(), cfg) {
        Ok(_) => None,
        Err(e) => Some(e.to_string()),
    };
    let mut cfg = LawConfig::default();
    cfg.idclf.epsilon = 2.0;
    let e = build(cfg).expect("ε = 2 refused");
    assert!(e.contains("controller.qp.epsilon = 2"), "{e}");
    let mut cfg = LawConfig::default();
    cfg.stance_pd.kp[0] = 2e4;
    let e = build(cfg).expect("K_p 2e4 refused");
    assert!(e.contains("controller.stance_pd.kp = 20000"), "{e}");
    let mut cfg = LawConfig::default();
    cfg.safe_damping[1] = f64::NAN;
    let e = build(cfg).expect("NaN damping refused");
    assert!(e.contains("controller.safe_damping = NaN"), "{e}");
    assert!(build(LawConfig::default()).is_none());
}
