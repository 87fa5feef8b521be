//! Benchmarks of stance's transport and loop, and the stand-in processes they use:
//!
//! - `stance-bench-cycle`: a cycle owner (publishes `sensors/raw` at the loop period, waits
//!   for the `command` of the same cycle until the deadline, applies the miss policy, reports
//!   end-to-end latency in `health`);
//! - `stance-bench-relay`: one hop of the chain (`--input` topic → `--output` topic, header
//!   carried over);
//! - `stance-ipc-bench`: two-process round-trip latency, raw iceoryx2 beside stance's `ipc` in
//!   each wait strategy and a Unix datagram socket pair;
//! - `stance-pipeline-bench`: the cycle owner plus N relays under the launcher, per wait
//!   strategy;
//! - `stance-bench-limit`: the loop's physical limit (stage compute + 4 raw spin hops) from
//!   the other benches' JSON, with each run's end-to-end latency over it;
//! - `stance-host-bench`: what the machine itself gives a 1 kHz SCHED_FIFO thread on each CPU
//!   (wake-up latency of an absolute sleep, the stalls past 0.5 / 1 / 3 ms, steal time): the
//!   floor under every real-time figure of the same run.
//!
//! Results are printed as a table and written as JSON; no test asserts a timing.

pub mod payload;
pub mod raw_pair;
pub mod report;
pub mod timer_ticks;
