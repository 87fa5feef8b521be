//! The pitch filter against synthetic IMU data of a known thigh motion with a gyro bias,
//! corrected by the flat-foot kinematics or the accelerometer; and the flat-foot detector
//! against the model's foot frame.

use stance_estimate::PitchConfig;
use stance_estimate::flat::{FlatFoot, FootAngle};
use stance_estimate::pitch::{ImuInput, PitchFilter};

const G: f64 = 9.81;

/// True pitch: a gait-like swing of ±0.35 rad at 1 Hz about 0.1 rad.
fn truth(t: f64) -> (f64, f64) {
    let w = 2.0 * core::f64::consts::PI;
    (0.1 + 0.35 * (w * t).sin(), 0.35 * w * (w * t).cos())
}

/// The IMU of a thigh rotating about the hip with the IMU on the rotation axis: gyro
/// y = −θ̇ + bias, specific force = gravity reaction rotated into the thigh.
fn imu(t: f64, bias: f64) -> ImuInput {
    let (th, thd) = truth(t);
    ImuInput {
        gyro_y: Some(-thd + bias),
        accel_xz: Some((G * th.sin(), G * th.cos())),
        flat_foot: None,
    }
}

#[test]
fn converges_to_the_true_pitch_and_learns_the_bias() {
    let cfg = PitchConfig::default();
    let gyro_bias = 0.05; // rad/s on gyro y, i.e. −0.05 rad/s on the pitch rate
    let mut f = PitchFilter::default();
    let dt = 1e-3;
    // Start from a wrong pitch: the first accelerometer reading is 0.3 rad off.
    let mut first = imu(0.0, gyro_bias);
    first.accel_xz = Some((G * 0.4f64.sin(), G * 0.4f64.cos()));
    f.step(&cfg, first, dt).unwrap();
    let mut worst_late = 0.0f64;
    let mut est = None;
    for k in 1..=40_000 {
        let t = k as f64 * dt;
        let e = f.step(&cfg, imu(t, gyro_bias), dt).unwrap();
        if t > 30.0 {
            worst_late = worst_late.max((e.pitch - truth(t).0).abs());
        }
        est = Some(e);
    }
    let e = est.unwrap();
    // Pitch-rate bias b = −gyro_bias.
    assert!(
        (e.bias + gyro_bias).abs() < 1e-3,
        "bias estimate {}",
        e.bias
    );
    assert!(
        worst_late < 2e-3,
        "pitch error after 30 s: {worst_late} rad"
    );
    assert!((e.rate - truth(40.0).1).abs() < 2e-3);
}

#[test]
fn without_bias_estimation_the_bias_leaves_an_offset() {
    // The reference point for the test above: with ki = 0 the steady pitch error is b/kp.
    let cfg = PitchConfig {
        ki: 0.0,
        ..PitchConfig::default()
    };
    let mut f = PitchFilter::default();
    let dt = 1e-3;
    let mut last = 0.0;
    for k in 0..20_000 {
        let t = k as f64 * dt;
        let e = f.step(&cfg, imu(t, 0.05), dt).unwrap();
        last = e.pitch - truth(t).0;
    }
    // ω_meas − θ̇ = −0.05 → offset −0.05/kp = −0.025 rad.
    assert!((last + 0.05 / cfg.kp).abs() < 2e-3, "offset {last}");
}

#[test]
fn untrusted_accelerometer_is_ignored_and_invalid_gyro_gives_nothing() {
    let cfg = PitchConfig::default();
    let mut f = PitchFilter::default();
    assert!(
        f.step(
            &cfg,
            ImuInput {
                gyro_y: Some(0.0),
                accel_xz: None,
                flat_foot: None,
            },
            1e-3
        )
        .is_none()
    );
    let p0 = f
        .step(
            &cfg,
            ImuInput {
                gyro_y: Some(0.0),
                accel_xz: Some((0.0, G)),
                flat_foot: None,
            },
            1e-3,
        )
        .unwrap();
    assert_eq!(p0.pitch, 0.0);
    // A heel-strike spike of 3 g pointing at 1 rad must not pull the estimate.
    let p = f
        .step(
            &cfg,
            ImuInput {
                gyro_y: Some(0.0),
                accel_xz: Some((3.0 * G * 1f64.sin(), 3.0 * G * 1f64.cos())),
                flat_foot: None,
            },
            1e-3,
        )
        .unwrap();
    assert_eq!(p.pitch, 0.0);
    assert!(
        f.step(
            &cfg,
            ImuInput {
                gyro_y: None,
                accel_xz: Some((0.0, G)),
                flat_foot: None,
            },
            1e-3
        )
        .is_none()
    );
    assert!(
        f.step(
            &cfg,
            ImuInput {
                gyro_y: Some(f64::NAN),
                accel_xz: Some((0.0, G)),
                flat_foot: None,
            },
            1e-3
        )
        .is_none()
    );
}

