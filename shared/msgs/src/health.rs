//! `health`: every process's heartbeat, state and cycle statistics.

use crate::{ZeroCopySend, header::Header, wire_enum};
use serde::{Deserialize, Serialize};

wire_enum! {
    /// Life-cycle state of a process.
    ProcessState {
        /// Setting up.
        Starting = 0 => "starting",
        /// Working normally.
        Running = 1 => "running",
        /// Working with a fallback (a flag in `detail` says which).
        Degraded = 2 => "degraded",
        /// Safe mode: commands are not applied.
        Safe = 3 => "safe",
        /// Shutting down cleanly.
        Stopping = 4 => "stopping",
        /// Failed; about to exit.
        Failed = 5 => "failed",
    }
}

wire_enum! {
    /// What a process wants the operator to know about its state.
    HealthDetail {
        /// Nothing to add.
        None = 0 => "none",
        /// No controller in the set: the plant applies zero torque.
        NoController = 1 => "no-controller",
        /// Command stream missing or late; holding the last command.
        HoldingLastCommand = 2 => "holding-last-command",
        /// Safe mode entered because the command stream stopped.
        SafeCommandTimeout = 3 => "safe-command-timeout",
        /// Safe mode entered on a drive fault.
        SafeDriveFault = 4 => "safe-drive-fault",
        /// Safe mode entered on over-temperature.
        SafeOverTemperature = 5 => "safe-over-temperature",
        /// Safe mode entered on bus-off.
        SafeBusOff = 6 => "safe-bus-off",
        /// A command was rejected (non-finite, stale, not from a running controller).
        CommandRejected = 7 => "command-rejected",
        /// Invalid input (non-finite, stale, missing).
        InvalidInput = 8 => "invalid-input",
        /// The QP failed or overran; the fallback was used.
        QpFallback = 9 => "qp-fallback",
        /// Re-arming after safe mode.
        Rearming = 10 => "rearming",
        /// Safe mode entered because a drive's replies were not believed (duplicates,
        /// jumps, out of range, velocity against position).
        SafeImplausibleReply = 11 => "safe-implausible-reply",
    }
}

/// Heartbeat and statistics of one process.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("stance::Health")]
pub struct Health {
    /// Header: `seq` is the process's last cycle, `publish_ns` the heartbeat time.
    pub header: Header,
    /// Cycles handled since start.
    pub cycles: u64,
    /// Deadline misses since start (cycle owner: command late or missing).
    pub deadline_misses: u64,
    /// Inputs rejected since start (non-finite, stale, malformed).
    pub rejected_inputs: u64,
    /// Samples lost since start, counted from sequence gaps.
    pub dropped_samples: u64,
    /// Latency of the last cycle (ns): for the cycle owner, command taken − t_k; for others,
    /// publish − origin.
    pub last_latency_ns: u64,
    /// Running latency percentiles since start (ns).
    pub latency_p50_ns: u64,
    /// 99th percentile (ns).
    pub latency_p99_ns: u64,
    /// 99.9th percentile (ns).
    pub latency_p999_ns: u64,
    /// Maximum (ns).
    pub latency_max_ns: u64,
    /// Entries into safe mode since start.
    pub safe_entries: u64,
    /// Operating-system process id.
    pub pid: u32,
    /// Raw [`ProcessState`].
    pub state: u32,
    /// Raw [`HealthDetail`].
    pub detail: u32,
    /// Padding, zero.
    pub _reserved: u32,
}

impl Health {
    /// The state, if the raw value is known.
    pub const fn state(&self) -> Option<ProcessState> {
        ProcessState::from_raw(self.state)
    }
}
