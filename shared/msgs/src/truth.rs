//! `sim/truth`: the simulator's ground truth, never seen by the controller except as the
//! exact-force reference in simulation.

use crate::{N_DOF, ZeroCopySend, header::Header};
use serde::{Deserialize, Serialize};

/// Ground truth of cycle k.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("stance::SimTruth")]
pub struct SimTruth {
    /// Header of cycle k.
    pub header: Header,
    /// True q (m, m, rad, rad, rad).
    pub q: [f64; N_DOF],
    /// True q̇ (m/s, m/s, rad/s, rad/s, rad/s).
    pub qd: [f64; N_DOF],
    /// True interaction wrench of the human on the socket, world frame: Fx (N), Fz (N), My (N·m).
    pub interaction_wrench: [f64; 3],
    /// The same projected to joint space (Jᵀ_socket · wrench), per model DoF.
    pub interaction_joint: [f64; N_DOF],
    /// The ground's contact forces in joint space (Σ J_cᵀ F_c over the contact points), per
    /// model DoF: with `interaction_joint`, the truth of the study's Fig. 7.3b quantity
    /// J_cᵀλ + J_fᵀF_f.
    pub contact_joint: [f64; N_DOF],
    /// True ground reaction on the foot, world frame: Fx (N), Fz (N), My about the ankle (N·m).
    pub ground_reaction: [f64; 3],
    /// Torques actually applied this cycle, knee and ankle (N·m).
    pub applied_torque: [f64; 2],
    /// Terrain preset id.
    pub terrain: u32,
    /// Raw true domain (`stance_msgs::Domain`), from contact: stance once the ground's normal
    /// force on the foot exceeds 20 N, swing once it falls below 10 N.
    pub domain: u32,
}
