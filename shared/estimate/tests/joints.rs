//! Joint angle checks and velocity filtering against analytic responses.

use stance_estimate::JointConfig;
use stance_estimate::joints::{JointFilter, LowPass};
use stance_msgs::{JointReading, sensor_valid};

const ALL: u32 = sensor_valid::joint_all(0) | sensor_valid::joint_all(1);

fn readings(pos: [f64; 2], vel: [f64; 2]) -> [JointReading; 2] {
    let mut r = [JointReading::default(); 2];
    for j in 0..2 {
        r[j].position = pos[j];
        r[j].velocity = vel[j];
    }
    r
}

/// The continuous first-order step response 1 − e^(−t/RC): the discretisation must match
/// it to O(dt) and have unit DC gain.
#[test]
fn low_pass_follows_the_first_order_step_response() {
    let fc = 10.0;
    let rc = 1.0 / (2.0 * std::f64::consts::PI * fc);
    let dt = 1e-4;
    let mut lp = LowPass::default();
    lp.step(0.0, dt, fc);
    let mut y = 0.0;
    for k in 1..=4000 {
        y = lp.step(1.0, dt, fc);
        let t = k as f64 * dt;
        let exact = 1.0 - (-t / rc).exp();
        assert!((y - exact).abs() < 5e-3, "t = {t}: {y} vs {exact}");
    }
    assert!((y - 1.0).abs() < 1e-6);
}

#[test]
fn differentiates_the_angle_when_the_drive_velocity_is_invalid() {
    let cfg = JointConfig::default();
    let mut f = JointFilter::default();
    let bits = ALL & !(sensor_valid::JOINT_VELOCITY << 1); // ankle velocity missing
    let dt = 1e-3;
    // The ankle ramps at 0.8 rad/s; the knee's drive says 1.5 rad/s.
    let mut last = None;
    for k in 0..400 {
        let t = k as f64 * dt;
        let r = readings([0.5, 0.1 + 0.8 * t], [1.5, 99.0]);
        last = f.step(&cfg, &r, bits, (k > 0).then_some(dt));
        if k == 0 {
            assert!(last.is_none(), "no ankle rate before two angles");
        }
    }
    let e = last.unwrap();
    assert!((e[0].velocity - 1.5).abs() < 1e-9);
    assert!((e[1].velocity - 0.8).abs() < 1e-9);
    assert!((e[1].position - (0.1 + 0.8 * 0.399)).abs() < 1e-12);
}

#[test]
fn out_of_range_or_flagged_angles_are_refused() {
    let cfg = JointConfig::default();
    let mut f = JointFilter::default();
    assert!(
        f.step(&cfg, &readings([0.5, 0.0], [0.0; 2]), ALL, None)
            .is_some()
    );
    assert!(
        f.step(&cfg, &readings([3.0, 0.0], [0.0; 2]), ALL, Some(1e-3))
            .is_none()
    );
    assert!(
        f.step(&cfg, &readings([0.5, f64::NAN], [0.0; 2]), ALL, Some(1e-3))
            .is_none()
    );
    let no_knee = ALL & !sensor_valid::JOINT_POSITION;
    assert!(
        f.step(&cfg, &readings([0.5, 0.0], [0.0; 2]), no_knee, Some(1e-3))
            .is_none()
    );
    // A velocity above the limit with no angle history to fall back on is refused.
    let mut g = JointFilter::default();
    assert!(
        g.step(&cfg, &readings([0.5, 0.0], [50.0, 0.0]), ALL, None)
            .is_none()
    );
}
