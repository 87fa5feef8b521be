//! The loop's physical limit, from the JSON the other benches wrote in the same run, and the
//! end-to-end latency of each measured run beside it (issue 16):
//!
//! limit = Σ stage compute + hops × one raw iceoryx2 spin hop
//!
//! - one hop = half the raw-spin round trip of `stance-ipc-bench` (a round trip is two hops);
//! - stage compute: for the main job, the per-cycle sum fusion + residual + controller (tuned)
//!   of `stance-controller-bench` (its percentiles, not a sum of percentiles); the pipeline's
//!   stand-in relays compute nothing (they copy the header), so its limit is the hops alone;
//! - hops: the chain sensors/raw → state → force → command, 4.
//!
//! The p50 limit adds medians; the p99 limit adds the p99s (an upper bound of the p99 of the
//! sum). Reads only files; measures nothing itself.
//!
//! `stance-bench-limit --ipc out/bench/ipc.json --controller out/bench/controller.json
//!  --pipeline out/bench/pipeline.json --main event=out/bench/main-event.json`

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::Parser;
use serde::Serialize;
use serde_json::Value;
use stance_benches::report::CHAIN_ROW;

#[derive(Debug, Parser)]
struct Args {
    /// `stance-ipc-bench --json` output (the raw-spin row).
    #[arg(long)]
    ipc: PathBuf,
    /// `stance-controller-bench --json` output (the chain row).
    #[arg(long)]
    controller: PathBuf,
    /// `stance-pipeline-bench --json` output.
    #[arg(long)]
    pipeline: Option<PathBuf>,
    /// A main-job run: `name=path` of its `stance run --summary-json`; repeatable.
    #[arg(long = "main", value_name = "NAME=PATH")]
    main_runs: Vec<String>,
    /// Hops of the chain from t_k to the command.
    #[arg(long, default_value_t = 4)]
    hops: u32,
    /// Also write the rows as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
}

#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
struct Pair {
    p50_us: f64,
    p99_us: f64,
}

#[derive(Debug, Serialize)]
struct Line {
    run: String,
    compute: Pair,
    limit: Pair,
    end_to_end: Pair,
    /// End-to-end / limit at p50 (issue 16's target ≤ 1.3) and at p99.
    ratio: Pair,
}

fn main() -> ExitCode {
    match run(&Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("stance-bench-limit: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn read(path: &Path) -> anyhow::Result<Value> {
    let text = std::fs::read_to_string(path).with_context(|| format!("{}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))
}

fn num(v: &Value, what: &str, path: &Path) -> anyhow::Result<f64> {
    v.as_f64()
        .filter(|x| x.is_finite())
        .with_context(|| format!("{}: {what} missing or not a number", path.display()))
}

/// p50 and p99 of the row named `name` in an array of bench rows.
fn row(rows: &Value, name: &str, path: &Path) -> anyhow::Result<Pair> {
    let r = rows
        .as_array()
        .and_then(|rs| rs.iter().find(|r| r["name"] == name))
        .with_context(|| format!("{}: no row {name:?}", path.display()))?;
    Ok(Pair {
        p50_us: num(&r["p50_us"], &format!("{name}.p50_us"), path)?,
        p99_us: num(&r["p99_us"], &format!("{name}.p99_us"), path)?,
    })
}

fn line(run: String, compute: Pair, hop: Pair, hops: u32, end_to_end: Pair) -> Line {
    let h = f64::from(hops);
    let limit = Pair {
        p50_us: compute.p50_us + h * hop.p50_us,
        p99_us: compute.p99_us + h * hop.p99_us,
    };
    Line {
        run,
        compute,
        limit,
        end_to_end,
        ratio: Pair {
            p50_us: end_to_end.p50_us / limit.p50_us,
            p99_us: end_to_end.p99_us / limit.p99_us,
        },
    }
}

fn run(args: &Args) -> anyhow::Result<()> {
    let ipc = read(&args.ipc)?;
    let spin = row(&ipc["rows"], "raw-spin", &args.ipc)?;
    let hop = Pair {
        p50_us: spin.p50_us / 2.0,
        p99_us: spin.p99_us / 2.0,
    };
    let chain = row(&read(&args.controller)?, CHAIN_ROW, &args.controller)?;
    let mut lines = Vec::new();
    if let Some(path) = &args.pipeline {
        let rows = read(path)?;
        for r in rows.as_array().into_iter().flatten() {
            let name = r["strategy"].as_str().unwrap_or("?");
            let e2e = Pair {
                p50_us: num(&r["e2e_p50_us"], "e2e_p50_us", path)?,
                p99_us: num(&r["e2e_p99_us"], "e2e_p99_us", path)?,
            };
            let none = Pair {
                p50_us: 0.0,
                p99_us: 0.0,
            };
            lines.push(line(format!("pipeline {name}"), none, hop, args.hops, e2e));
        }
    }
    for spec in &args.main_runs {
        let (name, path) = spec
            .split_once('=')
            .with_context(|| format!("--main {spec:?}: expected NAME=PATH"))?;
        let path = Path::new(path);
        let s = read(path)?;
        let e = &s["end_to_end_latency_us"];
        let e2e = Pair {
            p50_us: num(&e["p50"], "end_to_end_latency_us.p50", path)?,
            p99_us: num(&e["p99"], "end_to_end_latency_us.p99", path)?,
        };
        lines.push(line(format!("main job {name}"), chain, hop, args.hops, e2e));
    }
    println!(
        "physical limit = stage compute + {} × raw spin hop ({:.2} µs p50, {:.2} µs p99: half the raw-spin round trip)",
        args.hops, hop.p50_us, hop.p99_us
    );
    println!(
        "  {:<30} {:>11} {:>11} {:>11} {:>11} {:>11} {:>11} {:>8} {:>8}",
        "run",
        "comp p50",
        "comp p99",
        "limit p50",
        "limit p99",
        "e2e p50",
        "e2e p99",
        "×p50",
        "×p99"
    );
    for l in &lines {
        println!(
            "  {:<30} {:>11.1} {:>11.1} {:>11.1} {:>11.1} {:>11.1} {:>11.1} {:>8.2} {:>8.2}",
            l.run,
            l.compute.p50_us,
            l.compute.p99_us,
            l.limit.p50_us,
            l.limit.p99_us,
            l.end_to_end.p50_us,
            l.end_to_end.p99_us,
            l.ratio.p50_us,
            l.ratio.p99_us
        );
    }
    println!("  (µs; ×: end-to-end / limit, issue 16's target ≤ 1.3 at p50)");
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&lines)? + "\n")?;
    }
    Ok(())
}
