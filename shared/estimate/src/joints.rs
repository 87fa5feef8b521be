//! Joint angles (passed through after checks) and filtered joint velocities, and the check
//! that the encoder and the drive's velocity tell the same story: over the last
//! `agreement_window_s` the angle must have moved by the integral of the velocity, within
//! `agreement_tolerance`; and while the angle stays bit-identical, the velocity beyond a
//! dead band of [`STUCK_DEAD_BAND`] must not integrate past that tolerance either (a slow
//! joint moves too little in one window for the first check, but a frozen encoder falls
//! behind it all the same). A stuck encoder (the angle frozen while the joint moves) or a
//! velocity that lies makes the joint invalid; after such a disagreement the joint stays
//! invalid while its angle is bit-identical to the one it had then (a frozen encoder), so
//! damping that slows the leg does not make the stuck reading look good again.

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

/// Samples kept for the agreement check (at 1 kHz, 64 ms).
const AGREEMENT_HISTORY: usize = 64;

/// Velocity below which an unchanged angle is no sign of a stuck encoder (rad/s): a drive's
/// velocity offset at rest, well above a 14-bit encoder's resolution per cycle at that speed.
pub const STUCK_DEAD_BAND: f64 = 0.2;

/// One joint's history for the agreement check: (t, angle, ∫ velocity dt), a ring.
#[derive(Debug, Clone, Copy)]
struct Agreement {
    ring: [(f64, f64, f64); AGREEMENT_HISTORY],
    len: usize,
    head: usize,
    integral: f64,
    /// The angle a disagreement was found at, while it has not changed.
    frozen: Option<f64>,
    /// The last angle, and the velocity beyond the dead band integrated since it came.
    unchanged: Option<(f64, f64)>,
}

impl Default for Agreement {
    fn default() -> Self {
        Self {
            ring: [(0.0, 0.0, 0.0); AGREEMENT_HISTORY],
            len: 0,
            head: 0,
            integral: 0.0,
            frozen: None,
            unchanged: None,
        }
    }
}

impl Agreement {
    /// Adds a sample at `t` and says whether the angle and the integrated velocity
    /// disagree over the window.
    fn disagrees(&mut self, cfg: &JointConfig, t: f64, q: f64, v: f64, dt: f64) -> bool {
        if let Some(f) = self.frozen {
            if q == f {
                return true;
            }
            self.frozen = None;
            self.len = 0;
        }
        // Trapezoid with the previous velocity would need it kept; the rectangle with the
        // newest one errs by |Δv| dt / 2 per step, inside the tolerance.
        self.integral += v * dt;
        if let Some(slot) = self.ring.get_mut(self.head) {
            *slot = (t, q, self.integral);
        }
        self.head = (self.head + 1) % AGREEMENT_HISTORY;
        self.len = (self.len + 1).min(AGREEMENT_HISTORY);
        // The newest sample at least the window old.
        let old = (1..=self.len)
            .map(|back| (self.head + AGREEMENT_HISTORY - 1 - (back - 1)) % AGREEMENT_HISTORY)
            .filter_map(|i| self.ring.get(i))
            .find(|(ti, _, _)| t - ti >= cfg.agreement_window_s);
        let beyond = v.signum() * (v.abs() - STUCK_DEAD_BAND).max(0.0) * dt;
        let still = match self.unchanged {
            Some((last, acc)) if last == q => acc + beyond,
            _ => 0.0,
        };
        self.unchanged = Some((q, still));
        let window_bad = old.is_some_and(|&(_, q0, i0)| {
            ((self.integral - i0) - (q - q0)).abs() > cfg.agreement_tolerance
        });
        let bad = window_bad || still.abs() > cfg.agreement_tolerance;
        if bad {
            self.frozen = Some(q);
        }
        bad
    }
}

/// Per-joint filters.
#[derive(Debug, Clone, Copy, Default)]
pub struct JointFilter {
    velocity: [LowPass; N_JOINTS],
    last_position: [Option<f64>; N_JOINTS],
    agreement: [Agreement; N_JOINTS],
    disagreements: u64,
}

impl JointFilter {
    /// Forgets all state (after a gap), except a frozen encoder and the count.
    pub fn reset(&mut self) {
        let frozen = self.agreement.map(|a| a.frozen);
        let n = self.disagreements;
        *self = Self::default();
        for (a, f) in self.agreement.iter_mut().zip(frozen) {
            a.frozen = f;
        }
        self.disagreements = n;
    }

    /// Samples on which a joint's encoder and velocity disagreed.
    pub fn disagreements(&self) -> u64 {
        self.disagreements
    }

    /// Angles and filtered velocities of both joints at time `t` (s), or `None` if any
    /// joint's reading is flagged invalid, non-finite, out of range, or its encoder and
    /// velocity disagree. `dt` > 0 (s).
    pub fn step(
        &mut self,
        cfg: &JointConfig,
        joints: &[JointReading; N_JOINTS],
        valid_bits: u32,
        t: f64,
        dt: Option<f64>,
    ) -> Option<[JointEstimate; N_JOINTS]> {
        let mut out = [JointEstimate::default(); N_JOINTS];
        let mut ok = true;
        for (j, (r, (o, ((lp, last), agree)))) in joints
            .iter()
            .zip(
                out.iter_mut().zip(
                    self.velocity
                        .iter_mut()
                        .zip(self.last_position.iter_mut())
                        .zip(self.agreement.iter_mut()),
                ),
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
            // Only the drive's own velocity is independent of the encoder.
            if drive_ok
                && cfg.agreement_window_s > 0.0
                && agree.disagrees(cfg, t, r.position, r.velocity, dt.unwrap_or(0.0))
            {
                self.disagreements += 1;
                *last = None;
                lp.reset();
                ok = false;
                continue;
            }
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
