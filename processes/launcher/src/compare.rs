//! `stance compare`: the same simulated walk once per controller — lockstep, same seed, same
//! terrain — and one table of what each did.
//!
//! Each run is `stance run <config>` with these overrides (after the user's `--set`, which
//! cannot undo them): `controller.kind=<name>`; `force.source` = the source the variant needs
//! (exact / estimated / sensed; unchanged for pd and id-clf-qp); `sim.clock="lockstep"`;
//! `sim.stop_after_s=<duration>`; a long `controller.force_wait_us` and
//! `controller.qp.time_limit_us` (lockstep has no deadline, and a wait or a solve that timed
//! out on a busy machine would make two runs differ; the QP's iteration cap still holds);
//! `record.enabled=false` (the runs are not recorded), or with `--record <dir>`
//! `record.enabled=true` and `record.out=<dir>/<controller>-seed<k>.mcap` (for `stance plot`).

use std::path::PathBuf;
use std::process::ExitCode;

use serde::Serialize;
use stance_config::controller::{KINDS, controller_kind};
use stance_control::law::LawConfig;
use stance_metrics::WalkSummary;
use stance_msgs::{ControllerKind, ForceSource};

use crate::run::{RunArgs, run_summarized};
use crate::summary::Summary;

/// Arguments of `stance compare`.
#[derive(Debug, clap::Args)]
pub struct CompareArgs {
    /// The run configuration (TOML, with a [sim] section).
    config: PathBuf,
    /// Controllers to compare, comma separated: pd, id-clf-qp, id-clf-qp-exact,
    /// id-clf-qp-estimated, id-clf-qp-sensed, id-clf-qp-ess.
    #[arg(long, value_delimiter = ',', required = true)]
    controllers: Vec<String>,
    /// Simulated seconds per controller.
    #[arg(long, default_value_t = 10.0)]
    duration: f64,
    /// Leave the first simulated seconds out of the metrics (start-up).
    #[arg(long, default_value_t = 2.0)]
    warmup: f64,
    /// Also write the table and every run's summary as JSON to this file.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Extra overrides for every run, `KEY=VALUE` (e.g. `sim.terrain=sand`).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Sensor-noise seeds, comma separated: every controller walks once per seed and the
    /// table shows the mean and the spread (default: the file's `sim.seed` only).
    #[arg(long, value_delimiter = ',')]
    seeds: Vec<u64>,
    /// Record every run with the logger into `<DIR>/<controller>-seed<k>.mcap` (for
    /// `stance plot`).
    #[arg(long, value_name = "DIR")]
    record: Option<PathBuf>,
}

/// One controller's run with one seed.
#[derive(Debug, Clone, Serialize)]
pub struct CompareRow {
    /// Controller kind.
    pub controller: String,
    /// Sensor-noise seed.
    pub seed: u64,
    /// Force source it used.
    pub force_source: String,
    /// Exit code of its run.
    pub exit_code: u8,
    /// Why its run ended.
    pub reason: String,
    /// Cycles the plant ran.
    pub cycles: u64,
    /// Deadline misses (lockstep: commands that never came within the plant's time-out).
    pub deadline_misses: u64,
    /// The walking metrics.
    pub walk: Option<WalkSummary>,
}

#[derive(Debug, Serialize)]
struct CompareReport<'a> {
    config: String,
    duration_s: f64,
    warmup_s: f64,
    overrides: &'a [String],
    rows: Vec<CompareRow>,
    runs: Vec<Summary>,
}

/// The force source a stance law needs, as the `[force] source` name (`None`: leave as is).
fn source_for(kind: ControllerKind) -> Option<&'static str> {
    let law = LawConfig {
        kind,
        ..LawConfig::default()
    };
    match law.force_source() {
        ForceSource::Exact => Some("exact"),
        ForceSource::Estimated => Some("estimated"),
        ForceSource::Sensed => Some("sensed"),
        ForceSource::None => None,
    }
}

