//! `stance-bridge`: the live view and telemetry process (see the library's documentation).

use std::process::ExitCode;
use std::time::Duration;

use anyhow::Context;
use clap::Parser;
use crossbeam::channel::bounded;
use stance_bridge::forward::{Channels, Fanout};
use stance_bridge::zenoh_out::ZenohOut;
use stance_bridge::{Args, DEPTH, DRAIN_EVERY_NS, QUEUE};
use stance_ipc::WaitStrategy;
use stance_msgs::{HealthDetail, Role};
use stance_process::ProcessContext;
use stance_rt::MonotonicClock;
use stance_tap::Taps;

mod outputs;

fn main() -> ExitCode {
    stance_process::exit_code("stance-bridge", run(&Args::parse()))
}

fn run(args: &Args) -> anyhow::Result<()> {
    let mut ctx = ProcessContext::start(&args.common, Role::Bridge)?;
    let config = ctx.run.path.display().to_string();
    let bridge = ctx
        .run
        .bridge
        .clone()
        .filter(|b| b.is_on())
        .with_context(|| {
            format!("{config}: [bridge] sets neither foxglove nor zenoh: nothing to do")
        })?;
    let buses: Vec<String> = ctx.run.can.iter().map(|c| c.bus.clone()).collect();
    // Polled on a timer: no listener, no wake-up per cycle.
    let mut taps = Taps::subscribe(&ctx.ipc, DEPTH, WaitStrategy::Spin, &buses)?;
    let declared = taps.declared();
    let (time_base_ns, _) = stance_rt::time_base::run_offset_ns();

    let server = bridge
        .foxglove
        .and_then(|addr| outputs::foxglove_server(addr, declared.len(), &config));
    let (fox_tx, fox_rx) = bounded(QUEUE);
    let fox_forwarder = match &server {
        Some(_) => {
            let channels = Channels::declare(&declared)?;
            Some(
                std::thread::Builder::new()
                    .name("foxglove-forward".into())
                    .spawn(move || channels.forward(&fox_rx, time_base_ns))
                    .context("starting the Foxglove forwarder thread")?,
            )
        }
        None => None,
    };

    let zenoh = outputs::zenoh(
        bridge.zenoh.as_ref(),
        ctx.ipc.run().as_str(),
        &declared,
        &config,
    );
    let selected = zenoh.as_ref().map(ZenohOut::selected).unwrap_or_default();
    let (zenoh_tx, zenoh_rx) = bounded(QUEUE);
    let zenoh_forwarder = match zenoh {
        Some(out) => Some(
            std::thread::Builder::new()
                .name("zenoh-forward".into())
                .spawn(move || out.forward(&zenoh_rx))
                .context("starting the Zenoh forwarder thread")?,
        ),
        None => None,
    };
    ctx.apply_rt()?;
    ctx.running(HealthDetail::None);

    let mut sink = Fanout {
        foxglove: fox_forwarder.as_ref().map(|_| &fox_tx),
        zenoh: zenoh_forwarder.as_ref().map(|_| (&zenoh_tx, &selected[..])),
    };
    let serving = sink.foxglove.is_some() || sink.zenoh.is_some();
    let mut failure = None;
    while !ctx.term.is_raised() {
        std::thread::sleep(Duration::from_nanos(DRAIN_EVERY_NS));
        if serving && let Err(e) = taps.drain(&mut sink) {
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
    drop(fox_tx);
    drop(zenoh_tx);
    let served = fox_forwarder.map_or(0, |f| f.join().unwrap_or(0));
    let (published, failed) = zenoh_forwarder.map_or((0, 0), |f| f.join().unwrap_or((0, 0)));
    if let Some(s) = server {
        s.stop().wait_blocking();
    }
    let (taken, dropped) = taps.totals();
    ctx.health.health_mut().dropped_samples = dropped + failed;
    ctx.health.publish(MonotonicClock::now());
    let per_topic: Vec<String> = taps
        .counts()
        .iter()
        .filter(|(_, c)| c.dropped() > 0)
        .map(|(t, c)| format!("{t}: {}", c.dropped()))
        .collect();
    let per_topic = if per_topic.is_empty() {
        String::new()
    } else {
        format!(" ({})", per_topic.join(", "))
    };
    tracing::info!(
        "bridge: {taken} samples taken, {served} served to viewers, {published} published on Zenoh ({failed} failed), {dropped} dropped{per_topic}"
    );
    if let Some(e) = failure {
        anyhow::bail!("receiving: {e}");
    }
    Ok(())
}
