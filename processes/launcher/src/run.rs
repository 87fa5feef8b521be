//! `stance run`: start in order, wait for `running`, supervise, stop in reverse order.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use stance_config::{BinarySearch, RestartPolicy, RunConfig};
use stance_ipc::{Ipc, RunId, Subscriber, WaitStrategy};
use stance_msgs::Health;
use stance_rt::TerminationFlag;

use crate::child::{self, Reaped};
use crate::summary::{LatencyUs, ProcessSummary, Summary};
use crate::supervisor::Managed;

/// Exit code: bad usage or configuration.
const EXIT_CONFIG: u8 = 1;
/// Exit code: a critical process died.
const EXIT_CRITICAL: u8 = 2;
/// Exit code: a process did not come up.
const EXIT_STARTUP: u8 = 3;

/// How often the supervisor looks at its children.
const POLL: Duration = Duration::from_millis(5);

/// Arguments of `stance run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// The run configuration (TOML).
    config: PathBuf,
    /// Stop after this many seconds (default: run until Ctrl-C or SIGTERM).
    #[arg(long)]
    duration: Option<f64>,
    /// Also write the summary as JSON to this file.
    #[arg(long)]
    summary_json: Option<PathBuf>,
    /// Run id (default: generated from the run name, the pid and the clock).
    #[arg(long)]
    run_id: Option<String>,
    /// Override one field of the file, `KEY=VALUE` (repeatable), e.g.
    /// `--set controller.kind=pd --set sim.terrain=sand`. Every process gets the same.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Leave the first seconds of the run (by the samples' own clock) out of the walking
    /// metrics: start-up transients.
    #[arg(long, default_value_t = 1.0)]
    warmup: f64,
    /// Overwrite the recording's file if it exists (without it, a run refuses to start over
    /// an earlier run's recording).
    #[arg(long)]
    force: bool,
}

impl RunArgs {
    /// Arguments for a run of `config` (used by `stance compare`).
    pub fn new(config: PathBuf, run_id: Option<String>, set: Vec<String>, warmup: f64) -> Self {
        Self {
            config,
            duration: None,
            summary_json: None,
            run_id,
            set,
            warmup,
            force: false,
        }
    }

    /// The same, allowed to overwrite an existing recording (`--force`).
    pub fn overwriting(self, force: bool) -> Self {
        Self { force, ..self }
    }
}

/// Runs the set of `args` to its end and returns the exit code and the summary (printed
/// when `print`). Errors are configuration / set-up errors (exit code 1).
pub fn run_summarized(args: &RunArgs, print: bool) -> anyhow::Result<(u8, Summary)> {
    let mut l = Launcher::prepare(args)?;
    Ok(l.execute(print))
}

/// Entry point of `stance run`.
pub fn main(args: &RunArgs) -> ExitCode {
    stance_process::init_logging("stance");
    match Launcher::prepare(args) {
        Ok(mut l) => {
            let (code, _) = l.execute(true);
            ExitCode::from(code)
        }
        Err(e) => {
            eprintln!("stance run: {e:#}");
            ExitCode::from(EXIT_CONFIG)
        }
    }
}

/// Where the set's logger writes (absolute), passing `--out` to it unless its arguments
/// already name a file: `[record] out` with the run id, or the logger's own default.
fn point_logger_at_its_file(
    processes: &mut [stance_config::ProcessConfig],
    config: &RunConfig,
    run_id: &str,
) -> Option<PathBuf> {
    let logger = processes
        .iter_mut()
        .find(|p| p.role == stance_msgs::Role::Logger)?;
    if let Some(i) = logger.args.iter().position(|a| a == "--out") {
        return logger.args.get(i + 1).map(|p| crate::absolute(p.as_ref()));
    }
    let out = match &config.record {
        Some(r) => r.path_for(run_id),
        None => PathBuf::from(
            stance_config::record::DEFAULT_OUT.replace(stance_config::record::RUN_ID, run_id),
        ),
    };
    let out = crate::absolute(&out);
    logger.args.push("--out".into());
    logger.args.push(out.display().to_string());
    Some(out)
}

