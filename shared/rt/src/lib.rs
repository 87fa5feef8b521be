//! Real-time building blocks of stance: the absolute-deadline periodic loop, the clock
//! abstraction (a real CLOCK_MONOTONIC clock and a manual one for tests), allocation-free
//! latency statistics, the process-level real-time settings (SCHED_FIFO, mlockall, CPU
//! affinity, `/dev/cpu_dma_latency`), SCHED_FIFO for one supervising thread ([`ThreadFifo`]), a
//! termination flag for SIGINT / SIGTERM, and a wait for a
//! readable descriptor with a nanosecond time-out ([`wait_readable`]).
//!
//! Everything a loop calls per cycle ([`PeriodicLoop::wait_next`], [`LatencyStats::record`],
//! [`Clock::now_ns`]) is allocation-free and cannot panic. Set-up ([`apply_rt_settings`]) may
//! fail; each setting that cannot be applied gives one warning and the run goes on unless the
//! caller marks it required.

mod clock;
mod gate;
mod periodic;
mod readable;
mod settings;
mod signals;
mod stats;
mod thread_priority;
pub mod time_base;

pub use clock::{Clock, ManualClock, MonotonicClock};
pub use gate::{CommandGate, GateDecision};
pub use periodic::{PeriodicLoop, Tick};
pub use readable::{PollError, wait_readable};
pub use settings::{RtError, RtGuard, RtSettings, rt_throttling_runtime_us};
pub use signals::{TerminationFlag, install_termination_flag, process_alive};
pub use stats::{LatencyStats, LatencySummary};
pub use thread_priority::ThreadFifo;
