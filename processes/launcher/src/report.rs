//! `stance report <log.mcap>`: the walking metrics of a recorded run, computed from the file's
//! samples with the same `stance-metrics` code the run summary uses, plus the cycle owner's
//! last heartbeat (cycles, deadline misses, end-to-end latency, safe-mode entries) and what the
//! logger could not take per topic.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;

use serde::Serialize;
use stance_metrics::{WalkMetrics, WalkSettings, WalkSummary};
use stance_msgs::{ControllerDiag, Force, Health, Role, SimTruth, State};
use stance_record::Recording;

use crate::summary::LatencyUs;

/// Arguments of `stance report`.
#[derive(Debug, clap::Args)]
pub struct ReportArgs {
    /// The recording (MCAP written by stance-logger).
    file: PathBuf,
    /// Leave the first seconds (by the samples' own clock) out of the metrics.
    #[arg(long, default_value_t = 1.0)]
    warmup: f64,
    /// Also write the report as JSON to this file.
    #[arg(long)]
    json: Option<PathBuf>,
}

/// What a recording says.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// The file.
    pub file: String,
    /// Whether the logger finished the file (footer present); otherwise it was read up to its
    /// last complete chunk.
    pub complete: bool,
    /// The repair's `recovery` record when the logger died before finishing the file and
    /// the launcher repaired it (cause, messages kept, last log time).
    pub ended_early: Option<BTreeMap<String, String>>,
    /// Messages per topic.
    pub messages: BTreeMap<String, usize>,
    /// Samples the logger could not take, per topic (its `drops` record; empty if it was
    /// killed before writing it).
    pub dropped: BTreeMap<String, String>,
    /// Cycles the cycle owner reported in its last heartbeat.
    pub cycles: u64,
    /// Deadline misses in the owner's last heartbeat.
    pub deadline_misses: u64,
    /// Safe-mode entries in the owner's last heartbeat.
    pub safe_entries: u64,
    /// End-to-end latency percentiles of the owner's last heartbeat (µs).
    pub end_to_end_latency_us: LatencyUs,
    /// The walking metrics.
    pub walk: WalkSummary,
}

/// Computes the report of a recording (also used by the tests).
pub fn report_of(rec: &Recording, file: &str, warmup_s: f64) -> anyhow::Result<Report> {
    let diags = rec.samples::<ControllerDiag>()?;
    let forces = rec.samples::<Force>()?;
    let states = rec.samples::<State>()?;
    let truths = rec.samples::<SimTruth>()?;
    let health = rec.samples::<Health>()?;
    // Cycle order — force k, diag k, state k, truth k — as the observer of a live run takes
    // them (the metrics pair by seq, so the order within a cycle does not change them).
    let mut events: Vec<(u64, u8, usize)> = forces
        .iter()
        .enumerate()
        .map(|(i, f)| (f.sample.header.seq, 0, i))
        .chain(
            diags
                .iter()
                .enumerate()
                .map(|(i, d)| (d.sample.header.seq, 1, i)),
        )
        .chain(
            states
                .iter()
                .enumerate()
                .map(|(i, s)| (s.sample.header.seq, 2, i)),
        )
        .chain(
            truths
                .iter()
                .enumerate()
                .map(|(i, t)| (t.sample.header.seq, 3, i)),
        )
        .collect();
    events.sort_unstable();
    let mut m = WalkMetrics::with_settings(settings_of(rec), (warmup_s * 1e9) as u64);
    for (_, kind, i) in events {
        match kind {
            0 => m.push_force(&forces[i].sample),
            1 => m.push_diag(&diags[i].sample),
            2 => m.push_state(&states[i].sample),
            _ => m.push_truth(&truths[i].sample),
        }
    }
    // With can-io in the set it owns the cycle (an emulating sim-plant sits behind the bus).
    let last_of = |want: &dyn Fn(Role) -> bool| {
        health
            .iter()
            .rev()
            .map(|h| h.sample)
            .find(|h| h.header.role().is_some_and(want))
    };
    let owner = last_of(&|r| r == Role::CanIo).or_else(|| last_of(&Role::owns_cycle));
    let us = |ns: u64| ns as f64 / 1000.0;
    Ok(Report {
        file: file.to_string(),
        complete: rec.complete,
        ended_early: rec.metadata(stance_record::RECOVERY_RECORD).cloned(),
        messages: rec
            .messages
            .iter()
            .map(|(t, v)| (t.clone(), v.len()))
            .collect(),
        dropped: rec.metadata("drops").cloned().unwrap_or_default(),
        cycles: owner.map_or(0, |h| h.cycles),
        deadline_misses: owner.map_or(0, |h| h.deadline_misses),
        safe_entries: owner.map_or(0, |h| h.safe_entries),
        end_to_end_latency_us: owner
            .map(|h| LatencyUs {
                p50: us(h.latency_p50_ns),
                p99: us(h.latency_p99_ns),
                p999: us(h.latency_p999_ns),
                max: us(h.latency_max_ns),
            })
            .unwrap_or_default(),
        walk: m.summary(),
    })
}

