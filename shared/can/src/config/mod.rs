//! The validated `[can]` section: the hardware set of `can-io` (back end, bus, one drive per
//! joint, safe mode, the reply checks, the drives' own watchdog, DBC sensors and the frame
//! log). These are the types the CAN side works with, and [`limits`] their rules;
//! `stance-config` reads them from TOML, checks them by those rules with the file, line and
//! allowed values, and builds them.

use std::path::PathBuf;

use stance_msgs::N_JOINTS;

mod checks;
mod drive;
pub mod limits;
mod sensors;
mod watchdog;

pub use checks::ReplyChecks;
pub use drive::{DriveSpec, DriveSpecError, JointDrive};
pub use sensors::{CanSensors, CanSignal, SENSOR_FIELDS, default_sensor_range};
pub use watchdog::{DriveTimeoutReaction, DriveWatchdog};

/// `can.safe_torque_max` when not given (N·m per joint, at most the torque limit): damping
/// of 2 N·m·s/rad at 5 rad/s.
pub const DEFAULT_SAFE_TORQUE_MAX: f64 = 10.0;

/// Back end.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CanBackend {
    /// The project's virtual bus over shared memory (`can/<bus>`).
    Virtual,
    /// A SocketCAN interface.
    SocketCan,
}

/// Drive protocol.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DriveProtocol {
    /// CubeMars / T-Motor AK MIT mode.
    Mit,
    /// CANopen CiA 402, cyclic synchronous torque.
    Cia402,
}

/// Safe mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CanSafeMode {
    /// τ = −d q̇ (N·m·s/rad per joint).
    Damping([f64; N_JOINTS]),
    /// τ = 0.
    ZeroTorque,
}

/// One joint's drive, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct CanJoint {
    /// Protocol.
    pub protocol: DriveProtocol,
    /// Motor / node id.
    pub node_id: u8,
    /// MIT model name (canonical, e.g. `AK10-9`); `None` for CiA 402.
    pub model: Option<String>,
    /// Gear ratio (> 0).
    pub gear_ratio: f64,
    /// +1 or −1.
    pub direction: f64,
    /// Zero offset (rad).
    pub zero_offset: f64,
    /// Torque limit (N·m, > 0).
    pub torque_limit: f64,
    /// Joint range (rad), min < max.
    pub range: (f64, f64),
    /// Over-temperature threshold (°C).
    pub max_temperature_c: f64,
    /// CiA 402: position increments per revolution of the drive shaft (position actual
    /// 0x6064 in increments, velocity actual 0x606C in increments/s); `None` for MIT.
    pub counts_per_rev: Option<u32>,
}

/// Default capacity of the frame log's queue (frames): a saturated 1 Mbit/s classic bus
/// carries at most ≈ 9000 frames/s, so the writer may stall for almost a second before a
/// frame is dropped (a leg at 1 kHz with two drives and a few sensors: ≈ 6000 frames/s).
pub const DEFAULT_LOG_QUEUE: usize = 8192;

/// The placeholder a frame log path may contain.
pub const RUN_ID_PLACEHOLDER: &str = "{run_id}";

/// `can.log` / `can.log_queue`, validated: where can-io records every frame in the candump
/// `-l` format.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CanLogConfig {
    /// Path template, relative to the working directory unless absolute; every
    /// `{run_id}` is replaced by the run id.
    pub path: String,
    /// Frames the cycle may hand to the writer before further frames are dropped (counted).
    pub queue: usize,
}

impl CanLogConfig {
    /// The log file of run `run_id`.
    pub fn path_for(&self, run_id: &str) -> PathBuf {
        PathBuf::from(self.path.replace(RUN_ID_PLACEHOLDER, run_id))
    }
}

/// `[can]`, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct CanConfig {
    /// Back end.
    pub backend: CanBackend,
    /// Bus / interface name.
    pub bus: String,
    /// MIT reply id (≤ 0x7FF).
    pub reply_id: u32,
    /// Per-drive start-up time-out (ms).
    pub startup_timeout_ms: u64,
    /// Reply window after t_k (ns).
    pub reply_window_ns: u64,
    /// Silent cycles before a drive counts as lost (≥ 1).
    pub lost_after_cycles: u32,
    /// Safe mode.
    pub safe_mode: CanSafeMode,
    /// Most |torque| safe mode sends, per joint (N·m, 0..=torque_limit).
    pub safe_torque_max: [f64; N_JOINTS],
    /// What a drive reply must satisfy to be believed.
    pub checks: ReplyChecks,
    /// The drives' own watch on can-io (configured on CiA 402 drives at start-up).
    pub watchdog: DriveWatchdog,
    /// Knee (0) and ankle (1).
    pub joints: [CanJoint; N_JOINTS],
    /// DBC sensors, if any.
    pub sensors: Option<CanSensors>,
    /// The candump frame log, if enabled (off by default).
    pub log: Option<CanLogConfig>,
}
