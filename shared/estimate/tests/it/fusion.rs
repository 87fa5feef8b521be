//! The fusion step: IK base against forward kinematics, corrupted inputs, a walk.

use crate::common;

use common::*;
use proptest::prelude::*;
use stance_estimate::base::{BaseEstimator, LegPose, Sole};
use stance_estimate::{BaseConfig, Fusion};
use stance_model::Coords;
use stance_msgs::{Domain, SensorsRaw, State, sensor_valid, state_valid};

/// Ankle relative to the hip, closed form: the thigh points down and forward by `p`, the
/// shank by `p − k` (URDF: knee 0.4165 m below the hip, ankle 0.4182 m below the knee).
fn ankle_rel(p: f64, k: f64) -> (f64, f64) {
    (
        L_THIGH * p.sin() + L_SHANK * (p - k).sin(),
        -L_THIGH * p.cos() - L_SHANK * (p - k).cos(),
    )
}

proptest! {
    /// Two foot-flat poses of one stance: the hip recovered from the joint angles and pitch
    /// equals the hip that puts the foot flat on the ground at the same place (checked by
    /// the model's forward kinematics: heel and toe at z = 0, ankle over the same point).
    #[test]
    fn ik_base_matches_forward_kinematics(
        ax in -2.0..2.0f64,
        p1 in -0.4..0.4f64, k1 in 0.0..0.8f64,
        p2 in -0.4..0.4f64, k2 in 0.0..0.8f64,
        pk_rates in proptest::array::uniform2(-3.0..3.0f64),
    ) {
        // A foot that stays flat turns at zero rate: ankle rate = knee rate − pitch rate.
        let rates = [pk_rates[0], pk_rates[1], pk_rates[1] - pk_rates[0]];
        let m = model();
        let foot = m.frame("foot").unwrap();
        let (heel, toe) = (m.frame("heel").unwrap(), m.frame("toe").unwrap());
        let mut hips = vec![];
        for (p, k) in [(p1, k1), (p2, k2)] {
            let a = k - p; // foot flat: foot angle p − k + a = 0
            let (rx, rz) = ankle_rel(p, k);
            let hip = (ax - rx, ANKLE_HEIGHT - rz);
            let q = Coords::<5>::from([hip.0, hip.1, p, k, a]);
            let ankle = m.frame_pose(&q, foot).unwrap();
            prop_assert!((ankle.x - ax).abs() < 1e-12 && ankle.angle.abs() < 1e-12);
            prop_assert!(m.frame_pose(&q, heel).unwrap().z.abs() < 1e-12);
            prop_assert!(m.frame_pose(&q, toe).unwrap().z.abs() < 1e-12);
            hips.push((hip, a));
        }
        let mut b = BaseEstimator::new(Sole::from_model(&m, heel, toe).unwrap());
        let cfg = BaseConfig::default();
        let e1 = b.step(&m, &cfg, Domain::Stance, LegPose { angles: [p1, k1, hips[0].1], rates, foot_angle: 0.0 }, 1e-3).unwrap();
        let e2 = b.step(&m, &cfg, Domain::Stance, LegPose { angles: [p2, k2, hips[1].1], rates, foot_angle: 0.0 }, 1e-3).unwrap();
        // z is absolute (ground at 0); x is relative to where the stance began.
        prop_assert!((e1.position.y - hips[0].0.1).abs() < 1e-12);
        prop_assert!((e2.position.y - hips[1].0.1).abs() < 1e-12);
        let dx = e2.position.x - e1.position.x;
        prop_assert!((dx - (hips[1].0.0 - hips[0].0.0)).abs() < 1e-12);
        // Velocity: the hip moves as −d(ankle_rel)/dt (finite difference of the closed form).
        let h = 1e-6;
        let (p, k) = (p2, k2);
        let (xa, za) = ankle_rel(p + h * rates[0], k + h * rates[1]);
        let (xb, zb) = ankle_rel(p - h * rates[0], k - h * rates[1]);
        prop_assert!((e2.velocity.x + (xa - xb) / (2.0 * h)).abs() < 1e-6);
        prop_assert!((e2.velocity.y + (za - zb) / (2.0 * h)).abs() < 1e-6);
    }
}

