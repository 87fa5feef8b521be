//! The safety authority against the rules of DESIGN.md ("Safety"), each written out by
//! hand: the expected torques are computed here from the rule, not captured from the code.

use proptest::prelude::*;
use stance_can_io::safety::{
    Applied, JointFeedback, JointLimits, Mode, Rejection, SafeMode, SafetyAuthority, SafetyConfig,
    SafetyInput, limit,
};
use stance_msgs::{Command, CommandMode, Header, HealthDetail, N_JOINTS, ProcessState, Role};

const M: u32 = 3;
const R: u32 = 4;
const D: [f64; N_JOINTS] = [2.0, 1.5];

fn cfg(safe_mode: SafeMode) -> SafetyConfig {
    SafetyConfig {
        joints: [
            JointLimits {
                torque_limit: 60.0,
                position_min: -0.1,
                position_max: 1.9,
            },
            JointLimits {
                torque_limit: 40.0,
                position_min: -0.5,
                position_max: 0.4,
            },
        ],
        safe_mode,
        safe_torque_max: [1000.0; 2],
        hold_cycles: M,
        rearm_cycles: R,
    }
}

fn cmd(seq: u64, torque: [f64; N_JOINTS]) -> Command {
    Command {
        header: Header::new(seq, 0, Role::Controller),
        torque,
        mode: CommandMode::Torque.to_raw(),
        ..Command::default()
    }
}

/// Mid-range joints moving at known velocities.
fn joints() -> [JointFeedback; N_JOINTS] {
    [
        JointFeedback {
            position: Some(0.5),
            velocity: Some(1.0),
            damping_velocity: Some(1.0),
            ..Default::default()
        },
        JointFeedback {
            position: Some(0.0),
            velocity: Some(-2.0),
            damping_velocity: Some(-2.0),
            ..Default::default()
        },
    ]
}

fn step(
    a: &mut SafetyAuthority,
    k: u64,
    c: Option<&Command>,
) -> stance_can_io::safety::SafetyOutput {
    a.on_cycle(&SafetyInput {
        seq: k,
        command: c,
        joints: joints(),
        bus_off: false,
    })
}

/// Runs R fresh cycles from k0 so the authority is armed; returns the next k.
fn arm(a: &mut SafetyAuthority, k0: u64) -> u64 {
    for k in k0..k0 + u64::from(R) {
        step(a, k, Some(&cmd(k, [1.0, 1.0])));
    }
    assert_eq!(a.mode(), Mode::Armed);
    k0 + u64::from(R)
}

#[test]
fn starts_safe_and_arms_only_after_r_fresh_commands() {
    let mut a = SafetyAuthority::new(cfg(SafeMode::ZeroTorque));
    for k in 0..u64::from(R) - 1 {
        let o = step(&mut a, k, Some(&cmd(k, [5.0, 5.0])));
        assert_eq!(o.applied, Applied::Safe, "cycle {k}");
        assert_eq!(o.torque, [0.0, 0.0]);
        assert_eq!(
            a.health_state(&o),
            (ProcessState::Safe, HealthDetail::Rearming)
        );
    }
    let k = u64::from(R) - 1;
    let o = step(&mut a, k, Some(&cmd(k, [5.0, -3.0])));
    assert_eq!(o.applied, Applied::Fresh);
    assert_eq!(o.torque, [5.0, -3.0]);
    assert_eq!(a.health_state(&o).0, ProcessState::Running);
}

/// The controller is killed (SIGKILL): commands stop. Held for M cycles, safe at M + 1,
/// and the dead process's last command is never applied afterwards.
#[test]
fn a_stopped_stream_is_held_m_cycles_then_safe_damping() {
    let mut a = SafetyAuthority::new(cfg(SafeMode::Damping(D)));
    let k = arm(&mut a, 0);
    let last = cmd(k, [7.0, -4.0]);
    assert_eq!(step(&mut a, k, Some(&last)).torque, [7.0, -4.0]);
    for i in 1..=M as u64 {
        let o = step(&mut a, k + i, None);
        assert_eq!(o.applied, Applied::Held, "miss {i}");
        assert_eq!(o.torque, [7.0, -4.0]);
        assert_eq!(
            a.health_state(&o),
            (ProcessState::Degraded, HealthDetail::HoldingLastCommand)
        );
    }
    let before = a.counters().safe_entries;
    for i in M as u64 + 1..M as u64 + 20 {
        let o = step(&mut a, k + i, None);
        assert_eq!(o.applied, Applied::Safe, "miss {i}");
        // τ = −d q̇ with q̇ = (1, −2).
        assert_eq!(o.torque, [-2.0, 3.0]);
        assert_eq!(
            a.health_state(&o),
            (ProcessState::Safe, HealthDetail::SafeCommandTimeout)
        );
    }
    assert_eq!(a.counters().safe_entries, before + 1);
    // Armed → holding → safe.
    assert!(a.counters().transitions >= 3);
}

