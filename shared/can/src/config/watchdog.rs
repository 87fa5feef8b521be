//! `[can.watchdog]`, validated: the drives' own watch on can-io.

/// What a CiA 402 drive does when can-io's commands or heartbeat stop (its 0x6007).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DriveTimeoutReaction {
    /// Fault (fault reaction, then fault; zero torque).
    Fault,
    /// Disable voltage (power stage off at once: the joint goes limp).
    DisableVoltage,
    /// Quick stop (the drive's quick-stop ramp, then switch on disabled).
    QuickStop,
}

impl DriveTimeoutReaction {
    /// The config spelling.
    pub fn name(self) -> &'static str {
        match self {
            Self::Fault => "fault",
            Self::DisableVoltage => "disable-voltage",
            Self::QuickStop => "quick-stop",
        }
    }
}

/// `[can.watchdog]`, validated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DriveWatchdog {
    /// RPDO1 deadline of each CiA 402 drive (ms, 1..=1000).
    pub rpdo_timeout_ms: u16,
    /// can-io's heartbeat period (ms, 1..=1000).
    pub heartbeat_ms: u16,
    /// The drives' consumer time for can-io's heartbeat (ms, ≥ 2 · heartbeat_ms, ≤ 10 000).
    pub heartbeat_timeout_ms: u16,
    /// can-io's heartbeat node id (1..=127, no drive's).
    pub host_node_id: u8,
    /// The drives' reaction.
    pub on_timeout: DriveTimeoutReaction,
}

impl Default for DriveWatchdog {
    /// 20 ms without a command or 50 ms without a heartbeat (sent every 10 ms) → fault.
    fn default() -> Self {
        Self {
            rpdo_timeout_ms: 20,
            heartbeat_ms: 10,
            heartbeat_timeout_ms: 50,
            host_node_id: 127,
            on_timeout: DriveTimeoutReaction::Fault,
        }
    }
}
