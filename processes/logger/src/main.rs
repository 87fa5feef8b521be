//! `stance-logger`: the MCAP recorder process (see the library's documentation).

use std::process::ExitCode;
use std::time::Duration;

use anyhow::Context;
use clap::Parser;
use stance_logger::queue::{Queue, ToWriter};
use stance_logger::writer::FileWriter;
use stance_logger::{
    Args, CHUNK_PERIOD_NS, DEPTH, DRAIN_EVERY_NS, LOCKSTEP_QUEUE, QUEUE, output_path,
};
use stance_msgs::{HealthDetail, Role};
use stance_process::ProcessContext;
use stance_rt::MonotonicClock;
use stance_tap::Taps;

mod run_info;
use run_info::run_info;

fn main() -> ExitCode {
    stance_process::exit_code("stance-logger", run(&Args::parse()))
}

fn run(args: &Args) -> anyhow::Result<()> {
    let mut ctx = ProcessContext::start(&args.common, Role::Logger)?;
    let cwd = std::env::current_dir().context("reading the working directory")?;
    let path = output_path(args.out.as_deref(), &args.common.run_id, &cwd);
    let lockstep = ctx
        .run
        .sim
        .as_ref()
        .is_some_and(|s| s.clock == stance_config::SimClock::Lockstep);
    // The launcher starts the logger before every other process: a sample it never took, from
    // cycle 0 on, is a drop even before its first one (a logger starved at the start).
    let mut taps = Taps::subscribe(&ctx.ipc, DEPTH, ctx.wait_strategy(), &args.can_buses)?
        .counting_from_cycle_zero();
    // In lockstep the cycle owner waits for this logger's acknowledgements (complete
    // recordings); in real time they are sent and nobody waits.
    let mut acks = stance_process::AckPublisher::new(&ctx.ipc, Role::Logger)?;
    acks.announce();
    let file = FileWriter::create(
        &path,
        &taps.declared(),
        &run_info(&ctx),
        Duration::from_nanos(CHUNK_PERIOD_NS),
    )?;
    let (tx, rx) =
        crossbeam::channel::bounded::<ToWriter>(if lockstep { LOCKSTEP_QUEUE } else { QUEUE });
    let writer = std::thread::Builder::new()
        .name("mcap-writer".into())
        .spawn(move || file.run(&rx))
        .context("starting the writer thread")?;
    ctx.apply_rt()?;
    tracing::info!(
        "logger: recording {} topics into {}",
        taps.topics().len(),
        path.display()
    );
    ctx.running(HealthDetail::None);

    let mut queue = Queue {
        tx: &tx,
        block: lockstep,
    };
    let mut failure = None;
    while !ctx.term.is_raised() {
        if writer.is_finished() {
            break;
        }
        if let Err(e) = taps.wait_and_drain(&mut queue, DRAIN_EVERY_NS) {
            failure = Some(e);
            break;
        }
        match taps.newest_cycle() {
            Some(cycle) => acks.ack(cycle),
            None => acks.remind(),
        }
        let (taken, dropped) = taps.totals();
        let h = ctx.health.health_mut();
        h.cycles = taken;
        h.header.seq = taken;
        h.dropped_samples = dropped;
        ctx.health.beat_if_due(MonotonicClock::now());
    }
    // What the publishers sent before the end is still in the buffers.
    let _ = taps.drain(&mut queue);
    ctx.stopping();
    let counts = taps.counts();
    let drops: Vec<(String, u64)> = counts
        .iter()
        .map(|(t, c)| (t.clone(), c.dropped()))
        .collect();
    let (taken, dropped) = taps.totals();
    ctx.health.health_mut().dropped_samples = dropped;
    ctx.health.publish(MonotonicClock::now());
    let _ = tx.send(ToWriter::Finish(drops));
    drop(tx);
    let report = match writer.join() {
        Ok(r) => r.with_context(|| format!("writing {}", path.display()))?,
        Err(_) => anyhow::bail!("the writer thread panicked writing {}", path.display()),
    };
    let written: u64 = report.written.values().sum();
    tracing::info!(
        "logger: {} samples taken, {written} written, {dropped} dropped ({}) into {}",
        taken,
        counts
            .iter()
            .filter(|(_, c)| c.dropped() > 0)
            .map(|(t, c)| format!("{t}: {}", c.dropped()))
            .collect::<Vec<_>>()
            .join(", "),
        path.display()
    );
    if let Some(e) = failure {
        anyhow::bail!("receiving: {e}");
    }
    Ok(())
}
