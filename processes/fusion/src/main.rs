//! `stance-fusion`: wakes on the newest `sensors/raw`, turns it into the model's `state`
//! ([`stance_fusion::FusionStage`]) and publishes it with the raw sample's `seq`,
//! `origin_ns` and `stamp_ns`. Skipped sequence numbers are counted as dropped samples,
//! states unusable for control as rejected inputs; health beats every 10 ms.

use std::process::ExitCode;

use anyhow::Context;
use clap::Parser;
use stance_fusion::{FusionStage, is_usable};
use stance_ipc::Deadline;
use stance_msgs::{HealthDetail, ProcessState, Role, SensorsRaw, State};
use stance_process::{ProcessArgs, ProcessContext, StageStats, load_gait, load_model};
use stance_rt::MonotonicClock;

#[derive(Debug, Parser)]
struct Args {
    #[command(flatten)]
    common: ProcessArgs,
}

/// A wait gives up after this long (ns) so that the loop sees SIGTERM and keeps beating.
const IDLE_NS: u64 = 20_000_000;

fn main() -> ExitCode {
    stance_process::exit_code("stance-fusion", run(&Args::parse()))
}

fn run(args: &Args) -> anyhow::Result<()> {
    let mut ctx = ProcessContext::start(&args.common, Role::Fusion)?;
    let model = load_model(&ctx.run)?;
    let gait = load_gait(&ctx.run)?;
    let mut stage = FusionStage::new(model, &gait, &ctx.run.fusion).context("setting up fusion")?;
    let mut raw_sub = ctx.ipc.subscriber::<SensorsRaw>(1, ctx.wait_strategy())?;
    let mut state_pub = ctx.ipc.publisher::<State>()?;
    let mut stats = StageStats::new();
    ctx.apply_rt()?;
    ctx.running(HealthDetail::None);

    while !ctx.term.is_raised() {
        let raw = match raw_sub.wait_latest(Deadline::In(IDLE_NS)) {
            Ok(Some(raw)) => Some(raw),
            Ok(None) | Err(_) => None,
        };
        if let Some(raw) = raw {
            let state = stage.step(&raw, MonotonicClock::now());
            let _ = state_pub.publish(&state);
            stats.record(&state.header);
            let (s, detail) = if is_usable(&state) {
                (ProcessState::Running, HealthDetail::None)
            } else {
                (ProcessState::Degraded, HealthDetail::InvalidInput)
            };
            ctx.health.set_state(s, detail);
        }
        stats.fill_health(&mut ctx.health, stage.unusable(), raw_sub.stats().seq_gaps);
        ctx.health.beat_if_due(MonotonicClock::now());
    }
    stats.finish(&mut ctx.health);
    ctx.stopping();
    let c = stage.counters();
    tracing::info!(
        "fusion: {} cycles, {} unusable states, {} dropped samples, {} gaps over max_dt (filters restarted); rejected: {} time, {} joints ({} with encoder and velocity disagreeing: a stuck encoder?), {} pitch, {} contact ({} with the domain held over); {} contact load flickers not taken for a heel strike or toe-off",
        stats.cycles(),
        stage.unusable(),
        raw_sub.stats().seq_gaps,
        c.gaps,
        c.rejected_time,
        c.invalid_joints,
        c.joint_disagreements,
        c.invalid_pitch,
        c.invalid_contact,
        c.domain_held,
        c.domain_flickers
    );
    let (tilt, (used, refused)) = stage.sole_tilt();
    tracing::info!(
        "fusion: the sole stands at {tilt:+.4} rad (toe up) when flat, from {used} strides ({refused} not steady or not usable)"
    );
    Ok(())
}