struct Launcher {
    config: RunConfig,
    config_path: PathBuf,
    run_id: RunId,
    overrides: Vec<String>,
    duration: Option<Duration>,
    summary_json: Option<PathBuf>,
    term: TerminationFlag,
    processes: Vec<Managed>,
    order: Vec<usize>,
    health: Subscriber<Health>,
    observer: Option<crate::observe::Observer>,
    observed: crate::observe::Observed,
    /// The SCHED_FIFO priority of the observer and of the supervisor (this thread, while it
    /// starts and supervises the set): one below the loop's lowest; `None` when the loop
    /// runs on the normal scheduler.
    supervisor_priority: Option<u8>,
    /// The MCAP file the set's logger writes, if it has one.
    recording: Option<PathBuf>,
    /// CLOCK_REALTIME − CLOCK_MONOTONIC (ns), measured once: the run's time base, handed to
    /// every process (`stance_rt::time_base`).
    time_base_ns: i64,
    /// Set when the logger left its file unfinished (the launcher repaired it).
    recording_ended_early: Option<crate::recovery::EndedEarly>,
    _ipc: Ipc,
    /// This run's id is this launcher's until it ends (dropped last).
    _lock: crate::run_lock::RunLock,
}

/// Why the supervision ended.
enum Ending {
    Asked(String),
    Critical(String),
    Startup(String),
}

impl Launcher {
    fn prepare(args: &RunArgs) -> anyhow::Result<Self> {
        let config_path = crate::absolute(&args.config);
        let mut overrides = args
            .set
            .iter()
            .map(|s| stance_config::Override::parse(s).map_err(anyhow::Error::msg))
            .collect::<anyhow::Result<Vec<_>>>()?;
        let binaries = BinarySearch::from_environment();
        let mut config = stance_config::load_with_overrides(&config_path, &binaries, &overrides)?;
        match crate::force_source::check(&config, &overrides).map_err(anyhow::Error::msg)? {
            crate::force_source::SourceFix::Consistent => {}
            crate::force_source::SourceFix::Set { set, note } => {
                tracing::warn!("{note}");
                overrides.push(set);
                config = stance_config::load_with_overrides(&config_path, &binaries, &overrides)?;
            }
        }
        let run_id = match &args.run_id {
            Some(id) => RunId::new(id)?,
            None => RunId::generate(&config.name),
        };
        // Before anything joins the run's shared memory.
        let lock = crate::run_lock::RunLock::acquire(run_id.as_str(), &config_path)?;
        let duration = match args.duration {
            Some(d) if d.is_finite() && d > 0.0 => Some(Duration::from_secs_f64(d)),
            Some(d) => anyhow::bail!("--duration {d}: must be a positive number of seconds"),
            None => None,
        };
        let term = stance_rt::install_termination_flag()?;
        let ipc = Ipc::open(&run_id, "launcher")?;
        // The launcher polls (no listener): a deep buffer so that no heartbeat is lost between
        // polls even when the cycle owner beats every cycle.
        let health = ipc.subscriber::<Health>(stance_ipc::MAX_BUFFER, WaitStrategy::Spin)?;
        if !(args.warmup.is_finite() && args.warmup >= 0.0) {
            anyhow::bail!("--warmup {}: must be a number of seconds ≥ 0", args.warmup);
        }
        // One below the loop's lowest SCHED_FIFO priority (none if the loop has none).
        let observer_priority = config
            .processes
            .iter()
            .filter_map(|p| p.priority)
            .min()
            .and_then(|p| p.checked_sub(1))
            .filter(|p| *p >= 1);
        let observer = Some(crate::observe::Observer::start(
            &run_id,
            crate::observe::walk_settings(&config),
            (args.warmup * 1e9) as u64,
            observer_priority,
        )?);
        let order = config.start_order();
        let mut cfgs = config.processes.clone();
        let recording = point_logger_at_its_file(&mut cfgs, &config, run_id.as_str());
        if let Some(path) = recording.as_ref().filter(|p| p.exists())
            && !args.force
        {
            anyhow::bail!(
                "{} exists (an earlier run's recording): stance run does not overwrite one; choose another --run-id or record.out, or pass --force to overwrite it",
                path.display()
            );
        }
        let processes = cfgs.into_iter().map(Managed::new).collect();
        Ok(Self {
            config,
            config_path,
            run_id,
            overrides: overrides.iter().map(|o| o.to_arg()).collect(),
            duration,
            summary_json: args.summary_json.clone(),
            term,
            processes,
            order,
            health,
            observer,
            observed: crate::observe::Observed::default(),
            supervisor_priority: observer_priority,
            recording,
            time_base_ns: stance_rt::time_base::measure_unix_offset_ns(),
            recording_ended_early: None,
            _ipc: ipc,
            _lock: lock,
        })
    }

