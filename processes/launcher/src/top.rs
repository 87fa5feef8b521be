//! `stance top <run-id>`: a live table of every process of a running set, from its `health`
//! heartbeats, refreshed once a second (or `--interval`): state, cycles and their rate,
//! deadline misses, rejected inputs, dropped samples, safe-mode entries, latency percentiles
//! and the age of the last heartbeat. `--once` prints one table and exits (for scripts).
//! Read-only: it joins the run's shared memory as one more subscriber and never publishes.

use std::collections::BTreeMap;
use std::process::ExitCode;
use std::time::Instant;

use stance_ipc::{Deadline, Ipc, MAX_BUFFER, RunId, WaitStrategy};
use stance_msgs::{Health, HealthDetail, ProcessState, Role};

/// Arguments of `stance top`.
#[derive(Debug, clap::Args)]
pub struct TopArgs {
    /// The run id (as `stance run` prints it, or its `--run-id`).
    run_id: String,
    /// Seconds between refreshes.
    #[arg(long, default_value_t = 1.0)]
    interval: f64,
    /// Print one table (after one interval) and exit.
    #[arg(long)]
    once: bool,
}

/// How long to wait for the first heartbeat before saying the run is not there (s).
const FIND_S: f64 = 3.0;

/// The newest heartbeat of one process and when it came.
#[derive(Debug, Clone, Copy)]
struct Seen {
    health: Health,
    at: Instant,
    /// The first heartbeat since the previous table (when, cycles), for the rate.
    since: (Instant, u64),
}

impl Seen {
    fn take(seen: &mut BTreeMap<(u32, u32), Seen>, h: Health) {
        let now = Instant::now();
        let key = (h.header.source, h.header.instance);
        let since = seen.get(&key).map_or((now, h.cycles), |s| s.since);
        seen.insert(
            key,
            Seen {
                health: h,
                at: now,
                since,
            },
        );
    }

    /// Cycles per second between the first and the newest heartbeat since the last table.
    fn rate(&self) -> Option<f64> {
        let dt = self.at.duration_since(self.since.0).as_secs_f64();
        (dt > 0.0).then(|| self.health.cycles.saturating_sub(self.since.1) as f64 / dt)
    }
}

/// Entry point.
pub fn main(args: &TopArgs) -> ExitCode {
    stance_process::init_logging("stance");
    match top(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("stance top: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn top(args: &TopArgs) -> anyhow::Result<()> {
    if !(args.interval.is_finite() && (0.05..=60.0).contains(&args.interval)) {
        anyhow::bail!("--interval {}: must be 0.05 to 60 s", args.interval);
    }
    let run_id = RunId::new(&args.run_id)?;
    let term = stance_rt::install_termination_flag()?;
    let ipc = Ipc::open(&run_id, "top")?;
    let mut health = ipc.subscriber::<Health>(MAX_BUFFER, WaitStrategy::Spin)?;
    let mut seen: BTreeMap<(u32, u32), Seen> = BTreeMap::new();
    let started = Instant::now();
    let mut last_table = Instant::now();
    loop {
        if term.is_raised() {
            return Ok(());
        }
        while let Some(h) = health.try_next()? {
            Seen::take(&mut seen, h);
        }
        if seen.is_empty() && started.elapsed().as_secs_f64() > FIND_S {
            anyhow::bail!(
                "no process of run {:?} has sent a heartbeat in {FIND_S} s: is it running? (stance run prints its run id)",
                args.run_id
            );
        }
        let dt = last_table.elapsed().as_secs_f64();
        if dt >= args.interval && !seen.is_empty() {
            print_table(&args.run_id, &mut seen);
            last_table = Instant::now();
            if args.once {
                return Ok(());
            }
        }
        // Wait for the next heartbeat, at most to the next table.
        let left = (args.interval - last_table.elapsed().as_secs_f64()).max(0.01);
        if let Some(h) = health.wait_next(Deadline::In((left.min(0.05) * 1e9) as u64))? {
            Seen::take(&mut seen, h);
        }
    }
}

fn name(role: u32, instance: u32) -> String {
    let r = Role::from_raw(role).map_or_else(|| format!("role {role}"), |r| r.name().into());
    if instance == 0 {
        r
    } else {
        format!("{r}#{instance}")
    }
}

fn us(ns: u64) -> String {
    format!("{:.0}", ns as f64 * 1e-3)
}

fn print_table(run_id: &str, seen: &mut BTreeMap<(u32, u32), Seen>) {
    println!();
    println!("stance top — run {run_id} ({} processes)", seen.len());
    let w = [14, 8, 10, 12, 9, 8, 9, 8, 6, 9, 9, 9, 8, 22];
    let line = |cells: &[String]| {
        let mut out = String::from("  ");
        for (i, c) in cells.iter().enumerate() {
            if i == 0 || i + 1 == cells.len() {
                out += &format!("{c:<width$} ", width = w[i]);
            } else {
                out += &format!("{c:>width$} ", width = w[i]);
            }
        }
        println!("{}", out.trim_end());
    };
    line(
        &[
            "process", "pid", "state", "cycles", "rate/s", "misses", "rejected", "dropped", "safe",
            "p50 µs", "p99 µs", "max µs", "age s", "detail",
        ]
        .map(String::from),
    );
    for (&(role, instance), s) in seen.iter_mut() {
        let h = &s.health;
        let rate = s.rate().map_or("—".to_string(), |r| format!("{r:.0}"));
        s.since = (s.at, h.cycles);
        line(&[
            name(role, instance),
            h.pid.to_string(),
            ProcessState::from_raw(h.state)
                .map_or("?", |st| st.name())
                .to_string(),
            h.cycles.to_string(),
            rate,
            h.deadline_misses.to_string(),
            h.rejected_inputs.to_string(),
            h.dropped_samples.to_string(),
            h.safe_entries.to_string(),
            us(h.latency_p50_ns),
            us(h.latency_p99_ns),
            us(h.latency_max_ns),
            format!("{:.1}", s.at.elapsed().as_secs_f64()),
            HealthDetail::from_raw(h.detail)
                .map_or("?", |d| d.name())
                .to_string(),
        ]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn processes_are_named_by_role_and_instance() {
        assert_eq!(name(Role::Fusion.to_raw(), 0), "fusion");
        assert_eq!(name(Role::Fusion.to_raw(), 2), "fusion#2");
        assert_eq!(name(250, 0), "role 250");
    }
}