proptest! {
    /// A rolling foot: over the heel (toe up) the heel stays where it landed, over the toe
    /// (heel up) the toe stays a sole's length ahead of that; the hip recovered from the
    /// joints puts the pivot there (checked by the model's forward kinematics).
    #[test]
    fn ik_base_rolls_over_heel_and_toe(
        p in -0.3..0.4f64, k in 0.0..0.7f64,
        tilt in 0.05..0.5f64, toe_side in proptest::bool::ANY,
    ) {
        let m = model();
        let (heel, toe) = (m.frame("heel").unwrap(), m.frame("toe").unwrap());
        let sole = Sole::from_model(&m, heel, toe).unwrap();
        let cfg = BaseConfig::default();
        let mut b = BaseEstimator::new(sole);
        // Heel strike with the foot flat, the hip at x = 0: H is the heel's x.
        let a0 = k - p;
        let e0 = b.step(&m, &cfg, Domain::Stance, LegPose { angles: [p, k, a0], rates: [0.0; 3], foot_angle: 0.0 }, 1e-3).unwrap();
        let q0 = Coords::<5>::from([e0.position.x, e0.position.y, p, k, a0]);
        let h0 = m.frame_pose(&q0, heel).unwrap();
        prop_assert!(h0.z.abs() < 1e-12);
        // The same stance, the foot now tilted: toe up over the heel, or heel up over the toe.
        let phi = if toe_side { -tilt } else { tilt };
        let a = k - p + phi;
        let e = b.step(&m, &cfg, Domain::Stance, LegPose { angles: [p, k, a], rates: [0.0; 3], foot_angle: phi }, 1e-3).unwrap();
        let q = Coords::<5>::from([e.position.x, e.position.y, p, k, a]);
        let (pivot, x_want) = if toe_side {
            (m.frame_pose(&q, toe).unwrap(), h0.x + sole.length)
        } else {
            (m.frame_pose(&q, heel).unwrap(), h0.x)
        };
        prop_assert!((pivot.x - x_want).abs() < 1e-12 && pivot.z.abs() < 1e-12);
        prop_assert!((m.frame_pose(&q, heel).unwrap().angle - phi).abs() < 1e-12);
    }
}

/// Every f64 of a state is finite and every field whose bit is clear is zero.
fn assert_clean(s: &State) {
    let all: Vec<f64> =
        s.q.iter()
            .chain(&s.qd)
            .chain(&s.ground_reaction)
            .chain(&s.socket_wrench)
            .chain(&s.applied.torque)
            .chain([&s.tau, &s.tau_dot, &s.ground_angle])
            .copied()
            .collect();
    assert!(all.iter().all(|v| v.is_finite()), "{s:?}");
    let zero_unless = |bit: u32, v: &[f64]| {
        if s.valid & bit == 0 {
            assert!(v.iter().all(|x| *x == 0.0), "bit {bit:#x} clear but {v:?}");
        }
    };
    zero_unless(
        state_valid::BASE_POSITION,
        &[s.q[0], s.q[1], s.qd[0], s.qd[1]],
    );
    zero_unless(state_valid::PITCH, &[s.q[2], s.qd[2], s.ground_angle]);
    zero_unless(state_valid::JOINTS, &[s.q[3], s.q[4], s.qd[3], s.qd[4]]);
    zero_unless(state_valid::PHASE, &[s.tau, s.tau_dot]);
    zero_unless(state_valid::GROUND_REACTION, &s.ground_reaction);
    zero_unless(state_valid::SOCKET_WRENCH, &s.socket_wrench);
    if s.valid & state_valid::TERRAIN == 0 {
        assert_eq!(s.terrain, 0);
    }
}

/// The f64 fields of a reading, by index, for corruption.
fn field(r: &mut SensorsRaw, i: usize) -> &mut f64 {
    match i {
        0 => &mut r.joints[0].position,
        1 => &mut r.joints[1].position,
        2 => &mut r.joints[0].velocity,
        3 => &mut r.joints[1].velocity,
        4 => &mut r.imu.angular_rate[1],
        5 => &mut r.imu.linear_acceleration[0],
        6 => &mut r.imu.linear_acceleration[2],
        7 => &mut r.load_cell[0],
        8 => &mut r.load_cell[2],
        9 => &mut r.load_cell[4],
        10 => &mut r.insole.cells[3],
        _ => &mut r.insole.total,
    }
}

/// The state bit a corrupted field (with its sensor bit still set) must clear.
fn bit_of(i: usize) -> u32 {
    match i {
        0 | 1 => state_valid::JOINTS,
        // A bad drive velocity falls back to differentiating the angle.
        2 | 3 => 0,
        4 => state_valid::PITCH,
        7..=9 => state_valid::SOCKET_WRENCH,
        10 | 11 => state_valid::GROUND_REACTION,
        _ => 0, // a bad accelerometer only stops the tilt correction
    }
}