    fn execute(&mut self, print: bool) -> (u8, Summary) {
        let t0 = Instant::now();
        let start_ns = stance_rt::MonotonicClock::now();
        tracing::info!("run {} from {}", self.run_id, self.config_path.display());
        let supervisor = self.raise_supervisor();
        let ending = match self.start_all() {
            Ok(()) => self.supervise(t0),
            Err(e) => e,
        };
        self.shutdown();
        // The repair and the summary are no business of the real-time scheduler.
        drop(supervisor);
        if let Some(o) = self.observer.take() {
            self.observed = o.finish();
        }
        // The recording's times are on the run's time base.
        self.repair_recording(stance_rt::time_base::to_unix_ns(
            start_ns,
            self.time_base_ns,
        ));
        let (code, reason) = match ending {
            Ending::Asked(r) => (0, r),
            Ending::Critical(r) => (EXIT_CRITICAL, r),
            Ending::Startup(r) => (EXIT_STARTUP, r),
        };
        if code != 0 {
            eprintln!("stance run: {reason}");
        }
        let summary = self.summary(&reason, code, t0.elapsed().as_secs_f64());
        if print {
            summary.print();
        }
        if let Some(path) = &self.summary_json {
            let written = serde_json::to_string_pretty(&summary)
                .map_err(std::io::Error::other)
                .and_then(|json| std::fs::write(path, json + "\n"));
            if let Err(e) = written {
                eprintln!(
                    "stance run: cannot write the summary to {}: {e}",
                    path.display()
                );
            }
        }
        (code, summary)
    }

    /// Puts this thread at the observer's priority while it starts and supervises the set.
    /// An ordinary thread beside a real-time load that fills the CPUs (a lockstep chain, two
    /// on a 2-CPU machine) runs only in the kernel's fair-server slices, 50 ms in each
    /// second: it noticed exits and lost heartbeats up to a second late, and looked at a
    /// cycle owner's end at moments it did not expect. Its children still start on the
    /// normal scheduler (`SCHED_RESET_ON_FORK`). A refusal is one warning; supervision goes
    /// on.
    fn raise_supervisor(&self) -> Option<stance_rt::ThreadFifo> {
        let priority = self.supervisor_priority?;
        match stance_rt::ThreadFifo::raise(priority) {
            Ok(g) => Some(g),
            Err(e) => {
                tracing::warn!(
                    "launcher: the supervisor stays on the normal scheduler ({e}); under a real-time load it may notice exits and lost heartbeats late"
                );
                None
            }
        }
    }

