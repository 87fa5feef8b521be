//! The header every sample starts with, and the roles that publish samples.

use crate::{ZeroCopySend, wire_enum};
use serde::{Deserialize, Serialize};

/// Common header of every sample.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("stance::Header")]
pub struct Header {
    /// Cycle number k this sample belongs to: set by the cycle owner on `sensors/raw` and
    /// carried unchanged by every sample derived from it.
    pub seq: u64,
    /// Time the cycle owner stamped cycle k (CLOCK_MONOTONIC, ns). Carried unchanged.
    pub origin_ns: u64,
    /// Time this sample was published by its own process (CLOCK_MONOTONIC, ns).
    pub publish_ns: u64,
    /// Measurement time of cycle k on the cycle owner's measurement clock (ns): equal to
    /// `origin_ns` on hardware, the simulated time in `sim-plant` (in lockstep the wall
    /// clock says nothing about the physics). Carried unchanged. Estimators that difference
    /// samples in time use this stamp, never `origin_ns`.
    pub stamp_ns: u64,
    /// Raw [`Role`] of the publishing process.
    pub source: u32,
    /// Instance of the role (0 unless a role runs more than once, e.g. bench relays).
    pub instance: u32,
}

impl Header {
    /// A header for cycle `seq` stamped at `origin_ns` by `source`.
    pub const fn new(seq: u64, origin_ns: u64, source: Role) -> Self {
        Self {
            seq,
            origin_ns,
            publish_ns: origin_ns,
            stamp_ns: origin_ns,
            source: source.to_raw(),
            instance: 0,
        }
    }

    /// The publishing role, if the raw value is known.
    pub const fn role(&self) -> Option<Role> {
        Role::from_raw(self.source)
    }

    /// Age of the data behind this sample at `now_ns` (saturating at zero).
    pub const fn age_ns(&self, now_ns: u64) -> u64 {
        now_ns.saturating_sub(self.origin_ns)
    }
}

wire_enum! {
    /// The role of a process in the set.
    Role {
        /// Not set.
        Unknown = 0 => "unknown",
        /// CAN I/O: owns the buses and the cycle on hardware; the safety authority.
        CanIo = 1 => "can-io",
        /// The simulated plant: owns the cycle in simulation.
        SimPlant = 2 => "sim-plant",
        /// Sensor fusion: `sensors/raw` → `state`.
        Fusion = 3 => "fusion",
        /// Interaction-force term: `state` (+ `command`) → `force`.
        ForceEst = 4 => "force-est",
        /// The control law: `state` + `force` → `command`.
        Controller = 5 => "controller",
        /// The MCAP recorder.
        Logger = 6 => "logger",
        /// The `stance` launcher.
        Launcher = 7 => "launcher",
        /// Bench / test cycle owner: publishes `sensors/raw` on a timer, takes `command`.
        BenchCycle = 8 => "bench-cycle",
        /// Bench / test relay: one topic in, the next one out.
        BenchRelay = 9 => "bench-relay",
        /// The live view: serves the run's topics to Foxglove over a WebSocket, off the
        /// real-time path.
        Bridge = 10 => "bridge",
    }
}

impl Role {
    /// Whether this role owns the cycle clock (publishes `sensors/raw`).
    pub const fn owns_cycle(self) -> bool {
        matches!(self, Role::CanIo | Role::SimPlant | Role::BenchCycle)
    }
}
