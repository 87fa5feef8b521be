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
//!
//! `--sweep KEY=V1,V2,…` (repeatable) runs every controller and seed once per value, every
//! combination of the sweeps, and prints one row per controller and value: the study's ESS
//! sweeps (ch. 6) are `--sweep controller.qp.ess_eps_bar=none,10,3,1` and `--sweep
//! force.offset_scale=1,5,10`. `id-clf-qp-ess` walks on the study's force of that chapter,
//! the exact force plus an offset (`force.source=exact-offset`), unless `--set` picks its
//! source. Every run's configuration is loaded before the first starts, so a bad value
//! fails at once, naming the run.
//!
//! `--recovery DEG` adds `sim.fault=[{kind="swing-knee-push", …}]`: from the first true
//! toe-off after half the duration to the next heel strike the knee is pushed with DEG × the
//! swing PD's knee stiffness (the same swing law for every controller, so every stance starts
//! alike), and a second table gives per controller the knee's error at that heel strike and
//! the time until it stays within 1° of its reference (from `sim/truth`).

use std::path::PathBuf;
use std::process::ExitCode;

use serde::Serialize;
use stance_config::controller::{KINDS, controller_kind};
use stance_control::law::LawConfig;
use stance_metrics::WalkSummary;
use stance_msgs::{ControllerKind, ForceSource};

mod table;

use crate::run::{RunArgs, run_summarized};
use crate::summary::Summary;
use table::print_table;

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
    /// Record every run with the logger into `<DIR>/<controller>[-<sweep values>]-seed<k>.mcap`
    /// (for `stance plot`).
    #[arg(long, value_name = "DIR")]
    record: Option<PathBuf>,
    /// Sweep a parameter: `KEY=V1,V2,…` (e.g. `controller.qp.ess_eps_bar=none,10,3,1`);
    /// repeatable, every combination runs; one table row per controller and value.
    #[arg(long = "sweep", value_name = "KEY=V1,V2,…")]
    sweep: Vec<String>,
    /// With --record: overwrite recordings of an earlier comparison in the directory (without
    /// it, a comparison refuses to start over them).
    #[arg(long)]
    force: bool,
    /// The recovery scenario (the study's §7.4): in every run one swing is pushed so that
    /// the leg lands with the knee about this many degrees off (a `swing-knee-push` fault of
    /// DEG × the swing PD's knee stiffness, from the first true toe-off after half the
    /// duration to the heel strike; it replaces the file's `[[sim.fault]]`s), and a table
    /// says how far off each controller's stance started and how long it took to bring the
    /// knee inside 1° for good.
    #[arg(long, value_name = "DEG")]
    recovery: Option<f64>,
}

/// Keys `stance compare` sets itself (or has its own flag for): not sweepable.
const NOT_SWEPT: [(&str, &str); 6] = [
    ("controller.kind", "use --controllers"),
    ("sim.seed", "use --seeds"),
    ("sim.clock", "compare runs in lockstep"),
    ("sim.stop_after_s", "use --duration"),
    ("record", "use --record"),
    (
        "force.source",
        "compare sets the source each controller needs (--set force.source=… for id-clf-qp-ess)",
    ),
];

/// One `--sweep`: a key and its values, as `--set` would take them.
#[derive(Debug, Clone, PartialEq)]
struct Sweep {
    key: String,
    values: Vec<String>,
}

impl Sweep {
    fn parse(text: &str) -> anyhow::Result<Self> {
        let Some((key, values)) = text.split_once('=') else {
            anyhow::bail!(
                "--sweep {text:?}: expected KEY=V1,V2,…, e.g. controller.qp.ess_eps_bar=none,10,3,1"
            );
        };
        let key = key.trim().to_string();
        let values: Vec<String> = values.split(',').map(|v| v.trim().to_string()).collect();
        if key.is_empty() || values.iter().any(String::is_empty) {
            anyhow::bail!("--sweep {text:?}: needs a key and one or more values, none empty");
        }
        if let Some((k, why)) = NOT_SWEPT
            .iter()
            .find(|(k, _)| key == *k || key.starts_with(&format!("{k}.")))
        {
            anyhow::bail!("--sweep {text:?}: {k} cannot be swept: {why}");
        }
        Ok(Self { key, values })
    }