/// A walk-like sequence: the foot is flat for 0.4 s of every 1.2 s stride, and only then does
/// fusion hand the filter the encoders' pitch; the accelerometer reads a tilt spoiled by the
/// hip's accelerations (a constant 0.15 rad off). The filter follows the encoders, learns the
/// bias, ignores the accelerometer while walking, and carries the pitch on the gyro between
/// flat phases. The bias is learnt slowly on purpose (ik_ki = 1 /s², corrected a third of
/// the time: a time constant of ~30 s), so the check starts after 150 s.
#[test]
fn flat_foot_kinematics_correct_the_pitch_and_the_accelerometer_waits() {
    let cfg = PitchConfig::default();
    let gyro_bias = 0.01;
    let mut f = PitchFilter::default();
    let dt = 1e-3;
    let mut worst_late = 0.0f64;
    let mut last = None;
    for k in 0..200_000 {
        let t = k as f64 * dt;
        let (th, _) = truth(t);
        let mut input = imu(t, gyro_bias);
        input.accel_xz = Some((G * (th + 0.15).sin(), G * (th + 0.15).cos()));
        let flat = (t % 1.2) < 0.4;
        input.flat_foot = flat.then_some(th);
        let e = f.step(&cfg, input, dt).unwrap();
        if t > 150.0 {
            worst_late = worst_late.max((e.pitch - th).abs());
        }
        last = Some(e);
    }
    // The bias left after 150 s (≲ 1e-4 rad/s) drifts the pitch by ≲ 1e-4 rad between flat
    // phases; the accelerometer's 0.15 rad would show at once.
    assert!(
        worst_late < 5e-4,
        "pitch error after 150 s: {worst_late} rad"
    );
    assert!((last.unwrap().bias + gyro_bias).abs() < 2e-4);
}

/// Without a flat foot for `accel_after_s`, the accelerometer takes over again.
#[test]
fn the_accelerometer_corrects_long_after_the_last_flat_foot() {
    let cfg = PitchConfig::default();
    let mut f = PitchFilter::default();
    let dt = 1e-3;
    // Flat foot at a pitch of 0.2 rad, then standing still at 0 rad (accelerometer).
    let still = |flat: Option<f64>| ImuInput {
        gyro_y: Some(0.0),
        accel_xz: Some((0.0, G)),
        flat_foot: flat,
    };
    for _ in 0..100 {
        f.step(&cfg, still(Some(0.2)), dt).unwrap();
    }
    let mut at_wait = 0.0;
    let mut end = 0.0;
    for k in 1..=(cfg.accel_after_s / dt) as usize + 15_000 {
        let p = f.step(&cfg, still(None), dt).unwrap().pitch;
        if k == (cfg.accel_after_s / dt) as usize - 1 {
            at_wait = p;
        }
        end = p;
    }
    // Before the wait is over nothing pulls the pitch off the flat-foot value …
    assert!((at_wait - 0.2).abs() < 0.03, "{at_wait}");
    // … after it the accelerometer brings it toward 0: the error poles of s² + kp s + ki
    // (−0.29 and −1.71 /s with the defaults) take 0.2 rad below 0.01 rad within 15 s.
    assert!(end.abs() < 0.01, "{end}");
}

fn model() -> stance_model::Model<5> {
    stance_model::Model::from_urdf_str(include_str!("../../../../config/model/prosthesis.urdf"))
        .unwrap()
}