/// Entry point.
pub fn main(args: &CompareArgs) -> ExitCode {
    stance_process::init_logging("stance");
    match compare(args) {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("stance compare: {e:#}");
            ExitCode::from(1)
        }
    }
}

/// Exit code of a comparison stopped by SIGINT / SIGTERM (128 + SIGINT, as shells report it).
pub const EXIT_INTERRUPTED: u8 = 130;

fn compare(args: &CompareArgs) -> anyhow::Result<u8> {
    if !(args.duration.is_finite() && args.duration > 0.0) {
        anyhow::bail!(
            "--duration {}: must be a positive number of seconds",
            args.duration
        );
    }
    if !(args.warmup.is_finite() && args.warmup >= 0.0 && args.warmup < args.duration) {
        anyhow::bail!(
            "--warmup {}: must be ≥ 0 and shorter than --duration {}",
            args.warmup,
            args.duration
        );
    }
    let mut kinds = Vec::new();
    for name in &args.controllers {
        let Some(kind) = controller_kind(name.trim()) else {
            let names: Vec<&str> = KINDS.iter().map(|k| k.name()).collect();
            anyhow::bail!(
                "--controllers: unknown controller {name:?}; allowed: {}",
                names.join(", ")
            );
        };
        kinds.push(kind);
    }
    let config = crate::absolute(&args.config);
    let base = stance_config::load(&config, &stance_config::BinarySearch::from_environment())?;
    if base.sim.is_none() {
        anyhow::bail!(
            "{}: stance compare runs the simulated plant in lockstep: the file needs a [sim] section",
            config.display()
        );
    }
    let seeds = if args.seeds.is_empty() {
        vec![base.sim.as_ref().map_or(1, |s| s.seed)]
    } else {
        args.seeds.clone()
    };
    let record = match &args.record {
        Some(dir) => {
            std::fs::create_dir_all(dir).map_err(|e| {
                anyhow::anyhow!("--record {}: cannot create it: {e}", dir.display())
            })?;
            Some(crate::absolute(dir))
        }
        None => None,
    };
    // One flag for the whole comparison: Ctrl-C stops the run under way (its launcher sees
    // the signal too) and then the comparison, with no table of a part of it.
    let term = stance_rt::install_termination_flag()?;
    let total = kinds.len() * seeds.len();
    let mut rows = Vec::new();
    let mut runs = Vec::new();
    for kind in kinds {
        for &seed in &seeds {
            let mut set = args.set.clone();
            set.push(format!("sim.seed={seed}"));
            set.push(format!("controller.kind={}", kind.name()));
            if let Some(source) = source_for(kind) {
                set.push(format!("force.source={source}"));
            }
            set.push("sim.clock=lockstep".into());
            set.push(format!("sim.stop_after_s={}", args.duration));
            set.push("controller.force_wait_us=200000".into());
            set.push("controller.qp.time_limit_us=1000000".into());
            let recording = record
                .as_ref()
                .map(|d| d.join(format!("{}-seed{seed}.mcap", kind.name())));
            match &recording {
                Some(path) => {
                    set.push("record.enabled=true".into());
                    set.push(format!("record.out={:?}", path.display().to_string()));
                }
                None => set.push("record.enabled=false".into()),
            }
            let run_id = format!("cmp-{}-{}-{seed}", std::process::id(), kind.to_raw());
            eprintln!(
                "stance compare: run {} of {total}: {} — seed {seed}, {} simulated s in lockstep",
                rows.len() + 1,
                kind.name(),
                args.duration
            );
            let run_args = RunArgs::new(config.clone(), Some(run_id), set, args.warmup);
            let (code, summary) = run_summarized(&run_args, false)?;
            if term.is_raised() {
                eprintln!(
                    "stance compare: interrupted during run {} of {total} ({} seed {seed}): no table",
                    rows.len() + 1,
                    kind.name()
                );
                return Ok(EXIT_INTERRUPTED);
            }
            if let Some(path) = &recording {
                eprintln!("stance compare: recorded {}", path.display());
            }
            rows.push(CompareRow {
                controller: kind.name().into(),
                seed,
                force_source: source_for(kind).unwrap_or("none").into(),
                exit_code: code,
                reason: summary.reason.clone(),
                cycles: summary.cycles,
                deadline_misses: summary.deadline_misses,
                walk: summary.walk,
            });
            runs.push(summary);
        }
    }
    print_table(&config.display().to_string(), args, &rows);
    if let Some(path) = &args.json {
        let report = CompareReport {
            config: config.display().to_string(),
            duration_s: args.duration,
            warmup_s: args.warmup,
            overrides: &args.set,
            rows: rows.clone(),
            runs,
        };
        let json = serde_json::to_string_pretty(&report)?;
        std::fs::write(path, json + "\n")
            .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", path.display()))?;
        eprintln!("stance compare: wrote {}", path.display());
    }
    Ok(if rows.iter().all(|r| r.exit_code == 0) {
        0
    } else {
        2
    })
}

