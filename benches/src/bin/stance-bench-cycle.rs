//! Bench / test cycle owner: publishes `sensors/raw` every period, waits for the `command` of
//! the same cycle until the deadline, applies the miss policy, and reports the end-to-end
//! latency (command taken − t_k) in `health`. Stands in for `sim-plant` / `can-io` where only
//! the transport and the loop are being measured.

use std::process::ExitCode;

use clap::Parser;
use stance_msgs::{Command, Header, HealthDetail, Role, SensorsRaw};
use stance_process::{ProcessArgs, ProcessContext};
use stance_rt::{CommandGate, LatencyStats, MonotonicClock, PeriodicLoop};

#[derive(Debug, Parser)]
struct Args {
    #[command(flatten)]
    common: ProcessArgs,
}

/// Percentiles are recomputed every this many cycles (the HDR query walks the histogram).
const SUMMARY_EVERY: u64 = 256;

fn main() -> ExitCode {
    match run(&Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("stance-bench-cycle: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(args: &Args) -> anyhow::Result<()> {
    let mut ctx = ProcessContext::start(&args.common, Role::BenchCycle)?;
    let mut sensors = ctx.ipc.publisher::<SensorsRaw>()?;
    let mut commands = ctx.ipc.subscriber::<Command>(4, ctx.wait_strategy())?;
    let lp = ctx.run.loop_;
    let mut gate = CommandGate::<Command>::new(lp.hold_cycles, lp.rearm_cycles);
    let mut e2e = LatencyStats::new();
    ctx.apply_rt()?;
    ctx.running(HealthDetail::None);

    let mut periodic = PeriodicLoop::new(MonotonicClock, lp.period_ns);
    let mut raw = SensorsRaw::default();
    let mut cycles = 0u64;
    let mut misses = 0u64;
    let mut last_latency = 0;
    while !ctx.term.is_raised() {
        let tick = periodic.wait_next();
        let t_k = MonotonicClock::now();
        raw.header = Header::new(tick.k, t_k, Role::BenchCycle);
        let published = sensors.publish(&raw).is_ok();
        let cmd = if published {
            let k = tick.k;
            commands
                .wait_until(t_k + lp.deadline_ns, |c| c.header.seq == k)
                .ok()
                .flatten()
        } else {
            None
        };
        let taken = MonotonicClock::now();
        match cmd {
            Some(_) => {
                last_latency = taken - t_k;
                e2e.record(last_latency);
            }
            None => misses += 1,
        }
        let _decision = gate.on_cycle(cmd);
        cycles += 1;

        let h = ctx.health.health_mut();
        h.header.seq = tick.k;
        h.cycles = cycles;
        h.deadline_misses = misses;
        h.safe_entries = gate.safe_entries();
        h.dropped_samples = commands.stats().seq_gaps;
        h.rejected_inputs = commands.stats().discarded;
        if cycles.is_multiple_of(SUMMARY_EVERY) {
            ctx.health.set_latency(last_latency, &e2e);
        } else {
            ctx.health.health_mut().last_latency_ns = last_latency;
        }
        ctx.health.publish(MonotonicClock::now());
    }
    ctx.health.set_latency(last_latency, &e2e);
    ctx.stopping();
    let s = e2e.summary();
    tracing::info!(
        "{} cycles, {} deadline misses, {} overruns; end-to-end p50 {:.1} µs p99 {:.1} µs max {:.1} µs",
        cycles,
        misses,
        periodic.overruns(),
        s.p50_ns as f64 / 1e3,
        s.p99_ns as f64 / 1e3,
        s.max_ns as f64 / 1e3
    );
    Ok(())
}
