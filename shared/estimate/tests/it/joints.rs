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
    // The ankle ramps at 0.8 rad/s; the knee at 1.5 rad/s, as its drive says.
    let mut last = None;
    for k in 0..400 {
        let t = k as f64 * dt;
        let r = readings([0.5 + 1.5 * t, 0.1 + 0.8 * t], [1.5, 99.0]);
        last = f.step(&cfg, &r, bits, t, (k > 0).then_some(dt));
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
        f.step(&cfg, &readings([0.5, 0.0], [0.0; 2]), ALL, 0.0, None)
            .is_some()
    );
    assert!(
        f.step(
            &cfg,
            &readings([3.0, 0.0], [0.0; 2]),
            ALL,
            0.001,
            Some(1e-3)
        )
        .is_none()
    );
    assert!(
        f.step(
            &cfg,
            &readings([0.5, f64::NAN], [0.0; 2]),
            ALL,
            0.002,
            Some(1e-3)
        )
        .is_none()
    );
    let no_knee = ALL & !sensor_valid::JOINT_POSITION;
    assert!(
        f.step(
            &cfg,
            &readings([0.5, 0.0], [0.0; 2]),
            no_knee,
            0.003,
            Some(1e-3)
        )
        .is_none()
    );
    // A velocity above the limit with no angle history to fall back on is refused.
    let mut g = JointFilter::default();
    assert!(
        g.step(&cfg, &readings([0.5, 0.0], [50.0, 0.0]), ALL, 0.0, None)
            .is_none()
    );
}

/// The knee swings as 0.8 + 0.6 sin(2π t) with a −8 rad/s velocity step decaying over
/// 20 ms at 0.5 s (an impact: the angle is continuous), quantised to 14 bits, velocity with
/// 0.01 rad/s of noise: exact (q, q̇) at time t.
fn swing(t: f64) -> (f64, f64) {
    let w = 2.0 * std::f64::consts::PI;
    let (mut q, mut v) = (0.8 + 0.6 * (w * t).sin(), 0.6 * w * (w * t).cos());
    if t >= 0.5 {
        let s = t - 0.5;
        v += -8.0 * (-s / 0.02).exp();
        q += -8.0 * 0.02 * (1.0 - (-s / 0.02).exp());
    }
    (q, v)
}

fn quantised(q: f64) -> f64 {
    let lsb = std::f64::consts::TAU / 16384.0;
    (q / lsb).round() * lsb
}

#[test]
fn encoder_and_velocity_that_agree_are_always_valid_impacts_included() {
    let cfg = JointConfig::default();
    let mut f = JointFilter::default();
    let dt = 1e-3;
    let mut noise = 0.3f64;
    for k in 0..3000 {
        let t = k as f64 * dt;
        let (q, v) = swing(t);
        noise = (noise * 3.7 * (1.0 - noise)).clamp(0.01, 0.99); // logistic map in (0, 1)
        let r = readings([quantised(q), 0.0], [v + 0.02 * (noise - 0.5), 0.0]);
        assert!(
            f.step(&cfg, &r, ALL, t, (k > 0).then_some(dt)).is_some(),
            "t = {t}: q {q}, q̇ {v}"
        );
    }
    assert_eq!(f.disagreements(), 0);
}

#[test]
fn a_stuck_encoder_is_invalid_within_20_ms_and_while_it_stays_stuck() {
    let cfg = JointConfig::default();
    let mut f = JointFilter::default();
    let dt = 1e-3;
    // The knee moves at about 3.6 rad/s at 0.95 s (see `swing`), when the encoder sticks;
    // it stays stuck until 1.5 s while the drive's velocity goes on.
    let stuck_from = 950;
    let stuck_to = 1500;
    let mut held = 0.0;
    let mut first_invalid = None;
    for k in 0..2000u64 {
        let t = k as f64 * dt;
        let (q, v) = swing(t);
        let mut qr = quantised(q);
        if k == stuck_from {
            held = qr;
        }
        if (stuck_from..stuck_to).contains(&k) {
            qr = held;
        }
        let ok = f
            .step(
                &cfg,
                &readings([qr, 0.0], [v, 0.0]),
                ALL,
                t,
                (k > 0).then_some(dt),
            )
            .is_some();
        if k < stuck_from {
            assert!(ok, "t = {t}: valid before the fault");
        }
        if !ok && first_invalid.is_none() {
            first_invalid = Some(k);
        }
        if let Some(i) = first_invalid
            && k < stuck_to
        {
            // However slow the knee gets (it turns around at 1.25 s), a stuck reading
            // stays refused.
            assert!(!ok || k < i, "t = {t}: a stuck encoder was taken again");
        }
        if k >= stuck_to + 25 {
            assert!(
                ok,
                "t = {t}: still invalid 25 ms after the encoder came back"
            );
        }
    }
    let i = first_invalid.expect("the stuck encoder was never refused");
    assert!(
        i - stuck_from <= 20,
        "refused {} ms after it stuck",
        i - stuck_from
    );
}
