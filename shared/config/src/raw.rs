//! Stage one: the file as written. Unknown fields are rejected; values that are validated
//! later keep their position in the file (`Spanned`) so errors can point at them.

use serde::Deserialize;
use toml::Spanned;

/// The whole file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawFile {
    /// `[run]`.
    #[serde(default)]
    pub run: RawRun,
    /// `[loop]`.
    #[serde(rename = "loop")]
    pub loop_: Option<RawLoop>,
    /// `[launcher]`.
    #[serde(default)]
    pub launcher: RawLauncher,
    /// `[rt]`: defaults for every process.
    #[serde(default)]
    pub rt: RawRt,
    /// `[[process]]`.
    #[serde(default)]
    pub process: Vec<RawProcess>,
    /// `[sim]`: the simulated plant.
    pub sim: Option<crate::sim::RawSim>,
    /// `[controller]`: the control law.
    #[serde(default)]
    pub controller: crate::controller::RawController,
    /// `[model]`: the URDF of the estimators' and controller's model.
    pub model: Option<crate::model::RawModel>,
    /// `[gait]`: the gait reference.
    pub gait: Option<crate::gait::RawGait>,
    /// `[fusion]`: fusion tunables.
    pub fusion: Option<crate::fusion::RawFusion>,
    /// `[force]`: the interaction-force source.
    pub force: Option<crate::force::RawForce>,
    /// `[can]`: the hardware set of can-io.
    pub can: Option<crate::can::RawCan>,
    /// `[record]`.
    pub record: Option<crate::record::RawRecord>,
    /// `[bridge]`: the live view.
    pub bridge: Option<crate::bridge::RawBridge>,
}

/// `[run]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRun {
    /// Label of the run (used in the run id and the summary).
    pub name: Option<String>,
    /// Free text.
    pub description: Option<String>,
}

/// `[loop]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawLoop {
    /// Cycle period (µs).
    pub period_us: Spanned<i64>,
    /// Deadline for the command after the cycle's start (µs).
    pub deadline_us: Option<Spanned<i64>>,
    /// `hold` or `safe`.
    pub miss_policy: Option<Spanned<String>>,
    /// Cycles a late command stream is bridged by holding the last command.
    pub hold_cycles: Option<Spanned<i64>>,
    /// Consecutive fresh commands needed to leave safe mode.
    pub rearm_cycles: Option<Spanned<i64>>,
}

/// `[launcher]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawLauncher {
    /// Time for each process to report `running` (ms).
    pub startup_timeout_ms: Option<Spanned<i64>>,
    /// Heartbeat age after which a process is reported (ms).
    pub heartbeat_timeout_ms: Option<Spanned<i64>>,
    /// Time a process gets to exit after SIGTERM before SIGKILL (ms).
    pub shutdown_timeout_ms: Option<Spanned<i64>>,
}

/// `[rt]` and the per-process overrides.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRt {
    /// `mlockall`.
    pub lock_memory: Option<bool>,
    /// Hold `/dev/cpu_dma_latency` at 0.
    pub dma_latency: Option<bool>,
    /// Fail instead of warning when a setting cannot be applied.
    pub required: Option<bool>,
}

/// One `[[process]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawProcess {
    /// Unique name.
    pub name: Spanned<String>,
    /// Role (see `stance_msgs::Role`).
    pub role: Spanned<String>,
    /// Executable: a bare name (looked up beside `stance`, then in PATH) or a path relative
    /// to the configuration file.
    pub binary: Spanned<String>,
    /// Extra arguments.
    #[serde(default)]
    pub args: Vec<String>,
    /// SCHED_FIFO priority 1..=99.
    pub priority: Option<Spanned<i64>>,
    /// CPU to pin to.
    pub cpu: Option<Spanned<i64>>,
    /// `event`, `spin`, `hybrid` or `scheduled`.
    pub wait: Option<Spanned<String>>,
    /// Spin window of `hybrid`, or of `scheduled` past the learned arrival (µs).
    pub spin_us: Option<Spanned<i64>>,
    /// How long before the learned arrival `scheduled` stops sleeping (µs).
    pub margin_us: Option<Spanned<i64>>,
    /// `never`, `on-failure` or `always`.
    pub restart: Option<Spanned<String>>,
    /// Most restarts before giving up.
    pub max_restarts: Option<Spanned<i64>>,
    /// A critical process that dies stops the run.
    pub critical: Option<bool>,
    /// Processes that must be running before this one starts.
    #[serde(default)]
    pub after: Vec<Spanned<String>>,
    /// Per-process real-time overrides.
    #[serde(default)]
    pub rt: RawRt,
}
