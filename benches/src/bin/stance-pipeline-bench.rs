//! The 1 kHz pipeline under the launcher: a cycle owner and a chain of N relay processes
//! (default 3, like fusion → force-est → controller), once per wait strategy, all in one
//! run. Reports end-to-end latency (command taken − t_k) percentiles, deadline misses and CPU
//! use per strategy, as a table and as JSON.
//!
//! `scheduled` uses its default margin and spin window (50 µs each) unless `--scheduled-us`
//! gives them.
//!
//! Scheduling: `event`, `hybrid` and `scheduled` processes run SCHED_FIFO (owner 90, relays
//! 85, 84, 83, … down the chain); `spin` processes run under the normal scheduler, because
//! N + 1 busy-polling SCHED_FIFO processes on fewer CPUs would starve each other (no time
//! slicing at equal FIFO priority) and meet RT throttling.
//!
//! `cargo run --release -p stance-benches --bin stance-pipeline-bench -- --duration 10 --json out/pipeline.json`

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

use clap::Parser;
use serde::Serialize;

#[derive(Debug, Parser)]
struct Args {
    /// Relay processes in the chain.
    #[arg(long, default_value_t = 3)]
    relays: usize,
    /// Seconds per strategy.
    #[arg(long, default_value_t = 10.0)]
    duration: f64,
    /// Strategies, comma-separated.
    #[arg(long, default_value = "event,hybrid,scheduled,spin")]
    strategies: String,
    /// Spin window of `hybrid` (µs).
    #[arg(long, default_value_t = 50)]
    spin_us: u64,
    /// `scheduled`: wake-up margin before the learned arrival and spin past it (µs; the
    /// configuration's defaults when not given).
    #[arg(long, num_args = 2, value_names = ["MARGIN_US", "SPIN_US"])]
    scheduled_us: Option<Vec<u64>>,
    /// Write results as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
}

#[derive(Debug, Serialize)]
struct Row {
    strategy: String,
    relays: usize,
    cycles: u64,
    deadline_misses: u64,
    e2e_p50_us: f64,
    e2e_p99_us: f64,
    e2e_p999_us: f64,
    e2e_max_us: f64,
    cpu_percent_total: f64,
    cpu_percent_per_process: Vec<(String, f64)>,
}

