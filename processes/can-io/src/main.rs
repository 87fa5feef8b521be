//! `stance-can-io`: the hardware cycle owner. Brings the drives up (MIT: motor mode; CiA 402:
//! PDO map, CST, operation enabled), then each period
//! reads replies and sensor frames, publishes `sensors/raw`, waits for the controller's
//! command of the cycle until the deadline, and sends the torques the safety authority
//! allows. Every safety transition is logged (naming the drive at fault) and published in
//! `health`. On shutdown the drives are sent zero torque and "exit motor mode" (MIT) or
//! "disable voltage" and NMT stop (CiA 402) — also when the cycle panics: the panic is
//! caught, those frames go out, and can-io exits with an error naming it (a SIGKILL or a
//! power loss leaves it to the drives' own time-out, `[can.watchdog]`).

use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::Parser;
use stance_can_io::cycle::CanCycle;
use stance_can_io::drive::{Drive, bring_up};
use stance_can_io::safety::SafetyAuthority;
use stance_can_io::transitions::{Transition, TransitionReporter};
use stance_canbus::bus::Bus;
use stance_canbus::frame_log::{FrameLog, LoggingBus};
use stance_canbus::socketcan_bus::SocketCanBus;
use stance_canbus::virtual_bus::VirtualBus;
use stance_config::CanBackend;
use stance_config::{LoopConfig, SimClock, SimConfig, SimDevices};
use stance_msgs::{Command, ProcessState, Role, SensorsRaw};
use stance_process::{ProcessArgs, ProcessContext};
use stance_rt::{LatencyStats, MonotonicClock, PeriodicLoop};

/// The cycle's panic, kept by the panic hook until the drives have their shutdown frames.
static PANIC_REPORT: std::sync::Mutex<Option<String>> = std::sync::Mutex::new(None);

/// Latency percentiles go into `health` every this many cycles (the HDR query walks the
/// histogram).
const LATENCY_EVERY: u64 = 256;

/// How the cycle is paced: by the period (hardware, or the emulated devices in real time), or
/// in lockstep with the emulated devices (`sim.clock = "lockstep"`), where each cycle waits for
/// every reply and the command instead of a deadline, so a run is the same every time.
#[derive(Debug, Clone, Copy)]
struct Pacing {
    lockstep: bool,
    /// Replies wait this long after t_k (ns).
    reply_window_ns: u64,
    /// The command waits this long after t_k (ns).
    command_wait_ns: u64,
    /// `sim.stop_after_s` in cycles: can-io owns the cycle, so it ends the run.
    stop_after: Option<u64>,
    /// The devices are the simulator's (`sim.devices = "can"`): cycle k measures simulated
    /// time k · period, which `sensors/raw` carries as its measurement stamp (the plant steps
    /// one period per cycle, whatever the wall clock did; in lockstep the wall clock says
    /// nothing about the physics).
    period_ns: Option<u64>,
}

impl Pacing {
    fn of(sim: Option<&SimConfig>, lp: &LoopConfig, reply_window_ns: u64) -> Self {
        let lockstep = sim.is_some_and(|s| s.clock == SimClock::Lockstep);
        Self {
            lockstep,
            reply_window_ns,
            command_wait_ns: if lockstep {
                SimClock::LOCKSTEP_TIMEOUT_NS
            } else {
                lp.deadline_ns
            },
            stop_after: sim
                .and_then(|s| s.stop_after_s)
                .map(|s| (s * 1e9 / lp.period_ns as f64).ceil() as u64),
            period_ns: sim
                .is_some_and(|s| s.devices == SimDevices::Can)
                .then_some(lp.period_ns),
        }
    }

    /// How long a cycle collects replies: the window, or in lockstep until all are in (also
    /// in cycle 0: the start-up's zero torques are owed their replies).
    fn reply_wait_ns(&self) -> u64 {
        if self.lockstep {
            SimClock::LOCKSTEP_TIMEOUT_NS
        } else {
            self.reply_window_ns
        }
    }
}

#[derive(Debug, Parser)]
struct Args {
    #[command(flatten)]
    common: ProcessArgs,
    /// Fault injection for the safety tests: panic in cycle N, to check that the drives
    /// still get their shutdown frames.
    #[arg(long, hide = true, value_name = "N")]
    inject_panic_at_cycle: Option<u64>,
}