    /// The key's last part, for the row label (`ess_eps_bar`).
    fn short_key(&self) -> &str {
        self.key.rsplit('.').next().unwrap_or(&self.key)
    }
}

/// Every combination of the sweeps' values (one empty combination without sweeps), each as
/// `(short key, value, KEY=VALUE)` per sweep.
fn combinations(sweeps: &[Sweep]) -> Vec<Vec<(String, String, String)>> {
    let mut out: Vec<Vec<(String, String, String)>> = vec![Vec::new()];
    for sw in sweeps {
        let mut next = Vec::with_capacity(out.len() * sw.values.len());
        for combo in &out {
            for v in &sw.values {
                let mut c = combo.clone();
                c.push((
                    sw.short_key().to_string(),
                    v.clone(),
                    format!("{}={v}", sw.key),
                ));
                next.push(c);
            }
        }
        out = next;
    }
    out
}

/// One run of the comparison, planned (and its configuration checked) before any starts.
struct Planned {
    kind: ControllerKind,
    seed: u64,
    /// `ess_eps_bar=10 offset_scale=5` (empty without sweeps).
    label: String,
    set: Vec<String>,
    recording: Option<PathBuf>,
    source: ForceSource,
}

/// One controller's run with one seed.
#[derive(Debug, Clone, Serialize)]
pub struct CompareRow {
    /// Controller kind.
    pub controller: String,
    /// The swept values of this run, `key=value` separated by blanks (empty without
    /// `--sweep`).
    pub sweep: String,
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

impl CompareRow {
    /// The table row it belongs to: the controller and the swept values.
    fn label(&self) -> String {
        if self.sweep.is_empty() {
            self.controller.clone()
        } else {
            format!("{} {}", self.controller, self.sweep)
        }
    }
}

#[derive(Debug, Serialize)]
struct CompareReport<'a> {
    config: String,
    duration_s: f64,
    warmup_s: f64,
    overrides: &'a [String],
    sweeps: &'a [String],
    rows: Vec<CompareRow>,
    runs: Vec<Summary>,
}