    fn start_all(&mut self) -> Result<(), Ending> {
        let timeout = Duration::from_millis(self.config.launcher.startup_timeout_ms);
        for i in self.order.clone() {
            self.spawn(i).map_err(Ending::Startup)?;
            let deadline = Instant::now() + timeout;
            loop {
                self.drain_health();
                // Latched: in lockstep the last process started (the cycle owner) can run its
                // whole run and report `stopping` before a launcher starved by the real-time
                // set looks again; it did start, and `supervise` takes its exit.
                if self.processes[i].has_reported_running() {
                    break;
                }
                if self.term.is_raised() {
                    return Err(Ending::Asked("stopped during start-up (signal)".into()));
                }
                // Any started process that dies now fails the start-up, unless it is the
                // cycle owner that finished its run: it may have reported running and ended
                // between the drain above and this look (a supervisor preempted there).
                for j in self.order.clone() {
                    if let Some(pid) = self.processes[j].pid
                        && let Some(r) = child::try_reap(pid)
                    {
                        // Its last heartbeats may still be queued, as in `supervise`.
                        self.drain_health();
                        let m = &self.processes[j];
                        if m.finished_the_run(&r)
                            && m.has_reported_running()
                            && !self.term.is_raised()
                        {
                            return Err(self.run_finished(j, r));
                        }
                        let name = self.processes[j].cfg.name.clone();
                        self.processes[j].ended(r);
                        return Err(Ending::Startup(format!(
                            "process {name:?} ended during start-up ({})",
                            r.exit
                        )));
                    }
                }
                if Instant::now() > deadline {
                    let m = &self.processes[i];
                    let state = m
                        .health
                        .and_then(|h| h.state())
                        .map(|s| s.name())
                        .unwrap_or("no health report at all");
                    return Err(Ending::Startup(format!(
                        "process {:?} ({}) did not report running within {} ms (last state: {state}); see its log above",
                        m.cfg.name,
                        m.cfg.binary.display(),
                        timeout.as_millis()
                    )));
                }
                std::thread::sleep(Duration::from_millis(1));
            }
            tracing::info!("process {:?} is running", self.processes[i].cfg.name);
        }
        Ok(())
    }

    fn spawn(&mut self, i: usize) -> Result<(), String> {
        let m = &mut self.processes[i];
        let pid = child::spawn(
            &m.cfg,
            &self.config_path,
            self.run_id.as_str(),
            &self.overrides,
            self.time_base_ns,
        )
        .map_err(|e| {
            format!(
                "cannot start process {:?} ({}): {e}",
                m.cfg.name,
                m.cfg.binary.display()
            )
        })?;
        m.started(pid);
        tracing::info!("started {:?} (pid {pid})", m.cfg.name);
        Ok(())
    }

    fn drain_health(&mut self) {
        let now = Instant::now();
        while let Ok(Some(h)) = self.health.try_next() {
            for m in &mut self.processes {
                if m.offer(&h, now) {
                    break;
                }
            }
        }
    }

    fn supervise(&mut self, t0: Instant) -> Ending {
        let heartbeat_timeout = Duration::from_millis(self.config.launcher.heartbeat_timeout_ms);
        let started = Instant::now();
        tracing::info!(
            "all {} processes running (start-up took {:.2} s)",
            self.processes.len(),
            t0.elapsed().as_secs_f64()
        );
        loop {
            if self.term.is_raised() {
                return Ending::Asked("stopped by signal".into());
            }
            if let Some(d) = self.duration
                && started.elapsed() >= d
            {
                return Ending::Asked(format!("duration of {:.1} s elapsed", d.as_secs_f64()));
            }
            self.drain_health();
            for i in self.order.clone() {
                let Some(pid) = self.processes[i].pid else {
                    continue;
                };
                if let Some(r) = child::try_reap(pid) {
                    // Its last heartbeats may still be queued (a slow launcher, a lockstep
                    // owner that ran ahead): take them while its pid still names it, or the
                    // summary would count the cycles of an older heartbeat.
                    self.drain_health();
                    if let Some(ending) = self.on_exit(i, r) {
                        return ending;
                    }
                    continue;
                }
                let m = &mut self.processes[i];
                let last = m.last_beat.or(m.started).unwrap_or_else(Instant::now);
                if !m.beat_lost && last.elapsed() > heartbeat_timeout {
                    m.beat_lost = true;
                    tracing::warn!(
                        "process {:?} (pid {pid}): heartbeat stopped ({} ms without a health sample)",
                        m.cfg.name,
                        last.elapsed().as_millis()
                    );
                }
            }
            std::thread::sleep(POLL);
        }
    }

