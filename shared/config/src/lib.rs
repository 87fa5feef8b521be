//! The run configuration of stance: one TOML file describes a run — the loop (period,
//! deadline, miss policy), the launcher's time-outs, the real-time defaults, and the process
//! set (role, binary, arguments, priority, CPU, wait strategy, restart policy, criticality,
//! start order) — for simulation, the plant (`[sim]`, see [`sim`]) — and what the estimators
//! load: the model (`[model]`, [`model`]), the gait reference (`[gait]`, [`gait`]), the fusion
//! tunables (`[fusion]`, [`fusion`]) and the interaction-force source (`[force]`, [`force`]);
//! on hardware the CAN devices (`[can]`, [`can`]); and the recording (`[record]`, [`record`]).
//!
//! Loading happens in two stages, once, at start-up: the text is parsed into raw structs that
//! reject unknown fields ([`raw`]), then validated into typed values ([`RunConfig`]). Every
//! error is a [`ConfigError`] naming the file, the line, the field and what is allowed.
//!
//! Later subsystems add their own top-level sections: a raw struct in a module of its own,
//! a field in [`raw::RawFile`], and a validated form in [`RunConfig`].

pub mod bridge;
pub mod can;
mod can_checks;
mod can_watchdog;
mod can_written;
pub mod controller;
mod error;
pub mod force;
pub mod fusion;
pub mod gait;
pub mod model;
mod overrides;
mod process;
mod ranges;
pub mod raw;
pub mod record;
mod required;
mod run;
pub mod sim;
mod sim_raw;
mod source;
mod written;

pub use bridge::{BridgeConfig, ZenohConfig, ZenohMode};
pub use can::{
    CanBackend, CanConfig, CanJoint, CanLogConfig, CanSafeMode, CanSensors, CanSignal,
    DriveProtocol, DriveTimeoutReaction, DriveWatchdog, ReplyChecks,
};
pub use controller::ControllerConfig;
pub use error::ConfigError;
pub use force::ForceConfig;
pub use fusion::FusionSettings;
pub use gait::{GaitConfig, GaitSource};
pub use model::ModelConfig;
pub use overrides::{Override, load_with_overrides};
pub use process::{ProcessConfig, RestartPolicy, Wait};
pub use record::RecordConfig;
pub use required::MissingSection;
pub use run::{LauncherConfig, LoopConfig, MissPolicy, RtDefaults, RunConfig, load, load_str};
pub use sim::{
    EmulationConfig, FaultConfig, FaultJoint, FaultKind, HumanConfig, HumanMode, SensorGroup,
    SensorNoise, SensorsConfig, SimClock, SimConfig, SimDevices, TerrainKind, TerrainParams,
};
pub use source::BinarySearch;
