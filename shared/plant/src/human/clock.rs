//! The clock-driven human (`sim.human.mode = "walk-clock"`, a disturbance scenario, and
//! `"stand"`): an impedance on the base coordinates (hip x, hip z, thigh pitch) toward a hip
//! path that runs on a clock, taken from the gait data independently of the prosthesis
//! reference, plus a weight-bearing load through the prosthesis stance. It does not wait
//! for the leg: with the foot flat, three foot constraints and three stiff hip springs
//! over-determine the two joints, and the controller and the human fight. That is what
//! this mode is for (robustness against a human who does not walk the reference's gait);
//! `"walk"` ([`super::walk`]) is the consistent default.
//!
//! Walking path (stride phase s ∈ [0, 1), heel strike of the prosthesis at s = 0, period
//! T = 120 / cadence): hip x = v t; hip z = h + (A/2) cos(4π (s − 0.3)), the two-hump pelvic
//! excursion peaking at mid-stance (30 %) and mid-swing (80 %); thigh pitch = the hip angle of
//! the gait data at s (pelvis tilt neglected, as in `shared/gait`). The load is
//! share · m · g · sin(π s / 0.6) during stance (0–60 %), zero in swing, and is carried only
//! as far as the ground carries the foot (scaled by F_n / 50 N below 50 N), so a foot in
//! the air is never pushed into the ground by a clock.

use crate::config::{HumanConfig, HumanMode};
use stance_gait::data::GaitData;

/// Stance ends (toe-off) at this share of the stride, as in the gait data.
pub const TOE_OFF: f64 = super::walk::TOE_OFF;
/// Below this ground normal force (N) the load is scaled down.
const LOAD_GATE_N: f64 = 50.0;
/// Standing: the load ramps in over this time (s).
const STAND_RAMP_S: f64 = 0.5;
/// Gravity (m/s²) for the body-weight share.
const G: f64 = 9.81;

/// Desired base coordinates and their rates.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HipTarget {
    /// x (m), z (m), pitch (rad).
    pub pos: [f64; 3],
    /// Rates (m/s, m/s, rad/s).
    pub vel: [f64; 3],
}

/// The human model, built once from the gait data.
#[derive(Debug, Clone)]
pub struct ClockHuman {
    cfg: HumanConfig,
    period_s: f64,
    /// Stride fraction of each sample, strictly increasing in [0, 1].
    s: Vec<f64>,
    /// Hip angle (rad) of each sample.
    hip: Vec<f64>,
    /// Knee (rad) and ankle (rad) of each sample, for the initial posture.
    knee: Vec<f64>,
    ankle: Vec<f64>,
    x0: f64,
}

impl ClockHuman {
    /// A human walking along `gait` (or standing), starting with the hip at x = `x0`.
    pub fn new(cfg: &HumanConfig, gait: &GaitData, x0: f64) -> Self {
        Self {
            cfg: *cfg,
            period_s: 120.0 / cfg.cadence_spm,
            s: gait.percent.iter().map(|p| p / 100.0).collect(),
            hip: gait.hip.clone(),
            knee: gait.knee.clone(),
            ankle: gait.ankle.clone(),
            x0,
        }
    }

    /// Stride period T (s).
    pub fn stride_period(&self) -> f64 {
        self.period_s
    }

    /// The configuration.
    pub fn config(&self) -> &HumanConfig {
        &self.cfg
    }

    /// Stride phase s ∈ [0, 1) at time t (s).
    pub fn stride_phase(&self, t: f64) -> f64 {
        (t / self.period_s).rem_euclid(1.0)
    }

    /// Linear interpolation of a periodic table at stride phase s: value and slope (1/s of
    /// the stride fraction).
    fn table(&self, values: &[f64], s: f64) -> (f64, f64) {
        let n = self.s.len().min(values.len());
        if n < 2 {
            return (values.first().copied().unwrap_or(0.0), 0.0);
        }
        // Segment i from sample i to i+1; the last closes the stride back to sample 0.
        let i = self.s[..n].partition_point(|&x| x <= s).saturating_sub(1);
        let (s0, v0) = (self.s[i], values[i]);
        let (s1, v1) = if i + 1 < n {
            (self.s[i + 1], values[i + 1])
        } else {
            (self.s[0] + 1.0, values[0])
        };
        let w = (s1 - s0).max(1e-9);
        let slope = (v1 - v0) / w;
        (v0 + slope * (s - s0), slope)
    }