/// A late reply (this cycle's reading missing, the drive not yet lost): safe-mode damping
/// goes on (on the rate of the believed positions) and the range limit uses the drive's
/// last position, while a command's torque still needs this cycle's position (cut without
/// it).
#[test]
fn late_replies_keep_safe_damping_but_cut_commands() {
    let late = [
        JointFeedback {
            last_reading: Some((0.5, 1.0)),
            damping_velocity: Some(1.0),
            ..Default::default()
        },
        JointFeedback {
            last_reading: Some((0.0, -2.0)),
            damping_velocity: Some(-2.0),
            ..Default::default()
        },
    ];
    let mut a = SafetyAuthority::new(cfg(SafeMode::Damping(D)));
    let o = a.on_cycle(&SafetyInput {
        seq: 0,
        command: None,
        joints: late,
        bus_off: false,
    });
    assert_eq!(o.applied, Applied::Safe);
    // τ = −d q̇ with the rate of the believed positions q̇ = (1, −2), d = (2, 1.5).
    assert_eq!(o.torque, [-2.0, 3.0]);
    // Beyond a range end the last position still cuts damping that pushes further out.
    let mut out_of_range = late;
    out_of_range[1].last_reading = Some((10.0, -2.0));
    let o = a.on_cycle(&SafetyInput {
        seq: 1,
        command: None,
        joints: out_of_range,
        bus_off: false,
    });
    assert_eq!(o.torque, [-2.0, 0.0]);
    // Armed, a fresh command on a late drive is cut (its position this cycle is unknown).
    let k = arm(&mut a, 2);
    let o = a.on_cycle(&SafetyInput {
        seq: k,
        command: Some(&cmd(k, [7.0, -4.0])),
        joints: late,
        bus_off: false,
    });
    assert_eq!(o.applied, Applied::Fresh);
    assert_eq!(o.torque, [0.0, 0.0]);
}

#[test]
fn restart_rearms_after_r_fresh_and_an_interruption_restarts_the_count() {
    let mut a = SafetyAuthority::new(cfg(SafeMode::ZeroTorque));
    let mut k = arm(&mut a, 0);
    for _ in 0..=M {
        step(&mut a, k, None);
        k += 1;
    }
    assert_eq!(a.mode(), Mode::Safe);
    for _ in 0..R - 1 {
        assert_eq!(
            step(&mut a, k, Some(&cmd(k, [9.0, 9.0]))).applied,
            Applied::Safe
        );
        k += 1;
    }
    step(&mut a, k, None);
    k += 1;
    for _ in 0..R - 1 {
        assert_eq!(
            step(&mut a, k, Some(&cmd(k, [9.0, 9.0]))).torque,
            [0.0, 0.0]
        );
        k += 1;
    }
    let o = step(&mut a, k, Some(&cmd(k, [9.0, 9.0])));
    assert_eq!((o.applied, o.torque), (Applied::Fresh, [9.0, 9.0]));
}

fn rejected_is_never_applied(bad: Command, k: u64, why: Rejection) {
    let mut a = SafetyAuthority::new(cfg(SafeMode::ZeroTorque));
    let k0 = arm(&mut a, k - u64::from(R));
    assert_eq!(k0, k);
    let o = step(&mut a, k, Some(&bad));
    assert_eq!(o.rejected, Some(why));
    // Held instead: the last good command (1, 1), never the bad one.
    assert_eq!((o.applied, o.torque), (Applied::Held, [1.0, 1.0]));
    assert_eq!(a.health_state(&o).1, HealthDetail::HoldingLastCommand);
    assert_eq!(a.counters().rejected, 1);
    // A stream of bad commands is a stopped stream: safe after M.
    for i in 1..=u64::from(M) {
        let mut b = bad;
        b.header.seq = if why == Rejection::Stale {
            k + i - 1
        } else {
            k + i
        };
        let o = step(&mut a, k + i, Some(&b));
        assert_ne!(o.applied, Applied::Fresh);
    }
    assert_eq!(a.mode(), Mode::Safe);
}

