//! Shared test helpers: the model, a fusion config, and synthetic sensor samples.
#![allow(dead_code)]

use stance_estimate::FusionConfig;
use stance_gait::{PhaseKind, PhaseVariable};
use stance_model::Model;
use stance_msgs::{Header, Role, SensorsRaw};

pub const G: f64 = 9.81;
pub const L_THIGH: f64 = 0.4165;
pub const L_SHANK: f64 = 0.4182;
pub const ANKLE_HEIGHT: f64 = 0.0663;

pub fn model() -> Model<5> {
    Model::from_urdf_str(include_str!("../../../../../config/model/prosthesis.urdf")).unwrap()
}

pub fn config() -> FusionConfig {
    let stance = PhaseVariable::new(
        PhaseKind::HipOverAnkle {
            thigh_length: L_THIGH,
            shank_length: L_SHANK,
        },
        -0.25,
        0.3,
    )
    .unwrap();
    let swing = PhaseVariable::new(PhaseKind::ThighAngle, -0.2, 0.4).unwrap();
    FusionConfig::new(stance, swing)
}

/// A consistent, fully valid reading of a leg at (pitch, knee, ankle) with rates, a static
/// IMU (gravity only) and a contact load spread evenly over the insole.
pub fn reading(seq: u64, angles: [f64; 3], rates: [f64; 3], load: f64) -> SensorsRaw {
    let mut r = SensorsRaw {
        header: Header::new(seq, seq * 1_000_000, Role::SimPlant),
        ..SensorsRaw::default()
    };
    r.joints[0].position = angles[1];
    r.joints[1].position = angles[2];
    r.joints[0].velocity = rates[1];
    r.joints[1].velocity = rates[2];
    r.imu.orientation = [1.0, 0.0, 0.0, 0.0];
    r.imu.angular_rate = [0.0, -rates[0], 0.0];
    r.imu.linear_acceleration = [G * angles[0].sin(), 0.0, G * angles[0].cos()];
    r.load_cell = [0.0, 0.0, -load, 0.0, 0.0, 0.0];
    r.insole.cells = [load / 8.0; 8];
    r.insole.total = load;
    r.valid = (1 << 13) - 1;
    r
}