/// Mean and half range of one metric over a controller's seeds ("—" when absent).
fn agg(rows: &[&CompareRow], f: impl Fn(&WalkSummary) -> f64, scale: f64, digits: usize) -> String {
    let v: Vec<f64> = rows
        .iter()
        .filter_map(|r| r.walk.as_ref().map(&f))
        .filter(|x| x.is_finite())
        .map(|x| x * scale)
        .collect();
    if v.is_empty() {
        return "—".into();
    }
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    if v.len() == 1 {
        return format!("{mean:.digits$}");
    }
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    format!("{mean:.digits$}±{:.digits$}", (hi - lo) / 2.0)
}

/// A force-fit figure, or NaN (printed as "—") when the run had no estimate / truth pairs.
fn fit_or_nan(fit: &stance_metrics::ForceFit, value: f64) -> f64 {
    if fit.samples > 0 { value } else { f64::NAN }
}

fn print_table(config: &str, args: &CompareArgs, rows: &[CompareRow]) {
    let mut order: Vec<&str> = Vec::new();
    for r in rows {
        if !order.contains(&r.controller.as_str()) {
            order.push(&r.controller);
        }
    }
    let seeds: Vec<String> = {
        let mut s: Vec<u64> = rows.iter().map(|r| r.seed).collect();
        s.sort_unstable();
        s.dedup();
        s.iter().map(u64::to_string).collect()
    };
    println!();
    println!(
        "stance compare — {config}: {} s simulated per run (first {} s left out), lockstep, seed{} {}{}",
        args.duration,
        args.warmup,
        if seeds.len() > 1 { "s" } else { "" },
        seeds.join(", "),
        if args.set.is_empty() {
            String::new()
        } else {
            format!(", --set {}", args.set.join(" --set "))
        }
    );
    if seeds.len() > 1 {
        println!("  (values: mean ± half the range over the seeds)");
    }
    println!();
    let expected: Vec<f64> = rows
        .iter()
        .filter_map(|r| r.walk.as_ref()?.truth?.expected_heel_strikes)
        .collect();
    if let Some(e) = expected.first() {
        println!("  (the human's cadence implies {e:.1} heel strikes per run)");
    }
    println!();
    let w = [22, 9, 10, 11, 11, 11, 11, 11, 10, 10, 12, 12, 12, 12, 7, 7];
    let head = [
        ("controller", ""),
        ("heel", "strikes"),
        ("stance", "%"),
        ("stance °", "knee"),
        ("stance °", "ankle"),
        ("swing °", "knee"),
        ("swing °", "ankle"),
        ("at lim", "%"),
        ("chatter", "ankle %"),
        ("CLF ok %", "planned"),
        ("F RMSE N", "z"),
        ("F R²", "z"),
        ("ΣF R² st", "z"),
        ("ΣF R² st", "knee"),
        ("QP", "fails"),
        ("safe", "cmds"),
    ];
    let line = |cells: &[String]| {
        let mut out = String::from("  ");
        for (i, c) in cells.iter().enumerate() {
            if i == 0 {
                out += &format!("{c:<width$}", width = w[i]);
            } else {
                out += &format!("{c:>width$}", width = w[i]);
            }
        }
        println!("{out}");
    };
    line(&head.iter().map(|h| h.0.to_string()).collect::<Vec<_>>());
    line(&head.iter().map(|h| h.1.to_string()).collect::<Vec<_>>());
    let deg = 180.0 / std::f64::consts::PI;
    // Figures from the simulator's truth (NaN, printed "—", without one).
    let truth = |f: fn(&stance_metrics::TruthWalk) -> f64| {
        move |w: &WalkSummary| w.truth.as_ref().map_or(f64::NAN, f)
    };
    for name in order {
        let rs: Vec<&CompareRow> = rows.iter().filter(|r| r.controller == name).collect();
        if rs.iter().all(|r| r.walk.is_none()) {
            println!("  {name:<22} (no controller diagnostics: {})", rs[0].reason);
            continue;
        }
        line(&[
            name.to_string(),
            agg(&rs, truth(|t| t.heel_strikes as f64), 1.0, 0),
            agg(&rs, truth(|t| t.stance_share), 100.0, 1),
            agg(&rs, truth(|t| t.stance.knee_rms), deg, 2),
            agg(&rs, truth(|t| t.stance.ankle_rms), deg, 2),
            agg(&rs, truth(|t| t.swing.knee_rms), deg, 2),
            agg(&rs, truth(|t| t.swing.ankle_rms), deg, 2),
            agg(&rs, truth(|t| t.torque_at_limit_share), 100.0, 2),
            agg(&rs, truth(|t| t.chatter[1]), 100.0, 1),
            agg(&rs, |w| w.clf.planned, 100.0, 1),
            agg(&rs, |w| fit_or_nan(&w.force, w.force.rmse[1]), 1.0, 1),
            agg(&rs, |w| fit_or_nan(&w.force, w.force.r2[1]), 1.0, 2),
            agg(&rs, truth(|t| t.stance_external_force.r2[1]), 1.0, 2),
            agg(&rs, truth(|t| t.stance_external_force.r2[3]), 1.0, 2),
            agg(&rs, |w| w.qp_failures as f64, 1.0, 0),
            agg(&rs, |w| w.safe_commands as f64, 1.0, 0),
        ]);
    }
    let misses: u64 = rows.iter().map(|r| r.deadline_misses).sum();
    let failed: Vec<String> = rows
        .iter()
        .filter(|r| r.exit_code != 0)
        .map(|r| format!("{} seed {} ({})", r.controller, r.seed, r.reason))
        .collect();
    println!();
    println!(
        "  heel strikes, stance %, tracking (true joint angle − desired, by the true domain), at lim (cycles with an applied"
    );
    println!(
        "  torque at its limit) and chatter (share of the true ankle velocity's power above 40 Hz): from sim/truth;"
    );
    println!("  CLF ok: stance QP solutions meeting V̇ ≤ −c V without relaxation;");
    println!(
        "  F: the controller's force term alone against the simulator's truth, vertical (z) row, over all cycles (not the study's measure);"
    );
    println!(
        "  ΣF (the study's Fig. 7.3b): the QP's J_cᵀλ + F against the truth's J_cᵀλ + J_fᵀF_f, in true stance where the QP ran, z and knee rows;"
    );
    println!(
        "  sensed is compared with the truth one cycle older (force-est's truth_seq); deadline misses over all runs: {misses}."
    );
    if !failed.is_empty() {
        println!("  failed runs: {}", failed.join("; "));
    }
}