/// The `[force] source` compare sets for `kind` (`None`: leave it as the file and `--set`
/// have it). id-clf-qp-ess takes any source: the study's ESS experiment (ch. 6) gives it the
/// exact force plus an offset, unless the user's `--set` chose one.
fn source_for(kind: ControllerKind, user_set_source: bool) -> Option<ForceSource> {
    if kind == ControllerKind::IdClfQpEss {
        return (!user_set_source).then_some(ForceSource::ExactOffset);
    }
    let law = LawConfig {
        kind,
        ..LawConfig::default()
    };
    match law.force_source() {
        ForceSource::None => None,
        s => Some(s),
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
    if let Some(deg) = args.recovery
        && !(deg.is_finite() && deg != 0.0 && deg.abs() <= 25.0)
    {
        anyhow::bail!("--recovery {deg}: the knee offset must be 0 < |DEG| ≤ 25 degrees");
    }
    if args.recovery.is_some() && args.warmup >= args.duration / 2.0 {
        anyhow::bail!(
            "--recovery: the push comes after half the duration ({} s), inside the --warmup {} s: lengthen --duration or shorten --warmup",
            args.duration / 2.0,
            args.warmup
        );
    }
    let sweeps = args
        .sweep
        .iter()
        .map(|t| Sweep::parse(t))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let plans = plan(args, &config, &kinds, &seeds, &sweeps, record.as_deref())?;
    // One flag for the whole comparison: Ctrl-C stops the run under way (its launcher sees
    // the signal too) and then the comparison, with no table of a part of it.
    let term = stance_rt::install_termination_flag()?;
    let total = plans.len();
    let started = std::time::Instant::now();
    let mut rows = Vec::new();
    let mut runs = Vec::new();
    for (i, p) in plans.into_iter().enumerate() {
        let what = if p.label.is_empty() {
            format!("{} — seed {}", p.kind.name(), p.seed)
        } else {
            format!("{} {} — seed {}", p.kind.name(), p.label, p.seed)
        };
        eprintln!(
            "stance compare: run {} of {total}: {what}, {} simulated s in lockstep{}",
            i + 1,
            args.duration,
            progress(started.elapsed(), i, total)
        );
        let run_id = format!("cmp-{}-{}", std::process::id(), i + 1);
        let run_args =
            RunArgs::new(config.clone(), Some(run_id), p.set, args.warmup).overwriting(args.force);
        let (code, summary) = run_summarized(&run_args, false)?;
        if term.is_raised() {
            eprintln!(
                "stance compare: interrupted during run {} of {total} ({what}): no table",
                i + 1
            );
            return Ok(EXIT_INTERRUPTED);
        }
        if let Some(path) = &p.recording {
            eprintln!("stance compare: recorded {}", path.display());
        }
        rows.push(CompareRow {
            controller: p.kind.name().into(),
            sweep: p.label,
            seed: p.seed,
            force_source: p.source.name().into(),
            exit_code: code,
            reason: summary.reason.clone(),
            cycles: summary.cycles,
            deadline_misses: summary.deadline_misses,
            walk: summary.walk,
        });
        runs.push(summary);
    }
    print_table(&config.display().to_string(), args, &rows);
    if let Some(path) = &args.json {
        let report = CompareReport {
            config: config.display().to_string(),
            duration_s: args.duration,
            warmup_s: args.warmup,
            overrides: &args.set,
            sweeps: &args.sweep,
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

/// "; 12 s elapsed, about 30 s left" before run `done + 1` of `total` (the estimate: the
/// mean time of the runs done so far; nothing before the first).
fn progress(elapsed: std::time::Duration, done: usize, total: usize) -> String {
    if done == 0 {
        return String::new();
    }
    let e = elapsed.as_secs_f64();
    let left = e / done as f64 * (total - done) as f64;
    format!("; {e:.0} s elapsed, about {left:.0} s left")
}

/// Every run's overrides, recording and force source, each configuration loaded once to
/// refuse a bad value before the first run starts.
fn plan(
    args: &CompareArgs,
    config: &std::path::Path,
    kinds: &[ControllerKind],
    seeds: &[u64],
    sweeps: &[Sweep],
    record: Option<&std::path::Path>,
) -> anyhow::Result<Vec<Planned>> {
    let user: Vec<stance_config::Override> = args
        .set
        .iter()
        .map(|s| stance_config::Override::parse(s).map_err(anyhow::Error::msg))
        .collect::<anyhow::Result<_>>()?;
    let user_set_source = user.iter().any(crate::force_source::sets_force_source);
    let binaries = stance_config::BinarySearch::from_environment();
    // The push that deflects the swing PD's knee by --recovery degrees (the file's gains).
    let push = match args.recovery {
        Some(deg) => {
            let base = stance_config::load_with_overrides(config, &binaries, &user)?;
            Some(deg.to_radians() * base.controller.law.swing_pd.kp[0])
        }
        None => None,
    };
    let mut plans = Vec::new();
    for &kind in kinds {
        for combo in combinations(sweeps) {
            let label: Vec<String> = combo.iter().map(|(k, v, _)| format!("{k}={v}")).collect();
            let label = label.join(" ");
            for &seed in seeds {
                let mut set = args.set.clone();
                set.extend(combo.iter().map(|(_, _, kv)| kv.clone()));
                if let Some(torque) = push {
                    set.push(recovery_fault(torque, args.duration));
                }
                set.push(format!("sim.seed={seed}"));
                set.push(format!("controller.kind={}", kind.name()));
                if let Some(source) = source_for(kind, user_set_source) {
                    set.push(format!("force.source={}", source.name()));
                }
                set.push("sim.clock=lockstep".into());
                set.push(format!("sim.stop_after_s={}", args.duration));
                set.push("controller.force_wait_us=200000".into());
                set.push("controller.qp.time_limit_us=1000000".into());
                let recording = record.map(|d| {
                    let tag: String = label
                        .chars()
                        .map(|c| {
                            if c.is_ascii_alphanumeric() || c == '.' {
                                c
                            } else {
                                '-'
                            }
                        })
                        .collect();
                    let name = if tag.is_empty() {
                        format!("{}-seed{seed}.mcap", kind.name())
                    } else {
                        format!("{}-{tag}-seed{seed}.mcap", kind.name())
                    };
                    d.join(name)
                });
                match &recording {
                    Some(path) => {
                        set.push("record.enabled=true".into());
                        set.push(format!("record.out={:?}", path.display().to_string()));
                    }
                    None => set.push("record.enabled=false".into()),
                }
                if let Some(path) = recording.as_ref().filter(|p| p.exists())
                    && !args.force
                {
                    anyhow::bail!(
                        "--record: {} exists (an earlier comparison's recording): pass --force to overwrite, or record into another directory",
                        path.display()
                    );
                }
                let overrides = set
                    .iter()
                    .map(|s| stance_config::Override::parse(s).map_err(anyhow::Error::msg))
                    .collect::<anyhow::Result<Vec<_>>>()?;
                let what = format!("{} {label} seed {seed}", kind.name());
                let loaded = stance_config::load_with_overrides(config, &binaries, &overrides)
                    .map_err(|e| anyhow::anyhow!("the run of {what}: {e}"))?;
                crate::force_source::check(&loaded, &overrides)
                    .map_err(|e| anyhow::anyhow!("the run of {what}: {e}"))?;
                plans.push(Planned {
                    kind,
                    seed,
                    label: label.clone(),
                    set,
                    recording,
                    source: loaded.controller.law.force_source(),
                });
            }
        }
    }
    Ok(plans)
}

/// The `--set` of the recovery scenario's fault: `torque` (N·m) on the knee through the
/// swing of the first true toe-off in [duration/2, 3·duration/4) of simulated time.
fn recovery_fault(torque: f64, duration: f64) -> String {
    format!(
        "sim.fault=[{{kind=\"swing-knee-push\", value={torque}, start_s={}, duration_s={}}}]",
        duration / 2.0,
        duration / 4.0
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sweep_parses_its_values_and_refuses_what_compare_sets_itself() {
        let s = Sweep::parse("controller.qp.ess_eps_bar=none, 10,3").unwrap();
        assert_eq!(s.key, "controller.qp.ess_eps_bar");
        assert_eq!(s.values, ["none", "10", "3"]);
        assert_eq!(s.short_key(), "ess_eps_bar");
        for bad in [
            "controller.kind=pd,id-clf-qp",
            "sim.seed=1,2",
            "record.out=a,b",
            "force.source=exact,exact-offset",
            "controller.qp.epsilon",
            "controller.qp.epsilon=0.1,,0.2",
            "=1,2",
        ] {
            assert!(Sweep::parse(bad).is_err(), "{bad} was accepted");
        }
        // A key that only starts like a refused one is fine.
        assert!(Sweep::parse("sim.seeding=1").is_ok());
    }

    #[test]
    fn combinations_are_the_cartesian_product_in_order() {
        let a = Sweep::parse("controller.qp.ess_eps_bar=none,1").unwrap();
        let b = Sweep::parse("force.offset_scale=1,5,10").unwrap();
        let c = combinations(&[a, b]);
        assert_eq!(c.len(), 6);
        let labels: Vec<String> = c
            .iter()
            .map(|combo| {
                combo
                    .iter()
                    .map(|(k, v, _)| format!("{k}={v}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            })
            .collect();
        assert_eq!(labels[0], "ess_eps_bar=none offset_scale=1");
        assert_eq!(labels[5], "ess_eps_bar=1 offset_scale=10");
        assert_eq!(c[4][1].2, "force.offset_scale=5");
        assert_eq!(combinations(&[]), vec![Vec::new()]);
    }

    #[test]
    fn progress_estimates_the_time_left_from_the_runs_done() {
        use std::time::Duration;
        assert_eq!(progress(Duration::from_secs(0), 0, 6), "");
        assert_eq!(
            progress(Duration::from_secs(10), 2, 6),
            "; 10 s elapsed, about 20 s left"
        );
    }

    #[test]
    fn ess_gets_the_studys_force_unless_the_user_chose_one() {
        use ControllerKind as K;
        assert_eq!(
            source_for(K::IdClfQpEss, false),
            Some(ForceSource::ExactOffset)
        );
        assert_eq!(source_for(K::IdClfQpEss, true), None);
        assert_eq!(source_for(K::IdClfQpExact, true), Some(ForceSource::Exact));
        assert_eq!(
            source_for(K::IdClfQpEstimated, false),
            Some(ForceSource::Estimated)
        );
        assert_eq!(source_for(K::Pd, false), None);
    }
}
