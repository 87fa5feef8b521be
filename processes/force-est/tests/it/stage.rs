//! The force-est stage per source: which cycle an estimate refers to, the truth beside it,
//! and `valid = 0` with a count (never a guessed or non-finite number) on missing, stale or
//! corrupted input.

use crate::common;

use common::*;
use stance_msgs::{ForceSource, Role, state_valid};

#[test]
fn estimated_needs_the_command_of_the_previous_cycle() {
    let mut s = stage(ForceSource::Estimated, true);
    // k = 0: nothing to difference yet.
    let f = s.step(&state(0), 1);
    assert_eq!((f.valid, f.estimate_seq), (0, 0));
    s.on_command(&command(0, [1.0, 2.0]));
    let f = s.step(&state(1), 2);
    assert_eq!((f.valid, f.estimate_seq, f.window), (1, 0, 1));
    assert_eq!(f.source(), Some(ForceSource::Estimated));
    assert_eq!(
        (
            f.header.seq,
            f.header.origin_ns,
            f.header.stamp_ns,
            f.header.publish_ns
        ),
        (1, 9_000_001, 1_000_000, 2)
    );
    assert_eq!(f.header.role(), Some(Role::ForceEst));
    // Command 1 never arrives: no estimate for cycle 1, counted.
    let f = s.step(&state(2), 3);
    assert_eq!((f.valid, f.estimate_seq, f.joint_force), (0, 1, ZERO));
    assert_eq!(s.counters().missing_command, 1);
    // The history restarted at 2: with command 2, cycle 2 is estimated from states 2, 3.
    s.on_command(&command(2, [0.0, 0.0]));
    let f = s.step(&state(3), 4);
    assert_eq!((f.valid, f.estimate_seq), (1, 2));
    // A command with a NaN is not a usable command.
    let mut bad = command(3, [0.0, 0.0]);
    bad.constraint_force[1] = f64::NAN;
    s.on_command(&bad);
    let f = s.step(&state(4), 5);
    assert_eq!(f.valid, 0);
    assert!(finite(&f));
    assert_eq!(s.counters().missing_command, 2);
}

#[test]
fn without_a_controller_the_applied_force_is_zero() {
    let mut s = stage(ForceSource::Estimated, false);
    let valid: Vec<u32> = (0..5).map(|k| s.step(&state(k), 0).valid).collect();
    assert_eq!(valid, [0, 1, 1, 1, 1]);
    assert_eq!(s.counters().missing_command, 0);
}

#[test]
fn invalid_stale_and_non_finite_states_are_flagged_and_counted() {
    let mut s = stage(ForceSource::Estimated, false);
    assert_eq!(s.step(&state(0), 0).valid, 0);
    assert_eq!(s.step(&state(1), 0).valid, 1);
    // Missing bits.
    let mut st = state(2);
    st.valid &= !state_valid::PHASE;
    let f = s.step(&st, 0);
    assert_eq!((f.valid, f.joint_force), (0, ZERO));
    assert_eq!(s.counters().invalid_state, 1);
    // Stale: the same cycle again, then an older one.
    assert_eq!(s.step(&state(3), 0).valid, 0); // history restarted at 3
    assert_eq!(s.step(&state(3), 0).valid, 0);
    assert_eq!(s.step(&state(1), 0).valid, 0);
    assert_eq!(s.counters().stale, 2);
    // Bits set but a NaN inside (a corrupted producer): rejected, never published.
    let mut st = state(4);
    st.qd[3] = f64::NAN;
    let f = s.step(&st, 0);
    assert_eq!(f.valid, 0);
    assert!(finite(&f));
    assert_eq!(s.counters().rejected, 1);
    let mut st = state(5);
    st.q[2] = f64::INFINITY;
    assert!(finite(&s.step(&st, 0)));
    // And it recovers.
    assert_eq!(s.step(&state(6), 0).valid, 0);
    assert_eq!(s.step(&state(7), 0).valid, 1);
    assert!(s.counters().rejected_inputs() >= 5);
}

