//! Planar thigh pitch from the IMU: a Mahony-type complementary filter with gyro-bias
//! estimation.
//!
//! The IMU frame is the thigh frame (x forward, z along the thigh towards the hip when
//! upright). Pitch θ is the planar angle about −y, so the measured pitch rate is
//! ω = −gyro_y. At rest the accelerometer reads the specific force (0, +g) of the world
//! rotated into the thigh: f = (g sin θ, g cos θ), so θ_acc = atan2(f_x, f_z). The filter,
//! with e = wrap(θ_acc − θ̂) and ω = ω_true + b (constant gyro bias b):
//!
//!   θ̂̇ = ω − b̂ + k_p e,    b̂̇ = −k_i e,
//!
//! linear error dynamics s² + k_p s + k_i for (θ̃, b̃): both converge for k_p, k_i > 0.
//! The rate is integrated with the trapezoidal rule (the mean of the step's two gyro
//! readings).
//!
//! Two corrections, never at once:
//!
//! - **flat foot** (stance, the foot not turning): the encoders give the pitch exactly,
//!   θ_ik = the pitch at which the foot is level (inverse kinematics of knee and ankle), and
//!   e = wrap(θ_ik − θ̂) with the gains `ik_kp`, `ik_ki` (as in the study's §7.3: in stance
//!   the base state comes from flat-foot kinematics);
//! - **accelerometer**, only when no flat foot was seen for `accel_after_s`: trusted while
//!   | ‖f‖ − g | ≤ tol · g. While walking it is off: the hip's accelerations in stance and
//!   the thigh's in swing tilt the specific force away from gravity, and the gyro, with the
//!   bias the flat phases estimate, carries the pitch through rockers and swing.
//!
//! **Anchoring.** A pitch taken from the accelerometer (the first reading, or the corrections
//! long after the last flat foot) is off by whatever the thigh's acceleration was. The first
//! flat foot after it sets the pitch to θ_ik at once, without touching the bias: run through
//! the integral gain, that one acquisition error E would move the bias by ≈ ik_ki·E/ik_kp (a
//! 0.05 rad start gave 5 mrad/s, 10 s to unlearn, drifting the swing by 2–3 mrad). From then
//! on the flat phases correct through the gains.
//!
//! Without a correction the filter integrates the gyro. The device quaternion is not used:
//! the planar filter keeps the bias estimate and the gains under this crate's control.

use crate::config::PitchConfig;

/// The filter's state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PitchFilter {
    pitch: Option<f64>,
    bias: f64,
    /// The previous step's measured rate (rad/s), for the trapezoidal integration.
    last_rate: Option<f64>,
    /// Time since the last flat-foot correction (s), `None` before the first.
    since_flat: Option<f64>,
    /// The pitch rests on a flat-foot fix (not on the accelerometer, or nothing yet).
    anchored: bool,
}

/// One IMU reading as the filter sees it; `None` for a reading whose bit is clear.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuInput {
    /// Gyro y (rad/s, about +y in the IMU frame).
    pub gyro_y: Option<f64>,
    /// Specific force x and z in the IMU frame (m/s²).
    pub accel_xz: Option<(f64, f64)>,
    /// The pitch at which the foot is flat (rad), when the foot is flat on the ground now.
    pub flat_foot: Option<f64>,
}

/// Pitch and its rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PitchEstimate {
    /// Thigh pitch (rad, positive forward).
    pub pitch: f64,
    /// Pitch rate, bias-corrected (rad/s).
    pub rate: f64,
    /// Gyro-bias estimate b̂ on the pitch rate (rad/s).
    pub bias: f64,
}

fn wrap(a: f64) -> f64 {
    let two_pi = 2.0 * core::f64::consts::PI;
    (a + core::f64::consts::PI).rem_euclid(two_pi) - core::f64::consts::PI
}

impl PitchFilter {
    /// The current bias estimate (rad/s).
    pub fn bias(&self) -> f64 {
        self.bias
    }

    /// Forgets the pitch (re-initialised from the next trusted accelerometer reading);
    /// keeps the bias, which changes slowly.
    pub fn reset_pitch(&mut self) {
        self.pitch = None;
        self.last_rate = None;
        self.anchored = false;
    }

    /// Moves the pitch by `change` (rad), the bias and the anchoring untouched: the sole's tilt
    /// estimate changed by it at a stride boundary, the first flat foot of a stance
    /// ([`crate::level`]).
    pub fn shift(&mut self, change: f64) {
        if let Some(p) = self.pitch.as_mut() {
            *p = wrap(*p + change);
        }
    }

    /// Advances by `dt` (s, ≥ 0). `None` until initialised or while the gyro is invalid.
    pub fn step(&mut self, cfg: &PitchConfig, imu: ImuInput, dt: f64) -> Option<PitchEstimate> {
        let gyro = imu
            .gyro_y
            .filter(|g| g.is_finite() && g.abs() <= cfg.max_rate);
        let tilt = imu.accel_xz.and_then(|(fx, fz)| {
            let norm = fx.hypot(fz);
            let ok = fx.is_finite()
                && fz.is_finite()
                && norm <= cfg.max_accel
                && (norm - cfg.gravity).abs() <= cfg.accel_tolerance * cfg.gravity;
            ok.then(|| fx.atan2(fz))
        });
        let Some(g) = gyro else {
            self.last_rate = None;
            return None;
        };
        let omega = -g;
        // Trapezoidal: the rate over the step is the mean of its two ends (Euler's one-sided
        // rate lags the thigh by half a step, ~1 mrad at the swing's 2–3 rad/s).
        let mean_rate = self.last_rate.map_or(omega, |w| 0.5 * (w + omega));
        self.last_rate = Some(omega);
        let flat = imu.flat_foot.filter(|p| p.is_finite());
        self.since_flat = match (flat, self.since_flat) {
            (Some(_), _) => Some(0.0),
            (None, Some(s)) => Some(s + dt),
            (None, None) => None,
        };
        let accel_ok = self.since_flat.is_none_or(|s| s >= cfg.accel_after_s);
        // The correction of this step: (measured pitch, kp, ki).
        let correction = match (flat, tilt) {
            (Some(p), _) => Some((p, cfg.ik_kp, cfg.ik_ki)),
            (None, Some(t)) if accel_ok => Some((t, cfg.kp, cfg.ki)),
            _ => None,
        };
        // The first flat foot after an accelerometer pitch anchors it (module header).
        let anchor = flat.filter(|_| !self.anchored);
        let theta = match (self.pitch, anchor, correction) {
            (None, _, None) => return None,
            (None, _, Some((p, _, _))) => p,
            (Some(_), Some(p), _) => p,
            (Some(th), None, c) => {
                // Predict with the gyro, then correct the prediction: a measurement of t_k is
                // compared with the estimate of t_k, not of t_k−1 (that would lag the pitch by
                // the rate × one step, ~2 mrad at 2 rad/s).
                let predicted = th + (mean_rate - self.bias) * dt;
                let (e, kp, ki) =
                    c.map_or((0.0, 0.0, 0.0), |(p, kp, ki)| (wrap(p - predicted), kp, ki));
                self.bias = (self.bias - ki * e * dt).clamp(-cfg.max_bias, cfg.max_bias);
                wrap(predicted + kp * e * dt)
            }
        };
        self.pitch = Some(theta);
        self.anchored = match correction {
            Some(_) => flat.is_some(),
            None => self.anchored,
        };
        Some(PitchEstimate {
            pitch: theta,
            rate: omega - self.bias,
            bias: self.bias,
        })
    }
}
