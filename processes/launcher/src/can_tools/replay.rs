//! `stance can replay <log>`: plays a candump log onto a bus. The whole log is parsed
//! first, so a malformed line stops the replay before any frame reaches a bus (a leg may be
//! listening). Frame `i` is sent at `start + (t_i − t_0) / speed`; time stamps that go
//! backwards (several interfaces in one log) are sent at once. Error frames are carried by
//! the virtual bus and skipped (counted) on SocketCAN, which cannot send them.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, bail};
use stance_can::CanFrame;
use stance_canbus::bus::{Bus, BusError};
use stance_canbus::candump::parse_log;
use stance_canbus::socketcan_bus::SocketCanBus;
use stance_canbus::virtual_bus::VirtualBus;
use stance_ipc::{Ipc, RunId, WaitStrategy};
use stance_msgs::Role;
use stance_rt::MonotonicClock;

/// Where frames go.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Backend {
    /// The run's virtual bus (`can/<bus>` over shared memory; needs `--run-id`).
    Virtual,
    /// A SocketCAN interface (`can0`, `vcan0`).
    Socketcan,
}

/// Arguments of `stance can replay`.
#[derive(Debug, clap::Args)]
pub struct ReplayArgs {
    /// The candump log (`candump -l`, can-io's `can.log`, python-can's CanutilsLogWriter).
    log: PathBuf,
    /// Send every frame onto this bus (virtual bus name or SocketCAN interface); default:
    /// the interface each line names.
    #[arg(long)]
    bus: Option<String>,
    /// The back end.
    #[arg(long, value_enum, default_value = "virtual")]
    backend: Backend,
    /// The run whose virtual bus to join (services `stance/<run-id>/can/<bus>`); required
    /// with `--backend virtual`.
    #[arg(long)]
    run_id: Option<String>,
    /// Play at this multiple of the log's speed (2 = twice as fast, 0.5 = half).
    #[arg(long, default_value_t = 1.0, conflicts_with = "as_fast_as_possible")]
    speed: f64,
    /// Ignore the log's timing: send every frame as soon as the last one is out.
    #[arg(long)]
    as_fast_as_possible: bool,
    /// Start again from the first frame at the end, until Ctrl-C / SIGTERM.
    #[arg(long = "loop")]
    repeat: bool,
}

/// How long replay waits for another process on a virtual bus before refusing it.
const LISTENER_WAIT: Duration = Duration::from_secs(2);

/// After the last frame on a virtual bus, keep the publisher up this long so subscribers
/// that poll take the last frames before the service goes.
const LINGER: Duration = Duration::from_millis(200);

