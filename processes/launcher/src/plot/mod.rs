//! `stance plot <log.mcap>… --out <dir>`: the figures researchers look at, as PNG files,
//! drawn from recordings of stance-logger.
//!
//! Per recording `<stem>.mcap`: `<stem>-joints-vs-time.png`, `<stem>-joints-vs-phase.png`,
//! `<stem>-clf.png`, `<stem>-torque.png`, `<stem>-force.png` and `<stem>-summed-force.png`
//! (when the simulator's truth is recorded), `<stem>-recovery.png` (a run with a
//! `swing-knee-push` fault) and `<stem>-latency.png` (when the pipeline's topics are
//! recorded). With two
//! recordings or more (e.g. the runs of `stance compare --record <dir>`), also the
//! controllers side by side: `compare-joints-vs-phase.png`, `compare-clf.png`,
//! `compare-torque.png`, `compare-latency.png`, and `compare-recovery.png` for recovery runs. `figures.json` lists every figure with its
//! panels, their plotting areas in pixels and their series' colours.
//!
//! Modules: [`data`] takes what is drawn from the decoded samples (pure); [`style`] is the
//! shared look; [`tracking`], [`clf`], [`force`], [`latency`] draw one recording's figure
//! families, [`study`] the study's own figures (Fig. 7.3b, the recovery) and
//! [`side_by_side`] the comparison.

pub mod clf;
pub mod data;
pub mod force;
pub mod latency;
pub mod side_by_side;
pub mod study;
pub mod style;
pub mod tracking;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use stance_msgs::{Command, ControllerDiag, Force, Header, Sample, SensorsRaw, SimTruth, State};
use stance_record::{Recordable, Recording, Timed};

use data::{Cycle, ForcePoint, Pipeline, RecoveryTrace, Stage, SummedForcePoint, Window};
use style::{FigureInfo, Size};

/// Arguments of `stance plot`.
#[derive(Debug, clap::Args)]
pub struct PlotArgs {
    /// Recordings (MCAP written by stance-logger); several are drawn side by side, labelled
    /// by the controller their diagnostics name.
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Directory to write the figures to (created if missing).
    #[arg(long)]
    out: PathBuf,
    /// Leave the first seconds (by the samples' own clock) out of the figures.
    #[arg(long, default_value_t = 1.0)]
    warmup: f64,
    /// Draw from this time on (s, the samples' own clock; replaces --warmup).
    #[arg(long, value_name = "S")]
    from: Option<f64>,
    /// Draw up to this time (s, the samples' own clock; default the end of the recording).
    #[arg(long, value_name = "S")]
    to: Option<f64>,
    /// Figure width (px).
    #[arg(long, default_value_t = 1600)]
    width: u32,
    /// Figure height (px).
    #[arg(long, default_value_t = 1000)]
    height: u32,
}

/// What one recording gives the figures.
#[derive(Debug, Clone)]
pub struct Run {
    /// File stem: the prefix of its figures.
    pub stem: String,
    /// The controller kind its diagnostics name (made unique among the runs drawn).
    pub label: String,
    /// Controller cycles.
    pub cycles: Vec<Cycle>,
    /// Stance intervals (s).
    pub stance: Vec<(f64, f64)>,
    /// Force samples with the truth.
    pub force: Vec<ForcePoint>,
    /// Latency stages.
    pub latency: Vec<Stage>,
    /// The torque limits the controller clamped to, knee and ankle (N·m), when recorded.
    pub torque_limit: Option<[f64; 2]>,
    /// The QP's J_cᵀλ + F against the truth's in true stance (Fig. 7.3b), when the truth is
    /// recorded.
    pub summed_force: Vec<SummedForcePoint>,
    /// The pushed stance of a recovery run (`swing-knee-push`), when there is one.
    pub recovery: Option<RecoveryTrace>,
}

