//! Shared set-up of the plant tests: the shipped model and gait data, configurations, and a
//! joint-space PD harness (a test stand-in, not a product controller).

#![allow(dead_code)]

use stance_config::{HumanMode, SimConfig, TerrainKind};
use stance_gait::{BuildOptions, Domain, GaitReference, Phase, build_from_gait_csv};
use stance_sim_plant::Plant;
use stance_sim_plant::human::TOE_OFF;

pub const URDF: &str = include_str!("../../../../config/model/prosthesis.urdf");
pub const GAIT: &str = include_str!("../../../../config/gait/winter_gait_angles.csv");
pub const PERIOD_NS: u64 = 1_000_000;
/// Extra ankle dorsiflexion in swing (rad).
pub const SWING_DORSIFLEXION: f64 = 0.3;
/// Stride share at which the swing reference reaches the heel-strike posture.
pub const SWING_END: f64 = 0.9;

pub fn walking() -> SimConfig {
    SimConfig {
        clock: stance_config::SimClock::Lockstep,
        ..SimConfig::default()
    }
}

/// Standing with the hip free vertically (z stiffness 0): the ground carries the leg and the
/// human's share of body weight.
pub fn standing(terrain: TerrainKind) -> SimConfig {
    let mut cfg = walking();
    cfg.terrain = terrain;
    cfg.human.mode = HumanMode::Stand;
    cfg.human.stiffness[1] = 0.0;
    cfg
}

pub fn plant(cfg: &SimConfig) -> Plant {
    Plant::from_texts(URDF, GAIT, cfg, PERIOD_NS).unwrap()
}

/// PD toward fixed joint angles (knee, ankle): the "locked joints" of quiet standing. The
/// damping stays below the 1 kHz zero-order hold's limit for the light foot (d T / I < 1).
pub fn lock(plant: &Plant, target: [f64; 2]) -> [f64; 2] {
    let (q, qd) = plant.state();
    [
        400.0 * (target[0] - q[3]) - 3.0 * qd[3],
        400.0 * (target[1] - q[4]) - 3.0 * qd[4],
    ]
}

/// Joint-space PD toward the Bézier references fitted to the gait data, timed by the human's
/// stride clock (the harness knows the human; a product controller would not).
pub struct PdHarness {
    reference: GaitReference,
}

impl PdHarness {
    pub fn new() -> Self {
        let (reference, _) = build_from_gait_csv(GAIT, &BuildOptions::default()).unwrap();
        Self { reference }
    }

    pub fn torque(&self, plant: &Plant) -> [f64; 2] {
        let human = plant.human();
        let t_stride = human.stride_period();
        let s = human.stride_phase(plant.time());
        // Stance spans 0–60 % of the stride; the swing reference reaches its heel-strike
        // posture when the thigh first reaches its heel-strike angle, ~80 % in the data.
        let (domain, tau, rate) = if s < TOE_OFF {
            (Domain::Stance, s / TOE_OFF, 1.0 / (TOE_OFF * t_stride))
        } else if s < SWING_END {
            let w = SWING_END - TOE_OFF;
            (Domain::Swing, (s - TOE_OFF) / w, 1.0 / (w * t_stride))
        } else {
            (Domain::Swing, 1.0, 0.0)
        };
        let r = self.reference.domain(domain);
        let (a, b) = r.tau_range();
        let phase = Phase {
            tau: a + tau * (b - a),
            tau_dot: rate * (b - a),
            tau_raw: a + tau * (b - a),
            tau_dot_raw: rate * (b - a),
            ..Phase::default()
        };
        let mut out = [stance_gait::DesiredOutput::default(); 2];
        r.evaluate_at(&phase, &mut out).unwrap();
        let (q, qd) = plant.state();
        let mut desired = [[0.0; 2]; 2];
        for (o, d) in r.outputs().iter().zip(out) {
            desired[o.joint.index() - 3] = [d.y, d.y_dot];
        }
        if domain == Domain::Swing {
            // Toe clearance: powered ankles dorsiflex through swing (the planar leg cannot
            // hike the hip or circumduct as an amputee does).
            desired[1][0] += SWING_DORSIFLEXION;
        }
        let (kp, kd) = ([250.0, 250.0], [6.0, 4.0]);
        [
            kp[0] * (desired[0][0] - q[3]) + kd[0] * (desired[0][1] - qd[3]),
            kp[1] * (desired[1][0] - q[4]) + kd[1] * (desired[1][1] - qd[4]),
        ]
    }
}
