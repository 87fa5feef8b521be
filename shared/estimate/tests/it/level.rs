//! The sole's tilt from gravity over a stride, with the pitch filter, against a synthetic
//! walk of known truth: a thigh swinging at the stride frequency, an IMU point whose world
//! acceleration averages to zero over each stride (or to a known speed change), and
//! flat-foot kinematics that read the pitch at which the sole would be level while the sole
//! really stands tilted by ψ (soft ground under a loaded heel).

use stance_estimate::PitchConfig;
use stance_estimate::level::SoleLevel;
use stance_estimate::pitch::{ImuInput, PitchFilter};

const G: f64 = 9.81;
const DT: f64 = 1e-3;
/// Stride period (s) and the flat part of each stance (s into the stride).
const STRIDE: f64 = 1.15;
const FLAT: (f64, f64) = (0.2, 0.5);
const TAU: f64 = 2.0 * core::f64::consts::PI;

fn pitch(t: f64) -> (f64, f64) {
    let w = TAU / STRIDE;
    (0.1 + 0.35 * (w * t).sin(), 0.35 * w * (w * t).cos())
}

/// Periodic world acceleration of the IMU point (m/s², zero mean over a stride) plus, in
/// stride `n`, a constant `extra(n)` forward: a walk speeding up.
fn accel_world(t: f64, extra: f64) -> (f64, f64) {
    let w = TAU / STRIDE;
    (2.0 * (2.0 * w * t).sin() + extra, 1.0 * (w * t).cos())
}

struct Walked {
    level: SoleLevel,
    /// Largest |θ̂ − θ| over the last three strides (rad).
    late_error: f64,
}

/// Walks `strides` strides with the sole at `psi` (rad, toe up), the fusion wiring of
/// fusion.rs: a stride boundary at the first flat foot of each stance (the pitch moved by
/// the tilt's change),
/// flat-foot pitch + ψ̂, the hip's velocity from `velocity(n, v)` (None: not known).
fn walk(
    cfg: &PitchConfig,
    strides: usize,
    psi: f64,
    extra: impl Fn(usize) -> f64,
    velocity: impl Fn(usize, f64) -> Option<[f64; 2]>,
    stride_length: impl Fn(usize) -> f64,
) -> Walked {
    let mut filter = PitchFilter::default();
    let mut level = SoleLevel::default();
    let mut late_error = 0.0f64;
    let mut t = 0.0;
    let mut v = 1.0;
    let mut in_stance_flat = false;
    for n in 0..strides {
        let length = stride_length(n);
        let steps = (length / DT).round() as usize;
        for i in 0..steps {
            let phase = i as f64 * DT;
            // The stride's own clock runs over `length`; the thigh keeps its 1.15 s swing.
            let (th, thd) = pitch(t);
            let (ax, az) = accel_world(t, extra(n));
            // Body from world for the thigh turned by θ about −y.
            let (wx, wz) = (ax, az + G);
            let (s, c) = th.sin_cos();
            let f = (wx * c + wz * s, -wx * s + wz * c);
            let flat = (FLAT.0..FLAT.1).contains(&phase);
            if phase == 0.0 {
                in_stance_flat = false; // heel strike
            }
            if flat && !in_stance_flat {
                in_stance_flat = true;
                let change = level.stride_boundary(cfg, velocity(n, v));
                filter.shift(change);
            }
            let flat_foot = flat.then(|| th - psi + level.tilt());
            let out = filter
                .step(
                    cfg,
                    ImuInput {
                        gyro_y: Some(-thd + 0.004),
                        accel_xz: Some(f),
                        flat_foot,
                    },
                    DT,
                )
                .unwrap();
            level.accumulate(cfg, Some(out.pitch), Some(f), DT);
            v += extra(n) * DT;
            if n + 3 >= strides {
                late_error = late_error.max((out.pitch - th).abs());
            }
            t += DT;
        }
    }
    Walked { level, late_error }
}

fn steady(_: usize) -> f64 {
    0.0
}

fn known_velocity(_: usize, v: f64) -> Option<[f64; 2]> {
    Some([v, 0.0])
}

fn regular(_: usize) -> f64 {
    STRIDE
}