impl Run {
    /// Takes what the figures need from a recording; errors name what is missing.
    pub fn from_recording(
        rec: &Recording,
        name: &str,
        (from_s, to_s): (f64, Option<f64>),
    ) -> anyhow::Result<Self> {
        fn take<T: Recordable>(rec: &Recording, name: &str) -> anyhow::Result<Vec<T>> {
            Ok(rec
                .samples::<T>()
                .map_err(|e| anyhow::anyhow!("{name}: topic {}: {e}", T::TOPIC))?
                .into_iter()
                .map(|s: Timed<T>| s.sample)
                .collect())
        }
        let diags: Vec<ControllerDiag> = take(rec, name)?;
        if diags.is_empty() {
            let topics: Vec<&str> = rec.topics().collect();
            anyhow::bail!(
                "{name}: no {} samples recorded (topics in the file: {}); the figures need the \
                 controller's diagnostics: record a run whose set has a controller",
                ControllerDiag::TOPIC,
                if topics.is_empty() {
                    "none".to_string()
                } else {
                    topics.join(", ")
                }
            );
        }
        let sensors: Vec<Header> = take::<SensorsRaw>(rec, name)?
            .iter()
            .map(|s| s.header)
            .collect();
        let state: Vec<Header> = take::<State>(rec, name)?.iter().map(|s| s.header).collect();
        let forces: Vec<Force> = take(rec, name)?;
        let command: Vec<Header> = take::<Command>(rec, name)?
            .iter()
            .map(|s| s.header)
            .collect();
        let t0_ns = sensors
            .iter()
            .map(|h| h.stamp_ns)
            .chain(diags.iter().map(|d| d.header.stamp_ns))
            .min()
            .unwrap_or(0);
        let w = Window {
            t0_ns,
            warmup_ns: (from_s * 1e9) as u64,
            end_ns: to_s.map_or(u64::MAX, |t| (t * 1e9) as u64),
        };
        let cycles = data::cycles(&diags, w);
        if cycles.is_empty() {
            let last = diags
                .iter()
                .map(|d| d.header.stamp_ns.saturating_sub(t0_ns))
                .max()
                .unwrap_or(0) as f64
                * 1e-9;
            anyhow::bail!(
                "{name}: no {} sample lies between {from_s} s and {} (the recording spans 0 to {last:.2} s): change --from/--warmup or --to",
                ControllerDiag::TOPIC,
                to_s.map_or("its end".to_string(), |t| format!("{t} s"))
            );
        }
        let torque_limit = diags
            .iter()
            .map(|d| d.torque_limit)
            .find(|l| l.iter().all(|v| v.is_finite() && *v > 0.0));
        let truths: Vec<SimTruth> = take(rec, name)?;
        let recovery = recovery_window(rec).and_then(|w| data::recovery_trace(&diags, &truths, w));
        let forces_h: Vec<Header> = forces.iter().map(|f| f.header).collect();
        let pipeline = Pipeline {
            sensors: &sensors,
            state: &state,
            force: &forces_h,
            command: &command,
        };
        Ok(Self {
            stem: stem(name),
            label: data::controller_kind(&diags)
                .map_or("unknown controller", |k| k.name())
                .to_string(),
            stance: data::stance_intervals(&cycles),
            force: data::force_points(&forces, w),
            latency: data::latency(pipeline, w),
            summed_force: data::summed_force_points(&diags, &truths, w),
            recovery,
            cycles,
            torque_limit,
        })
    }
}

/// The `swing-knee-push` window the logger wrote into the `run` metadata (s).
fn recovery_window(rec: &Recording) -> Option<(f64, f64)> {
    let run = rec.metadata("run")?;
    let get = |k: &str| run.get(k)?.parse::<f64>().ok();
    Some((get("recovery_from_s")?, get("recovery_to_s")?))
}

/// The file name without directory and `.mcap`.
fn stem(name: &str) -> String {
    Path::new(name)
        .file_stem()
        .map_or_else(|| "run".to_string(), |s| s.to_string_lossy().into_owned())
}

/// Entry point.
pub fn main(args: &PlotArgs) -> ExitCode {
    match run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("stance plot: {e:#}");
            ExitCode::from(1)
        }
    }
}

/// Reads a recording, refusing a file that is not one (no channel and no footer: not MCAP,
/// or cut before its first record); `stance report` reads through it too.
pub(crate) fn read_recording(path: &Path) -> anyhow::Result<Recording> {
    let f = std::fs::File::open(path)
        .map_err(|e| anyhow::anyhow!("cannot open {}: {e}", path.display()))?;
    let rec = Recording::read(std::io::BufReader::new(f))
        .map_err(|e| anyhow::anyhow!("{}: not a readable MCAP recording: {e}", path.display()))?;
    if rec.channels.is_empty() && !rec.complete {
        anyhow::bail!(
            "{}: not an MCAP recording ({})",
            path.display(),
            rec.stopped_by
                .as_deref()
                .unwrap_or("no channel and no footer")
        );
    }
    Ok(rec)
}