#[test]
fn exact_is_the_truth_of_the_previous_cycle() {
    let mut s = stage(ForceSource::Exact, true);
    s.on_truth(&truth(4));
    let f = s.step(&state(5), 0);
    assert_eq!((f.valid, f.estimate_seq, f.truth_valid), (1, 4, 1));
    assert_eq!(f.joint_force, truth(4).interaction_joint);
    assert_eq!(f.truth, truth(4).interaction_joint);
    // The truth of 5 is not in: no number.
    let f = s.step(&state(6), 0);
    assert_eq!((f.valid, f.truth_valid, f.joint_force), (0, 0, ZERO));
    assert_eq!(s.counters().missing_truth, 1);
}

#[test]
fn exact_offset_is_the_truth_plus_the_configured_offset_beside_the_unbiased_truth() {
    let offset = [-80.0, -310.0, -25.0, 0.0, 0.0]; // the study's, 5×
    let model = stance_model::Model::from_urdf_str(URDF).unwrap();
    let cfg = stance_config::ForceConfig {
        source: ForceSource::ExactOffset,
        offset,
        ..stance_config::ForceConfig::default()
    };
    let mut s = stance_force_est::ForceStage::new(model, &cfg, true).unwrap();
    s.on_truth(&truth(4));
    let f = s.step(&state(5), 0);
    assert_eq!((f.valid, f.estimate_seq, f.truth_valid), (1, 4, 1));
    assert_eq!(f.source(), Some(ForceSource::ExactOffset));
    let t = truth(4).interaction_joint;
    for i in 0..5 {
        assert_eq!(f.joint_force[i], t[i] + offset[i], "row {i}");
    }
    assert_eq!(f.truth, t, "the truth beside it carries no offset");
    let f = s.step(&state(6), 0);
    assert_eq!((f.valid, f.joint_force), (0, ZERO));
    assert_eq!(s.counters().missing_truth, 1);
}

#[test]
fn sensed_is_the_socket_wrench_through_the_jacobian_transpose() {
    let mut s = stage(ForceSource::Sensed, true);
    s.on_truth(&truth(2));
    let st = state(3);
    let f = s.step(&st, 0);
    assert_eq!((f.valid, f.estimate_seq, f.window), (1, 3, 1));
    // The socket is on the base body at the hip: a translation of the base moves it one to
    // one (x, z rows = Fx, Fz) and the joints do not move it (knee, ankle rows = 0).
    let [fx, fz, _] = st.socket_wrench;
    assert!((f.joint_force[0] - fx).abs() < 1e-9 && (f.joint_force[1] - fz).abs() < 1e-9);
    assert_eq!((f.joint_force[3], f.joint_force[4]), (0.0, 0.0));
    // Its cycle is k, whose truth does not exist yet: the newest one, k−1, is beside it.
    assert_eq!((f.truth_valid, f.truth_seq), (1, 2));
    assert_eq!(f.truth, truth(2).interaction_joint);
    // Without the socket-wrench bit: no number.
    let mut st = state(4);
    st.valid &= !state_valid::SOCKET_WRENCH;
    assert_eq!(s.step(&st, 0).valid, 0);
    assert_eq!(s.counters().invalid_state, 1);
}

#[test]
fn estimated_carries_the_truth_of_the_cycle_it_refers_to() {
    let mut s = stage(ForceSource::Estimated, false);
    s.on_truth(&truth(0));
    let _ = s.step(&state(0), 0);
    s.on_truth(&truth(1));
    let f = s.step(&state(1), 0);
    assert_eq!((f.estimate_seq, f.truth_valid, f.truth_seq), (0, 1, 0));
    assert_eq!(f.truth, truth(0).interaction_joint);
}

#[test]
fn a_restarted_cycle_owner_is_followed_after_a_few_stale_states() {
    let mut s = stage(ForceSource::Estimated, false);
    for k in 100..110 {
        let _ = s.step(&state(k), 0);
    }
    // The plant starts again from cycle 0: two stale states, then a fresh start.
    assert_eq!(s.step(&state(0), 0).valid, 0);
    assert_eq!(s.step(&state(1), 0).valid, 0);
    assert_eq!(s.counters().stale, 2);
    assert_eq!(s.step(&state(2), 0).valid, 0); // first sample of the new history
    assert_eq!(s.counters().restarts, 1);
    assert_eq!(s.step(&state(3), 0).valid, 1);
    assert_eq!(s.counters().stale, 2);
}

