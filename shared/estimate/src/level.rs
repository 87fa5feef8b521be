//! The sole's tilt while the foot stands "flat", from gravity averaged over a stride.
//!
//! Flat-foot kinematics ([`crate::flat`]) take the sole for level, φ = 0. A loaded foot on
//! soft ground stands tilted — on sand the heel, which carries most of the load, sinks
//! deeper and the sole stays ~0.015 rad toe-up through the flat phase — and on a slope φ is
//! the slope: the kinematics then read the pitch off by −φ. Gravity does not depend on the
//! ground. Over one stride of steady walking the IMU's velocity returns to itself, so its
//! mean acceleration is ~0 and the mean specific force, turned into the world with the
//! estimated pitch θ̂ = θ + δ, is gravity turned by the stride's mean error δ̄:
//!
//!   f̄_w = (1/T) Σ R(θ̂) f dt = R(δ̄)·(0, g) + Δv/T,   δ̄ = −atan2(f̄_x − Δv_x/T, f̄_z − Δv_z/T)
//!
//! with R(θ̂) f = (f_x cos θ̂ − f_z sin θ̂, f_x sin θ̂ + f_z cos θ̂) (the thigh turned by θ about −y)
//! and Δv the change of the hip's velocity between the stride's two ends (the base estimate:
//! a walk that speeds up or slows down). Each stride moves the tilt estimate ψ̂ by −gain·δ̄,
//! clamped to ±`level_max`; the flat-foot kinematics then give the pitch at which the sole
//! is at ψ̂. A stride runs from the first flat foot of one stance to the first of the next,
//! where the kinematics measure the hip's velocity, and its correction is taken there:
//! fusion moves the pitch by the same amount and places the base's pivot afresh under the
//! hip. (Moving only the tilt, the flat phase would pull the pitch to the new target within
//! ~0.1 s while the pivot stays, and the base would slide by the leg's length × the change:
//! 12.7 mm at the first stride of a PD walk.) A stride
//! counts only if every accelerometer reading and pitch in it was valid, its length is
//! within `level_stride_s` and within [`STEADY_STRIDE_CHANGE`] of the last one's, both ends
//! have a base velocity, the mean specific force (less Δv/T) is gravity's magnitude within
//! [`GRAVITY_TOLERANCE`] (a biased or broken accelerometer fails that first), and
//! |δ̄| ≤ `level_max_step`. Whatever the accelerometer says, the tilt stays within
//! ±`level_max`.
//!
//! It needs an accelerometer that reads the mean over its sample period, as an IMU's
//! decimation filter gives: instantaneous samples alias the foot's impacts (on the rigid
//! floor a stride's mean of them was 0.2 rad off gravity).

use crate::config::PitchConfig;

/// A stride longer or shorter than the last by more than this fraction is not steady walking
/// (a start, a stop, a stumble): its mean acceleration is not ~0, and it is not used.
pub const STEADY_STRIDE_CHANGE: f64 = 0.25;

/// A stride whose mean specific force (less the speed change) is farther than this share
/// from `gravity` in magnitude is not used: over a whole stride it is gravity itself, so a
/// larger difference is an accelerometer fault, not a tilt.
pub const GRAVITY_TOLERANCE: f64 = 0.05;

/// The estimator's state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SoleLevel {
    tilt: f64,
    /// Σ R(θ̂) f dt over the open stride (m/s).
    sum: [f64; 2],
    /// Its length so far (s); `None` before the first onset.
    duration: Option<f64>,
    /// Every sample of the open stride was usable.
    usable: bool,
    /// The hip's velocity at the open stride's start (m/s).
    start_velocity: Option<[f64; 2]>,
    /// The last closed stride's length (s).
    last_stride: Option<f64>,
    used: u64,
    refused: u64,
}

impl SoleLevel {
    /// ψ̂: the sole's angle to the world while flat (rad, toe up positive).
    pub fn tilt(&self) -> f64 {
        self.tilt
    }

    /// Strides used and refused so far.
    pub fn strides(&self) -> (u64, u64) {
        (self.used, self.refused)
    }

    /// A gap in the samples: the open stride does not count (the tilt is kept).
    pub fn interrupt(&mut self) {
        self.usable = false;
    }

    /// At the first flat foot of a stance: closes the open stride, takes its correction into
    /// the tilt and returns the change (rad), for the pitch to move by the same; opens the
    /// next stride at the hip's world velocity `base_velocity` (m/s, the latest base
    /// estimate).
    pub fn stride_boundary(&mut self, cfg: &PitchConfig, base_velocity: Option<[f64; 2]>) -> f64 {
        let mut change = 0.0;
        if let Some(duration) = self.duration {
            match self.stride_error(cfg, duration, base_velocity) {
                Some(delta) => {
                    let tilt =
                        (self.tilt - cfg.level_gain * delta).clamp(-cfg.level_max, cfg.level_max);
                    change = tilt - self.tilt;
                    self.tilt = tilt;
                    self.used += 1;
                }
                None => self.refused += 1,
            }
            self.last_stride = Some(duration);
        }
        *self = Self {
            sum: [0.0; 2],
            duration: Some(0.0),
            usable: true,
            start_velocity: base_velocity,
            ..*self
        };
        change
    }

    /// One cycle of `dt` (s) of the open stride: the pitch estimate θ̂ of the cycle (rad) and
    /// the specific force x, z in the IMU frame (m/s²). Nothing before the first boundary.
    pub fn accumulate(
        &mut self,
        cfg: &PitchConfig,
        pitch: Option<f64>,
        accel_xz: Option<(f64, f64)>,
        dt: f64,
    ) {
        let Some(duration) = self.duration.as_mut() else {
            return;
        };
        *duration += dt;
        let sample = match (pitch, accel_xz) {
            (Some(th), Some((fx, fz)))
                if th.is_finite()
                    && fx.is_finite()
                    && fz.is_finite()
                    && fx.hypot(fz) <= cfg.max_accel =>
            {
                let (s, c) = th.sin_cos();
                Some([fx * c - fz * s, fx * s + fz * c])
            }
            _ => None,
        };
        match sample {
            Some(w) => {
                self.sum[0] += w[0] * dt;
                self.sum[1] += w[1] * dt;
            }
            None => self.usable = false,
        }
    }

    /// δ̄ of the stride just closed (rad), or `None` when it does not count.
    fn stride_error(&self, cfg: &PitchConfig, duration: f64, end: Option<[f64; 2]>) -> Option<f64> {
        let (lo, hi) = cfg.level_stride_s;
        let steady = self
            .last_stride
            .is_none_or(|last| (duration - last).abs() <= STEADY_STRIDE_CHANGE * last);
        let (Some(v0), Some(v1)) = (self.start_velocity, end) else {
            return None;
        };
        if !(self.usable && steady && duration >= lo && duration <= hi) {
            return None;
        }
        let fx = self.sum[0] - (v1[0] - v0[0]);
        let fz = self.sum[1] - (v1[1] - v0[1]);
        let mean = fx.hypot(fz) / duration;
        if !mean.is_finite() || (mean - cfg.gravity).abs() > GRAVITY_TOLERANCE * cfg.gravity {
            return None;
        }
        let delta = -fx.atan2(fz);
        (delta.is_finite() && delta.abs() <= cfg.level_max_step).then_some(delta)
    }
}
