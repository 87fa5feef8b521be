//! `stance-host-bench`: what this machine gives a 1 kHz real-time thread, whatever stance
//! does — the floor under every real-time figure of the same `scripts/bench.sh` run.
//!
//! One SCHED_FIFO thread per CPU the process may run on (its affinity mask), pinned to it,
//! sleeps with an absolute `clock_nanosleep` to every tick of the period (as a cycle owner
//! does) for the duration, with memory locked and `cpu_dma_latency` held like stance's
//! processes (best effort: without root the normal scheduler, said so in the output). Per CPU: the wake-up
//! latency (woke − deadline) p50 / p99 / p99.9 / max, the wake-ups later than 0.5, 1 and 3 ms,
//! the ticks a late wake-up swallowed, and the CPU's steal time from `/proc/stat` over the run.
//!
//! Why: on a VM the host may stop a virtual CPU for milliseconds (a `perf` trace of a sim-can
//! run on 2026-12-24 showed CPU 1 without a single event for 9.1 ms while can-io slept there
//! until the next cycle); a wake-up 3 ms late is three cycles without a drive reply, which
//! can-io rightly answers with safe mode. A bench of stance alone cannot tell that from a
//! defect of stance; this one measures the machine without stance.
//!
//! Written here rather than taken from `cyclictest` (rt-tests): that is not on the machine,
//! and the README's set-up installs nothing beyond the Rust toolchain.
//!
//! ```sh
//! ./target/release/stance-host-bench --duration 10 --json out/host.json
//! ```

use std::process::ExitCode;

use anyhow::Context;
use clap::Parser;
use serde::Serialize;
use stance_benches::report::Row;
use stance_benches::timer_ticks::{LATE_THRESHOLDS_US, TickCounter, TickCounts};
use stance_rt::{Clock, MonotonicClock, RtSettings};

#[derive(Debug, Parser)]
struct Args {
    /// How long to tick (s).
    #[arg(long, default_value_t = 10.0)]
    duration: f64,
    /// The tick period (µs): the loop's.
    #[arg(long, default_value_t = 1000)]
    period_us: u64,
    /// SCHED_FIFO priority of the ticking threads (0: normal scheduler).
    #[arg(long, default_value_t = 80)]
    priority: u8,
    /// Write the figures as JSON here.
    #[arg(long)]
    json: Option<std::path::PathBuf>,
}

/// One CPU's figures.
#[derive(Debug, Serialize)]
struct CpuReport {
    cpu: usize,
    latency: Row,
    counts: TickCounts,
    steal_ms: Option<f64>,
}

