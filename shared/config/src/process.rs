//! One process of the set, validated.

use std::path::PathBuf;

use stance_msgs::Role;

/// How the process waits for its input (mirrors `stance_ipc::WaitStrategy`, which this crate
/// does not depend on).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wait {
    /// Block on the topic's event service.
    Event,
    /// Busy-poll.
    Spin,
    /// Spin for `spin_ns`, then block.
    Hybrid {
        /// Spin window (ns).
        spin_ns: u64,
    },
    /// Sleep until `margin_ns` before the input's learned arrival, spin until `spin_ns` after
    /// it, then block.
    Scheduled {
        /// Wake-up before the learned arrival (ns).
        margin_ns: u64,
        /// Spin past the learned arrival (ns).
        spin_ns: u64,
    },
}

/// `scheduled`'s default wake-up margin (µs): above the ~20–50 µs a timer wake-up takes in
/// the VMs measured (README, "Waiting strategies").
pub const SCHEDULED_MARGIN_US: u64 = 50;
/// `scheduled`'s default spin past the learned arrival (µs).
pub const SCHEDULED_SPIN_US: u64 = 50;

impl Wait {
    /// Whether it busy-polls.
    pub const fn spins(self) -> bool {
        !matches!(self, Wait::Event)
    }
}

/// When the launcher restarts a process that exited.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RestartPolicy {
    /// Never.
    Never,
    /// When it exits with a non-zero status or a signal.
    OnFailure,
    /// Whenever it exits before the run ends.
    Always,
}

/// A process of the set.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ProcessConfig {
    /// Unique name.
    pub name: String,
    /// Role.
    pub role: Role,
    /// Whether it owns the cycle clock: its role can ([`Role::owns_cycle`]) and, for a
    /// sim-plant, it is not emulating CAN devices behind a can-io (`sim.devices = "can"`).
    pub owns_cycle: bool,
    /// The executable, resolved.
    pub binary: PathBuf,
    /// Extra arguments, after the common ones (`--config`, `--run-id`, `--name`).
    pub args: Vec<String>,
    /// SCHED_FIFO priority, or the normal scheduler.
    pub priority: Option<u8>,
    /// CPU to pin to.
    pub cpu: Option<usize>,
    /// Wait strategy.
    pub wait: Wait,
    /// Restart policy.
    pub restart: RestartPolicy,
    /// Most restarts.
    pub max_restarts: u32,
    /// Whether its death stops the run.
    pub critical: bool,
    /// Names of processes that must be running first.
    pub after: Vec<String>,
    /// `mlockall`.
    pub lock_memory: bool,
    /// Hold `/dev/cpu_dma_latency` at 0.
    pub dma_latency: bool,
    /// Real-time settings are required (fail instead of warn).
    pub rt_required: bool,
}
