//! `stance-wait-bench`: how late a timed wait for an event returns when nothing arrives —
//! the wait every cycle owner does for its command, and can-io for its drive replies.
//!
//! Side by side in one run, interleaved in blocks so both see the same machine:
//! - **baseline**: iceoryx2's `Listener::timed_wait` (a socket receive with `SO_RCVTIMEO`,
//!   what `stance_ipc` used until this bench was written);
//! - **stance**: `stance_rt::wait_readable` (`ppoll` on the listener's descriptor, what
//!   `stance_ipc::Subscriber` waits in now).
//!
//! Reported: the overshoot (return time − deadline) p50 / p99 / max in µs, and the ratio
//! baseline / stance. Run as root to get SCHED_FIFO (`--priority`, default 80): timer slack
//! is zero for real-time threads.
//!
//! ```sh
//! ./target/release/stance-wait-bench --timeout-us 100 --waits 2000
//! ```

use std::process::ExitCode;
use std::time::Duration;

use clap::Parser;
use iceoryx2::prelude::*;
use stance_rt::{LatencyStats, MonotonicClock, RtSettings, wait_readable};

#[derive(Debug, Parser)]
struct Args {
    /// Time-out of each wait (µs).
    #[arg(long, default_value_t = 100)]
    timeout_us: u64,
    /// Waits per method.
    #[arg(long, default_value_t = 2000)]
    waits: u32,
    /// Waits per block (the methods alternate block by block).
    #[arg(long, default_value_t = 100)]
    block: u32,
    /// SCHED_FIFO priority of the waiting thread (0: normal scheduler).
    #[arg(long, default_value_t = 80)]
    priority: u8,
}

fn main() -> ExitCode {
    // As stance's own processes: iceoryx2 says only errors (its "no config file" notice
    // on every start is not one), unless IOX2_LOG_LEVEL asks for more.
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    match run(&Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("stance-wait-bench: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(args: &Args) -> anyhow::Result<()> {
    if args.timeout_us == 0 || args.waits == 0 || args.block == 0 {
        anyhow::bail!("--timeout-us, --waits and --block must be > 0");
    }
    let _rt = (args.priority > 0)
        .then(|| {
            RtSettings {
                priority: Some(args.priority),
                ..Default::default()
            }
            .apply()
        })
        .transpose()?;
    let node = NodeBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()?;
    let name = ServiceName::new(&format!("stance-wait-bench/{}", std::process::id()))?;
    let listener = node
        .service_builder(&name)
        .event()
        .open_or_create()?
        .listener_builder()
        .create()?;
    let timeout_ns = args.timeout_us * 1000;
    // SAFETY: the descriptor stays owned by the listener, which outlives every wait here.
    let fd = unsafe { listener.file_descriptor().native_handle() };

    let mut baseline = LatencyStats::new();
    let mut stance = LatencyStats::new();
    let (mut done_a, mut done_b) = (0, 0);
    while done_a < args.waits || done_b < args.waits {
        for _ in 0..args.block.min(args.waits - done_a) {
            let deadline = MonotonicClock::now() + timeout_ns;
            listener.timed_wait(|_| {}, Duration::from_nanos(timeout_ns))?;
            baseline.record(MonotonicClock::now().saturating_sub(deadline));
            done_a += 1;
        }
        for _ in 0..args.block.min(args.waits - done_b) {
            let deadline = MonotonicClock::now() + timeout_ns;
            wait_readable(fd, Some(timeout_ns))
                .map_err(|e| anyhow::anyhow!("ppoll: errno {}", e.0))?;
            stance.record(MonotonicClock::now().saturating_sub(deadline));
            done_b += 1;
        }
    }
    let (a, b) = (baseline.summary(), stance.summary());
    let us = |ns: u64| ns as f64 / 1000.0;
    println!(
        "timed wait of {} µs with nothing arriving, {} waits each, blocks of {}, {}",
        args.timeout_us,
        args.waits,
        args.block,
        if args.priority > 0 {
            format!("SCHED_FIFO {}", args.priority)
        } else {
            "normal scheduler".into()
        }
    );
    println!("overshoot past the deadline (µs):      p50       p99       max");
    println!(
        "  listener timed_wait (SO_RCVTIMEO) {:>8.1}  {:>8.1}  {:>8.1}",
        us(a.p50_ns),
        us(a.p99_ns),
        us(a.max_ns)
    );
    println!(
        "  stance wait_readable (ppoll)      {:>8.1}  {:>8.1}  {:>8.1}",
        us(b.p50_ns),
        us(b.p99_ns),
        us(b.max_ns)
    );
    let ratio = |x: u64, y: u64| x as f64 / (y.max(1)) as f64;
    println!(
        "  ratio baseline / stance           {:>8.1}  {:>8.1}  {:>8.1}",
        ratio(a.p50_ns, b.p50_ns),
        ratio(a.p99_ns, b.p99_ns),
        ratio(a.max_ns, b.max_ns)
    );
    Ok(())
}
