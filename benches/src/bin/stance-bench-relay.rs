//! Bench / test relay: waits for the newest sample on `--input`, publishes a sample on
//! `--output` carrying the same header (seq, origin), stamped with its own publish time.
//! A chain of relays stands in for fusion → force-est → controller.

use std::process::ExitCode;

use clap::Parser;
use stance_ipc::{Deadline, Publisher, Subscriber};
use stance_msgs::{Command, Force, HealthDetail, Role, Sample, SensorsRaw, State};
use stance_process::{ProcessArgs, ProcessContext};
use stance_rt::{LatencyStats, MonotonicClock};

#[derive(Debug, Parser)]
struct Args {
    #[command(flatten)]
    common: ProcessArgs,
    /// Input topic (`sensors/raw`, `state`, `force`, or `bench/<name>` carrying `State`).
    #[arg(long)]
    input: String,
    /// Output topic (`state`, `force`, `command`, or `bench/<name>` carrying `State`).
    #[arg(long)]
    output: String,
}

/// Idle wake-up for heartbeats and the termination flag (ns).
const IDLE_NS: u64 = 50_000_000;

fn main() -> ExitCode {
    match run(&Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("stance-bench-relay: {e:#}");
            ExitCode::FAILURE
        }
    }
}

#[derive(Clone, Copy)]
enum Kind {
    Sensors,
    State,
    Force,
    Command,
}

fn kind_of(topic: &str) -> anyhow::Result<Kind> {
    Ok(match topic {
        "sensors/raw" => Kind::Sensors,
        "state" => Kind::State,
        "force" => Kind::Force,
        "command" => Kind::Command,
        t if t.starts_with("bench/") => Kind::State,
        t => anyhow::bail!(
            "relay topic {t:?}: expected sensors/raw, state, force, command or bench/<name>"
        ),
    })
}

fn run(args: &Args) -> anyhow::Result<()> {
    let ctx = ProcessContext::start(&args.common, Role::BenchRelay)?;
    match (kind_of(&args.input)?, kind_of(&args.output)?) {
        (Kind::Sensors, Kind::State) => relay::<SensorsRaw, State>(ctx, args),
        (Kind::Sensors, Kind::Command) => relay::<SensorsRaw, Command>(ctx, args),
        (Kind::State, Kind::State) => relay::<State, State>(ctx, args),
        (Kind::State, Kind::Force) => relay::<State, Force>(ctx, args),
        (Kind::State, Kind::Command) => relay::<State, Command>(ctx, args),
        (Kind::Force, Kind::Command) => relay::<Force, Command>(ctx, args),
        _ => anyhow::bail!(
            "no relay from {:?} to {:?}: the chain runs sensors/raw → state → force → command",
            args.input,
            args.output
        ),
    }
}

fn relay<In: Sample, Out: Sample>(mut ctx: ProcessContext, args: &Args) -> anyhow::Result<()> {
    let mut input: Subscriber<In> = ctx.ipc.subscriber_on(&args.input, 1, ctx.wait_strategy())?;
    let mut output: Publisher<Out> = ctx.ipc.publisher_on(&args.output)?;
    let mut own = LatencyStats::new();
    ctx.apply_rt()?;
    ctx.running(HealthDetail::None);
    let mut out = Out::default();
    let mut cycles = 0u64;
    while !ctx.term.is_raised() {
        if let Ok(Some(sample)) = input.wait_latest(Deadline::In(IDLE_NS)) {
            *out.header_mut() = *sample.header();
            out.header_mut().source = Role::BenchRelay.to_raw();
            let t = MonotonicClock::now();
            out.header_mut().publish_ns = t;
            let _ = output.publish(&out);
            own.record(t.saturating_sub(sample.header().origin_ns));
            cycles += 1;
            let h = ctx.health.health_mut();
            h.header.seq = sample.header().seq;
            h.cycles = cycles;
            h.dropped_samples = input.stats().seq_gaps;
        }
        let now = MonotonicClock::now();
        if ctx.health.beat_if_due(now) {
            ctx.health.set_latency(0, &own);
        }
    }
    ctx.health.set_latency(0, &own);
    ctx.stopping();
    Ok(())
}