#[test]
fn gravity_over_the_strides_finds_the_soles_tilt_and_the_true_pitch() {
    let cfg = PitchConfig::default();
    let psi = 0.02;
    let w = walk(&cfg, 20, psi, steady, known_velocity, regular);
    assert!(
        (w.level.tilt() - psi).abs() < 1.5e-3,
        "tilt {} for a sole at {psi}",
        w.level.tilt()
    );
    assert!(w.late_error < 3e-3, "pitch error {} rad", w.late_error);
    assert_eq!(w.level.strides(), (19, 0));
    // The reference point: without the estimate the kinematics leave the pitch ψ off.
    let off = PitchConfig {
        level_gain: 0.0,
        ..cfg
    };
    let w = walk(&off, 20, psi, steady, known_velocity, regular);
    assert!(w.late_error > 0.8 * psi, "pitch error {} rad", w.late_error);
    assert_eq!(w.level.tilt(), 0.0);
}

/// On level ground the estimate stays at zero (within the stride-to-stride residue).
#[test]
fn a_level_sole_stays_level() {
    let w = walk(
        &PitchConfig::default(),
        20,
        0.0,
        steady,
        known_velocity,
        regular,
    );
    assert!(w.level.tilt().abs() < 1.5e-3, "tilt {}", w.level.tilt());
    assert!(w.late_error < 3e-3, "pitch error {} rad", w.late_error);
}

/// A walk that speeds up by 0.5 m/s per stride from stride 10 on: the base velocity's
/// change accounts for it. Without the base velocity those strides are refused, so the
/// speed change (0.05 rad of apparent tilt) never enters the estimate.
#[test]
fn a_change_of_speed_is_taken_out_or_the_stride_is_refused() {
    let cfg = PitchConfig::default();
    let psi = 0.02;
    let speeding = |n: usize| if n >= 10 { 0.5 / STRIDE } else { 0.0 };
    let w = walk(&cfg, 16, psi, speeding, known_velocity, regular);
    assert!(
        (w.level.tilt() - psi).abs() < 1.5e-3,
        "tilt {} while speeding up",
        w.level.tilt()
    );
    let unknown = |n: usize, v: f64| (n < 10).then_some([v, 0.0]);
    let w = walk(&cfg, 16, psi, speeding, unknown, regular);
    // Strides 10… end with no velocity (stride 9 too: its end is stride 10's start).
    assert_eq!(w.level.strides(), (9, 6));
    assert!(
        (w.level.tilt() - psi).abs() < 3e-3,
        "tilt {}",
        w.level.tilt()
    );
}

/// A stride 40 % longer than the last (a stop, a stumble) is not steady walking.
#[test]
fn an_irregular_stride_is_refused() {
    let cfg = PitchConfig::default();
    let length = |n: usize| if n == 8 { 1.4 * STRIDE } else { STRIDE };
    let w = walk(&cfg, 12, 0.02, steady, known_velocity, length);
    // Stride 8 itself, and stride 9, 29 % shorter than stride 8.
    assert_eq!(w.level.strides(), (9, 2));
}

/// The correction is taken at the stride's boundary and returned, for the pitch to move by
/// the same.
#[test]
fn the_correction_is_taken_at_the_boundary() {
    let cfg = PitchConfig::default();
    let mut level = SoleLevel::default();
    // The estimate was 0.01 rad high all along: gravity turned by it.
    let delta: f64 = 0.01;
    let f = (-G * delta.sin(), G * delta.cos());
    assert_eq!(level.stride_boundary(&cfg, Some([1.0, 0.0])), 0.0);
    for _ in 0..1150 {
        level.accumulate(&cfg, Some(0.0), Some(f), DT);
    }
    assert_eq!(level.tilt(), 0.0);
    let change = level.stride_boundary(&cfg, Some([1.0, 0.0]));
    assert!((change + cfg.level_gain * delta).abs() < 1e-9, "{change}");
    assert_eq!(level.tilt(), change);
    assert_eq!(level.strides(), (1, 0));
    // An unusable reading spoils the stride.
    for k in 0..1150 {
        let a = if k == 500 {
            Some((f64::NAN, G))
        } else {
            Some(f)
        };
        level.accumulate(&cfg, Some(0.0), a, DT);
    }
    assert_eq!(level.stride_boundary(&cfg, Some([1.0, 0.0])), 0.0);
    assert_eq!(level.strides(), (1, 1));
    // An accelerometer reading 10 % high (a scale fault) tilted by 0.05 rad: its mean is not
    // gravity's magnitude, so it moves nothing.
    let tilted = (-1.1 * G * 0.05f64.sin(), 1.1 * G * 0.05f64.cos());
    for _ in 0..1150 {
        level.accumulate(&cfg, Some(0.0), Some(tilted), DT);
    }
    assert_eq!(level.stride_boundary(&cfg, Some([1.0, 0.0])), 0.0);
    assert_eq!(level.strides(), (1, 2));
}