fn valid_bus_name(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= 15
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

fn sleep_until(t_ns: u64) {
    loop {
        let now = MonotonicClock::now();
        if now >= t_ns {
            return;
        }
        let left = t_ns - now;
        // Sleep most of the way, spin the last 200 µs for a steadier interval.
        if left > 300_000 {
            std::thread::sleep(Duration::from_nanos(left - 200_000));
        } else {
            std::hint::spin_loop();
        }
    }
}

/// Sends `f`, retrying a full transmit queue for up to 100 ms (SocketCAN at speed).
fn send(bus: &mut dyn Bus, f: &CanFrame) -> Result<(), BusError> {
    let end = MonotonicClock::now() + 100_000_000;
    loop {
        match bus.send(f) {
            Err(BusError::TxFull) if MonotonicClock::now() < end => {
                std::thread::sleep(Duration::from_micros(50));
            }
            r => return r,
        }
    }
}

pub(super) fn main(args: &ReplayArgs) -> anyhow::Result<()> {
    if !(args.speed.is_finite() && args.speed > 0.0) {
        bail!(
            "--speed {}: give a finite factor > 0 (or --as-fast-as-possible)",
            args.speed
        );
    }
    let text = std::fs::read_to_string(&args.log)
        .with_context(|| format!("cannot read {}", args.log.display()))?;
    let file = args.log.display().to_string();
    let mut frames: Vec<(u64, String, CanFrame)> = Vec::new();
    for (_, r) in parse_log(&file, &text) {
        let l = r.map_err(|e| anyhow::anyhow!("{e} (nothing was sent)"))?;
        let bus = args.bus.clone().unwrap_or_else(|| l.interface.to_string());
        frames.push((l.t_ns, bus, l.frame));
    }
    if frames.is_empty() {
        bail!("{file}: no frames in the log");
    }
    let mut names: Vec<String> = frames.iter().map(|(_, b, _)| b.clone()).collect();
    names.sort();
    names.dedup();
    if let Some(bad) = names.iter().find(|n| !valid_bus_name(n)) {
        bail!(
            "bus {bad:?} is not allowed: 1-15 characters of a-z, A-Z, 0-9, '_' or '-' (pick one with --bus)"
        );
    }
    let term = stance_rt::install_termination_flag().context("installing signal handlers")?;
    let ipc = match args.backend {
        Backend::Virtual => {
            let Some(id) = &args.run_id else {
                bail!(
                    "--backend virtual needs --run-id <id>: the run whose bus to join (stance run prints it)"
                );
            };
            let run = RunId::new(id)?;
            Some(Ipc::open(
                &run,
                &format!("can-replay-{}", std::process::id()),
            )?)
        }
        Backend::Socketcan => None,
    };
    let mut buses: BTreeMap<String, Box<dyn Bus>> = BTreeMap::new();
    for n in &names {
        let b: Box<dyn Bus> = match &ipc {
            Some(ipc) => {
                let bus = VirtualBus::open(
                    ipc,
                    n,
                    Role::Launcher,
                    std::process::id(),
                    WaitStrategy::Spin,
                )?;
                // Frames onto a bus nobody is on are lost: a run id or bus name that is not
                // the running set's is an error, not a replay into the void.
                let deadline = std::time::Instant::now() + LISTENER_WAIT;
                while bus.listeners() == 0 && std::time::Instant::now() < deadline {
                    std::thread::sleep(Duration::from_millis(10));
                }
                if bus.listeners() == 0 {
                    bail!(
                        "nobody is on bus {n:?} of run {:?} (waited {} s): is that run running (stance run prints its id), and is {n:?} its can.bus (choose with --bus)?",
                        args.run_id.as_deref().unwrap_or(""),
                        LISTENER_WAIT.as_secs()
                    );
                }
                Box::new(bus)
            }
            None => Box::new(SocketCanBus::open(n).with_context(|| {
                format!("cannot open SocketCAN interface {n:?} (is it up? see scripts/can-up.sh)")
            })?),
        };
        buses.insert(n.clone(), b);
    }
    let socketcan = args.backend == Backend::Socketcan;
    let (mut sent, mut skipped, mut failed) = (0u64, 0u64, 0u64);
    let started = MonotonicClock::now();
    'passes: loop {
        let start = MonotonicClock::now();
        let t0 = frames[0].0;
        let mut offset = 0u64;
        for (t, name, f) in &frames {
            if term.is_raised() {
                break 'passes;
            }
            if !args.as_fast_as_possible {
                // Monotone: a time stamp that goes back is sent at once.
                offset = offset.max(((t.saturating_sub(t0)) as f64 / args.speed) as u64);
                sleep_until(start + offset);
            }
            if socketcan && f.is_error() {
                skipped += 1;
                continue;
            }
            let Some(bus) = buses.get_mut(name) else {
                continue;
            };
            match send(bus.as_mut(), f) {
                Ok(()) => sent += 1,
                Err(e) => {
                    failed += 1;
                    if failed <= 5 {
                        eprintln!("stance can replay: {name}: send failed: {e}");
                    }
                }
            }
        }
        if !args.repeat {
            break;
        }
    }
    if ipc.is_some() {
        std::thread::sleep(LINGER);
    }
    let secs = (MonotonicClock::now() - started) as f64 * 1e-9;
    eprintln!(
        "stance can replay: {sent} frames onto {} ({}) in {secs:.3} s; {skipped} error frames skipped (SocketCAN cannot send them); {failed} sends failed",
        names.join(", "),
        match args.backend {
            Backend::Virtual => "virtual",
            Backend::Socketcan => "socketcan",
        }
    );
    if failed > 0 {
        bail!("{failed} frames could not be sent");
    }
    Ok(())
}
