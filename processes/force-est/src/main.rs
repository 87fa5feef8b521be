//! `stance-force-est`: wakes on `state` k, takes in every `command` and `sim/truth` that
//! arrived since (kept in small rings), computes the interaction-force term of the
//! configured source ([`stance_force_est::ForceStage`]) and publishes `force` with the
//! state's `seq`, `origin_ns` and `stamp_ns`. Skipped state sequence numbers are counted as
//! dropped samples, unusable inputs as rejected inputs; health beats every 10 ms.

use std::process::ExitCode;

use anyhow::Context;
use clap::Parser;
use stance_force_est::ForceStage;
use stance_ipc::Deadline;
use stance_msgs::{Command, Force, HealthDetail, ProcessState, Role, SimTruth, State};
use stance_process::{ProcessArgs, ProcessContext, StageStats, load_model};
use stance_rt::MonotonicClock;

#[derive(Debug, Parser)]
struct Args {
    #[command(flatten)]
    common: ProcessArgs,
}

/// A wait gives up after this long (ns) so that the loop sees SIGTERM and keeps beating.
const IDLE_NS: u64 = 20_000_000;
/// Buffer of the command and truth subscribers (drained every cycle).
const SIDE_BUFFER: usize = 8;

fn main() -> ExitCode {
    stance_process::exit_code("stance-force-est", run(&Args::parse()))
}

fn run(args: &Args) -> anyhow::Result<()> {
    let mut ctx = ProcessContext::start(&args.common, Role::ForceEst)?;
    let model = load_model(&ctx.run)?;
    let has_controller = ctx.run.has_role(Role::Controller);
    let has_truth = ctx.run.sim.is_some();
    let mut stage =
        ForceStage::new(model, &ctx.run.force, has_controller).context("setting up force-est")?;
    let strategy = ctx.wait_strategy();
    let mut states = ctx.ipc.subscriber::<State>(1, strategy)?;
    // Commands and truths are only drained, never waited on: no listener needed.
    let mut commands = ctx
        .ipc
        .subscriber::<Command>(SIDE_BUFFER, stance_ipc::WaitStrategy::Spin)?;
    let mut truths = if has_truth {
        Some(
            ctx.ipc
                .subscriber::<SimTruth>(SIDE_BUFFER, stance_ipc::WaitStrategy::Spin)?,
        )
    } else {
        None
    };
    let mut force_pub = ctx.ipc.publisher::<Force>()?;
    let mut stats = StageStats::new();
    ctx.apply_rt()?;
    ctx.running(HealthDetail::None);
    tracing::info!(
        "force-est: source {}, window {} (fit {}), {}{}",
        stage.source(),
        ctx.run.force.residual.window,
        ctx.run.force.residual.fit.name(),
        if has_controller {
            "applied torque as the cycle owner reports it, constraint forces from the controller's commands"
        } else {
            "no controller in the set: the cycle owner applies zero torque"
        },
        if has_truth {
            ", truth from sim/truth"
        } else {
            ""
        }
    );

    while !ctx.term.is_raised() {
        let state = states.wait_latest(Deadline::In(IDLE_NS)).ok().flatten();
        if let Some(state) = state {
            while let Ok(Some(c)) = commands.try_next() {
                stage.on_command(&c);
            }
            if let Some(t) = truths.as_mut() {
                while let Ok(Some(s)) = t.try_next() {
                    stage.on_truth(&s);
                }
            }
            let force = stage.step(&state, MonotonicClock::now());
            let _ = force_pub.publish(&force);
            stats.record(&force.header);
            let (s, detail) = if force.valid == 1 {
                (ProcessState::Running, HealthDetail::None)
            } else {
                (ProcessState::Degraded, HealthDetail::InvalidInput)
            };
            ctx.health.set_state(s, detail);
        }
        stats.fill_health(
            &mut ctx.health,
            stage.counters().rejected_inputs(),
            states.stats().seq_gaps,
        );
        ctx.health.beat_if_due(MonotonicClock::now());
    }
    stats.finish(&mut ctx.health);
    ctx.stopping();
    let c = stage.counters();
    tracing::info!(
        "force-est: {} cycles, {} valid; invalid state {}, stale {}, missing command {}, missing truth {}, rejected {}; {} dropped states; the owner held a command {} and applied its safe torque {} cycles; {} cycles unreported, {} reports unusable",
        c.cycles,
        c.valid,
        c.invalid_state,
        c.stale,
        c.missing_command,
        c.missing_truth,
        c.rejected,
        states.stats().seq_gaps,
        c.held_applied,
        c.safe_applied,
        c.unreported,
        c.bad_report
    );
    Ok(())
}
