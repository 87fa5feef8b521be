//! Bench / test cycle owner: publishes `sensors/raw` every period, waits for the `command` of
//! the same cycle until the deadline, applies the miss policy, and reports the end-to-end
//! latency (command taken − t_k) in `health`. Stands in for `sim-plant` / `can-io` where only
//! the transport and the loop are being measured.

use std::process::ExitCode;

use clap::Parser;
use stance_msgs::{Header, HealthDetail, Role, SensorsRaw};
use stance_process::{CommandIntake, ProcessArgs, ProcessContext};
use stance_rt::{MonotonicClock, PeriodicLoop};

#[derive(Debug, Parser)]
struct Args {
    #[command(flatten)]
    common: ProcessArgs,
}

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
    let lp = ctx.run.loop_;
    let mut intake = CommandIntake::new(&ctx.ipc, ctx.wait_strategy(), &lp)?;
    ctx.apply_rt()?;
    ctx.running(HealthDetail::None);

    let mut periodic = PeriodicLoop::new(MonotonicClock, lp.period_ns);
    let mut raw = SensorsRaw::default();
    let mut cycles = 0u64;
    while !ctx.term.is_raised() {
        let tick = periodic.wait_next();
        let t_k = MonotonicClock::now();
        raw.header = Header::new(tick.k, t_k, Role::BenchCycle);
        let published = sensors.publish(&raw).is_ok();
        // The bench only measures: the decision (apply / hold / safe) has no plant to act on.
        let _decision = intake.take(tick.k, t_k, t_k + lp.deadline_ns, published);
        cycles += 1;
        intake.fill_health(&mut ctx.health, tick.k, cycles);
        ctx.health.publish(MonotonicClock::now());
    }
    intake.finish(&mut ctx.health);
    ctx.stopping();
    let s = intake.e2e().summary();
    tracing::info!(
        "{} cycles, {} deadline misses, {} overruns; end-to-end p50 {:.1} µs p99 {:.1} µs max {:.1} µs",
        cycles,
        intake.misses(),
        periodic.overruns(),
        s.p50_ns as f64 / 1e3,
        s.p99_ns as f64 / 1e3,
        s.max_ns as f64 / 1e3
    );
    Ok(())
}
