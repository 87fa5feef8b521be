//! `stance-logger`: records every sample of every topic of a run into one MCAP file.
//!
//! Two threads:
//!
//! - the **reader** (the process's main thread) holds one deep subscriber (512 samples) per
//!   topic (`stance-tap`), waits event-driven on `sensors/raw` — the cycle owner's topic, one
//!   notification per cycle — with a bounded time-out (so topics that keep publishing after
//!   the cycle stops, `health`, are still drained), then drains every subscriber and hands the
//!   samples to the writer through a bounded crossbeam channel without ever blocking
//!   ([`queue`]);
//! - the **writer** encodes them as JSON and writes the file through `stance-record`: small
//!   zstd chunks, one closed at least every second, so a logger killed with SIGKILL leaves a
//!   file readable up to its last closed chunk ([`writer`]).
//!
//! # Never blocking the publishers
//!
//! The logger cannot slow down the control loop: the topics are iceoryx2 services with *safe
//! overflow* (`stance-ipc`), so a publisher whose sample finds the logger's buffer full
//! overwrites the oldest sample in it instead of waiting, and publishing takes no lock the
//! logger holds. Inside the logger, the reader offers each sample to the writer with
//! `try_send` and counts it as dropped if the queue is full, so a slow disk makes the logger
//! lose samples — counted — rather than fall behind until its subscriber buffers overflow
//! unnoticed.
//!
//! # Counting drops
//!
//! Per topic: sequence gaps seen by the subscriber (samples overwritten in the full buffer,
//! or never published upstream — the file cannot tell which), the samples before the first
//! one taken (every cycle-numbered topic starts at cycle 0, and the logger starts before the
//! cycle owner), plus samples the full queue refused. `health` has several publishers whose
//! `seq` is their last cycle, so its gaps say nothing and are not counted there. A CAN bus
//! `can/<bus>` has a publisher per node, each numbering its own frames: its gaps are counted
//! per sender (header source and instance). The totals go into the file (metadata record
//! `drops`, written at the end) and into the logger's `health.dropped_samples`.

pub mod queue;
pub mod writer;

use std::path::{Path, PathBuf};

use stance_process::ProcessArgs;

/// Command line of `stance-logger`: the common arguments, then the logger's own (given in
/// the configuration's `args = [...]`).
#[derive(Debug, clap::Parser)]
#[command(name = "stance-logger")]
pub struct Args {
    /// The common process arguments.
    #[command(flatten)]
    pub common: ProcessArgs,
    /// The file to write (default `runs/<run-id>.mcap` under the working directory).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// A CAN bus whose frame log `can/<bus>` to record (repeatable).
    #[arg(long = "can-bus")]
    pub can_buses: Vec<String>,
}

/// The output path: `out` if given, else `runs/<run-id>.mcap`, relative to `cwd`.
pub fn output_path(out: Option<&Path>, run_id: &str, cwd: &Path) -> PathBuf {
    let p = match out {
        Some(p) => p.to_path_buf(),
        None => Path::new("runs").join(format!("{run_id}.mcap")),
    };
    if p.is_absolute() { p } else { cwd.join(p) }
}

/// Depth of every subscriber buffer (the deepest the transport allows).
pub const DEPTH: usize = stance_ipc::MAX_BUFFER;

/// Capacity of the reader → writer queue in real time (samples): a few seconds of every
/// topic at 1 kHz, so that a writer held up for a moment drops nothing.
pub const QUEUE: usize = 32 * 1024;

/// Capacity of the queue in lockstep (samples, about 150 cycles of the main job). There the
/// reader waits for room and acknowledges only what it queued, so the owner runs at most this
/// far ahead of what is written, and what is left to write when the run stops is small. With
/// the real-time queue a writer starved by a second lockstep walk still had seconds of
/// samples to encode when the launcher's 3 s SIGTERM → SIGKILL ran out: the file was
/// repaired, its last 1 000–1 400 cycles lost (2026-12-24, the test suite beside a second
/// walk).
pub const LOCKSTEP_QUEUE: usize = 1024;

/// Longest wait for the next `sensors/raw` before the other topics are drained anyway (ns).
pub const DRAIN_EVERY_NS: u64 = 20_000_000;

/// Longest time a chunk stays open (ns): the most a SIGKILL can lose (chunks also close
/// at 256 KiB, every few tens of ms in a walk). Half the 1 s the recording promises, so
/// that the queue to the writer and the drain period fit in the rest.
pub const CHUNK_PERIOD_NS: u64 = 500_000_000;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_output_is_runs_run_id_under_the_working_directory() {
        let cwd = Path::new("/work/here");
        assert_eq!(
            output_path(None, "sim-42", cwd),
            Path::new("/work/here/runs/sim-42.mcap")
        );
        assert_eq!(
            output_path(Some(Path::new("a/b.mcap")), "x", cwd),
            Path::new("/work/here/a/b.mcap")
        );
        assert_eq!(
            output_path(Some(Path::new("/tmp/c.mcap")), "x", cwd),
            Path::new("/tmp/c.mcap")
        );
    }
}