    /// A child ended during supervision: restart it, give up on it, or stop the run.
    fn on_exit(&mut self, i: usize, r: Reaped) -> Option<Ending> {
        if self.processes[i].finished_the_run(&r) {
            return Some(self.run_finished(i, r));
        }
        let m = &mut self.processes[i];
        m.ended(r);
        let name = m.cfg.name.clone();
        tracing::warn!("process {name:?} ended: {}", r.exit);
        let wants_restart = match m.cfg.restart {
            RestartPolicy::Never => false,
            RestartPolicy::OnFailure => r.exit.is_failure(),
            RestartPolicy::Always => true,
        };
        if wants_restart && m.restarts < m.cfg.max_restarts {
            m.restarts += 1;
            tracing::info!(
                "restarting {name:?} ({} of at most {})",
                m.restarts,
                m.cfg.max_restarts
            );
            if let Err(e) = self.spawn(i) {
                tracing::error!("{e}");
                return self.give_up(i, format!("process {name:?} could not be restarted: {e}"));
            }
            return None;
        }
        let why = if wants_restart {
            format!(
                "process {name:?} ended ({}) and used up its {} restarts",
                r.exit, m.cfg.max_restarts
            )
        } else {
            format!("process {name:?} ended ({})", r.exit)
        };
        self.give_up(i, why)
    }

    /// The cycle owner `i` ended its run (e.g. sim.stop_after_s): the run is over.
    fn run_finished(&mut self, i: usize, r: Reaped) -> Ending {
        let m = &mut self.processes[i];
        m.ended(r);
        Ending::Asked(format!("the cycle owner {:?} finished its run", m.cfg.name))
    }

    fn give_up(&mut self, i: usize, why: String) -> Option<Ending> {
        let m = &mut self.processes[i];
        m.given_up = true;
        if m.cfg.critical {
            Some(Ending::Critical(format!(
                "critical {why}: stopping the run"
            )))
        } else {
            tracing::warn!("{why}; it is not critical, the run goes on without it");
            None
        }
    }

    /// Stops every live child in reverse start order: SIGTERM, then SIGKILL after the
    /// shutdown time-out.
    fn shutdown(&mut self) {
        let timeout = Duration::from_millis(self.config.launcher.shutdown_timeout_ms);
        for i in self.order.clone().into_iter().rev() {
            self.drain_health();
            let Some(pid) = self.processes[i].pid else {
                continue;
            };
            tracing::info!("stopping {:?} (pid {pid})", self.processes[i].cfg.name);
            let r = child::stop(pid, timeout);
            self.drain_health();
            self.processes[i].ended(r);
        }
    }

    /// Once every process has stopped: a recording its logger did not finish is repaired
    /// so that every MCAP reader opens it, and the summary says it ended early.
    fn repair_recording(&mut self, run_start_ns: u64) {
        let Some(path) = &self.recording else { return };
        let logger = processes_of_role(&self.processes, stance_msgs::Role::Logger);
        let cause = match logger.map(|m| m.exits.join("; ")) {
            Some(exits) if !exits.is_empty() => format!("the logger {exits}"),
            _ => "the logger did not finish the file".to_owned(),
        };
        self.recording_ended_early =
            crate::recovery::repair_if_unfinished(path, &cause, Some(run_start_ns));
        if let Some(e) = &self.recording_ended_early {
            match &e.error {
                None => tracing::warn!(
                    "recording {} ended early ({}); repaired: {} messages kept",
                    path.display(),
                    e.cause,
                    e.messages_kept
                ),
                Some(why) => tracing::error!(
                    "recording {} ended early ({}) and could not be repaired: {why}",
                    path.display(),
                    e.cause
                ),
            }
        }
    }

