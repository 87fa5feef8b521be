//! The drives' own watch on can-io (`[can.watchdog]`): what CiA 402 start-up writes into
//! each drive (RPDO1 deadline 0x1400 sub 5, heartbeat consumer 0x1016 sub 1, abort
//! connection option code 0x6007) and the heartbeat the cycle produces for it, so that a
//! can-io that dies costs at most the deadline (20 ms by default) before the drives stop.
//!
//! MIT (AK) drives have no CAN object for their time-out: it is set on the drive over its
//! serial set-up menu, and start-up says so in the log.

use stance_can::canopen::NodeId;
use stance_can::canopen::watchdog::AbortConnection;
use stance_config::{DriveTimeoutReaction, DriveWatchdog};

/// What a CiA 402 drive is told to watch, and the heartbeat the cycle sends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HostWatch {
    /// RPDO1 deadline (ms, > 0).
    pub rpdo_timeout_ms: u16,
    /// The drives' consumer time for can-io's heartbeat (ms, > 0).
    pub heartbeat_timeout_ms: u16,
    /// can-io's heartbeat node id.
    pub host_node: NodeId,
    /// The drives' reaction (0x6007).
    pub on_timeout: AbortConnection,
    /// The heartbeat goes out every this many cycles (≥ 1).
    pub heartbeat_every: u32,
}

impl HostWatch {
    /// From `[can.watchdog]` and the loop period (ns). `None` if the host node id is not a
    /// CANopen node id (validation makes it one).
    pub fn new(w: &DriveWatchdog, period_ns: u64) -> Option<Self> {
        let every = (u64::from(w.heartbeat_ms) * 1_000_000 / period_ns.max(1)).max(1);
        Some(Self {
            rpdo_timeout_ms: w.rpdo_timeout_ms,
            heartbeat_timeout_ms: w.heartbeat_timeout_ms,
            host_node: NodeId::new(w.host_node_id).ok()?,
            on_timeout: match w.on_timeout {
                DriveTimeoutReaction::Fault => AbortConnection::Fault,
                DriveTimeoutReaction::DisableVoltage => AbortConnection::DisableVoltage,
                DriveTimeoutReaction::QuickStop => AbortConnection::QuickStop,
            },
            heartbeat_every: u32::try_from(every).unwrap_or(u32::MAX),
        })
    }

    /// Whether cycle `k` sends the heartbeat.
    pub fn heartbeat_due(&self, k: u64) -> bool {
        k.is_multiple_of(u64::from(self.heartbeat_every))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_give_a_heartbeat_every_10_cycles_at_1_khz() {
        let w = HostWatch::new(&DriveWatchdog::default(), 1_000_000).unwrap();
        assert_eq!(w.heartbeat_every, 10);
        assert_eq!(w.host_node.get(), 127);
        assert_eq!(w.on_timeout.code(), 1);
        assert!(w.heartbeat_due(0) && w.heartbeat_due(10) && !w.heartbeat_due(5));
        // A heartbeat period below the loop period still sends one every cycle.
        let fast = DriveWatchdog {
            heartbeat_ms: 1,
            ..DriveWatchdog::default()
        };
        assert_eq!(HostWatch::new(&fast, 2_000_000).unwrap().heartbeat_every, 1);
    }
}
