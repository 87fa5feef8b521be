//! Shared set-up of the plant tests: the shipped model and gait data, configurations, and a
//! joint-space PD harness (a test stand-in, not a product controller).

#![allow(dead_code)]

use stance_gait::{BuildOptions, Domain, GaitReference, build_from_gait_csv};
use stance_plant::Plant;
use stance_plant::config::{HumanMode, SimConfig, TerrainKind};

pub const URDF: &str = include_str!("../../../../../config/model/prosthesis.urdf");
pub const GAIT: &str = include_str!("../../../../../config/gait/winter_gait_angles.csv");
pub const PERIOD_NS: u64 = 1_000_000;
/// Extra ankle dorsiflexion in swing (rad).
pub const SWING_DORSIFLEXION: f64 = 0.3;

pub fn walking() -> SimConfig {
    SimConfig {
        clock: stance_plant::config::SimClock::Lockstep,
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

/// Joint-space PD toward the Bézier references fitted to the gait data, with the plant's true
/// state: the domain is the true contact of the last step (stance before the first), τ the
/// reference's phase variable on the true q, q̇ (the harness reads the truth; a product
/// controller would not).
pub struct PdHarness {
    reference: GaitReference,
}

impl PdHarness {
    pub fn new() -> Self {
        let (reference, _) = build_from_gait_csv(GAIT, &BuildOptions::default()).unwrap();
        Self { reference }
    }

    pub fn torque(&self, plant: &Plant) -> [f64; 2] {
        let domain = match stance_msgs::Domain::from_raw(plant.truth().domain) {
            Some(stance_msgs::Domain::Swing) => Domain::Swing,
            _ => Domain::Stance,
        };
        let r = self.reference.domain(domain);
        let (q, qd) = plant.state();
        let mut out = [stance_gait::DesiredOutput::default(); 2];
        let phase = r.evaluate(q.as_slice(), qd.as_slice(), &mut out).unwrap();
        let mut desired = [[0.0; 2]; 2];
        for (o, d) in r.outputs().iter().zip(out) {
            desired[o.joint.index() - 3] = [d.y, d.y_dot];
        }
        if domain == Domain::Swing {
            // Toe clearance: powered ankles dorsiflex through swing (the planar leg cannot
            // hike the hip or circumduct as an amputee does), a half-sine over the swing.
            let pi = core::f64::consts::PI;
            desired[1][0] += SWING_DORSIFLEXION * (pi * phase.tau).sin();
            desired[1][1] += SWING_DORSIFLEXION * pi * (pi * phase.tau).cos() * phase.tau_dot;
        }
        let (kp, kd) = ([250.0, 250.0], [6.0, 4.0]);
        [
            kp[0] * (desired[0][0] - q[3]) + kd[0] * (desired[0][1] - qd[3]),
            kp[1] * (desired[1][0] - q[4]) + kd[1] * (desired[1][1] - qd[4]),
        ]
    }
}