/// `state` k with the owner's report of [t_k−1, t_k).
fn reported(k: u64, applied: stance_msgs::Actuation) -> stance_msgs::State {
    stance_msgs::State {
        applied,
        ..state(k)
    }
}

/// Runs states 0..=2 through a stage that is handed `commands` and the reports `applied`
/// (for states 1 and 2), and returns the force of state 2 and the counters.
fn estimate_with(
    commands: &[stance_msgs::Command],
    applied: [stance_msgs::Actuation; 2],
) -> (stance_msgs::Force, stance_force_est::ForceCounters) {
    let mut s = stage(ForceSource::Estimated, true);
    for c in commands {
        s.on_command(c);
    }
    s.step(&state(0), 1);
    s.step(&reported(1, applied[0]), 2);
    let f = s.step(&reported(2, applied[1]), 3);
    (f, s.counters())
}

#[test]
fn the_owners_report_decides_what_was_applied() {
    use stance_msgs::{Actuation, ActuationSource};
    let mut c0 = command(0, [1.0, 2.0]);
    c0.constraint_force = [30.0, 400.0, -5.0, 1.0, 2.0];
    let c1 = command(1, [50.0, -60.0]);
    let on_time = Actuation::of_command(ActuationSource::Command, 0, [1.0, 2.0]);
    // The reference: an owner that applied command 1 as sent, with command 1 made to be
    // what the joints really got (command 0's torque and constraint held; the safe torque
    // with no constraint).
    let unreported = [Actuation::default(); 2];
    let as_sent = |torque: [f64; 2], constraint: [f64; 5]| {
        let mut c = command(1, torque);
        c.constraint_force = constraint;
        estimate_with(&[c0, c], unreported).0
    };

    // Command 1 was late: the owner held command 0.
    let held = Actuation::of_command(ActuationSource::Held, 0, [1.0, 2.0]);
    let (f, n) = estimate_with(&[c0, c1], [on_time, held]);
    assert_eq!(f.valid, 1);
    assert_eq!(
        f.joint_force,
        as_sent(c0.torque, c0.constraint_force).joint_force
    );
    assert_ne!(
        f.joint_force,
        estimate_with(&[c0, c1], unreported).0.joint_force
    );
    assert_eq!((n.held_applied, n.safe_applied), (1, 0));

    // The owner applied its safe torque: no constraint wrench behind it.
    let safe = Actuation::own(ActuationSource::Safe, [0.5, -0.5]);
    let (f, n) = estimate_with(&[c0, c1], [on_time, safe]);
    assert_eq!(f.valid, 1);
    assert_eq!(f.joint_force, as_sent([0.5, -0.5], [0.0; 5]).joint_force);
    assert_eq!((n.held_applied, n.safe_applied), (0, 1));

    // A report naming a command not in hand, "on time" for a command that is not k−1's,
    // "held" for the command of k−1 itself, a torque past the joints' effort limits (80 and
    // 120 N·m in the shipped URDF), or a source no one knows (what fusion passes on for a
    // non-finite report): no estimate, counted.
    let gone = Actuation::of_command(ActuationSource::Held, 7, [1.0, 2.0]);
    let not_last = Actuation::of_command(ActuationSource::Command, 0, [1.0, 2.0]);
    let held_last = Actuation::of_command(ActuationSource::Held, 1, [50.0, -60.0]);
    let too_strong = Actuation::own(ActuationSource::Safe, [80.5, 0.0]);
    let corrupt = Actuation {
        source: u32::MAX,
        ..Actuation::default()
    };
    for bad in [gone, not_last, held_last, too_strong, corrupt] {
        let (f, n) = estimate_with(&[c0, c1], [on_time, bad]);
        assert_eq!(
            (f.valid, n.missing_command, n.bad_report),
            (0, 1, 1),
            "{bad:?}"
        );
        assert!(finite(&f));
    }
    // At the limit itself: used.
    let at_limit = Actuation::own(ActuationSource::Safe, [80.0, -120.0]);
    assert_eq!(estimate_with(&[c0, c1], [on_time, at_limit]).0.valid, 1);
    // An owner that does not report: the command of k−1 as applied, counted.
    let (f, n) = estimate_with(&[c0, c1], unreported);
    assert_eq!((f.valid, n.unreported, n.bad_report), (1, 2, 0));
}
