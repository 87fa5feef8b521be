//! `stance-bridge`: the live view of a running set and its telemetry to other machines.
//! Every topic of the run is served over the Foxglove WebSocket protocol (the `foxglove`
//! crate's server), with the same JSON schemas and JSON messages as the MCAP recordings, so
//! a layout made on a recording works live; the topics `[bridge] zenoh` selects are published
//! on a Zenoh session as `stance/<run-id>/<topic>` ([`zenoh_out`]).
//!
//! Two threads, as in the logger:
//!
//! - the **reader** (the main thread) drains every topic (`stance-tap`) every
//!   [`DRAIN_EVERY_NS`] — woken by a timer, not by the cycle, so the bridge adds 50
//!   wake-ups a second to the machine, not 1 000 — and offers the samples to the forwarder
//!   through a bounded queue with `try_send`;
//! - the **forwarders**, one per output: the Foxglove one encodes a sample as JSON only if a
//!   viewer subscribes to its channel, and hands it to the server, which queues it per client
//!   and drops for a client that does not keep up ([`forward`]); the Zenoh one encodes and
//!   `put`s every selected sample, which Zenoh drops under congestion ([`zenoh_out`]).
//!
//! # Never slowing the loop
//!
//! The bridge runs without a real-time priority and is never critical ([`stance_config::bridge`]).
//! It never blocks a publisher: the topics have safe overflow, so a bridge that falls behind
//! loses samples from its own buffers (counted as sequence gaps); a full queue to the
//! forwarder drops (counted); a slow viewer makes the server drop for that viewer alone.
//! Zenoh is never on the control path: the loop's processes do not link it. The
//! bridge's counts go into its `health.dropped_samples` and its last line.

pub mod forward;
pub mod zenoh_out;

use stance_process::ProcessArgs;

/// Command line of `stance-bridge`: the common arguments (the address is in `[bridge]`).
#[derive(Debug, clap::Parser)]
#[command(name = "stance-bridge")]
pub struct Args {
    /// The common process arguments.
    #[command(flatten)]
    pub common: ProcessArgs,
}

/// Depth of every subscriber buffer (samples): more than a drain period of any topic.
pub const DEPTH: usize = stance_ipc::MAX_BUFFER;

/// Capacity of the reader → forwarder queue (samples): a few drain periods of every topic.
pub const QUEUE: usize = 8 * 1024;

/// Time between drains (ns). Every topic publishes at most once a cycle, so a 512-deep
/// buffer holds 0.5 s at 1 kHz: 20 ms leaves a wide margin.
pub const DRAIN_EVERY_NS: u64 = 20_000_000;

/// The server's name, as Foxglove shows it.
pub const SERVER_NAME: &str = "stance";
