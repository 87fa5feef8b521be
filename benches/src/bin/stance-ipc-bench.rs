//! Two-process round-trip latency of a 256-byte sample, all in one run:
//!
//! - `raw-spin`, `raw-event`: iceoryx2 used directly (publisher, subscriber, and for
//!   `raw-event` a notifier/listener pair blocked on with `ppoll` on the listener's socket,
//!   as stance's event wait blocks: the best raw wait), the baseline;
//! - `stance-spin`, `stance-event`, `stance-hybrid`: the same through `stance-ipc`;
//! - `uds`: a Unix datagram socket pair;
//! - `spin-pair`: raw spin and stance spin interleaved in blocks of 1 000 round trips between
//!   the same two processes (rows `raw-spin (interleaved)`, `stance-spin (interleaved)`).
//!   The two vCPUs of a VM land on the host's cores differently from one process pair to the
//!   next (here the spin round trip is either ~1.1 or ~2.3 µs for both kinds), so the ratio of
//!   two separate modes can be off by 2× in either direction; interleaved, both kinds see the
//!   same placement.
//!
//! The parent ("ping", CPU 0) sends sample i and waits for its echo from the child ("pong",
//! CPU 1), re-executed from this binary. Ratios stance/raw compare the median round trip of
//! each stance mode with the raw mode of the same kind (spin ↔ raw-spin, event ↔ raw-event,
//! hybrid ↔ raw-spin, since a spin window longer than the hop makes hybrid spin).
//!
//! `cargo run --release -p stance-benches --bin stance-ipc-bench -- --samples 100000 --json out/ipc.json`

use std::os::unix::net::UnixDatagram;
use std::path::PathBuf;
use std::process::{Command, ExitCode};
use std::time::Duration;

use clap::Parser;
use serde::Serialize;
use stance_benches::payload::{BenchSample, sample};
use stance_benches::raw_pair::RawPair;
use stance_benches::report::{Row, machine, print_table};
use stance_ipc::{Deadline, Ipc, Publisher, RunId, Subscriber, WaitStrategy};
use stance_rt::{LatencyStats, MonotonicClock, RtSettings};

const MODES: &[&str] = &[
    "raw-spin",
    "raw-event",
    "stance-spin",
    "stance-event",
    "stance-hybrid",
    "uds",
    "spin-pair",
];

/// Round trips per block of `spin-pair` (raw, then stance, then raw, …).
const PAIR_BLOCK: u64 = 1_000;

#[derive(Debug, Parser)]
struct Args {
    /// Measured round trips per mode (after 2 000 warm-up round trips).
    #[arg(long, default_value_t = 100_000)]
    samples: u64,
    /// Modes to run, comma-separated.
    #[arg(
        long,
        default_value = "raw-spin,raw-event,stance-spin,stance-event,stance-hybrid,uds,spin-pair"
    )]
    modes: String,
    /// Spin window of `stance-hybrid` (µs).
    #[arg(long, default_value_t = 50)]
    spin_us: u64,
    /// SCHED_FIFO priority for the blocking modes (raw-event, stance-event, uds); spinning
    /// modes run under the normal scheduler so RT throttling cannot stall them. 0 = none.
    #[arg(long, default_value_t = 80)]
    priority: u8,
    /// Write results as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Internal: the child's part.
    #[arg(long, hide = true)]
    pong: Option<String>,
    /// Internal: the pairing id.
    #[arg(long, hide = true, default_value = "")]
    id: String,
}

#[derive(Debug, Serialize)]
struct Output {
    machine: String,
    samples: u64,
    payload_bytes: usize,
    rows: Vec<Row>,
    ratios_p50: Vec<(String, f64)>,
}

