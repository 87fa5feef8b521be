//! `force`: the joint-space human–prosthesis interaction force term.

use crate::{N_DOF, ZeroCopySend, header::Header, wire_enum};
use serde::{Deserialize, Serialize};

wire_enum! {
    /// Where the interaction force term comes from.
    ForceSource {
        /// None: the controller runs without a force term.
        None = 0 => "none",
        /// Residual-dynamics estimate F̂ from discrete velocity differences.
        Estimated = 1 => "estimated",
        /// Socket load cell projected through the socket Jacobian transpose.
        Sensed = 2 => "sensed",
        /// The simulator's exact force (simulation only).
        Exact = 3 => "exact",
        /// The simulator's exact force plus a constant offset (simulation only): the force
        /// error of the study's ESS experiment (ch. 6), `[force] offset × offset_scale`.
        ExactOffset = 4 => "exact-offset",
    }
}

/// Joint-space interaction force.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("stance::Force")]
pub struct Force {
    /// Header carrying the `seq` and `origin_ns` of the cycle it belongs to.
    pub header: Header,
    /// F per model DoF: base x (N), base z (N), base pitch (N·m), knee (N·m), ankle (N·m).
    pub joint_force: [f64; N_DOF],
    /// The true force beside it when running in simulation (same units), else zeros.
    pub truth: [f64; N_DOF],
    /// Cycle the estimate refers to (the residual method estimates cycle k−1 at cycle k).
    pub estimate_seq: u64,
    /// Cycle of the simulator truth in `truth` (when `truth_valid = 1`): `estimate_seq` for
    /// the estimated and exact sources; k−1 for the sensed one, whose own cycle k has no
    /// truth yet when force k is published (the truth comes after the plant's step).
    pub truth_seq: u64,
    /// Number of values averaged (N of the moving average; 1 = no averaging).
    pub window: u32,
    /// Raw [`ForceSource`].
    pub source: u32,
    /// 1 if `joint_force` may be used, 0 if not (warming up, invalid input).
    pub valid: u32,
    /// 1 if `truth` holds the simulator's true force.
    pub truth_valid: u32,
}

impl Force {
    /// The source, if the raw value is known.
    pub const fn source(&self) -> Option<ForceSource> {
        ForceSource::from_raw(self.source)
    }
}
