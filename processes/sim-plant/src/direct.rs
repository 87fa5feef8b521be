//! `sim.devices = "direct"`: the plant owns the cycle, publishes `sensors/raw` and
//! `sim/truth` every cycle and applies the cycle's command through the hold-then-safe gate
//! (zero torque, said in `health`, when the set has no controller).

use anyhow::bail;
use stance_config::SimConfig;
use stance_msgs::{
    Actuation, ActuationSource, Command, HealthDetail, ProcessState, Role, SensorsRaw, SimTruth,
};
use stance_plant::Plant;
use stance_process::{CommandIntake, CyclePacing, ProcessContext};
use stance_rt::{GateDecision, MonotonicClock, PeriodicLoop};

use crate::LOCKSTEP_TIMEOUT_NS;

/// The owner's decision as the plant takes it: the command applied on time or held, or
/// (`None`) the safe command.
fn decided(decision: &GateDecision<Command>) -> Option<(&Command, ActuationSource)> {
    match decision {
        GateDecision::Apply(c) => Some((c, ActuationSource::Command)),
        GateDecision::Hold(c) => Some((c, ActuationSource::Held)),
        GateDecision::Safe => None,
    }
}

/// The direct loop, until the run ends (`sim.stop_after_s`, a signal) or the plant fails.
pub fn run(ctx: &mut ProcessContext, sim: &SimConfig, mut plant: Plant) -> anyhow::Result<()> {
    let lp = ctx.run.loop_;
    let has_controller = ctx.run.has_role(Role::Controller);
    let mut sensors = ctx.ipc.publisher::<SensorsRaw>()?;
    let mut truth_pub = ctx.ipc.publisher::<SimTruth>()?;
    let mut intake = CommandIntake::new(&ctx.ipc, ctx.wait_strategy(), &lp)?;
    let pacing = CyclePacing::of(Some(sim), &lp, 0);
    ctx.apply_rt()?;
    let detail = if has_controller {
        HealthDetail::None
    } else {
        HealthDetail::NoController
    };
    ctx.running(detail);
    tracing::info!(
        "sim-plant: clock {:?}, terrain {}, {} sub-steps, seed {}, {}",
        sim.clock,
        plant.terrain().kind.name(),
        sim.substeps,
        sim.seed,
        if has_controller {
            "waiting for the controller's command each cycle"
        } else {
            "no controller in the set: zero torque"
        }
    );

    let mut periodic = PeriodicLoop::new(MonotonicClock, lp.period_ns);
    // Lockstep: run no further ahead of the logger and the launcher's observer than they
    // can take (their acknowledgements on `ack`), so that recordings and summaries are
    // complete. Real time never waits for them.
    let mut acks = if pacing.lockstep {
        Some(stance_process::AckGate::new(&ctx.ipc)?)
    } else {
        None
    };
    let mut readers_given_up = 0u64;
    let mut failure = None;
    // What the joints got during the period before the cycle being sensed (nothing yet).
    let mut applied = Actuation::own(
        if has_controller {
            ActuationSource::Safe
        } else {
            ActuationSource::NoController
        },
        [0.0; 2],
    );
    while !ctx.term.is_raised() {
        if pacing.stop_after.is_some_and(|n| plant.cycle() >= n) {
            break;
        }
        let k = plant.cycle();
        if let Some(gate) = acks.as_mut() {
            match gate.wait_unless(k, LOCKSTEP_TIMEOUT_NS, || ctx.term.is_raised()) {
                stance_process::AckWait::Ready => {}
                stance_process::AckWait::GaveUp(_) => readers_given_up += 1,
                stance_process::AckWait::Stopped => break,
            }
        }
        if !pacing.lockstep {
            periodic.wait_next();
        }
        let t_k = MonotonicClock::now();
        let mut raw = match plant.sense() {
            Ok(r) => r,
            Err(e) => {
                failure = Some(e);
                break;
            }
        };
        raw.header.origin_ns = t_k;
        raw.applied = applied;
        raw.header.publish_ns = MonotonicClock::now();
        let published = sensors.publish(&raw).is_ok();
        let (torque, detail) = if has_controller {
            let decision = intake.take(k, t_k, t_k + pacing.command_wait_ns, published);
            let detail = match decision {
                GateDecision::Apply(_) => HealthDetail::None,
                GateDecision::Hold(_) => HealthDetail::HoldingLastCommand,
                GateDecision::Safe => HealthDetail::SafeCommandTimeout,
            };
            let (torque, report) = plant.applies(decided(&decision));
            applied = report;
            (torque, detail)
        } else {
            ([0.0; 2], HealthDetail::NoController)
        };
        let mut truth = match plant.step(torque) {
            Ok(t) => *t,
            Err(e) => {
                failure = Some(e);
                break;
            }
        };
        truth.header.origin_ns = t_k;
        truth.header.publish_ns = MonotonicClock::now();
        let _ = truth_pub.publish(&truth);

        let state = if has_controller && intake.is_safe() {
            ProcessState::Safe
        } else {
            ProcessState::Running
        };
        ctx.health.set_state(state, detail);
        intake.fill_health(&mut ctx.health, k, k + 1);
        ctx.health.publish(MonotonicClock::now());
    }
    intake.finish(&mut ctx.health);
    if let Some(e) = failure {
        ctx.health
            .set_state(ProcessState::Failed, HealthDetail::None);
        bail!("cycle {}: {e}", plant.cycle());
    }
    // Keep the detail in the last heartbeat: the launcher's summary reports it.
    let detail = if has_controller {
        HealthDetail::None
    } else {
        HealthDetail::NoController
    };
    ctx.health.set_state(ProcessState::Stopping, detail);
    if readers_given_up > 0 {
        tracing::warn!(
            "sim-plant: {readers_given_up} reader(s) (logger, launcher) stopped acknowledging in lockstep and were no longer waited for: their record of the run is incomplete"
        );
    }
    tracing::info!(
        "sim-plant: {} cycles ({:.2} s simulated), {} deadline misses, {} overruns{}",
        plant.cycle(),
        plant.time(),
        intake.misses(),
        periodic.overruns(),
        if has_controller {
            ""
        } else {
            "; zero torque throughout (no controller)"
        }
    );
    Ok(())
}