fn bad_value() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(1e12),
        Just(-1e12),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    /// Corrupted readings (non-finite or absurd values, random validity bits, time going
    /// backwards) never produce a non-finite number, never leave a number under a clear
    /// bit, and clear the bit of the corrupted part.
    #[test]
    fn corrupted_inputs_clear_bits_and_never_leak_numbers(
        warm in 1usize..30,
        fields in proptest::collection::vec((0usize..12, bad_value()), 1..4),
        bits in any::<u32>(),
        backwards in any::<bool>(),
    ) {
        let m = model();
        let mut f = Fusion::new(&m, config()).unwrap();
        let angles = [0.1, 0.3, 0.2];
        for k in 0..warm as u64 {
            let s = f.step(&m, &reading(k, angles, [0.0; 3], 600.0), k as f64 * 1e-3);
            assert_clean(&s);
        }
        let k = warm as u64;
        // Corrupted values with every sensor bit set.
        let mut r = reading(k, angles, [0.0; 3], 600.0);
        for (i, v) in &fields {
            *field(&mut r, *i) = *v;
        }
        let s = f.step(&m, &r, k as f64 * 1e-3);
        assert_clean(&s);
        for (i, _) in &fields {
            prop_assert_eq!(s.valid & bit_of(*i), 0, "field {} corrupted", i);
        }
        // Random validity bits over corrupted values.
        r.valid = bits;
        let s = f.step(&m, &r, (k + 1) as f64 * 1e-3);
        assert_clean(&s);
        // Clear sensor bits clear the state bits that depend on them.
        if bits & sensor_valid::joint_all(0) & sensor_valid::JOINT_POSITION == 0 {
            prop_assert_eq!(s.valid & state_valid::JOINTS, 0);
        }
        if bits & sensor_valid::IMU_GYRO == 0 {
            prop_assert_eq!(s.valid & state_valid::PITCH, 0);
        }
        // Time going backwards or not advancing: the sample is rejected whole.
        let t = if backwards { k as f64 * 1e-3 } else { f64::NAN };
        let before = f.counters().rejected_time;
        let s = f.step(&m, &reading(k + 2, angles, [0.0; 3], 600.0), t);
        prop_assert_eq!(s.valid, 0);
        assert_clean(&s);
        prop_assert_eq!(f.counters().rejected_time, before + 1);
    }
}

/// The cycle owner's report of what it applied is passed on as it came; a non-finite one
/// as a source no one knows, with no number.
#[test]
fn the_owners_report_is_passed_on_and_a_corrupt_one_is_marked() {
    use stance_msgs::{Actuation, ActuationSource};
    let m = model();
    let mut f = Fusion::new(&m, config()).unwrap();
    let mut r = reading(0, [0.1, 0.3, 0.2], [0.0; 3], 600.0);
    r.applied = Actuation::of_command(ActuationSource::Held, 41, [3.0, -4.0]);
    assert_eq!(f.step(&m, &r, 0.0).applied, r.applied);
    let mut r = reading(1, [0.1, 0.3, 0.2], [0.0; 3], 600.0);
    r.applied = Actuation::of_command(ActuationSource::Command, 1, [f64::NAN, 1.0]);
    let s = f.step(&m, &r, 1e-3);
    assert_clean(&s);
    assert_eq!((s.applied.source, s.applied.torque), (u32::MAX, [0.0; 2]));
    assert_eq!(s.applied.source(), None);
}

