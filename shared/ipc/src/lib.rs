//! Typed publishers and subscribers of stance samples over iceoryx2 `ipc` services.
//!
//! - Every service name lives under the run prefix `stance/<run-id>/`, so two runs on one
//!   machine never see each other ([`RunId`]).
//! - Each topic is a publish–subscribe service plus an event service of the same name; a
//!   [`Publisher`] notifies the event service after every send so that subscribers can block.
//! - A [`Subscriber`] waits for the next sample with the [`WaitStrategy`] its process is
//!   configured with: `event` (block on the event service's listener), `spin` (busy-poll), or
//!   `hybrid` (spin for a bounded window, then block), or `scheduled` (sleep until shortly
//!   before the input's learned arrival, spin briefly, then block).
//! - [`Ipc::open`] removes the resources of dead nodes (a run killed with SIGKILL leaves
//!   them in `/dev/shm` and `/tmp/iceoryx2`) before anything is opened, so a process started
//!   after a crash starts cleanly.
//!
//! Publishing, receiving and waiting are allocation-free after the ports are created
//! (`tests/it/no_alloc.rs` proves it) and report failures as `Copy` error values.

mod context;
mod errors;
mod publisher;
mod qos;
mod run_id;
mod schedule;
mod subscriber;
mod wait;

pub use context::Ipc;
pub use errors::{IpcError, PublishError, ReceiveError};
pub use publisher::Publisher;
pub use qos::{MAX_BUFFER, MAX_NODES, MAX_PUBLISHERS, MAX_SUBSCRIBERS};
pub use run_id::{RunId, RunIdError};
pub use schedule::{ArrivalSchedule, WaitWindow};
pub use subscriber::{Deadline, ReceiveStats, Subscriber};
pub use wait::WaitStrategy;