    fn summary(&self, reason: &str, exit_code: u8, wall_s: f64) -> Summary {
        let us = |ns: u64| ns as f64 / 1000.0;
        let mut processes = Vec::new();
        let mut owner = None;
        for &i in &self.order {
            let m = &self.processes[i];
            let lat = m
                .last_health_seen()
                .map(|h| LatencyUs {
                    p50: us(h.latency_p50_ns),
                    p99: us(h.latency_p99_ns),
                    p999: us(h.latency_p999_ns),
                    max: us(h.latency_max_ns),
                })
                .unwrap_or_default();
            if m.cfg.owns_cycle {
                owner = Some((m, lat));
            }
            processes.push(ProcessSummary {
                name: m.cfg.name.clone(),
                role: m.cfg.role.name().into(),
                restarts: m.restarts,
                exits: m.exits.clone(),
                cpu_s: m.cpu_ns as f64 * 1e-9,
                cpu_percent: if m.alive_s > 0.0 {
                    100.0 * m.cpu_ns as f64 * 1e-9 / m.alive_s
                } else {
                    0.0
                },
                cycles: m.totals.cycles,
                rejected_inputs: m.totals.rejected_inputs,
                dropped_samples: m.totals.dropped_samples,
                last_state: m
                    .last_health_seen()
                    .map(|h| state_with_detail(&h))
                    .unwrap_or_else(|| "never reported".into()),
                latency_us: lat,
            });
        }
        Summary {
            config: self.config_path.display().to_string(),
            run_id: self.run_id.to_string(),
            reason: reason.into(),
            exit_code,
            wall_s,
            cycle_owner: owner.map(|(m, _)| m.cfg.name.clone()),
            cycle_owner_no_controller: owner
                .and_then(|(m, _)| m.last_health_seen())
                .is_some_and(|h| h.detail == stance_msgs::HealthDetail::NoController.to_raw()),
            cycles: owner.map(|(m, _)| m.totals.cycles).unwrap_or(0),
            deadline_misses: owner.map(|(m, _)| m.totals.deadline_misses).unwrap_or(0),
            safe_entries: owner.map(|(m, _)| m.totals.safe_entries).unwrap_or(0),
            end_to_end_latency_us: owner.map(|(_, l)| l).unwrap_or_default(),
            restarts: self.processes.iter().map(|m| m.restarts).sum(),
            processes,
            walk: (self.observed.diag_samples > 0).then_some(self.observed.walk),
            observed_diag_samples: self.observed.diag_samples,
            observer_missed: self.observed.missed,
            recording: self.recording.as_ref().map(|path| {
                let logger = processes_of_role(&self.processes, stance_msgs::Role::Logger);
                crate::summary::RecordingSummary {
                    path: path.display().to_string(),
                    bytes: std::fs::metadata(path).map(|m| m.len()).ok(),
                    dropped_samples: logger.map(|m| m.totals.dropped_samples).unwrap_or(0),
                    ended_early: self.recording_ended_early.clone(),
                }
            }),
        }
    }
}

/// "running", or "running (no-controller)" when the process adds a detail.
fn state_with_detail(h: &stance_msgs::Health) -> String {
    let state = h.state().map(|s| s.name()).unwrap_or("unknown state");
    match stance_msgs::HealthDetail::from_raw(h.detail) {
        Some(stance_msgs::HealthDetail::None) => state.to_string(),
        Some(d) => format!("{state} ({d})"),
        None => format!("{state} (detail {})", h.detail),
    }
}

fn processes_of_role(processes: &[Managed], role: stance_msgs::Role) -> Option<&Managed> {
    processes.iter().find(|m| m.cfg.role == role)
}