/// The metrics' settings the logger wrote into the file's `run` metadata (cadence, torque
/// limits, period, recovery window); the defaults for what a file does not say.
fn settings_of(rec: &Recording) -> WalkSettings {
    let d = WalkSettings::default();
    let run = rec.metadata("run");
    let get = |k: &str| {
        run.and_then(|m| m.get(k))
            .and_then(|v| v.parse::<f64>().ok())
    };
    WalkSettings {
        cadence_spm: get("cadence_spm"),
        torque_limit: [
            get("torque_limit_knee").unwrap_or(d.torque_limit[0]),
            get("torque_limit_ankle").unwrap_or(d.torque_limit[1]),
        ],
        period_s: get("period_ns").map_or(d.period_s, |ns| ns * 1e-9),
        recovery_window_s: get("recovery_from_s").zip(get("recovery_to_s")),
    }
}

/// Entry point.
pub fn main(args: &ReportArgs) -> ExitCode {
    match run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("stance report: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn run(args: &ReportArgs) -> anyhow::Result<()> {
    if !(args.warmup.is_finite() && args.warmup >= 0.0) {
        anyhow::bail!("--warmup {}: must be a number of seconds ≥ 0", args.warmup);
    }
    let rec = crate::plot::read_recording(&args.file)?;
    let r = report_of(&rec, &args.file.display().to_string(), args.warmup)?;
    println!();
    println!(
        "stance report — {}{}",
        r.file,
        if r.complete {
            String::new()
        } else {
            format!(
                " (not finished: read up to its last complete chunk{})",
                rec.stopped_by
                    .as_deref()
                    .map(|s| format!("; {s}"))
                    .unwrap_or_default()
            )
        }
    );
    if let Some(e) = &r.ended_early {
        let at = e
            .get("last_log_time_ns")
            .zip(e.get("run_start_ns"))
            .and_then(|(t, t0)| Some((t.parse::<u64>().ok()?, t0.parse::<u64>().ok()?)))
            .map(|(t, t0)| format!(" at {:.2} s of the run", t.saturating_sub(t0) as f64 * 1e-9))
            .unwrap_or_default();
        println!(
            "  ENDED EARLY{at}: {} (repaired; the file holds everything up to the logger's last complete chunk)",
            e.get("cause").map_or("cause not recorded", String::as_str)
        );
    }
    let l = &r.end_to_end_latency_us;
    println!(
        "  cycles:           {} (owner's last heartbeat), {} deadline misses, {} safe-mode entries",
        r.cycles, r.deadline_misses, r.safe_entries
    );
    println!(
        "  end-to-end:       p50 {:.1} µs, p99 {:.1} µs, p99.9 {:.1} µs, max {:.1} µs",
        l.p50, l.p99, l.p999, l.max
    );
    let topics: Vec<String> = r.messages.iter().map(|(t, n)| format!("{t} {n}")).collect();
    println!("  messages:         {}", topics.join(", "));
    if r.dropped.is_empty() {
        println!("  dropped:          (no drops record: the logger did not finish the file)");
    } else {
        let d: Vec<String> = r.dropped.iter().map(|(t, n)| format!("{t} {n}")).collect();
        println!("  dropped:          {}", d.join(", "));
    }
    if r.walk.cycles > 0 {
        crate::summary::print_walk(&r.walk, 0);
    } else {
        println!("  walking:          no controller diagnostics in the file");
    }
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&r)? + "\n")
            .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", path.display()))?;
    }
    Ok(())
}