#[test]
fn nan_stale_wrong_source_and_bad_mode_are_never_applied() {
    let k = 10;
    rejected_is_never_applied(cmd(k, [f64::NAN, 1.0]), k, Rejection::NotFinite);
    rejected_is_never_applied(cmd(k, [1.0, f64::INFINITY]), k, Rejection::NotFinite);
    let mut c = cmd(k, [30.0, 30.0]);
    c.constraint_force[2] = f64::NAN;
    rejected_is_never_applied(c, k, Rejection::NotFinite);
    rejected_is_never_applied(cmd(k - 1, [30.0, 30.0]), k, Rejection::Stale);
    rejected_is_never_applied(cmd(k + 1, [30.0, 30.0]), k, Rejection::Stale);
    let mut c = cmd(k, [30.0, 30.0]);
    c.header.source = Role::BenchRelay.to_raw();
    rejected_is_never_applied(c, k, Rejection::WrongSource);
    let mut c = cmd(k, [30.0, 30.0]);
    c.mode = 99;
    rejected_is_never_applied(c, k, Rejection::BadMode);
    let mut c = cmd(k, [30.0, 30.0]);
    c.mode = CommandMode::Damping.to_raw();
    c.damping = [-5.0, 1.0];
    rejected_is_never_applied(c, k, Rejection::BadMode);
}

#[test]
fn torque_is_clamped_and_cut_beyond_the_range() {
    let mut a = SafetyAuthority::new(cfg(SafeMode::ZeroTorque));
    let k = arm(&mut a, 0);
    let o = step(&mut a, k, Some(&cmd(k, [500.0, -500.0])));
    assert_eq!(o.torque, [60.0, -40.0]);
    assert_eq!(o.limited, [true, true]);
    // Knee beyond its upper end (1.9 rad): pushing further is cut, pulling back passes.
    let mut j = joints();
    j[0].position = Some(2.0);
    j[1].position = Some(-0.6);
    let o = a.on_cycle(&SafetyInput {
        seq: k + 1,
        command: Some(&cmd(k + 1, [10.0, -10.0])),
        joints: j,
        bus_off: false,
    });
    assert_eq!(o.torque, [0.0, 0.0]);
    let o = a.on_cycle(&SafetyInput {
        seq: k + 2,
        command: Some(&cmd(k + 2, [-10.0, 10.0])),
        joints: j,
        bus_off: false,
    });
    assert_eq!(o.torque, [-10.0, 10.0]);
    // No position reading: the range cannot be checked, nothing is sent on that joint.
    j[1].position = None;
    let o = a.on_cycle(&SafetyInput {
        seq: k + 3,
        command: Some(&cmd(k + 3, [-10.0, 10.0])),
        joints: j,
        bus_off: false,
    });
    assert_eq!(o.torque, [-10.0, 0.0]);
}