/// The foot angle map agrees with the model's foot frame, and the flat-foot pitch puts the
/// foot level.
#[test]
fn foot_angle_follows_the_model_and_flat_pitch_levels_the_foot() {
    let m = model();
    let foot = m.frame("foot").unwrap();
    let map = FootAngle::from_model(&m, foot).unwrap();
    for (p, k, a) in [(0.2, 0.3, 0.05), (-0.1, 0.8, -0.3), (0.0, 0.0, 0.0)] {
        let q = stance_model::Coords::<5>::from([0.0, 0.0, p, k, a]);
        let angle = m.frame_pose(&q, foot).unwrap().angle;
        assert!((p + map.relative([k, a]) - angle).abs() < 1e-12);
        let flat = -map.relative([k, a]);
        let q = stance_model::Coords::<5>::from([0.0, 0.0, flat, k, a]);
        assert!(m.frame_pose(&q, foot).unwrap().angle.abs() < 1e-12);
    }
}

/// The detector: still in stance for `flat_min_s` → the flat-foot pitch; turning (a rocker),
/// in swing or without joints → none.
#[test]
fn flat_foot_needs_stance_a_still_foot_and_time() {
    let m = model();
    let map = FootAngle::from_model(&m, m.frame("foot").unwrap()).unwrap();
    let cfg = PitchConfig::default();
    let joints = ([0.3, 0.1], [0.5, 0.5]);
    // Thigh rate that keeps the foot still with these joint rates.
    let still = -map.relative_rate(joints.1);
    let mut d = FlatFoot::new(map);
    let dt = 1e-3;
    let mut t = 0.0;
    let mut first = None;
    for k in 0..30 {
        if d.step(&cfg, true, Some(still), Some(joints), t).is_some() && first.is_none() {
            first = Some(k);
        }
        t += dt;
    }
    assert_eq!(first, Some((cfg.flat_min_s / dt).round() as usize));
    let p = d.step(&cfg, true, Some(still), Some(joints), t).unwrap();
    assert!((p + map.relative(joints.0)).abs() < 1e-12);
    // A rocker turns the foot at 3 rad/s: not flat; and it must be still again for a while.
    assert!(
        d.step(&cfg, true, Some(still + 3.0), Some(joints), t)
            .is_none()
    );
    assert!(
        d.step(&cfg, true, Some(still), Some(joints), t + dt)
            .is_none()
    );
    assert!(
        d.step(&cfg, false, Some(still), Some(joints), t + 1.0)
            .is_none()
    );
    assert!(d.step(&cfg, true, None, Some(joints), t + 2.0).is_none());
    assert!(d.step(&cfg, true, Some(still), None, t + 3.0).is_none());
}

/// The first flat foot after a pitch taken from a spoiled accelerometer anchors the pitch
/// and leaves the bias alone: run through the integral gain, the acquisition error (here
/// 0.15 rad) would teach the filter a bias of ≈ ik_ki·0.15/ik_kp that takes tens of seconds
/// to unlearn and drifts every swing.
#[test]
fn the_first_flat_foot_anchors_the_pitch_without_teaching_a_bias() {
    let cfg = PitchConfig::default();
    let mut f = PitchFilter::default();
    let dt = 1e-3;
    let mut worst = 0.0f64;
    let mut bias_worst = 0.0f64;
    // No gyro bias at all; the accelerometer is 0.15 rad off (the hip accelerating).
    for k in 0..6_000 {
        let t = k as f64 * dt;
        let (th, _) = truth(t);
        let mut input = imu(t, 0.0);
        input.accel_xz = Some((G * (th + 0.15).sin(), G * (th + 0.15).cos()));
        input.flat_foot = ((t % 1.2) > 0.2 && (t % 1.2) < 0.6).then_some(th);
        let e = f.step(&cfg, input, dt).unwrap();
        // From the second stride on, where the gains alone would have settled the pitch too.
        if t > 1.2 {
            worst = worst.max((e.pitch - th).abs());
            bias_worst = bias_worst.max(e.bias.abs());
        }
    }
    assert!(
        worst < 1e-3,
        "pitch error from the second stride: {worst} rad"
    );
    assert!(
        bias_worst < 1e-4,
        "bias learnt from the acquisition: {bias_worst} rad/s"
    );
}
