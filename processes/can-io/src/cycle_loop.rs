//! The cycle: the drives brought up, then each period the replies and sensor frames read,
//! `sensors/raw` published, the controller's command of the cycle awaited until the deadline,
//! and the torques the safety authority allows sent; on the way out (also after a panic in
//! the cycle) every drive's shutdown frames.

use anyhow::bail;
use stance_can_io::cycle::CanCycle;
use stance_can_io::drive::{Drive, bring_up};
use stance_can_io::safety::{Applied, SafetyAuthority, SafetyOutput};
use stance_can_io::setup::Parts;
use stance_can_io::transitions::{Transition, TransitionReporter};
use stance_canbus::bus::Bus;
use stance_canbus::frame_log::LoggingBus;
use stance_config::{CanBackend, CanConfig};
use stance_msgs::{ProcessState, SensorsRaw};
use stance_process::{CommandWait, CycleCounts, CyclePacing, ProcessContext};
use stance_rt::{MonotonicClock, PeriodicLoop};

/// The cycle's panic, kept by the panic hook until the drives have their shutdown frames.
static PANIC_REPORT: std::sync::Mutex<Option<String>> = std::sync::Mutex::new(None);

/// Brings the drives up and runs the cycle until the run ends (a signal, `sim.stop_after_s`),
/// then sends every drive its shutdown frames; a panic in the cycle is caught for that and
/// returned as the error.
pub fn run<B: Bus>(
    ctx: &mut ProcessContext,
    mut bus: LoggingBus<B>,
    mut parts: Parts,
    can: &CanConfig,
    inject_panic_at: Option<u64>,
) -> anyhow::Result<()> {
    let lp = ctx.run.loop_;
    bring_up(
        &mut bus,
        &mut parts.drives,
        parts.settings.reply_id,
        parts.settings.host_watch.as_ref(),
        can.startup_timeout_ms * 1_000_000,
    )?;
    if let Some(w) = &parts.settings.host_watch {
        tracing::info!(
            "can-io: CiA 402 drives watch can-io: no command for {} ms or no heartbeat (node {}, every {} cycles) for {} ms → {}",
            w.rpdo_timeout_ms,
            w.host_node.get(),
            w.heartbeat_every,
            w.heartbeat_timeout_ms,
            can.watchdog.on_timeout.name()
        );
    }
    if parts.drives.iter().any(|d| matches!(d, Drive::Mit(_))) {
        let say = "can-io: MIT drives have no CAN object for their own time-out: set it on each drive (its serial set-up menu, set_can_time_out; 0 = none, the factory setting), or a dead can-io leaves them on their last torque";
        match can.backend {
            CanBackend::SocketCan => tracing::warn!("{say}"),
            CanBackend::Virtual => tracing::info!("{say}"),
        }
    }
    tracing::info!(
        "can-io: drives up (MIT: motor mode, CiA 402: operation enabled) on {:?} ({:?})",
        can.bus,
        can.backend
    );
    let (reporter, transitions) = TransitionReporter::start(parts.drives, parts.settings)?;
    let mut cycle = CanCycle::new(
        bus,
        parts.drives,
        parts.settings,
        parts.sensors,
        SafetyAuthority::new(parts.safety),
    );
    let mut sensors = ctx.ipc.publisher::<SensorsRaw>()?;
    let mut commands = CommandWait::new(&ctx.ipc, ctx.wait_strategy())?;
    let pacing = CyclePacing::of(ctx.run.sim.as_ref(), &lp, can.reply_window_ns);
    cycle.set_replies_end_cycle(pacing.period_ns.is_some());
    ctx.apply_rt()?;
    let first = cycle.authority().health_state(&SafetyOutput {
        torque: [0.0; 2],
        applied: Applied::Safe,
        rejected: None,
        limited: [false; 2],
    });
    ctx.health.set_state(first.0, first.1);
    if pacing.lockstep {
        tracing::info!(
            "can-io: lockstep with the emulated devices: each cycle waits for every reply and the command"
        );
    }
    let mut last_state = first;
    let mut periodic = PeriodicLoop::new(MonotonicClock, lp.period_ns);
    let mut k = 0u64;
    let mut first_t: Option<u64> = None;
    // Lockstep: no further ahead of the logger and the launcher's observer than they take.
    let mut acks = if pacing.lockstep {
        Some(stance_process::AckGate::new(&ctx.ipc)?)
    } else {
        None
    };
    let mut readers_given_up = 0u64;
    // A panic in the cycle must not leave the drives on their last torque: it is caught here
    // and the shutdown frames below go out. Only the drives and the bus are used after it.
    // The hook only keeps the message and its location, printed once the frames are out: no
    // backtrace, whose capture alone took 82 ms here (debug build, RUST_BACKTRACE=1) while
    // the drives held the last torque.
    std::panic::set_hook(Box::new(|info| {
        let report = info.to_string();
        if let Ok(mut p) = PANIC_REPORT.lock() {
            *p = Some(report);
        }
    }));
    let looped = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        while !ctx.term.is_raised() && pacing.stop_after.is_none_or(|n| k < n) {
            if inject_panic_at == Some(k) {
                panic!("injected at cycle {k} (--inject-panic-at-cycle)");
            }
            if !pacing.lockstep {
                periodic.wait_next();
            }
            if let Some(gate) = acks.as_mut() {
                match gate.wait_unless(k, pacing.command_wait_ns, || ctx.term.is_raised()) {
                    stance_process::AckWait::Ready => {}
                    stance_process::AckWait::GaveUp(_) => readers_given_up += 1,
                    stance_process::AckWait::Stopped => break,
                }
            }
            let t_k = MonotonicClock::now();
            let mut raw = *cycle.sense(k, t_k, t_k + pacing.reply_wait_ns());
            if let Some(p) = pacing.period_ns {
                raw.header.stamp_ns = k.saturating_mul(p);
            }
            raw.header.publish_ns = MonotonicClock::now();
            let published = sensors.publish(&raw).is_ok();
            let cmd = commands.wait(k, t_k, t_k + pacing.command_wait_ns, published);
            // In real time the drives move in real time: their replies are checked as
            // measured when the command went out (s since cycle 0), so that a host stall is
            // time they moved in. Lockstep's drives step once per command: the nominal clock.
            let out = if pacing.lockstep {
                cycle.act(k, cmd.as_ref())
            } else {
                let t0 = *first_t.get_or_insert(t_k);
                let sent = MonotonicClock::now().saturating_sub(t0) as f64 * 1e-9;
                cycle.act_at(k, cmd.as_ref(), sent)
            };
            let state = cycle.authority().health_state(&out);
            if state != last_state {
                transitions.send(Transition {
                    k,
                    from: last_state.0,
                    to: state.0,
                    detail: state.1,
                    drives: cycle.statuses(),
                });
                last_state = state;
            }
            let c = cycle.authority().counters();
            ctx.health.set_state(state.0, state.1);
            ctx.health.set_cycle(
                k,
                CycleCounts {
                    deadline_misses: c.missing,
                    rejected_inputs: c.rejected,
                    // Missing drive replies and frames the frame log could not take.
                    dropped_samples: cycle.counters().missing_replies
                        + cycle.bus_mut().log_dropped(),
                    safe_entries: c.safe_entries,
                },
            );
            commands.fill_latency(&mut ctx.health, k + 1);
            ctx.health.publish(MonotonicClock::now());
            k += 1;
        }
    }));
    for d in *cycle.drives() {
        d.shutdown_frames(|f| {
            let _ = cycle.bus_mut().send(f);
        });
    }
    drop(std::panic::take_hook());
    if let Err(payload) = looped {
        if let Some(report) = PANIC_REPORT.lock().ok().and_then(|mut p| p.take()) {
            eprintln!("stance-can-io: {report}");
        }
        let why = payload
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| payload.downcast_ref::<&str>().copied())
            .unwrap_or("no message");
        bail!(
            "the cycle panicked in cycle {k} ({why}): zero torque and exit motor mode (MIT) / disable voltage (CiA 402) were sent to every drive"
        );
    }
    commands.finish(&mut ctx.health);
    ctx.health.set_state(ProcessState::Stopping, last_state.1);
    let (logged, unlogged) = reporter.finish();
    crate::exit_report::log(
        &cycle,
        k,
        periodic.overruns(),
        (logged, unlogged),
        readers_given_up,
    );
    Ok(())
}
