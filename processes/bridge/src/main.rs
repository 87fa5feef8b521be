//! `stance-bridge`: the Foxglove live view process (see the library's documentation).

use std::process::ExitCode;
use std::time::Duration;

use anyhow::Context;
use clap::Parser;
use stance_bridge::forward::{Channels, Queue};
use stance_bridge::{Args, DEPTH, DRAIN_EVERY_NS, QUEUE, SERVER_NAME};
use stance_ipc::WaitStrategy;
use stance_msgs::{HealthDetail, Role};
use stance_process::ProcessContext;
use stance_rt::MonotonicClock;
use stance_tap::Taps;

fn main() -> ExitCode {
    match run(&Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("stance-bridge: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(args: &Args) -> anyhow::Result<()> {
    let mut ctx = ProcessContext::start(&args.common, Role::Bridge)?;
    let config = ctx.run.path.display().to_string();
    let addr = ctx
        .run
        .bridge
        .as_ref()
        .and_then(|b| b.foxglove)
        .with_context(|| format!("{config}: [bridge] foxglove is not set: nothing to serve"))?;
    let buses: Vec<String> = ctx.run.can.iter().map(|c| c.bus.clone()).collect();
    // Polled on a timer: no listener, no wake-up per cycle.
    let mut taps = Taps::subscribe(&ctx.ipc, DEPTH, WaitStrategy::Spin, &buses)?;
    let channels = Channels::declare(&taps.declared())?;
    let server = foxglove::WebSocketServer::new()
        .name(SERVER_NAME)
        .bind(addr.ip().to_string(), addr.port())
        .start_blocking();
    let server = match server {
        Ok(s) => {
            tracing::info!(
                "bridge: serving {} topics on ws://{addr} (Foxglove: Open connection → Foxglove WebSocket)",
                taps.topics().len()
            );
            Some(s)
        }
        Err(e) => {
            // A live view that cannot start must not stop the run.
            tracing::warn!(
                "bridge: cannot serve on {addr} ({e}); bridge.foxglove in {config}: another run may hold the port, pick another with --set bridge.foxglove=127.0.0.1:<port> or turn it off with --set bridge.foxglove=off; the run goes on without a live view"
            );
            None
        }
    };
    let (tx, rx) = crossbeam::channel::bounded(QUEUE);
    let (time_base_ns, _) = stance_rt::time_base::run_offset_ns();
    let forwarder = std::thread::Builder::new()
        .name("foxglove-forward".into())
        .spawn(move || channels.forward(&rx, time_base_ns))
        .context("starting the forwarder thread")?;
    ctx.apply_rt()?;
    ctx.running(HealthDetail::None);

    let mut queue = Queue(&tx);
    let mut failure = None;
    while !ctx.term.is_raised() {
        std::thread::sleep(Duration::from_nanos(DRAIN_EVERY_NS));
        if server.is_some()
            && let Err(e) = taps.drain(&mut queue)
        {
            failure = Some(e);
            break;
        }
        let (taken, dropped) = taps.totals();
        let h = ctx.health.health_mut();
        h.cycles = taken;
        h.header.seq = taken;
        h.dropped_samples = dropped;
        ctx.health.beat_if_due(MonotonicClock::now());
    }
    ctx.stopping();
    drop(tx);
    let served = forwarder.join().unwrap_or(0);
    if let Some(s) = server {
        s.stop().wait_blocking();
    }
    let (taken, dropped) = taps.totals();
    ctx.health.health_mut().dropped_samples = dropped;
    ctx.health.publish(MonotonicClock::now());
    tracing::info!(
        "bridge: {taken} samples taken, {served} served to viewers, {dropped} dropped ({})",
        taps.counts()
            .iter()
            .filter(|(_, c)| c.dropped() > 0)
            .map(|(t, c)| format!("{t}: {}", c.dropped()))
            .collect::<Vec<_>>()
            .join(", ")
    );
    if let Some(e) = failure {
        anyhow::bail!("receiving: {e}");
    }
    Ok(())
}