fn main() -> ExitCode {
    // As stance's own processes: iceoryx2 says only errors (its "no config file" notice
    // on every start is not one), unless IOX2_LOG_LEVEL asks for more.
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    let args = Args::parse();
    let result = match &args.pong {
        Some(mode) => pong(mode, &args),
        None => ping_all(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("stance-ipc-bench: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn blocking(mode: &str) -> bool {
    matches!(mode, "raw-event" | "stance-event" | "uds")
}

fn pin(cpu: usize, mode: &str, args: &Args) {
    let settings = RtSettings {
        priority: (blocking(mode) && args.priority > 0).then_some(args.priority),
        cpu: Some(cpu),
        lock_memory: true,
        dma_latency: true,
        spinning: !blocking(mode),
        required: false,
    };
    // Leaked on purpose: the guard holds /dev/cpu_dma_latency for the process's life.
    core::mem::forget(settings.apply());
}

fn ping_all(args: &Args) -> anyhow::Result<()> {
    let modes: Vec<&str> = args
        .modes
        .split(',')
        .map(str::trim)
        .filter(|m| !m.is_empty())
        .collect();
    for m in &modes {
        anyhow::ensure!(
            MODES.contains(m),
            "unknown mode {m:?}: expected one of {MODES:?}"
        );
    }
    let mut rows = Vec::new();
    for mode in &modes {
        let id = format!("ipcb{}-{}", std::process::id(), mode.replace('-', ""));
        let mut child = Command::new(std::env::current_exe()?)
            .args([
                "--pong",
                mode,
                "--id",
                &id,
                "--samples",
                &args.samples.to_string(),
            ])
            .args([
                "--spin-us",
                &args.spin_us.to_string(),
                "--priority",
                &args.priority.to_string(),
            ])
            .spawn()?;
        pin(0, mode, args);
        let stats = if *mode == "spin-pair" {
            ping_pair(&id, args)?
        } else {
            vec![(mode.to_string(), ping(mode, &id, args)?)]
        };
        child.wait()?;
        // Restore the normal scheduler between modes.
        // SAFETY: plain syscall on the calling process.
        unsafe {
            let p = libc::sched_param { sched_priority: 0 };
            libc::sched_setscheduler(0, libc::SCHED_OTHER, &p);
        }
        for (name, stats) in &stats {
            let row = Row::from_stats(name, stats);
            eprintln!("{name}: p50 {:.2} µs", row.p50_us);
            rows.push(row);
        }
    }
    let p50 = |n: &str| rows.iter().find(|r| r.name == n).map(|r| r.p50_us);
    let mut ratios = Vec::new();
    for (stance, raw) in [
        ("stance-spin", "raw-spin"),
        ("stance-event", "raw-event"),
        ("stance-hybrid", "raw-spin"),
        ("stance-spin (interleaved)", "raw-spin (interleaved)"),
    ] {
        if let (Some(s), Some(r)) = (p50(stance), p50(raw)) {
            ratios.push((format!("{stance} / {raw}"), s / r));
        }
    }
    print_table(
        &format!(
            "ipc round trip, 256-byte sample, {} round trips per mode (µs)",
            args.samples
        ),
        &rows,
    );
    println!("  median ratios (stance / raw iceoryx2):");
    for (name, r) in &ratios {
        println!("    {name:<28} {r:.3}");
    }
    if let Some(path) = &args.json {
        let out = Output {
            machine: machine(),
            samples: args.samples,
            payload_bytes: core::mem::size_of::<BenchSample>(),
            rows,
            ratios_p50: ratios,
        };
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)?;
        }
        std::fs::write(path, serde_json::to_string_pretty(&out)? + "\n")?;
    }
    Ok(())
}

const WARMUP: u64 = 2_000;

/// Runs the ping side: send i, wait for echo i, record the round trip.
fn ping(mode: &str, id: &str, args: &Args) -> anyhow::Result<LatencyStats> {
    let mut stats = LatencyStats::new();
    let total = WARMUP + args.samples;
    let mut rt = |i: u64,
                  send_and_wait: &mut dyn FnMut(u64) -> anyhow::Result<bool>|
     -> anyhow::Result<()> {
        let t0 = MonotonicClock::now();
        anyhow::ensure!(send_and_wait(i)?, "{mode}: no echo for round trip {i}");
        if i >= WARMUP {
            stats.record(MonotonicClock::now() - t0);
        }
        Ok(())
    };
    match mode {
        "raw-spin" | "raw-event" => {
            let mut raw = RawPair::open(id, "ping", "pong", mode == "raw-event")?;
            raw.handshake()?;
            for i in 0..total {
                rt(i, &mut |i| raw.send_and_wait(i))?;
            }
        }
        "stance-spin" | "stance-event" | "stance-hybrid" => {
            let strategy = strategy_of(mode, args.spin_us);
            let ipc = Ipc::open(&RunId::new(id)?, "ping")?;
            let mut out = ipc.publisher_on::<BenchSample>("bench/ping")?;
            let mut inp = ipc.subscriber_on::<BenchSample>("bench/pong", 1, strategy)?;
            stance_handshake(&mut out, &mut inp)?;
            for i in 0..total {
                rt(i, &mut |i| {
                    out.publish(&sample(i)).map_err(anyhow::Error::msg)?;
                    let deadline = Deadline::In(1_000_000_000);
                    Ok(inp
                        .wait_until(deadline, |s| s.header.seq == i)
                        .map_err(anyhow::Error::msg)?
                        .is_some())
                })?;
            }
        }
        "uds" => {
            let (me, peer) = uds_paths(id);
            let _ = std::fs::remove_file(&me);
            let sock = UnixDatagram::bind(&me)?;
            sock.set_read_timeout(Some(Duration::from_millis(20)))?;
            let mut buf = [0u8; 256];
            loop {
                let hs = sample(u64::MAX);
                if sock.send_to(bytes(&hs), &peer).is_ok() && sock.recv(&mut buf).is_ok() {
                    break;
                }
            }
            sock.set_read_timeout(Some(Duration::from_secs(1)))?;
            for i in 0..total {
                rt(i, &mut |i| {
                    let s = sample(i);
                    sock.send_to(bytes(&s), &peer)?;
                    loop {
                        let n = sock.recv(&mut buf)?;
                        if n == 256 && u64::from_ne_bytes(buf[..8].try_into()?) == i {
                            return Ok(true);
                        }
                    }
                })?;
            }
            let _ = std::fs::remove_file(&me);
        }
        _ => unreachable!(),
    }
    Ok(stats)
}

/// The ping side's stance handshake: resend the handshake sample until the child echoes it.
fn stance_handshake(
    out: &mut Publisher<BenchSample>,
    inp: &mut Subscriber<BenchSample>,
) -> anyhow::Result<()> {
    loop {
        out.publish(&sample(u64::MAX)).map_err(anyhow::Error::msg)?;
        let echo = inp
            .wait_latest(Deadline::In(20_000_000))
            .map_err(anyhow::Error::msg)?;
        if echo.is_some_and(|s| s.header.seq == u64::MAX) {
            return Ok(());
        }
    }
}

/// Which kind round trip `seq` of `spin-pair` uses: raw in even blocks, stance in odd ones.
fn pair_is_raw(seq: u64) -> bool {
    (seq / PAIR_BLOCK).is_multiple_of(2)
}

/// The ping side of `spin-pair`: both channels open between the same two processes, round
/// trip i over raw iceoryx2 or stance by its block.
fn ping_pair(id: &str, args: &Args) -> anyhow::Result<Vec<(String, LatencyStats)>> {
    let total = WARMUP + args.samples * 2;
    let mut raw = RawPair::open(&format!("{id}raw"), "ping", "pong", false)?;
    raw.handshake()?;
    let ipc = Ipc::open(&RunId::new(id)?, "ping")?;
    let mut out = ipc.publisher_on::<BenchSample>("bench/ping")?;
    let mut inp = ipc.subscriber_on::<BenchSample>("bench/pong", 1, WaitStrategy::Spin)?;
    stance_handshake(&mut out, &mut inp)?;
    let (mut raw_stats, mut stance_stats) = (LatencyStats::new(), LatencyStats::new());
    for i in 0..total {
        let t0 = MonotonicClock::now();
        let echoed = if pair_is_raw(i) {
            raw.send_and_wait(i)?
        } else {
            out.publish(&sample(i)).map_err(anyhow::Error::msg)?;
            inp.wait_until(Deadline::In(1_000_000_000), |s| s.header.seq == i)
                .map_err(anyhow::Error::msg)?
                .is_some()
        };
        let dt = MonotonicClock::now() - t0;
        anyhow::ensure!(echoed, "spin-pair: no echo for round trip {i}");
        if i >= WARMUP {
            if pair_is_raw(i) {
                raw_stats.record(dt);
            } else {
                stance_stats.record(dt);
            }
        }
    }
    Ok(vec![
        ("raw-spin (interleaved)".into(), raw_stats),
        ("stance-spin (interleaved)".into(), stance_stats),
    ])
}

/// The pong side of `spin-pair`: answers both handshakes, then echoes round trip `next` on
/// the channel its block uses (a repeated handshake sample is echoed and skipped).
fn pong_pair(args: &Args) -> anyhow::Result<()> {
    let id = &args.id;
    let last = WARMUP + args.samples * 2 - 1;
    let raw = RawPair::open(&format!("{id}raw"), "pong", "ping", false)?;
    while raw.wait_any()? != u64::MAX {}
    raw.send(u64::MAX)?;
    let ipc = Ipc::open(&RunId::new(id)?, "pong")?;
    let mut inp = ipc.subscriber_on::<BenchSample>("bench/ping", 1, WaitStrategy::Spin)?;
    let mut out = ipc.publisher_on::<BenchSample>("bench/pong")?;
    loop {
        let s = inp
            .wait_latest(Deadline::In(10_000_000_000))
            .map_err(anyhow::Error::msg)?;
        anyhow::ensure!(s.is_some(), "pong: no stance handshake for 10 s");
        if let Some(s) = s.filter(|s| s.header.seq == u64::MAX) {
            out.publish(&s).map_err(anyhow::Error::msg)?;
            break;
        }
    }
    let mut next = 0u64;
    while next <= last {
        let seq = if pair_is_raw(next) {
            let seq = raw.wait_any()?;
            raw.send(seq)?;
            seq
        } else {
            let Some(s) = inp
                .wait_latest(Deadline::In(10_000_000_000))
                .map_err(anyhow::Error::msg)?
            else {
                anyhow::bail!("pong: nothing received for 10 s");
            };
            out.publish(&s).map_err(anyhow::Error::msg)?;
            s.header.seq
        };
        if seq != u64::MAX {
            next = seq + 1;
        }
    }
    Ok(())
}

/// The pong side: echo everything until the last round trip.
fn pong(mode: &str, args: &Args) -> anyhow::Result<()> {
    pin(1, mode, args);
    let id = &args.id;
    let last = WARMUP + args.samples - 1;
    match mode {
        "raw-spin" | "raw-event" => {
            let raw = RawPair::open(id, "pong", "ping", mode == "raw-event")?;
            loop {
                let seq = raw.wait_any()?;
                raw.send(seq)?;
                if seq == last {
                    break;
                }
            }
        }
        "stance-spin" | "stance-event" | "stance-hybrid" => {
            let strategy = strategy_of(mode, args.spin_us);
            let ipc = Ipc::open(&RunId::new(id)?, "pong")?;
            let mut inp = ipc.subscriber_on::<BenchSample>("bench/ping", 1, strategy)?;
            let mut out = ipc.publisher_on::<BenchSample>("bench/pong")?;
            loop {
                let Some(s) = inp
                    .wait_latest(Deadline::In(10_000_000_000))
                    .map_err(anyhow::Error::msg)?
                else {
                    anyhow::bail!("pong: nothing received for 10 s");
                };
                out.publish(&s).map_err(anyhow::Error::msg)?;
                if s.header.seq == last {
                    break;
                }
            }
        }
        "uds" => {
            let (peer, me) = uds_paths(id);
            let _ = std::fs::remove_file(&me);
            let sock = UnixDatagram::bind(&me)?;
            let mut buf = [0u8; 256];
            loop {
                let n = sock.recv(&mut buf)?;
                let _ = sock.send_to(&buf[..n], &peer);
                if n >= 8 && u64::from_ne_bytes(buf[..8].try_into()?) == last {
                    break;
                }
            }
            let _ = std::fs::remove_file(&me);
        }
        "spin-pair" => pong_pair(args)?,
        m => anyhow::bail!("unknown mode {m}"),
    }
    Ok(())
}

fn strategy_of(mode: &str, spin_us: u64) -> WaitStrategy {
    match mode {
        "stance-spin" => WaitStrategy::Spin,
        "stance-event" => WaitStrategy::Event,
        _ => WaitStrategy::Hybrid {
            spin_ns: spin_us * 1000,
        },
    }
}

fn uds_paths(id: &str) -> (PathBuf, PathBuf) {
    let dir = std::env::temp_dir();
    (
        dir.join(format!("{id}-ping.sock")),
        dir.join(format!("{id}-pong.sock")),
    )
}

fn bytes(s: &BenchSample) -> &[u8] {
    // SAFETY: BenchSample is repr(C) plain data without padding (256 bytes, asserted).
    unsafe { core::slice::from_raw_parts((s as *const BenchSample).cast::<u8>(), 256) }
}
