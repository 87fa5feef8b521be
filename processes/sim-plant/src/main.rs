//! `stance-sim-plant`: the simulated plant as a process. With `sim.devices = "direct"` it
//! owns the cycle in simulation: publishes `sensors/raw` and `sim/truth` every cycle, takes
//! the `command` of the cycle (through the hold-then-safe gate) when the set has a
//! controller, applies zero torque and says so in `health` when it has none. Clocks:
//! `realtime` (absolute-deadline periodic loop) or `lockstep` (the next cycle starts as soon
//! as this one's command is in).
//!
//! With `sim.devices = "can"` it emulates the `[can]` drives and DBC sensors on the virtual
//! bus and can-io owns the cycle: the plant steps when the cycle's commands arrive (see
//! `stance_sim_plant::emulation` for the clock and reply timing), and still publishes
//! `sim/truth` every step with the torques the emulated drives applied.

use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::Parser;
use stance_config::{SimClock, SimConfig, SimDevices};
use stance_msgs::{Command, CommandMode, HealthDetail, ProcessState, Role, SensorsRaw, SimTruth};
use stance_process::{CommandIntake, ProcessArgs, ProcessContext};
use stance_rt::{GateDecision, MonotonicClock, PeriodicLoop};
use stance_sim_plant::Plant;
use stance_sim_plant::emulation::Emulator;

mod can_port;
use can_port::CanPort;

#[derive(Debug, Parser)]
struct Args {
    #[command(flatten)]
    common: ProcessArgs,
}

/// Lockstep without a deadline still gives up on a command after this long (ns), so a dead
/// controller cannot hang the plant.
const LOCKSTEP_TIMEOUT_NS: u64 = SimClock::LOCKSTEP_TIMEOUT_NS;

