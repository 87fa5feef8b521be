//! `state`: the model's state as fusion estimates it.

use crate::{Actuation, N_DOF, ZeroCopySend, header::Header, wire_enum};
use serde::{Deserialize, Serialize};

/// Validity bits of [`State::valid`].
pub mod state_valid {
    /// q and q̇ of the joints (knee, ankle).
    pub const JOINTS: u32 = 1 << 0;
    /// Base pitch from the IMU.
    pub const PITCH: u32 = 1 << 1;
    /// Base x, z from kinematics.
    pub const BASE_POSITION: u32 = 1 << 2;
    /// Phase variable τ, τ̇.
    pub const PHASE: u32 = 1 << 3;
    /// Domain.
    pub const DOMAIN: u32 = 1 << 4;
    /// Ground reaction wrench.
    pub const GROUND_REACTION: u32 = 1 << 5;
    /// Socket wrench.
    pub const SOCKET_WRENCH: u32 = 1 << 6;
    /// Terrain estimate.
    pub const TERRAIN: u32 = 1 << 7;
    /// Everything a model-based controller needs.
    pub const FOR_CONTROL: u32 = JOINTS | PITCH | BASE_POSITION | PHASE | DOMAIN;
}

wire_enum! {
    /// Hybrid domain of the gait.
    Domain {
        /// Not known (start-up, invalid contact sensing).
        Unknown = 0 => "unknown",
        /// Prosthesis foot on the ground.
        Stance = 1 => "stance",
        /// Prosthesis foot in the air.
        Swing = 2 => "swing",
    }
}

/// Estimated state of the prosthesis subsystem model.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("stance::State")]
pub struct State {
    /// Header carrying the `seq` and `origin_ns` of the `sensors/raw` it came from.
    pub header: Header,
    /// q = [base x (m), base z (m), base pitch (rad), knee (rad), ankle (rad)].
    pub q: [f64; N_DOF],
    /// q̇ (m/s, m/s, rad/s, rad/s, rad/s).
    pub qd: [f64; N_DOF],
    /// Phase variable τ of the current domain (unitless, 0..1).
    pub tau: f64,
    /// τ̇ (1/s).
    pub tau_dot: f64,
    /// Ground reaction on the foot in the world frame: Fx (N), Fz (N), My about the ankle (N·m).
    pub ground_reaction: [f64; 3],
    /// Socket wrench on the prosthesis in the world frame: Fx (N), Fz (N), My (N·m).
    pub socket_wrench: [f64; 3],
    /// The sole's angle to the world when the foot lies flat (rad, toe up positive): 0 on a
    /// rigid level floor; soft ground under load or a slope tilt it. Valid with the pitch
    /// (fusion's estimate from gravity over a stride). Absent from older recordings: 0.
    #[serde(default)]
    pub ground_angle: f64,
    /// Raw [`Domain`].
    pub domain: u32,
    /// Terrain cue: raw terrain preset id (0 = unknown), from the insole.
    pub terrain: u32,
    /// Cycles spent in the current domain.
    pub domain_cycles: u32,
    /// Validity bits, see [`state_valid`].
    pub valid: u32,
    /// What the cycle owner applied during [t_k−1, t_k), as `sensors/raw` k reported it
    /// (absent from older recordings: unreported).
    #[serde(default)]
    pub applied: Actuation,
}

impl State {
    /// The domain, if the raw value is known.
    pub const fn domain(&self) -> Option<Domain> {
        Domain::from_raw(self.domain)
    }
}
