//! The main job's loop latency with and without the logger, side by side in one run: runs
//! `stance run <config>` (default `config/sim.toml`, real time) alternately with
//! `record.enabled=false` and `record.enabled=true`, `--rounds` times each, and reports per
//! variant the median over rounds of the end-to-end latency percentiles (command taken − t_k),
//! the deadline misses, the logger's dropped samples, and the ratio logger / no logger.
//! Interleaving keeps a drift of the machine's load from looking like the logger's cost.
//!
//! `cargo run --release -p stance-benches --bin stance-record-bench -- --duration 10 --rounds 3`

use std::path::PathBuf;
use std::process::{Command, ExitCode};

use clap::Parser;
use serde::Serialize;

#[derive(Debug, Parser)]
struct Args {
    /// Run configuration (a set with a `[record]` section).
    #[arg(long, default_value = "config/sim.toml")]
    config: PathBuf,
    /// Seconds per run.
    #[arg(long, default_value_t = 10.0)]
    duration: f64,
    /// Runs per variant (alternating).
    #[arg(long, default_value_t = 3)]
    rounds: usize,
    /// Write results as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
}

/// One `stance run`.
#[derive(Debug, Clone, Serialize)]
struct RunRow {
    logger: bool,
    cycles: u64,
    deadline_misses: u64,
    e2e_p50_us: f64,
    e2e_p99_us: f64,
    e2e_p999_us: f64,
    logger_dropped: u64,
    recording_bytes: u64,
}

/// Medians over the rounds of one variant.
#[derive(Debug, Serialize)]
struct Variant {
    logger: bool,
    rounds: usize,
    cycles: u64,
    deadline_misses: u64,
    e2e_p50_us: f64,
    e2e_p99_us: f64,
    e2e_p999_us: f64,
    logger_dropped: u64,
}

fn main() -> ExitCode {
    match run(&Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("stance-record-bench: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

fn one_run(
    stance: &PathBuf,
    args: &Args,
    logger: bool,
    dir: &std::path::Path,
) -> anyhow::Result<RunRow> {
    let json = dir.join("summary.json");
    let out = dir.join("run.mcap");
    let status = Command::new(stance)
        .arg("run")
        .arg(&args.config)
        .args(["--duration", &args.duration.to_string(), "--summary-json"])
        .arg(&json)
        .args(["--set", &format!("record.enabled={logger}")])
        .args([
            "--set",
            &format!("record.out={:?}", out.display().to_string()),
        ])
        .env("STANCE_LOG", "warn")
        .stdout(std::process::Stdio::null())
        .status()?;
    anyhow::ensure!(
        status.success(),
        "stance run (logger {logger}) failed: {status}"
    );
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json)?)?;
    let f = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
    let recording = &s["recording"];
    anyhow::ensure!(
        recording.is_null() != logger,
        "the run {} a recording: does {} have a [record] section?",
        if logger { "lacks" } else { "has" },
        args.config.display()
    );
    let row = RunRow {
        logger,
        cycles: s["cycles"].as_u64().unwrap_or(0),
        deadline_misses: s["deadline_misses"].as_u64().unwrap_or(0),
        e2e_p50_us: f(&s["end_to_end_latency_us"]["p50"]),
        e2e_p99_us: f(&s["end_to_end_latency_us"]["p99"]),
        e2e_p999_us: f(&s["end_to_end_latency_us"]["p999"]),
        logger_dropped: recording["dropped_samples"].as_u64().unwrap_or(0),
        recording_bytes: recording["bytes"].as_u64().unwrap_or(0),
    };
    let _ = std::fs::remove_file(&out);
    Ok(row)
}

fn summarize(rows: &[RunRow], logger: bool) -> Variant {
    let mine: Vec<&RunRow> = rows.iter().filter(|r| r.logger == logger).collect();
    let m = |f: fn(&RunRow) -> f64| median(mine.iter().map(|r| f(r)).collect());
    Variant {
        logger,
        rounds: mine.len(),
        cycles: m(|r| r.cycles as f64) as u64,
        deadline_misses: mine.iter().map(|r| r.deadline_misses).sum(),
        e2e_p50_us: m(|r| r.e2e_p50_us),
        e2e_p99_us: m(|r| r.e2e_p99_us),
        e2e_p999_us: m(|r| r.e2e_p999_us),
        logger_dropped: mine.iter().map(|r| r.logger_dropped).sum(),
    }
}

fn run(args: &Args) -> anyhow::Result<()> {
    anyhow::ensure!(args.rounds >= 1, "--rounds must be at least 1");
    let exe = std::env::current_exe()?;
    let stance = exe
        .parent()
        .ok_or_else(|| anyhow::anyhow!("no binary directory"))?
        .join("stance");
    anyhow::ensure!(
        stance.exists(),
        "{} not built: cargo build --release --workspace --bins",
        stance.display()
    );
    let dir = std::env::temp_dir().join(format!("stance-record-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let mut rows = Vec::new();
    for round in 0..args.rounds {
        for logger in [false, true] {
            eprintln!(
                "record bench: round {}/{}, logger {}, {} s",
                round + 1,
                args.rounds,
                if logger { "on" } else { "off" },
                args.duration
            );
            rows.push(one_run(&stance, args, logger, &dir)?);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    let off = summarize(&rows, false);
    let on = summarize(&rows, true);
    println!(
        "record bench: {} in real time, {} s per run, {} rounds alternating; medians over rounds, end-to-end = command taken − t_k",
        args.config.display(),
        args.duration,
        args.rounds
    );
    println!(
        "  {:<10} {:>8} {:>8} {:>9} {:>9} {:>10} {:>14}",
        "logger", "cycles", "misses", "p50 µs", "p99 µs", "p99.9 µs", "logger drops"
    );
    for v in [&off, &on] {
        println!(
            "  {:<10} {:>8} {:>8} {:>9.1} {:>9.1} {:>10.1} {:>14}",
            if v.logger { "on" } else { "off" },
            v.cycles,
            v.deadline_misses,
            v.e2e_p50_us,
            v.e2e_p99_us,
            v.e2e_p999_us,
            if v.logger {
                v.logger_dropped.to_string()
            } else {
                "—".into()
            }
        );
    }
    println!(
        "  ratio on/off: p50 {:.2}, p99 {:.2}, p99.9 {:.2}",
        on.e2e_p50_us / off.e2e_p50_us,
        on.e2e_p99_us / off.e2e_p99_us,
        on.e2e_p999_us / off.e2e_p999_us
    );
    if let Some(path) = &args.json {
        if let Some(d) = path.parent() {
            std::fs::create_dir_all(d)?;
        }
        let all = serde_json::json!({ "runs": rows, "off": off, "on": on });
        std::fs::write(path, serde_json::to_string_pretty(&all)? + "\n")?;
    }
    Ok(())
}
