//! The imperative shell every stance process shares, so that each process's `main` stays thin:
//!
//! - the common arguments the launcher passes (`--config`, `--run-id`, `--name`);
//! - start-up: logging, the termination flag, loading and validating the run configuration,
//!   finding this process's entry, opening the transport, applying the real-time settings;
//! - loading the model's URDF and the gait reference the configuration names
//!   and the sensors' DBC file ([`load_model`], [`load_gait`], [`load_dbc`]);
//! - the health heartbeat (`starting` → `running` → `stopping`) with cycle statistics
//!   ([`CommandIntake`] / [`CommandWait`] for the cycle owner, [`StageStats`] for
//!   event-driven stages);
//! - the cycle owner's pacing, by the period or in lockstep ([`CyclePacing`]).
//!
//! Set-up may allocate and fail with a clear error; [`HealthReporter::publish`] and
//! [`HealthReporter::beat_if_due`] are allocation-free and called from loops.

mod ack;
mod args;
mod context;
mod health;
mod intake;
mod logging;
mod models;
mod pacing;
mod stage;

pub use ack::{ACK_LAG, ACK_PATIENCE_NS, AckGate, AckPublisher, AckWait};
pub use args::{ProcessArgs, exit_code};
pub use context::{ProcessContext, wait_strategy};
pub use health::{CycleCounts, HealthReporter};
pub use intake::{CommandIntake, CommandWait};
pub use logging::init_logging;
pub use models::{load_dbc, load_gait, load_model};
pub use pacing::CyclePacing;
pub use stage::StageStats;
