//! `stance-controller`: `state` (+ `force`) → `command` + `diag/controller`, event-driven.

use std::process::ExitCode;

use anyhow::Context;
use clap::Parser;
use stance_control::law::ControlLaw;
use stance_controller::{health, intake};
use stance_ipc::Deadline;
use stance_msgs::{Command, ControllerDiag, Force, ForceSource, HealthDetail, Role, State};
use stance_process::{ProcessArgs, ProcessContext, StageStats, load_gait, load_model};
use stance_rt::MonotonicClock;

#[derive(Debug, Parser)]
struct Args {
    #[command(flatten)]
    common: ProcessArgs,
}

/// Idle wake-up for heartbeats and the termination flag (ns).
const IDLE_NS: u64 = 50_000_000;
/// Force samples kept (the matching one may sit behind an older one).
const FORCE_DEPTH: usize = 4;

fn main() -> ExitCode {
    stance_process::exit_code("stance-controller", run(&Args::parse()))
}

fn run(args: &Args) -> anyhow::Result<()> {
    let mut ctx = ProcessContext::start(&args.common, Role::Controller)?;
    let model = load_model(&ctx.run)?;
    let reference = load_gait(&ctx.run)?;
    let cfg = ctx.run.controller;
    let mut law = ControlLaw::new(&model, reference, cfg.law)
        .with_context(|| format!("{}: [controller]", ctx.run.path.display()))?;
    let needs_force = cfg.law.force_source() != ForceSource::None;
    // In lockstep the controller also waits for force-est when it does not use the force:
    // the chain then runs strictly in order, so force-est never misses a state and two runs
    // give the same numbers whatever the machine's load.
    let lockstep = ctx
        .run
        .sim
        .as_ref()
        .is_some_and(|s| s.clock == stance_config::SimClock::Lockstep);
    let wait_force = needs_force || (lockstep && ctx.run.has_role(Role::ForceEst));
    let strategy = ctx.wait_strategy();
    let mut states = ctx.ipc.subscriber::<State>(1, strategy)?;
    let mut forces = if wait_force {
        Some(ctx.ipc.subscriber::<Force>(FORCE_DEPTH, strategy)?)
    } else {
        None
    };
    let mut commands = ctx.ipc.publisher::<Command>()?;
    let mut diags = ctx.ipc.publisher::<ControllerDiag>()?;
    let mut stats = StageStats::new();
    ctx.apply_rt()?;
    ctx.running(HealthDetail::None);
    tracing::info!(
        "controller: stance {}, swing pd, fallback {:?}{}",
        cfg.law.kind,
        cfg.law.fallback,
        if needs_force {
            format!(", force term from force-est ({})", cfg.law.force_source())
        } else {
            String::new()
        }
    );
    while !ctx.term.is_raised() {
        if let Ok(Some(state)) = states.wait_latest(Deadline::In(IDLE_NS)) {
            let force = forces.as_mut().and_then(|f| {
                f.wait_until(Deadline::In(cfg.force_wait_ns), |f| {
                    intake::force_matches(&state, f)
                })
                .ok()
                .flatten()
            });
            let (mut cmd, mut diag) =
                law.step(&model, &state, intake::force_for(&state, force.as_ref()));
            let now = MonotonicClock::now();
            cmd.header.publish_ns = now;
            diag.header.publish_ns = now;
            let _ = commands.publish(&cmd);
            let _ = diags.publish(&diag);
            stats.record(&cmd.header);
            let (st, detail) = health::state_of(&diag);
            ctx.health.set_state(st, detail);
            let dropped = states.stats().seq_gaps;
            stats.fill_health(
                &mut ctx.health,
                health::rejected_inputs(&law.counters()),
                dropped,
            );
        }
        ctx.health.beat_if_due(MonotonicClock::now());
    }
    stats.finish(&mut ctx.health);
    let c = law.counters();
    tracing::info!(
        "controller: {} cycles, {} QP failures (fallback), {} rejected states, {} cycles without the force term",
        c.cycles,
        c.qp_failures,
        c.rejected_states,
        c.force_missing
    );
    ctx.stopping();
    Ok(())
}
