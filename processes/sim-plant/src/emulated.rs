//! `sim.devices = "can"`: the plant as the `[can]` drives and DBC sensors on the virtual
//! bus; can-io owns the cycle and the plant steps when the cycle's commands arrive (see
//! `stance_plant::emulation` for the clock and reply timing).

use anyhow::{Context, bail};
use stance_config::{SimClock, SimConfig};
use stance_msgs::{HealthDetail, ProcessState, Role, SensorsRaw, SimTruth};
use stance_plant::Plant;
use stance_plant::emulation::Emulator;
use stance_process::{CycleCounts, ProcessContext};
use stance_rt::MonotonicClock;

use crate::LOCKSTEP_TIMEOUT_NS;
use stance_canbus::bus::Bus;
use stance_canbus::virtual_bus::VirtualBus;

/// Health heartbeat while no step happens (can-io starting or gone), ns.
const IDLE_HEARTBEAT_NS: u64 = 10_000_000;

/// The emulated devices' loop, until a signal or a failure of the plant (can-io ends the run).
pub fn run(ctx: &mut ProcessContext, sim: &SimConfig, mut plant: Plant) -> anyhow::Result<()> {
    let Some(can) = ctx.run.can.clone() else {
        bail!(
            "{}: sim.devices = \"can\" needs a [can] section",
            ctx.run.path.display()
        );
    };
    let dbc = stance_process::load_dbc(&can)?;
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
    let mut port = VirtualBus::open(&ctx.ipc, &can.bus, Role::SimPlant, 0, ctx.wait_strategy())?;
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
        while let Ok(Some(f)) = port.recv_until(0) {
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
            // The truth is numbered by can-io's newest cycle, never by the plant's own count
            // of steps. The first step after can-io's sensors/raw k starts from the state
            // that cycle measured: it is cycle k's truth, whether the drives took it on k's
            // commands or on their time-out with the ones they held. Every further step before
            // cycle k + 1 (can-io late, or gone) repeats k; readers pair only the first truth
            // of a cycle. Counting steps instead (one past the last on a time-out) ran the
            // truth's numbers ahead of can-io's for good after the first time-out: fused
            // against true velocity 0.109 rad/s RMS by number, 0.012 one cycle apart, in the
            // last third of bench.sh's sim-can run of 2026-12-24 03:13.
            // Steps on can-io's start-up frames, before its first cycle, have no number.
            if let Some(seq) = last_k {
                let first = truth_seq_prev != Some(seq);
                truth_seq_prev = Some(seq);
                truth.header.seq = seq;
                // t_k of can-io's cycle, as the direct plant stamps its own; a repeat is no
                // cycle's own step and is stamped when it stepped.
                truth.header.origin_ns = if first { last_t_k } else { now };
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
            ctx.health.set_cycle(
                k,
                CycleCounts {
                    deadline_misses: c.timeout_steps,
                    rejected_inputs: c.malformed,
                    dropped_samples: c.withheld_messages,
                    safe_entries: 0,
                },
            );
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
        if let Ok(Some(f)) = port.recv_until(deadline) {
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