#[test]
fn faults_force_safe_at_once_and_hold_it_while_they_last() {
    type Fault = fn(&mut SafetyInput<'_>);
    let cases: [(Fault, HealthDetail); 5] = [
        (|i| i.joints[1].fault = true, HealthDetail::SafeDriveFault),
        (|i| i.joints[0].lost = true, HealthDetail::SafeDriveFault),
        (
            |i| i.joints[0].over_temperature = true,
            HealthDetail::SafeOverTemperature,
        ),
        (|i| i.bus_off = true, HealthDetail::SafeBusOff),
        (
            |i| i.joints[1].implausible = true,
            HealthDetail::SafeImplausibleReply,
        ),
    ];
    for (set, detail) in cases {
        let mut a = SafetyAuthority::new(cfg(SafeMode::Damping(D)));
        let mut k = arm(&mut a, 0);
        for _ in 0..10 {
            let c = cmd(k, [5.0, 5.0]);
            let mut input = SafetyInput {
                seq: k,
                command: Some(&c),
                joints: joints(),
                bus_off: false,
            };
            set(&mut input);
            let o = a.on_cycle(&input);
            assert_eq!(o.applied, Applied::Safe, "{detail:?}");
            assert_eq!(o.torque, [-2.0, 3.0]);
            assert_eq!(a.health_state(&o), (ProcessState::Safe, detail));
            k += 1;
        }
        assert_eq!(a.counters().safe_entries, 1);
        // Cleared: R fresh commands before anything is applied again.
        for _ in 0..R - 1 {
            assert_eq!(
                step(&mut a, k, Some(&cmd(k, [5.0, 5.0]))).applied,
                Applied::Safe
            );
            k += 1;
        }
        assert_eq!(
            step(&mut a, k, Some(&cmd(k, [5.0, 5.0]))).applied,
            Applied::Fresh
        );
    }
}

#[test]
fn safe_damping_uses_the_position_rate_and_never_pushes_past_safe_torque_max() {
    let mut c = cfg(SafeMode::Damping(D));
    c.safe_torque_max = [10.0, 4.0];
    let mut a = SafetyAuthority::new(c);
    let mut input = SafetyInput {
        seq: 0,
        command: None,
        joints: joints(),
        bus_off: false,
    };
    // The position rate, not the drive's velocity (1.0 / −2.0 rad/s), is damped.
    input.joints[0].damping_velocity = Some(3.0);
    input.joints[1].damping_velocity = Some(-1.0);
    let o = a.on_cycle(&input);
    assert_eq!(o.applied, Applied::Safe);
    assert_eq!(o.torque, [-6.0, 1.5]);
    // However fast the joint seems to move, safe mode pushes at most safe_torque_max.
    input.seq = 1;
    input.joints[0].damping_velocity = Some(-40.0);
    input.joints[1].damping_velocity = Some(40.0);
    let o = a.on_cycle(&input);
    assert_eq!(o.torque, [10.0, -4.0]);
    // Without a position rate, no damping: never the drive's velocity field (1.0 / −2.0
    // rad/s here), which a believed reply may still carry forged.
    input.seq = 2;
    input.joints[0].damping_velocity = None;
    input.joints[1].damping_velocity = None;
    let o = a.on_cycle(&input);
    assert_eq!(o.torque, [0.0, 0.0]);
}

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -1e4f64..1e4,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => any::<f64>(),
    ]
}

proptest! {
    /// Whatever arrives, what is sent is finite, within the limit, and never pushes a
    /// joint further beyond its range.
    #[test]
    fn output_is_always_finite_limited_and_range_safe(
        steps in prop::collection::vec(
            (any_f64(), any_f64(), -3.0f64..3.0, -3.0f64..3.0, any_f64(), 0u64..3, any::<bool>(), any::<bool>()),
            1..40,
        ),
    ) {
        let c = cfg(SafeMode::Damping(D));
        let mut a = SafetyAuthority::new(c);
        for (k, (t0, t1, q0, q1, v, seq_off, present, controller)) in steps.into_iter().enumerate() {
            let k = k as u64 + 10;
            let mut command = cmd(k + seq_off - 1, [t0, t1]);
            if !controller { command.header.source = Role::Fusion.to_raw(); }
            let j = [
                JointFeedback { position: Some(q0), velocity: Some(v), ..Default::default() },
                JointFeedback { position: Some(q1), velocity: Some(v), ..Default::default() },
            ];
            let fresh_ok = seq_off == 1 && controller && t0.is_finite() && t1.is_finite();
            let o = a.on_cycle(&SafetyInput { seq: k, command: present.then_some(&command), joints: j, bus_off: false });
            for (i, lim) in c.joints.iter().enumerate() {
                let t = o.torque[i];
                let q = [q0, q1][i];
                prop_assert!(t.is_finite());
                prop_assert!(t.abs() <= lim.torque_limit);
                prop_assert!(!(q >= lim.position_max && t > 0.0));
                prop_assert!(!(q <= lim.position_min && t < 0.0));
            }
            if o.applied == Applied::Fresh {
                prop_assert!(present && fresh_ok);
            }
        }
    }

    #[test]
    fn limit_matches_the_rule(t in any_f64(), q in -3.0f64..3.0) {
        let lim = JointLimits { torque_limit: 10.0, position_min: -1.0, position_max: 1.0 };
        let (out, changed) = limit(t, &lim, Some(q));
        let expected = if !t.is_finite() || (q >= 1.0 && t > 0.0) || (q <= -1.0 && t < 0.0) {
            0.0
        } else {
            t.clamp(-10.0, 10.0)
        };
        prop_assert_eq!(out, expected);
        prop_assert_eq!(changed, !(out == t));
    }
}