fn main() -> ExitCode {
    match run(&Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("stance-can-io: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(args: &Args) -> anyhow::Result<()> {
    let mut ctx = ProcessContext::start(&args.common, Role::CanIo)?;
    let Some(can) = ctx.run.can.clone() else {
        bail!(
            "{}: no [can] section: can-io needs one",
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
    let parts = stance_can_io::setup::build(&can, &ctx.run.loop_, dbc.as_deref())?;
    let (log, rec) = FrameLog::open_configured(&can, ctx.ipc.run().as_str())?.unzip();
    let done = match can.backend {
        CanBackend::Virtual => {
            let bus = VirtualBus::open(&ctx.ipc, &can.bus, Role::CanIo, 0, ctx.wait_strategy())?;
            run_with(
                &mut ctx,
                LoggingBus::new(bus, rec),
                parts,
                &can,
                args.inject_panic_at_cycle,
            )
        }
        CanBackend::SocketCan => {
            let bus = SocketCanBus::open(&can.bus).with_context(|| {
                format!("can.bus: cannot open SocketCAN interface {:?}", can.bus)
            })?;
            run_with(
                &mut ctx,
                LoggingBus::new(bus, rec),
                parts,
                &can,
                args.inject_panic_at_cycle,
            )
        }
    };
    if let Some(log) = log {
        let path = log.path().map(|p| p.display().to_string());
        let s = log.finish();
        tracing::info!(
            "can-io: frame log {}: {} frames written, {} dropped (queue full), {} lost to I/O{}",
            path.unwrap_or_default(),
            s.written,
            s.dropped,
            s.lost_to_io,
            s.error.map(|e| format!(" ({e})")).unwrap_or_default()
        );
    }
    done
}

fn run_with<B: Bus>(
    ctx: &mut ProcessContext,
    mut bus: LoggingBus<B>,
    mut parts: stance_can_io::setup::Parts,
    can: &stance_config::CanConfig,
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
    let mut commands = ctx.ipc.subscriber::<Command>(4, ctx.wait_strategy())?;
    let pacing = Pacing::of(ctx.run.sim.as_ref(), &lp, can.reply_window_ns);
    cycle.set_replies_end_cycle(pacing.period_ns.is_some());
    ctx.apply_rt()?;
    let first = cycle
        .authority()
        .health_state(&stance_can_io::safety::SafetyOutput {
            torque: [0.0; 2],
            applied: stance_can_io::safety::Applied::Safe,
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
    let mut e2e = LatencyStats::new();
    let mut last_latency_ns = 0;
    let mut periodic = PeriodicLoop::new(MonotonicClock, lp.period_ns);
    let mut k = 0u64;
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
            if let Some(gate) = acks.as_mut()
                && let stance_process::AckWait::GaveUp(_) = gate.wait(k, pacing.command_wait_ns)
            {
                readers_given_up += 1;
            }
            let t_k = MonotonicClock::now();
            let mut raw = *cycle.sense(k, t_k, t_k + pacing.reply_wait_ns());
            if let Some(p) = pacing.period_ns {
                raw.header.stamp_ns = k.saturating_mul(p);
            }
            raw.header.publish_ns = MonotonicClock::now();
            let published = sensors.publish(&raw).is_ok();
            let cmd = if published {
                commands
                    .wait_until(t_k + pacing.command_wait_ns, |c| c.header.seq == k)
                    .ok()
                    .flatten()
            } else {
                None
            };
            if cmd.is_some() {
                last_latency_ns = MonotonicClock::now().saturating_sub(t_k);
                e2e.record(last_latency_ns);
            }
            let out = cycle.act(k, cmd.as_ref());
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
            let h = ctx.health.health_mut();
            h.header.seq = k;
            h.cycles = k + 1;
            h.deadline_misses = c.missing;
            h.rejected_inputs = c.rejected;
            h.safe_entries = c.safe_entries;
            // Missing drive replies and frames the frame log could not take.
            h.dropped_samples = cycle.counters().missing_replies + cycle.bus_mut().log_dropped();
            if (k + 1).is_multiple_of(LATENCY_EVERY) {
                ctx.health.set_latency(last_latency_ns, &e2e);
            } else {
                ctx.health.health_mut().last_latency_ns = last_latency_ns;
            }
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
    ctx.health.set_latency(last_latency_ns, &e2e);
    ctx.health.set_state(ProcessState::Stopping, last_state.1);
    let n = cycle.counters();
    let (logged, unlogged) = reporter.finish();
    tracing::info!(
        "can-io: {k} cycles ({} overruns), {} safe entries, {} transitions, {} rejected, {} limited (clamped or cut at a range end), {} error frames, {} unknown ids, {} malformed, {} missing replies, {} readings not believed, {} sensor values out of range",
        periodic.overruns(),
        cycle.authority().counters().safe_entries,
        cycle.authority().counters().transitions,
        cycle.authority().counters().rejected,
        cycle.authority().counters().limited,
        n.error_frames,
        n.unknown_ids,
        n.malformed,
        n.missing_replies,
        n.rejected_replies,
        n.sensor_out_of_range
    );
    for (j, name) in stance_can_io::cycle::JOINT_NAMES.iter().enumerate() {
        let r = cycle.checker().counts(j);
        if r.total() > 0 {
            tracing::warn!(
                "can-io: {name} drive: {} readings not believed ({}); {} times implausible (safe mode)",
                r.total(),
                r.reasons(),
                r.implausible_entries
            );
        }
    }
    if unlogged > 0 {
        tracing::warn!("can-io: {logged} transitions logged, {unlogged} not (report queue full)");
    }
    if readers_given_up > 0 {
        tracing::warn!(
            "can-io: {readers_given_up} reader(s) (logger, launcher) stopped acknowledging in lockstep and were no longer waited for"
        );
    }
    Ok(())
}
