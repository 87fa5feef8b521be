//! What the cycle owner applied to the joints during one period, carried in `sensors/raw`
//! and copied by fusion into `state`, so that the residual force estimate differences the
//! torque the leg really got, not the command the controller sent: when the owner held an
//! earlier command or answered a late stream with its safe command, the two differ.

use crate::{N_JOINTS, ZeroCopySend, wire_enum};
use serde::{Deserialize, Serialize};

wire_enum! {
    /// Whose torque the joints got during the period.
    ActuationSource {
        /// Not reported (a source that does not fill it, or a recording made before it
        /// existed): force-est takes the command of cycle k−1 as applied.
        Unreported = 0 => "unreported",
        /// The command of cycle k−1, on time (after the owner's torque limits).
        Command = 1 => "command",
        /// An earlier command, held because the one of cycle k−1 was late or refused.
        Held = 2 => "held",
        /// The owner's safe command (zero torque or joint damping): the command stream
        /// was late for too long, or the owner is re-arming or saw a fault.
        Safe = 3 => "safe",
        /// No controller in the set: zero torque.
        NoController = 4 => "no-controller",
    }
}

/// What the joints got during [t_k−1, t_k), reported with the sample of cycle k.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("stance::Actuation")]
pub struct Actuation {
    /// Torque the owner applied, knee and ankle (N·m), after its limits; for damping, the
    /// −d q̇ it computed at t_k−1.
    pub torque: [f64; N_JOINTS],
    /// `seq` of the command whose torque was applied (with `command` and `held`; 0
    /// otherwise).
    pub command_seq: u64,
    /// Raw [`ActuationSource`].
    pub source: u32,
    /// Padding, zero.
    pub _reserved: u32,
}

impl Actuation {
    /// The source, if the raw value is known.
    pub const fn source(&self) -> Option<ActuationSource> {
        ActuationSource::from_raw(self.source)
    }

    /// The command `command_seq`'s torque, as applied.
    pub const fn of_command(
        source: ActuationSource,
        command_seq: u64,
        torque: [f64; N_JOINTS],
    ) -> Self {
        Self {
            torque,
            command_seq,
            source: source.to_raw(),
            _reserved: 0,
        }
    }

    /// A torque the owner chose itself (safe command, no controller): no command behind it.
    pub const fn own(source: ActuationSource, torque: [f64; N_JOINTS]) -> Self {
        Self::of_command(source, 0, torque)
    }
}
