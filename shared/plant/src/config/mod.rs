//! The validated `[sim]` section: clock, devices, emulation timing, terrain presets, the
//! human, sensor imperfections and faults. These are the plant's own types, and [`limits`]
//! their rules; `stance-config` reads them from TOML, checks them by those rules with the
//! file, line and allowed values, and builds them.

use std::path::PathBuf;

mod faults;
mod human;
pub mod limits;
mod sensors;
mod terrain;

pub use faults::{FaultConfig, FaultJoint, FaultKind, MAX_FAULTS};
pub use human::{HumanConfig, HumanMode};
pub use sensors::{MAX_SENSOR_DELAY, SensorGroup, SensorNoise, SensorsConfig};
pub use terrain::{TerrainKind, TerrainParams};

/// How the simulated cycle is clocked (by the plant, or by can-io when the plant emulates
/// the CAN devices).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SimClock {
    /// CLOCK_MONOTONIC, absolute-deadline periodic loop at the loop period.
    Realtime,
    /// Advance as soon as the command of the cycle arrives (or at once without controller).
    Lockstep,
}

impl SimClock {
    /// In lockstep there is no deadline, but a wait for an input still gives up after this
    /// long (ns), so a dead process cannot hang the chain.
    pub const LOCKSTEP_TIMEOUT_NS: u64 = 1_000_000_000;
}

/// How the plant meets the rest of the set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SimDevices {
    /// The plant owns the cycle and publishes `sensors/raw`, takes `command`.
    Direct,
    /// The plant emulates the `[can]` drives and DBC sensors on the virtual bus; can-io owns
    /// the cycle.
    Can,
}

/// Timing and watchdog of the emulated CAN devices (`sim.devices = "can"`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EmulationConfig {
    /// Shortest and longest delay of a drive's reply after its command (ns); each reply
    /// draws uniformly in between (seeded).
    pub reply_delay_ns: (u64, u64),
    /// Without a command from every answering drive, the plant steps this long (ns) after
    /// its last step with what the drives apply on their own.
    pub step_timeout_ns: u64,
    /// An MIT drive that received no command for this long (ns) applies zero torque; until
    /// then it keeps applying its last command (as AK firmware does with its CAN time-out
    /// set on the drive). A CiA 402 drive instead honours the deadline and heartbeat
    /// consumer time its host configured (`[can.watchdog]`), and none if it configured none.
    pub drive_watchdog_ns: u64,
    /// The shortest CiA 402 deadline the emulated drives honour (ns): 0 in real time; in
    /// lockstep the lockstep time-out, as a slow cycle there is not a dead host. Not read
    /// from the file.
    pub deadline_floor_ns: u64,
}

impl Default for EmulationConfig {
    /// Replies 100–300 µs after the command, step time-out 2 ms, drive watchdog 20 ms.
    fn default() -> Self {
        Self {
            reply_delay_ns: (100_000, 300_000),
            step_timeout_ns: 2_000_000,
            drive_watchdog_ns: 20_000_000,
            deadline_floor_ns: 0,
        }
    }
}

/// `[sim]`, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    /// Clock.
    pub clock: SimClock,
    /// Direct or behind the virtual CAN bus.
    pub devices: SimDevices,
    /// Emulated-device timing (used with [`SimDevices::Can`]).
    pub emulation: EmulationConfig,
    /// Noise seed.
    pub seed: u64,
    /// URDF path (resolved against the configuration file's directory).
    pub model_path: PathBuf,
    /// Gait CSV path (resolved likewise).
    pub gait_path: PathBuf,
    /// The selected terrain.
    pub terrain: TerrainKind,
    /// Parameters of every preset, indexed by [`TerrainKind::index`].
    pub terrains: [TerrainParams; 4],
    /// Sub-steps per cycle.
    pub substeps: u32,
    /// Stop after this much simulated time (s).
    pub stop_after_s: Option<f64>,
    /// The human.
    pub human: HumanConfig,
    /// Sensors.
    pub sensors: SensorsConfig,
    /// Faults, in file order.
    pub faults: Vec<FaultConfig>,
}

impl Default for SimConfig {
    /// Real time, seed 1, the shipped model and gait paths (relative), rigid floor, 10
    /// sub-steps, default human and ideal sensors, no faults.
    fn default() -> Self {
        Self {
            clock: SimClock::Realtime,
            devices: SimDevices::Direct,
            emulation: EmulationConfig::default(),
            seed: 1,
            model_path: PathBuf::from("model/prosthesis.urdf"),
            gait_path: PathBuf::from("gait/winter_gait_angles.csv"),
            terrain: TerrainKind::Rigid,
            terrains: TerrainKind::ALL.map(TerrainParams::preset),
            substeps: 10,
            stop_after_s: None,
            human: HumanConfig::default(),
            sensors: SensorsConfig::default(),
            faults: Vec::new(),
        }
    }
}

impl SimConfig {
    /// Parameters of the selected terrain.
    pub fn terrain_params(&self) -> &TerrainParams {
        &self.terrains[self.terrain.index()]
    }

    /// The window (s, [start, end)) of the first `swing-knee-push` fault: the walking metrics
    /// watch the stance after the first true toe-off in it for the recovery.
    pub fn recovery_window_s(&self) -> Option<(f64, f64)> {
        self.faults
            .iter()
            .find(|f| matches!(f.kind, FaultKind::SwingKneePush { .. }))
            .map(|f| (f.start_s, f.start_s + f.duration_s))
    }
}
