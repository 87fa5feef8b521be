//! The pitch filter against synthetic IMU data of a known thigh motion with a gyro bias.

use stance_estimate::PitchConfig;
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
                accel_xz: None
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
                accel_xz: Some((0.0, G))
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
                accel_xz: Some((0.0, G))
            },
            1e-3
        )
        .is_none()
    );
}