fn main() -> ExitCode {
    match run(&Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("stance-pipeline-bench: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn config_text(args: &Args, strategy: &str, bin: &Path) -> String {
    let (relays, spin_us) = (args.relays, args.spin_us);
    let wait = match (strategy, args.scheduled_us.as_deref()) {
        ("hybrid", _) => format!("wait = \"hybrid\"\nspin_us = {spin_us}"),
        ("scheduled", Some([m, s])) => {
            format!("wait = \"scheduled\"\nmargin_us = {m}\nspin_us = {s}")
        }
        (s, _) => format!("wait = \"{s}\""),
    };
    let prio = |p: u8| {
        if strategy == "spin" {
            String::new()
        } else {
            format!("priority = {p}")
        }
    };
    let mut text = format!(
        "[run]\nname = \"pipeline-{strategy}\"\n\n[loop]\nperiod_us = 1000\ndeadline_us = 800\n\n[launcher]\nstartup_timeout_ms = 20000\n\n[rt]\nlock_memory = true\ndma_latency = true\n"
    );
    let topic = |i: usize| -> String {
        if i == 0 {
            "sensors/raw".into()
        } else if i == relays {
            "command".into()
        } else if relays == 3 {
            ["sensors/raw", "state", "force"][i].into()
        } else {
            format!("bench/hop{i}")
        }
    };
    for i in 0..relays {
        text.push_str(&format!(
            "\n[[process]]\nname = \"relay-{}\"\nrole = \"bench-relay\"\nbinary = \"{}\"\nargs = [\"--input\", \"{}\", \"--output\", \"{}\"]\n{}\n{}\n",
            i + 1,
            bin.join("stance-bench-relay").display(),
            topic(i),
            topic(i + 1),
            // Descending along the chain, as in the shipped configs (fusion 85, force-est 84,
            // controller 83): a stage whose input is ready preempts a later one still
            // waiting, so overlapping `scheduled` spins hand the CPU down the chain.
            prio(85u8.saturating_sub(i as u8).max(1)),
            wait
        ));
    }
    text.push_str(&format!(
        "\n[[process]]\nname = \"cycle\"\nrole = \"bench-cycle\"\nbinary = \"{}\"\n{}\n{}\n",
        bin.join("stance-bench-cycle").display(),
        prio(90),
        wait
    ));
    text
}

fn run(args: &Args) -> anyhow::Result<()> {
    anyhow::ensure!(args.relays >= 1, "--relays must be at least 1");
    let exe = std::env::current_exe()?;
    let bin = exe
        .parent()
        .ok_or_else(|| anyhow::anyhow!("no binary directory"))?
        .to_path_buf();
    let stance = bin.join("stance");
    anyhow::ensure!(
        stance.exists(),
        "{} not built: cargo build --release --workspace",
        stance.display()
    );
    let dir = std::env::temp_dir().join(format!("stance-pipeline-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let mut rows = Vec::new();
    for strategy in args.strategies.split(',').map(str::trim) {
        anyhow::ensure!(
            matches!(strategy, "event" | "spin" | "hybrid" | "scheduled"),
            "unknown strategy {strategy:?}"
        );
        let cfg = dir.join(format!("{strategy}.toml"));
        std::fs::write(&cfg, config_text(args, strategy, &bin))?;
        let json = dir.join(format!("{strategy}.json"));
        eprintln!(
            "pipeline bench: {strategy}, {} relays, {} s",
            args.relays, args.duration
        );
        let status = Command::new(&stance)
            .arg("run")
            .arg(&cfg)
            .args(["--duration", &args.duration.to_string(), "--summary-json"])
            .arg(&json)
            .env("STANCE_LOG", "warn")
            .stdout(std::process::Stdio::null())
            .status()?;
        anyhow::ensure!(
            status.success(),
            "stance run for {strategy} failed: {status}"
        );
        let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json)?)?;
        let f = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
        let per: Vec<(String, f64)> = s["processes"]
            .as_array()
            .map(|ps| {
                ps.iter()
                    .map(|p| {
                        (
                            p["name"].as_str().unwrap_or("?").to_string(),
                            f(&p["cpu_percent"]),
                        )
                    })
                    .collect()
            })
            .unwrap_or_default();
        rows.push(Row {
            strategy: strategy.into(),
            relays: args.relays,
            cycles: s["cycles"].as_u64().unwrap_or(0),
            deadline_misses: s["deadline_misses"].as_u64().unwrap_or(0),
            e2e_p50_us: f(&s["end_to_end_latency_us"]["p50"]),
            e2e_p99_us: f(&s["end_to_end_latency_us"]["p99"]),
            e2e_p999_us: f(&s["end_to_end_latency_us"]["p999"]),
            e2e_max_us: f(&s["end_to_end_latency_us"]["max"]),
            cpu_percent_total: per.iter().map(|(_, c)| c).sum(),
            cpu_percent_per_process: per,
        });
    }
    println!(
        "pipeline: 1 kHz cycle owner + {} relays, {} s per strategy; end-to-end = command taken − t_k",
        args.relays, args.duration
    );
    println!(
        "  {:<8} {:>8} {:>8} {:>9} {:>9} {:>10} {:>9} {:>12}",
        "wait", "cycles", "misses", "p50 µs", "p99 µs", "p99.9 µs", "max µs", "CPU % (sum)"
    );
    for r in &rows {
        println!(
            "  {:<8} {:>8} {:>8} {:>9.1} {:>9.1} {:>10.1} {:>9.1} {:>12.1}",
            r.strategy,
            r.cycles,
            r.deadline_misses,
            r.e2e_p50_us,
            r.e2e_p99_us,
            r.e2e_p999_us,
            r.e2e_max_us,
            r.cpu_percent_total
        );
    }
    if let Some(path) = &args.json {
        if let Some(d) = path.parent() {
            std::fs::create_dir_all(d)?;
        }
        std::fs::write(path, serde_json::to_string_pretty(&rows)? + "\n")?;
    }
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}