    /// Knee and ankle of the gait data at stride phase s (rad), and their rates at time
    /// scale T (rad/s).
    pub fn joint_posture(&self, s: f64) -> ([f64; 2], [f64; 2]) {
        let (k, dk) = self.table(&self.knee, s);
        let (a, da) = self.table(&self.ankle, s);
        ([k, a], [dk / self.period_s, da / self.period_s])
    }

    /// Where the human wants the hip and thigh at time t (s).
    pub fn target(&self, t: f64) -> HipTarget {
        let c = &self.cfg;
        match c.mode {
            HumanMode::Stand => HipTarget {
                pos: [self.x0, c.hip_height_m, 0.0],
                vel: [0.0; 3],
            },
            HumanMode::Walk | HumanMode::WalkClock => {
                let s = self.stride_phase(t);
                let w = 4.0 * core::f64::consts::PI;
                let a = 0.5 * c.vertical_excursion_m;
                let (pitch, dpitch) = self.table(&self.hip, s);
                HipTarget {
                    pos: [
                        self.x0 + c.speed_mps * t,
                        c.hip_height_m + a * (w * (s - 0.3)).cos(),
                        pitch,
                    ],
                    vel: [
                        c.speed_mps,
                        -a * w / self.period_s * (w * (s - 0.3)).sin(),
                        dpitch / self.period_s,
                    ],
                }
            }
        }
    }

    /// The downward weight-bearing load (N, ≥ 0) at time t, given the ground's normal force
    /// on the foot (N).
    pub fn load(&self, t: f64, ground_normal: f64) -> f64 {
        let c = &self.cfg;
        let weight = c.weight_share * c.body_mass_kg * G;
        let shape = match c.mode {
            HumanMode::Stand => (t / STAND_RAMP_S).clamp(0.0, 1.0),
            HumanMode::Walk | HumanMode::WalkClock => {
                let s = self.stride_phase(t);
                if s < TOE_OFF {
                    (core::f64::consts::PI * s / TOE_OFF).sin()
                } else {
                    0.0
                }
            }
        };
        weight * shape * (ground_normal / LOAD_GATE_N).clamp(0.0, 1.0)
    }

    /// Generalized force of the human on the base coordinates (x: N, z: N, pitch: N·m) at
    /// time t and base state (pos, vel), with the ground's normal force for the load gate.
    pub fn base_force(
        &self,
        t: f64,
        pos: &[f64; 3],
        vel: &[f64; 3],
        ground_normal: f64,
    ) -> [f64; 3] {
        let target = self.target(t);
        let c = &self.cfg;
        let mut f = [0.0; 3];
        for i in 0..3 {
            f[i] =
                c.stiffness[i] * (target.pos[i] - pos[i]) + c.damping[i] * (target.vel[i] - vel[i]);
        }
        f[1] -= self.load(t, ground_normal);
        f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gait() -> GaitData {
        stance_gait::data::parse_gait_csv(include_str!(
            "../../../../config/gait/winter_gait_angles.csv"
        ))
        .unwrap()
    }

    #[test]
    fn the_hip_path_follows_the_data_and_the_speed() {
        let g = gait();
        let h = ClockHuman::new(&HumanConfig::default(), &g, 0.0);
        let t_stride = h.stride_period();
        assert!((t_stride - 1.2).abs() < 1e-12);
        // At heel strike the thigh angle is the data's first hip sample.
        let t0 = h.target(0.0);
        assert!((t0.pos[2] - g.hip[0]).abs() < 1e-12);
        // One stride later x has advanced by v T and the thigh is back.
        let t1 = h.target(t_stride);
        assert!((t1.pos[0] - 0.9 * t_stride).abs() < 1e-9);
        assert!((t1.pos[2] - g.hip[0]).abs() < 1e-9);
        // Rates agree with finite differences of the path.
        let dt = 1e-6;
        let (a, b) = (h.target(0.37), h.target(0.37 + dt));
        for i in 0..3 {
            let fd = (b.pos[i] - a.pos[i]) / dt;
            assert!(
                (fd - a.vel[i]).abs() < 1e-3 * (1.0 + fd.abs()),
                "{i}: {fd} vs {}",
                a.vel[i]
            );
        }
    }

    #[test]
    fn load_peaks_at_the_weight_share_in_stance_and_vanishes_in_swing() {
        let h = ClockHuman::new(&HumanConfig::default(), &gait(), 0.0);
        let t = h.stride_period();
        let w = 0.8 * 62.0 * 9.81;
        assert!((h.load(0.3 * t, 1000.0) - w).abs() < 1e-9);
        assert_eq!(h.load(0.8 * t, 1000.0), 0.0);
        // No ground, no load.
        assert_eq!(h.load(0.3 * t, 0.0), 0.0);
    }
}