fn run(args: &PlotArgs) -> anyhow::Result<()> {
    if !(args.warmup.is_finite() && args.warmup >= 0.0) {
        anyhow::bail!("--warmup {}: must be a number of seconds ≥ 0", args.warmup);
    }
    let from = args.from.unwrap_or(args.warmup);
    if !(from.is_finite() && from >= 0.0) {
        anyhow::bail!("--from {from}: must be a number of seconds ≥ 0");
    }
    if let Some(to) = args.to
        && !(to.is_finite() && to > from)
    {
        anyhow::bail!("--to {to}: must be a number of seconds after --from / --warmup ({from})");
    }
    if !(200..=8000).contains(&args.width) || !(200..=8000).contains(&args.height) {
        anyhow::bail!(
            "--width {} --height {}: each must be 200 to 8000 px",
            args.width,
            args.height
        );
    }
    let mut runs = Vec::new();
    for path in &args.files {
        let rec = read_recording(path)?;
        let name = path.display().to_string();
        runs.push(Run::from_recording(&rec, &name, (from, args.to))?);
    }
    unique_labels(&mut runs);
    let mut stems: Vec<&str> = runs.iter().map(|r| r.stem.as_str()).collect();
    stems.sort_unstable();
    if let Some(w) = stems.windows(2).find(|w| w[0] == w[1]) {
        anyhow::bail!(
            "two recordings are called {}: their figures would overwrite each other; rename one",
            w[0]
        );
    }
    std::fs::create_dir_all(&args.out)
        .map_err(|e| anyhow::anyhow!("cannot create {}: {e}", args.out.display()))?;
    let size = Size {
        width: args.width,
        height: args.height,
    };
    let figures = draw_all(&args.out, &runs, size)?;
    let index = args.out.join("figures.json");
    std::fs::write(&index, serde_json::to_string_pretty(&figures)? + "\n")
        .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", index.display()))?;
    println!(
        "stance plot: wrote {} figures to {}",
        figures.len(),
        args.out.display()
    );
    for f in &figures {
        println!("  {}  {}", args.out.join(&f.file).display(), f.title);
    }
    println!(
        "  {}  (index: panels, plotting areas, series colours)",
        index.display()
    );
    Ok(())
}

/// Every figure of `runs` into `dir`.
pub fn draw_all(dir: &Path, runs: &[Run], size: Size) -> anyhow::Result<Vec<FigureInfo>> {
    let mut out = Vec::new();
    for r in runs {
        out.push(tracking::vs_time(dir, r, size)?);
        out.push(tracking::vs_phase(dir, r, size)?);
        out.push(clf::clf(dir, r, size)?);
        out.push(clf::torque(dir, r, size)?);
        if r.force.is_empty() {
            eprintln!(
                "stance plot: {}: no force samples with the truth: no force figure",
                r.stem
            );
        } else {
            out.push(force::force(dir, r, size)?);
        }
        if r.summed_force.is_empty() {
            eprintln!(
                "stance plot: {}: no QP solution in true stance with the truth recorded: no summed-force figure",
                r.stem
            );
        } else {
            out.push(study::summed_force(dir, r, size)?);
        }
        if r.recovery.is_some() {
            out.push(study::recovery(dir, r, size)?);
        }
        if r.latency.is_empty() {
            eprintln!(
                "stance plot: {}: sensors/raw, state, force or command not recorded: no latency figure",
                r.stem
            );
        } else {
            out.push(latency::latency(dir, r, size)?);
        }
    }
    if runs.len() > 1 {
        out.extend(side_by_side::all(dir, runs, size)?);
        if runs.iter().filter(|r| r.recovery.is_some()).count() > 1 {
            out.push(study::compare_recovery(dir, runs, size)?);
        }
    }
    Ok(out)
}

/// Makes labels unique: a controller that appears twice is told apart by its file stem.
fn unique_labels(runs: &mut [Run]) {
    let labels: Vec<String> = runs.iter().map(|r| r.label.clone()).collect();
    for r in runs.iter_mut() {
        if labels.iter().filter(|l| **l == r.label).count() > 1 {
            r.label = format!("{} ({})", r.label, r.stem);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stems_drop_the_directory_and_the_extension() {
        assert_eq!(stem("/tmp/rec/pd-seed1.mcap"), "pd-seed1");
        assert_eq!(stem("run.mcap"), "run");
    }

    #[test]
    fn repeated_controllers_are_told_apart_by_file() {
        let run = |stem: &str, label: &str| Run {
            stem: stem.into(),
            label: label.into(),
            cycles: vec![],
            stance: vec![],
            force: vec![],
            latency: vec![],
            torque_limit: None,
            summed_force: vec![],
            recovery: None,
        };
        let mut rs = vec![run("a", "pd"), run("b", "pd"), run("c", "id-clf-qp")];
        unique_labels(&mut rs);
        let l: Vec<_> = rs.iter().map(|r| r.label.as_str()).collect();
        assert_eq!(l, ["pd (a)", "pd (b)", "id-clf-qp"]);
    }
}
