//! Joint angles (passed through after checks) and filtered joint velocities.

use stance_msgs::{JointReading, N_JOINTS, sensor_valid};

use crate::config::JointConfig;

/// First-order low-pass y ← y + α (u − y), α = dt / (dt + 1/(2π f_c)) (the backward-Euler
/// discretisation of 1/(1 + s/(2π f_c)); exact DC gain, no overshoot for any dt).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LowPass {
    value: Option<f64>,
}

impl LowPass {
    /// Filters `u` over `dt` (s) with cut-off `cutoff_hz`; the first input passes unchanged.
    pub fn step(&mut self, u: f64, dt: f64, cutoff_hz: f64) -> f64 {
        let y = match self.value {
            None => u,
            Some(y) => {
                let rc = 1.0 / (2.0 * core::f64::consts::PI * cutoff_hz);
                y + dt / (dt + rc) * (u - y)
            }
        };
        self.value = Some(y);
        y
    }

    /// Forgets the state.
    pub fn reset(&mut self) {
        self.value = None;
    }
}

/// One joint's estimate.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointEstimate {
    /// Angle (rad).
    pub position: f64,
    /// Filtered velocity (rad/s).
    pub velocity: f64,
}

/// Per-joint filters.
#[derive(Debug, Clone, Copy, Default)]
pub struct JointFilter {
    velocity: [LowPass; N_JOINTS],
    last_position: [Option<f64>; N_JOINTS],
}

impl JointFilter {
    /// Forgets all state (after a gap).
    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// Angles and filtered velocities of both joints, or `None` if any joint's reading is
    /// flagged invalid, non-finite or out of range. `dt` > 0 (s).
    pub fn step(
        &mut self,
        cfg: &JointConfig,
        joints: &[JointReading; N_JOINTS],
        valid_bits: u32,
        dt: Option<f64>,
    ) -> Option<[JointEstimate; N_JOINTS]> {
        let mut out = [JointEstimate::default(); N_JOINTS];
        let mut ok = true;
        for (j, (r, (o, (lp, last)))) in joints
            .iter()
            .zip(
                out.iter_mut()
                    .zip(self.velocity.iter_mut().zip(self.last_position.iter_mut())),
            )
            .enumerate()
        {
            let (lo, hi) = cfg.position_range.get(j).copied().unwrap_or((0.0, 0.0));
            let pos_ok = valid_bits & (sensor_valid::JOINT_POSITION << j) != 0
                && r.position.is_finite()
                && r.position >= lo
                && r.position <= hi;
            if !pos_ok {
                // The derivative across a missing angle would be wrong: restart.
                *last = None;
                lp.reset();
                ok = false;
                continue;
            }
            let drive_ok = cfg.use_drive_velocity
                && valid_bits & (sensor_valid::JOINT_VELOCITY << j) != 0
                && r.velocity.is_finite()
                && r.velocity.abs() <= cfg.max_velocity;
            let raw = if drive_ok {
                Some(r.velocity)
            } else {
                match (*last, dt) {
                    (Some(p), Some(dt)) => Some((r.position - p) / dt),
                    _ => None,
                }
            };
            *last = Some(r.position);
            let Some(raw) = raw.filter(|v| v.is_finite() && v.abs() <= cfg.max_velocity) else {
                lp.reset();
                ok = false;
                continue;
            };
            let v = if cfg.velocity_cutoff_hz > 0.0 {
                lp.step(raw, dt.unwrap_or(0.0), cfg.velocity_cutoff_hz)
            } else {
                raw
            };
            *o = JointEstimate {
                position: r.position,
                velocity: v,
            };
        }
        ok.then_some(out)
    }
}
