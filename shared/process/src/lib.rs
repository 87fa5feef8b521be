//! The imperative shell every stance process shares, so that each process's `main` stays thin:
//!
//! - the common arguments the launcher passes (`--config`, `--run-id`, `--name`);
//! - start-up: logging, the termination flag, loading and validating the run configuration,
//!   finding this process's entry, opening the transport, applying the real-time settings;
//! - loading the model's URDF and the gait reference the configuration names
//!   ([`load_model`], [`load_gait`]);
//! - the health heartbeat (`starting` → `running` → `stopping`) with cycle statistics
//!   ([`CommandIntake`] for the cycle owner, [`StageStats`] for event-driven stages).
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
mod stage;

pub use ack::{ACK_LAG, ACK_PATIENCE_NS, AckGate, AckPublisher, AckWait};
pub use args::ProcessArgs;
pub use context::{ProcessContext, wait_strategy};
pub use health::HealthReporter;
pub use intake::CommandIntake;
pub use logging::init_logging;
pub use models::{load_gait, load_model};
pub use stage::StageStats;
