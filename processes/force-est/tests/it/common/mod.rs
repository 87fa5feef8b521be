//! Samples for the stage tests.

#![allow(dead_code)]

use stance_config::ForceConfig;
use stance_force_est::ForceStage;
use stance_model::Model;
use stance_msgs::{
    Command, CommandMode, Domain, ForceSource, Header, N_DOF, Role, SimTruth, State, state_valid,
};

pub const URDF: &str = include_str!("../../../../../config/model/prosthesis.urdf");

pub fn stage(source: ForceSource, has_controller: bool) -> ForceStage {
    let model = Model::from_urdf_str(URDF).unwrap();
    let cfg = ForceConfig {
        source,
        ..ForceConfig::default()
    };
    ForceStage::new(model, &cfg, has_controller).unwrap()
}

/// A usable state of cycle k at t = k ms, leg hanging still with a slow pitch motion.
pub fn state(k: u64) -> State {
    let mut header = Header::new(k, 9_000_000 + k, Role::Fusion);
    header.stamp_ns = k * 1_000_000;
    let t = k as f64 * 1e-3;
    State {
        header,
        q: [0.1 * t, 0.9, 0.2 * t.sin(), 0.3, -0.1],
        qd: [0.1, 0.0, 0.2 * t.cos(), 0.0, 0.0],
        socket_wrench: [10.0, -500.0, 3.0],
        valid: state_valid::FOR_CONTROL | state_valid::SOCKET_WRENCH,
        domain: Domain::Stance.to_raw(),
        ..State::default()
    }
}

pub fn command(seq: u64, torque: [f64; 2]) -> Command {
    Command {
        header: Header::new(seq, 0, Role::Controller),
        torque,
        mode: CommandMode::Torque.to_raw(),
        ..Command::default()
    }
}

pub fn truth(seq: u64) -> SimTruth {
    SimTruth {
        header: Header::new(seq, 0, Role::SimPlant),
        interaction_joint: [seq as f64, -500.0, 2.0, 0.0, 0.0],
        ..SimTruth::default()
    }
}

pub fn finite(f: &stance_msgs::Force) -> bool {
    f.joint_force.iter().chain(&f.truth).all(|v| v.is_finite())
}

pub const ZERO: [f64; N_DOF] = [0.0; N_DOF];