fn main() -> ExitCode {
    match run(&Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("stance-host-bench: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(args: &Args) -> anyhow::Result<()> {
    if !(args.duration > 0.0 && args.duration <= 3600.0) || args.period_us == 0 {
        anyhow::bail!("--duration must be in (0, 3600] s and --period-us > 0");
    }
    let cpus = allowed_cpus()?;
    let _process = RtSettings {
        lock_memory: true,
        dma_latency: true,
        ..Default::default()
    }
    .apply()?;
    let period_ns = args.period_us * 1000;
    let ticks = (args.duration * 1e9 / period_ns as f64).ceil() as u64;
    let steal_before = steal_ticks();
    // Every thread starts on the same tick, 50 ms ahead (time to pin and raise itself).
    let start = MonotonicClock::now() + 50_000_000;
    let threads: Vec<_> = cpus
        .iter()
        .map(|&cpu| {
            let priority = (args.priority > 0).then_some(args.priority);
            std::thread::spawn(move || tick(cpu, priority, start, period_ns, ticks))
        })
        .collect();
    let mut counters = Vec::with_capacity(cpus.len());
    let mut all_fifo = true;
    for (&cpu, t) in cpus.iter().zip(threads) {
        let (c, fifo) = t
            .join()
            .map_err(|_| anyhow::anyhow!("the thread of CPU {cpu} panicked"))??;
        counters.push((cpu, c));
        all_fifo &= fifo;
    }
    let steal_after = steal_ticks();
    let hz = clock_ticks_per_s();
    let reports: Vec<CpuReport> = counters
        .iter()
        .map(|&(cpu, ref c)| CpuReport {
            cpu,
            latency: Row::from_stats(&format!("cpu {cpu}"), c.latency()),
            counts: c.counts(),
            steal_ms: match (&steal_before, &steal_after) {
                (Some(a), Some(b)) => a
                    .get(&cpu)
                    .zip(b.get(&cpu))
                    .map(|(x, y)| y.saturating_sub(*x) as f64 * 1000.0 / hz),
                _ => None,
            },
        })
        .collect();
    print(args, all_fifo, &reports);
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&reports)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

/// One CPU's thread: pinned, raised, then `ticks` absolute sleeps.
fn tick(
    cpu: usize,
    priority: Option<u8>,
    start_ns: u64,
    period_ns: u64,
    ticks: u64,
) -> anyhow::Result<(TickCounter, bool)> {
    // Pinned or nothing: a thread that drifted to another CPU would measure that one. The
    // priority is best effort, as in scripts/bench.sh's other benches (without root the
    // normal scheduler's figures, said so in the header line).
    let _pin = RtSettings {
        cpu: Some(cpu),
        required: true,
        ..Default::default()
    }
    .apply()
    .with_context(|| format!("CPU {cpu}"))?;
    let rt = RtSettings {
        priority,
        ..Default::default()
    }
    .apply()?;
    let fifo = priority.is_some() && rt.warnings.is_empty();
    let clock = MonotonicClock;
    let mut c = TickCounter::new(start_ns, period_ns);
    let end_ns = start_ns + ticks * period_ns;
    while c.deadline_ns() < end_ns {
        clock.sleep_until_ns(c.deadline_ns());
        c.woke(MonotonicClock::now());
    }
    Ok((c, fifo))
}

fn print(args: &Args, fifo: bool, reports: &[CpuReport]) {
    println!(
        "absolute sleeps every {} µs for {} s, one thread per CPU, {}",
        args.period_us,
        args.duration,
        match (args.priority > 0, fifo) {
            (true, true) => format!("SCHED_FIFO {}", args.priority),
            (true, false) => format!(
                "normal scheduler (SCHED_FIFO {} refused: not root?)",
                args.priority
            ),
            (false, _) => "normal scheduler".into(),
        }
    );
    let [a, b, c] = LATE_THRESHOLDS_US;
    println!(
        "  {:<6} {:>8} {:>8} {:>8} {:>9} {:>10} {:>7} {:>7} {:>7} {:>8} {:>9}",
        "cpu",
        "ticks",
        "p50 µs",
        "p99 µs",
        "p99.9 µs",
        "max µs",
        format!(">{a}µs"),
        format!(">{b}µs"),
        format!(">{c}µs"),
        "skipped",
        "steal ms"
    );
    for r in reports {
        let l = &r.latency;
        let n = &r.counts;
        println!(
            "  {:<6} {:>8} {:>8.1} {:>8.1} {:>9.1} {:>10.1} {:>7} {:>7} {:>7} {:>8} {:>9}",
            r.cpu,
            n.ticks,
            l.p50_us,
            l.p99_us,
            l.p999_us,
            l.max_us,
            n.late[0],
            n.late[1],
            n.late[2],
            n.skipped,
            r.steal_ms.map_or("?".into(), |s| format!("{s:.0}"))
        );
    }
    println!(
        "  a wake-up later than {c} µs is {} cycles without a drive reply at this period: can-io's drive-fault rule puts the leg in safe mode",
        c / args.period_us.max(1)
    );
}

/// Each CPU's steal time (clock ticks) from `/proc/stat`, by CPU number (`cpuN` lines; an
/// offline CPU has none); `None` where it cannot be read.
fn steal_ticks() -> Option<std::collections::BTreeMap<usize, u64>> {
    let stat = std::fs::read_to_string("/proc/stat").ok()?;
    let mut per_cpu = std::collections::BTreeMap::new();
    for line in stat.lines() {
        let mut f = line.split_whitespace();
        let Some(name) = f.next() else { continue };
        let Some(n) = name.strip_prefix("cpu").and_then(|n| n.parse().ok()) else {
            continue;
        };
        // user nice system idle iowait irq softirq steal
        per_cpu.insert(n, f.nth(7)?.parse().ok()?);
    }
    Some(per_cpu)
}

/// The CPUs this process may run on (its affinity mask), by number.
fn allowed_cpus() -> anyhow::Result<Vec<usize>> {
    // SAFETY: an all-zero cpu_set_t is a valid empty set; sched_getaffinity writes at most
    // its size into it.
    let mut set: libc::cpu_set_t = unsafe { core::mem::zeroed() };
    // SAFETY: `set` is a valid, writable cpu_set_t of the size passed.
    let rc =
        unsafe { libc::sched_getaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), &mut set) };
    if rc != 0 {
        anyhow::bail!("sched_getaffinity: {}", std::io::Error::last_os_error());
    }
    // SAFETY: CPU_ISSET reads the set within its size.
    let cpus: Vec<usize> = (0..libc::CPU_SETSIZE as usize)
        .filter(|&c| unsafe { libc::CPU_ISSET(c, &set) })
        .collect();
    if cpus.is_empty() {
        anyhow::bail!("the affinity mask allows no CPU");
    }
    Ok(cpus)
}

fn clock_ticks_per_s() -> f64 {
    // SAFETY: sysconf has no preconditions.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    if hz > 0 { hz as f64 } else { 100.0 }
}