fn main() -> ExitCode {
    match run(&Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("stance-sim-plant: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// The plant of `[sim]`, its human walking the reference the set tracks (`[gait]`, or
/// `sim.gait` fitted with the defaults).
fn build_plant(
    run: &stance_config::RunConfig,
    sim: &SimConfig,
    period_ns: u64,
) -> anyhow::Result<Plant> {
    let urdf = std::fs::read_to_string(&sim.model_path)
        .with_context(|| format!("sim.model: cannot read {}", sim.model_path.display()))?;
    let gait = std::fs::read_to_string(&sim.gait_path)
        .with_context(|| format!("sim.gait: cannot read {}", sim.gait_path.display()))?;
    let model = stance_model::Model::<{ stance_sim_plant::N }>::from_urdf_str(&urdf).with_context(
        || {
            format!(
                "sim.model: {} is not a usable model",
                sim.model_path.display()
            )
        },
    )?;
    let data = stance_gait::data::parse_gait_csv(&gait).with_context(|| {
        format!(
            "sim.gait: {} is not a stride table",
            sim.gait_path.display()
        )
    })?;
    let reference = stance_process::load_gait(run)?;
    Plant::new(model, &data, &reference, sim, period_ns).context("building the plant")
}

/// The torque of a gate decision (N·m): the command's torque in torque mode, −d q̇ in damping
/// mode, zero in safe mode or for a zero-torque command.
fn torque_of(decision: &GateDecision<Command>, joint_rates: [f64; 2]) -> [f64; 2] {
    let cmd = match decision {
        GateDecision::Apply(c) | GateDecision::Hold(c) => c,
        GateDecision::Safe => return [0.0; 2],
    };
    match CommandMode::from_raw(cmd.mode) {
        Some(CommandMode::Torque) => cmd.torque,
        Some(CommandMode::Damping) => [
            -cmd.damping[0] * joint_rates[0],
            -cmd.damping[1] * joint_rates[1],
        ],
        _ => [0.0; 2],
    }
}

fn run(args: &Args) -> anyhow::Result<()> {
    let mut ctx = ProcessContext::start(&args.common, Role::SimPlant)?;
    let Some(sim) = ctx.run.sim.clone() else {
        bail!(
            "{}: no [sim] section: the simulated plant needs one",
            ctx.run.path.display()
        );
    };
    let lp = ctx.run.loop_;
    let mut plant = build_plant(&ctx.run, &sim, lp.period_ns)?;
    if sim.devices == SimDevices::Can {
        return run_emulated(&mut ctx, &sim, plant);
    }
    let has_controller = ctx.run.has_role(Role::Controller);
    let mut sensors = ctx.ipc.publisher::<SensorsRaw>()?;
    let mut truth_pub = ctx.ipc.publisher::<SimTruth>()?;
    let mut intake = CommandIntake::new(&ctx.ipc, ctx.wait_strategy(), &lp)?;
    let stop_after = sim
        .stop_after_s
        .map(|s| (s * 1e9 / lp.period_ns as f64).ceil() as u64);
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
    let mut acks = match sim.clock {
        SimClock::Lockstep => Some(stance_process::AckGate::new(&ctx.ipc)?),
        SimClock::Realtime => None,
    };
    let mut readers_given_up = 0u64;
    let mut failure = None;
    while !ctx.term.is_raised() {
        if stop_after.is_some_and(|n| plant.cycle() >= n) {
            break;
        }
        let k = plant.cycle();
        if let Some(gate) = acks.as_mut()
            && let stance_process::AckWait::GaveUp(_) = gate.wait(k, LOCKSTEP_TIMEOUT_NS)
        {
            readers_given_up += 1;
        }
        let t_k = match sim.clock {
            SimClock::Realtime => {
                periodic.wait_next();
                MonotonicClock::now()
            }
            SimClock::Lockstep => MonotonicClock::now(),
        };
        let mut raw = match plant.sense() {
            Ok(r) => r,
            Err(e) => {
                failure = Some(e);
                break;
            }
        };
        raw.header.origin_ns = t_k;
        raw.header.publish_ns = MonotonicClock::now();
        let published = sensors.publish(&raw).is_ok();
        let (torque, detail) = if has_controller {
            let deadline = match sim.clock {
                SimClock::Realtime => t_k + lp.deadline_ns,
                SimClock::Lockstep => t_k + LOCKSTEP_TIMEOUT_NS,
            };
            let decision = intake.take(k, t_k, deadline, published);
            let (_, qd) = plant.state();
            let detail = match decision {
                GateDecision::Apply(_) => HealthDetail::None,
                GateDecision::Hold(_) => HealthDetail::HoldingLastCommand,
                GateDecision::Safe => HealthDetail::SafeCommandTimeout,
            };
            (torque_of(&decision, [qd[3], qd[4]]), detail)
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

/// Health heartbeat while no step happens (can-io starting or gone), ns.
const IDLE_HEARTBEAT_NS: u64 = 10_000_000;

/// `sim.devices = "can"`: the plant as emulated devices behind the virtual bus.
fn run_emulated(ctx: &mut ProcessContext, sim: &SimConfig, mut plant: Plant) -> anyhow::Result<()> {
    let Some(can) = ctx.run.can.clone() else {
        bail!(
            "{}: sim.devices = \"can\" needs a [can] section",
            ctx.run.path.display()
        );
    };
    let dbc =
        match &can.sensors {
            Some(s) => Some(std::fs::read_to_string(&s.dbc_path).with_context(|| {
                format!("can.sensors.dbc: cannot read {}", s.dbc_path.display())
            })?),
            None => None,
        };
    let lockstep = sim.clock == SimClock::Lockstep;
    let emulation = if lockstep {
        // can-io waits for every reply instead of a window: reply at once (after the step),
        // and step without commands (or let a drive's watchdog expire) only when can-io is
        // gone for longer than it waits: a slow cycle must not change the physics.
        stance_config::EmulationConfig {
            reply_delay_ns: (0, 0),
            step_timeout_ns: 2 * LOCKSTEP_TIMEOUT_NS,
            drive_watchdog_ns: 2 * LOCKSTEP_TIMEOUT_NS,
            deadline_floor_ns: 2 * LOCKSTEP_TIMEOUT_NS,
        }
    } else {
        sim.emulation
    };
    let mut emu = Emulator::new(&can, &emulation, dbc.as_deref(), sim.seed)
        .context("emulating the [can] devices")?;
    let mut port = CanPort::open(&ctx.ipc, &can.bus, ctx.wait_strategy())?;
    let mut truth_pub = ctx.ipc.publisher::<SimTruth>()?;
    // can-io's cycle numbers, only to number the truth like the direct simulation does (the
    // truth of cycle k is the step that applied cycle k's commands): can-io publishes
    // sensors/raw k before it sends those commands. Never used by the physics.
    let mut cycles = ctx
        .ipc
        .subscriber::<SensorsRaw>(16, stance_ipc::WaitStrategy::Spin)?;
    let mut last_k: Option<u64> = None;
    let mut truth_seq_prev: Option<u64> = None;
    let mut last_t_k = 0u64;
    // sim.stop_after_s is can-io's to honour: it owns the cycle and ends the run.
    ctx.apply_rt()?;
    let mut raw = plant.sense()?;
    emu.set_reading(&raw);
    emu.set_silent(plant.drive_silent());
    ctx.running(HealthDetail::None);
    tracing::info!(
        "sim-plant: emulating the [can] drives and sensors on virtual bus {:?} (reply delay {}–{} µs, step time-out {} µs, MIT drive time-out {} µs); can-io owns the cycle",
        can.bus,
        sim.emulation.reply_delay_ns.0 / 1000,
        sim.emulation.reply_delay_ns.1 / 1000,
        sim.emulation.step_timeout_ns / 1000,
        sim.emulation.drive_watchdog_ns / 1000
    );
    let mut last_beat = MonotonicClock::now();
    let mut failure = None;
    while !ctx.term.is_raised() {
        // Frames already on the bus reach the drives first, as on a real bus: after a
        // preemption longer than the step time-out, a step must not apply a drive's old
        // command while its new one sits unread in the queue (a drive in safe mode would
        // have applied the dead controller's held torque for one more step).
        while let Some(f) = port.recv_until(0) {
            emu.on_frame(&f, MonotonicClock::now());
        }
        let now = MonotonicClock::now();
        // Step before replying: a reply due now carries the state after this step.
        if emu.step_due(now) && emu.release_if_first(now) {
            emu.sensor_frames(&raw, |f| {
                let _ = port.send(f);
            });
            continue;
        }
        if emu.step_due(now) {
            let k = plant.cycle();
            let torque = emu.take_step(now);
            let mut truth = match plant.step(torque) {
                Ok(t) => *t,
                Err(e) => {
                    failure = Some(e);
                    break;
                }
            };
            while let Ok(Some(r)) = cycles.try_next() {
                last_k = Some(r.header.seq);
                last_t_k = r.header.origin_ns;
            }
            // Never backwards, never twice (a step without can-io's cycle moves on by one).
            // Steps on can-io's start-up frames, before its first cycle, have no number.
            let seq = match (last_k, truth_seq_prev) {
                (Some(k), Some(p)) => Some(k.max(p + 1)),
                (Some(k), None) => Some(k),
                (None, _) => None,
            };
            if let Some(seq) = seq {
                truth_seq_prev = Some(seq);
                truth.header.seq = seq;
                // t_k of can-io's cycle, as the direct plant stamps its own.
                truth.header.origin_ns = if Some(seq) == last_k { last_t_k } else { now };
                truth.header.publish_ns = MonotonicClock::now();
                let _ = truth_pub.publish(&truth);
            }
            raw = match plant.sense() {
                Ok(r) => r,
                Err(e) => {
                    failure = Some(e);
                    break;
                }
            };
            emu.set_reading(&raw);
            emu.set_silent(plant.drive_silent());
            emu.sensor_frames(&raw, |f| {
                let _ = port.send(f);
            });
            while let Some(f) = emu.due_reply(MonotonicClock::now()) {
                let _ = port.send(&f);
            }
            let c = emu.counters();
            ctx.health
                .set_state(ProcessState::Running, HealthDetail::None);
            let h = ctx.health.health_mut();
            h.header.seq = k;
            h.cycles = k + 1;
            h.deadline_misses = c.timeout_steps;
            h.dropped_samples = c.withheld_messages;
            h.rejected_inputs = c.malformed;
            last_beat = MonotonicClock::now();
            ctx.health.publish(last_beat);
            continue;
        }
        while let Some(f) = emu.due_reply(now) {
            let _ = port.send(&f);
        }
        if now >= last_beat + IDLE_HEARTBEAT_NS {
            last_beat = now;
            ctx.health.publish(now);
        }
        let idle = last_beat + IDLE_HEARTBEAT_NS;
        let deadline = emu.next_due().map_or(idle, |t| t.min(idle));
        if let Some(f) = port.recv_until(deadline) {
            emu.on_frame(&f, MonotonicClock::now());
        }
    }
    if let Some(e) = failure {
        ctx.health
            .set_state(ProcessState::Failed, HealthDetail::None);
        bail!("cycle {}: {e}", plant.cycle());
    }
    ctx.health
        .set_state(ProcessState::Stopping, HealthDetail::None);
    let c = emu.counters();
    tracing::info!(
        "sim-plant: {} steps ({:.2} s simulated) as emulated devices: {} on the cycle's commands, {} after the time-out; {} frames received, {} for other nodes, {} malformed, {} sensor messages withheld",
        plant.cycle(),
        plant.time(),
        c.commanded_steps,
        c.timeout_steps,
        c.received,
        c.not_mine,
        c.malformed,
        c.withheld_messages
    );
    Ok(())
}