/// A synthetic walk: stance on a fixed ankle point while the thigh rotates back, then
/// swing; x advances stride after stride, domain, phase, wrenches and terrain are set.
#[test]
fn a_walk_advances_x_and_fills_the_state() {
    let m = model();
    // The synthetic joints jump between stance and swing (knee 0.1 ↔ 0.6 rad at zero
    // velocity), which the encoder-velocity agreement check rightly refuses: off here (it
    // is tested in tests/joints.rs and against the walk in tests/tests/it/faults.rs).
    let mut cfg = config();
    cfg.joints.agreement_window_s = 0.0;
    let mut f = Fusion::new(&m, cfg).unwrap();
    let dt = 1e-3;
    let mut k = 0u64;
    let mut stride_x = vec![];
    let mut last = State::default();
    for _stride in 0..3 {
        // Stance, 0.6 s: pitch 0.3 → −0.2 rad, knee 0.1, foot flat; load ramps to 600 N.
        for i in 0..600 {
            let s = i as f64 / 600.0;
            let p = 0.3 - 0.5 * s;
            let pd = -0.5 / 0.6;
            let knee = 0.1;
            let load = (i as f64 * 20.0).min(600.0);
            let r = reading(k, [p, knee, knee - p], [pd, 0.0, -pd], load);
            last = f.step(&m, &r, k as f64 * dt);
            assert_clean(&last);
            if last.domain() == Some(Domain::Stance) {
                // Foot flat on level ground: the hip height is the ankle height minus the
                // closed-form ankle offset (pitch estimated to < 2 mrad, hence 2 mm).
                let (_, rz) = ankle_rel(p, knee);
                assert!((last.q[1] - (ANKLE_HEIGHT - rz)).abs() < 2e-3, "{last:?}");
            }
            k += 1;
        }
        assert_eq!(last.domain(), Some(Domain::Stance));
        assert_eq!(
            last.valid & state_valid::FOR_CONTROL,
            state_valid::FOR_CONTROL
        );
        stride_x.push(last.q[0]);
        // The synthetic pitch jumps a little between swing and stance (the test data are
        // not integrable there), so the filter lags by less than a milliradian.
        assert!(
            (last.q[2] - (0.3 - 0.5 * 599.0 / 600.0)).abs() < 2e-3,
            "{last:?}"
        );
        // The ground reaction is the load along the sole normal of the estimated foot
        // angle φ = pitch − knee + ankle, at the centre of pressure (cells evenly spread:
        // the middle of the foot, 0.0646 m ahead of the ankle).
        let phi = last.q[2] - last.q[3] + last.q[4];
        assert!(
            (last.ground_reaction[0] + 600.0 * phi.sin()).abs() < 1e-9,
            "{last:?}"
        );
        assert!((last.ground_reaction[1] - 600.0 * phi.cos()).abs() < 1e-9);
        assert!((last.ground_reaction[2] - 600.0 * 0.0646).abs() < 1e-9);
        // The socket wrench is the load cell rotated by the pitch: −600 N along the thigh.
        let p = last.q[2];
        assert!((last.socket_wrench[0] - 600.0 * p.sin()).abs() < 1e-9);
        assert!((last.socket_wrench[1] + 600.0 * p.cos()).abs() < 1e-9);
        assert_ne!(last.terrain, 0);
        // Swing, 0.4 s: unloaded, thigh swings forward again.
        for i in 0..400 {
            let s = i as f64 / 400.0;
            let p = -0.2 + 0.5 * s;
            let r = reading(k, [p, 0.6, 0.0], [1.25, 0.0, 0.0], 0.0);
            last = f.step(&m, &r, k as f64 * dt);
            assert_clean(&last);
            k += 1;
        }
        assert_eq!(last.domain(), Some(Domain::Swing));
        assert_ne!(last.valid & state_valid::BASE_POSITION, 0);
    }
    // Each stance moves the hip forward by the ankle travel L_t (sin 0.3 + sin 0.2) + …;
    // x grows stride after stride instead of snapping back.
    assert!(
        stride_x[1] > stride_x[0] + 0.3 && stride_x[2] > stride_x[1] + 0.3,
        "{stride_x:?}"
    );
    assert_eq!(f.counters().rejected_time, 0);
    assert_eq!(f.counters().gaps, 0);
    // A 100 ms gap (> max_dt = 20 ms) restarts the filters: counted, and the ankle rate
    // (differentiated when the drive's is missing) is not taken across the gap.
    let mut r = reading(k, [0.1, 0.3, 0.2], [0.0; 3], 0.0);
    r.valid &= !(sensor_valid::JOINT_VELOCITY << 1);
    let s = f.step(&m, &r, k as f64 * dt + 0.1);
    assert_eq!(f.counters().gaps, 1);
    assert_eq!(s.valid & state_valid::JOINTS, 0);
    assert_clean(&s);
    let s = f.step(
        &m,
        &reading(k + 1, [0.1, 0.3, 0.2], [0.0; 3], 0.0),
        k as f64 * dt + 0.101,
    );
    assert_ne!(s.valid & state_valid::JOINTS, 0);
}

#[test]
fn setup_rejects_bad_config() {
    let m = model();
    let mut c = config();
    c.domain.stance_on = 10.0; // below swing_off
    let e = Fusion::new(&m, c).unwrap_err().to_string();
    assert!(e.contains("domain.stance_on"), "{e}");
    let mut c = config();
    c.pitch.kp = f64::NAN;
    assert!(
        Fusion::new(&m, c)
            .unwrap_err()
            .to_string()
            .contains("pitch.kp")
    );
    let mut c = config();
    c.insole.cell_x[3] = c.insole.cell_x[2];
    assert!(
        Fusion::new(&m, c)
            .unwrap_err()
            .to_string()
            .contains("insole.cell_x")
    );
}
