//! Stage two: validation of the raw file into a typed [`RunConfig`].

use std::path::{Path, PathBuf};

use stance_msgs::Role;
use toml::Spanned;

use crate::controller::{ControllerConfig, validate_controller};
use crate::ranges::uint_in;
use crate::raw::{RawFile, RawLauncher, RawLoop, RawProcess, RawRt};
use crate::sim::{SimConfig, validate_sim};
use crate::source::Source;
use crate::{BinarySearch, ConfigError, ProcessConfig, RestartPolicy, Wait};

/// What the cycle owner does when the command for a cycle is late or missing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MissPolicy {
    /// Hold the last command for at most `hold_cycles` cycles, then safe mode.
    Hold,
    /// Safe mode at once.
    Safe,
}

/// `[loop]`, validated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LoopConfig {
    /// Cycle period (ns).
    pub period_ns: u64,
    /// Command deadline after the cycle's start (ns), < period.
    pub deadline_ns: u64,
    /// Miss policy.
    pub miss_policy: MissPolicy,
    /// M: cycles the last command may be held.
    pub hold_cycles: u32,
    /// Consecutive fresh commands needed to leave safe mode.
    pub rearm_cycles: u32,
}

/// `[launcher]`, validated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LauncherConfig {
    /// Time for each process to report `running` (ms).
    pub startup_timeout_ms: u64,
    /// Heartbeat age after which a process is reported (ms).
    pub heartbeat_timeout_ms: u64,
    /// Time to exit after SIGTERM before SIGKILL (ms).
    pub shutdown_timeout_ms: u64,
}

/// `[rt]`, validated: the defaults of every process.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RtDefaults {
    /// `mlockall`.
    pub lock_memory: bool,
    /// Hold `/dev/cpu_dma_latency` at 0.
    pub dma_latency: bool,
    /// Fail instead of warning.
    pub required: bool,
}

/// A whole run, validated.
#[derive(Debug, Clone)]
pub struct RunConfig {
    /// The file it came from.
    pub path: PathBuf,
    /// The file's text (stored with recordings).
    pub text: String,
    /// Run label.
    pub name: String,
    /// The loop.
    pub loop_: LoopConfig,
    /// The launcher.
    pub launcher: LauncherConfig,
    /// Real-time defaults.
    pub rt: RtDefaults,
    /// The process set, in file order.
    pub processes: Vec<ProcessConfig>,
    /// `[sim]`, when the file has one.
    pub sim: Option<SimConfig>,
    /// `[controller]` (every default when absent).
    pub controller: ControllerConfig,
    /// `[model]` (or `sim.model` without it), when there is one.
    pub model: Option<crate::ModelConfig>,
    /// `[gait]` (or `sim.gait` without it), when there is one.
    pub gait: Option<crate::GaitConfig>,
    /// `[fusion]` (defaults without it).
    pub fusion: crate::FusionSettings,
    /// `[force]` (defaults without it).
    pub force: crate::ForceConfig,
    /// `[can]`, when the file has one (required with a can-io process).
    pub can: Option<crate::CanConfig>,
    /// `[record]`, when the file has one (its logger is then in `processes`, first).
    pub record: Option<crate::RecordConfig>,
    /// `[bridge]`, when the file has one (with `foxglove` or `zenoh` set, its bridge is in
    /// `processes`, after the logger).
    pub bridge: Option<crate::BridgeConfig>,
}

/// Reads and validates the file at `path`.
pub fn load(path: &Path, binaries: &BinarySearch) -> Result<RunConfig, ConfigError> {
    let text = std::fs::read_to_string(path).map_err(|e| ConfigError {
        file: path.to_path_buf(),
        line: None,
        field: "(file)".into(),
        message: format!("cannot read the file: {e}"),
    })?;
    load_str(path, &text, binaries)
}

/// Validates `text` as if read from `path`.
pub fn load_str(
    path: &Path,
    text: &str,
    binaries: &BinarySearch,
) -> Result<RunConfig, ConfigError> {
    let src = Source { path, text };
    let raw: RawFile = toml::from_str(text).map_err(|e| src.toml_error(&e))?;
    let Some(raw_loop) = &raw.loop_ else {
        return Err(src.error("loop", "missing section [loop]: period_us is required"));
    };
    let loop_ = validate_loop(&src, raw_loop)?;
    let launcher = validate_launcher(&src, &raw.launcher)?;
    let rt = RtDefaults {
        lock_memory: raw.rt.lock_memory.unwrap_or(true),
        dma_latency: raw.rt.dma_latency.unwrap_or(true),
        required: raw.rt.required.unwrap_or(false),
    };
    if raw.process.is_empty() {
        return Err(src.error(
            "process",
            "no [[process]] entries: a run needs at least one process",
        ));
    }
    let mut processes = Vec::with_capacity(raw.process.len());
    for p in &raw.process {
        let v = validate_process(&src, p, &rt, binaries)?;
        if processes.iter().any(|q: &ProcessConfig| q.name == v.name) {
            return Err(src.error_at(
                p.name.span(),
                "process.name",
                format!("duplicate process name {:?}: names must be unique", v.name),
            ));
        }
        processes.push(v);
    }
    let sim = raw
        .sim
        .as_ref()
        .map(|s| validate_sim(&src, s))
        .transpose()?;
    let emulates = sim
        .as_ref()
        .is_some_and(|s| s.devices == crate::sim::SimDevices::Can);
    if emulates {
        // The plant sits behind the bus; can-io owns the cycle.
        for p in processes.iter_mut().filter(|p| p.role == Role::SimPlant) {
            p.owns_cycle = false;
        }
    }
    check_set(&src, &raw.process, &processes)?;
    let record = crate::record::validate_record(&src, raw.record.as_ref())?;
    if let Some(r) = record.as_ref().filter(|r| r.enabled)
        && !processes.iter().any(|p| p.role == Role::Logger)
    {
        if processes
            .iter()
            .any(|p| p.name == crate::record::LOGGER_NAME)
        {
            return Err(src.error(
                "record",
                "[record] adds a process named \"logger\", but another process has that name: rename it, or list the logger yourself",
            ));
        }
        processes.insert(0, crate::record::logger_process(&src, r, &rt, binaries)?);
    }
    let bridge = crate::bridge::validate_bridge(&src, raw.bridge.as_ref())?;
    if let Some(b) = bridge.as_ref().filter(|b| b.is_on())
        && !processes.iter().any(|p| p.role == Role::Bridge)
    {
        if processes
            .iter()
            .any(|p| p.name == crate::bridge::BRIDGE_NAME)
        {
            return Err(src.error(
                "bridge",
                "[bridge] adds a process named \"bridge\", but another process has that name: rename it, or list the bridge yourself",
            ));
        }
        // After the logger (which is first when [record] added it), before the loop.
        let at = usize::from(processes.first().is_some_and(|p| p.role == Role::Logger));
        processes.insert(at, crate::bridge::bridge_process(&src, b, &rt, binaries)?);
    }
    let mut controller = validate_controller(&src, &raw.controller)?;
    if controller.law.kind == stance_msgs::ControllerKind::IdClfQpExact && sim.is_none() {
        return Err(src.error(
            "controller.kind",
            "\"id-clf-qp-exact\" uses the simulator's true force: it needs a [sim] section",
        ));
    }
    let model = crate::model::validate_model(&src, raw.model.as_ref(), sim.as_ref(), &processes)?;
    let gait = crate::gait::validate_gait(&src, raw.gait.as_ref(), sim.as_ref(), &processes)?;
    let fusion = crate::fusion::validate_fusion(&src, raw.fusion.as_ref())?;
    let mut force = crate::force::validate_force(&src, raw.force.as_ref(), sim.is_some())?;
    // id-clf-qp-ess runs on whichever force the file gives it.
    controller.law.ess_force = force.source;
    if force.cutoff_follows_fusion {
        let hz = fusion.joints.velocity_cutoff_hz;
        force.residual.applied_cutoff_hz = (hz > 0.0).then_some(hz);
    }
    let can = crate::can::validate_can(&src, raw.can.as_ref(), loop_.period_ns)?;
    if can.is_none() && processes.iter().any(|p| p.role == Role::CanIo) {
        return Err(src.error(
            "can",
            "missing section [can]: a can-io process needs its back end, bus and drives",
        ));
    }
    if emulates {
        match &can {
            None => {
                return Err(src.error(
                    "sim.devices",
                    "\"can\" emulates the devices of the [can] section: the file needs one (or use \"direct\")",
                ));
            }
            Some(c) if c.backend != crate::can::CanBackend::Virtual => {
                return Err(src.error(
                    "sim.devices",
                    "\"can\" emulates the devices on the virtual bus: it needs can.backend = \"virtual\"",
                ));
            }
            Some(_) => {}
        }
        // A command sent at the deadline must have its replies in before the next cycle
        // reads them; otherwise every miss costs the next cycle its joint readings too.
        if let Some(sim) = &sim {
            let latest_reply = loop_.deadline_ns + sim.emulation.reply_delay_ns.1;
            if latest_reply > loop_.period_ns {
                return Err(src.error(
                    "loop.deadline_us",
                    format!(
                        "{} µs plus the emulated drives' largest reply delay (sim.emulation.reply_delay_us, {} µs) is past the period ({} µs): replies to a command sent at the deadline would miss the next cycle; allowed: deadline_us ≤ {} µs",
                        loop_.deadline_ns / 1000,
                        sim.emulation.reply_delay_ns.1 / 1000,
                        loop_.period_ns / 1000,
                        loop_.period_ns.saturating_sub(sim.emulation.reply_delay_ns.1) / 1000
                    ),
                ));
            }
        }
    }
    Ok(RunConfig {
        path: path.to_path_buf(),
        text: text.to_string(),
        name: raw.run.name.clone().unwrap_or_else(|| {
            path.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "run".into())
        }),
        loop_,
        launcher,
        rt,
        processes,
        sim,
        controller,
        model,
        gait,
        fusion,
        force,
        can,
        record,
        bridge,
    })
}

impl RunConfig {
    /// The process named `name`.
    pub fn process(&self, name: &str) -> Option<&ProcessConfig> {
        self.processes.iter().find(|p| p.name == name)
    }

    /// Indices of the processes in start order: file order, except that a process comes
    /// after everything in its `after` list. (Validation rejected cycles.)
    pub fn start_order(&self) -> Vec<usize> {
        let mut order: Vec<usize> = Vec::with_capacity(self.processes.len());
        while order.len() < self.processes.len() {
            let before = order.len();
            for (i, p) in self.processes.iter().enumerate() {
                if order.contains(&i) {
                    continue;
                }
                let ready = p
                    .after
                    .iter()
                    .all(|a| order.iter().any(|&j| self.processes[j].name == *a));
                if ready {
                    order.push(i);
                    break;
                }
            }
            if order.len() == before {
                break; // unreachable after validation; never loop forever
            }
        }
        order
    }

    /// Whether the set has a process with `role`.
    pub fn has_role(&self, role: Role) -> bool {
        self.processes.iter().any(|p| p.role == role)
    }

    /// The process that owns the cycle, if the set has one.
    pub fn cycle_owner(&self) -> Option<&ProcessConfig> {
        self.processes.iter().find(|p| p.owns_cycle)
    }
}

pub(crate) fn one_of<T: Copy>(
    src: &Source<'_>,
    v: &Spanned<String>,
    field: &str,
    options: &[(&str, T)],
) -> Result<T, ConfigError> {
    src.choice(v.get_ref(), v.span(), field, options)
}

fn validate_loop(src: &Source<'_>, raw: &RawLoop) -> Result<LoopConfig, ConfigError> {
    let period_us = uint_in(src, &raw.period_us, "loop.period_us", (100, 100_000), "µs")?;
    let deadline_us = match &raw.deadline_us {
        Some(d) => {
            let v = *d.get_ref();
            if v <= 0 || v as u64 >= period_us {
                return Err(src.error_at(
                    d.span(),
                    "loop.deadline_us",
                    format!("{v} µs is not allowed: the deadline must be > 0 and < the period ({period_us} µs)"),
                ));
            }
            v as u64
        }
        None => period_us * 8 / 10,
    };
    let miss_policy = match &raw.miss_policy {
        Some(m) => one_of(
            src,
            m,
            "loop.miss_policy",
            &[("hold", MissPolicy::Hold), ("safe", MissPolicy::Safe)],
        )?,
        None => MissPolicy::Hold,
    };
    let hold_cycles = match &raw.hold_cycles {
        Some(h) => uint_in(src, h, "loop.hold_cycles", (0, 1000), "cycles")? as u32,
        None => 3,
    };
    let hold_cycles = if miss_policy == MissPolicy::Safe {
        0
    } else {
        hold_cycles
    };
    let rearm_cycles = match &raw.rearm_cycles {
        Some(r) => uint_in(src, r, "loop.rearm_cycles", (1, 100_000), "cycles")? as u32,
        None => 10,
    };
    Ok(LoopConfig {
        period_ns: period_us * 1000,
        deadline_ns: deadline_us * 1000,
        miss_policy,
        hold_cycles,
        rearm_cycles,
    })
}

fn validate_launcher(src: &Source<'_>, raw: &RawLauncher) -> Result<LauncherConfig, ConfigError> {
    let ms = |v: &Option<Spanned<i64>>, field: &str, lo: u64, hi: u64, default: u64| match v {
        Some(v) => uint_in(src, v, field, (lo, hi), "ms"),
        None => Ok(default),
    };
    Ok(LauncherConfig {
        startup_timeout_ms: ms(
            &raw.startup_timeout_ms,
            "launcher.startup_timeout_ms",
            100,
            600_000,
            20_000,
        )?,
        heartbeat_timeout_ms: ms(
            &raw.heartbeat_timeout_ms,
            "launcher.heartbeat_timeout_ms",
            10,
            600_000,
            1_000,
        )?,
        shutdown_timeout_ms: ms(
            &raw.shutdown_timeout_ms,
            "launcher.shutdown_timeout_ms",
            10,
            600_000,
            3_000,
        )?,
    })
}

/// Roles a configuration may start (the launcher is the one starting them).
fn startable_roles() -> Vec<(&'static str, Role)> {
    Role::ALL
        .iter()
        .filter(|r| !matches!(r, Role::Unknown | Role::Launcher))
        .map(|r| (r.name(), *r))
        .collect()
}

fn validate_process(
    src: &Source<'_>,
    raw: &RawProcess,
    rt: &RtDefaults,
    binaries: &BinarySearch,
) -> Result<ProcessConfig, ConfigError> {
    let name = raw.name.get_ref().clone();
    let f = |field: &str| format!("process[{name}].{field}");
    if name.is_empty()
        || !name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        return Err(src.error_at(
            raw.name.span(),
            "process.name",
            format!("{name:?} is not allowed: use 1 or more of letters, digits, '-', '_'"),
        ));
    }
    let role = one_of(src, &raw.role, &f("role"), &startable_roles())?;
    let binary = binaries
        .resolve(raw.binary.get_ref(), src.path)
        .map_err(|m| src.error_at(raw.binary.span(), f("binary"), m))?;
    let priority = match &raw.priority {
        Some(p) => Some(uint_in(src, p, &f("priority"), (1, 99), "(SCHED_FIFO)")? as u8),
        None => None,
    };
    let cpu = match &raw.cpu {
        Some(c) => Some(uint_in(src, c, &f("cpu"), (0, 1023), "")? as usize),
        None => None,
    };
    let kind = match &raw.wait {
        Some(w) => one_of(
            src,
            w,
            &f("wait"),
            &[("event", 0), ("spin", 1), ("hybrid", 2), ("scheduled", 3)],
        )?,
        None => 0,
    };
    let spin_us = |s: &Spanned<i64>| uint_in(src, s, &f("spin_us"), (1, 10_000), "µs");
    if let (Some(m), false) = (&raw.margin_us, kind == 3) {
        return Err(src.error_at(
            m.span(),
            f("margin_us"),
            "margin_us is only allowed with wait = \"scheduled\"",
        ));
    }
    let wait = match (kind, &raw.spin_us) {
        (2, Some(s)) => Wait::Hybrid {
            spin_ns: spin_us(s)? * 1000,
        },
        (2, None) => {
            return Err(src.error_at(
                raw.wait.as_ref().map(|w| w.span()).unwrap_or(0..0),
                f("spin_us"),
                "wait = \"hybrid\" needs spin_us (1..=10000 µs)",
            ));
        }
        (3, spin) => Wait::Scheduled {
            margin_ns: match &raw.margin_us {
                Some(m) => uint_in(src, m, &f("margin_us"), (0, 900), "µs")? * 1000,
                None => crate::process::SCHEDULED_MARGIN_US * 1000,
            },
            spin_ns: match spin {
                Some(s) => spin_us(s)? * 1000,
                None => crate::process::SCHEDULED_SPIN_US * 1000,
            },
        },
        (_, Some(s)) => {
            return Err(src.error_at(
                s.span(),
                f("spin_us"),
                "spin_us is only allowed with wait = \"hybrid\" or \"scheduled\"",
            ));
        }
        (0, None) => Wait::Event,
        (_, None) => Wait::Spin,
    };
    let restart = match &raw.restart {
        Some(r) => one_of(
            src,
            r,
            &f("restart"),
            &[
                ("never", RestartPolicy::Never),
                ("on-failure", RestartPolicy::OnFailure),
                ("always", RestartPolicy::Always),
            ],
        )?,
        None => RestartPolicy::Never,
    };
    let max_restarts = match &raw.max_restarts {
        Some(m) => uint_in(src, m, &f("max_restarts"), (0, 1000), "")? as u32,
        None => 3,
    };
    let RawRt {
        lock_memory,
        dma_latency,
        required,
    } = &raw.rt;
    Ok(ProcessConfig {
        name: name.clone(),
        role,
        owns_cycle: role.owns_cycle(),
        binary,
        args: raw.args.clone(),
        priority,
        cpu,
        wait,
        restart,
        max_restarts,
        critical: raw.critical.unwrap_or(true),
        after: raw.after.iter().map(|a| a.get_ref().clone()).collect(),
        lock_memory: lock_memory.unwrap_or(rt.lock_memory),
        dma_latency: dma_latency.unwrap_or(rt.dma_latency),
        rt_required: required.unwrap_or(rt.required),
    })
}

/// Checks across processes: `after` names exist and have no cycle; one cycle owner at most.
fn check_set(
    src: &Source<'_>,
    raw: &[RawProcess],
    processes: &[ProcessConfig],
) -> Result<(), ConfigError> {
    for (r, p) in raw.iter().zip(processes) {
        for a in &r.after {
            if a.get_ref() == &p.name || !processes.iter().any(|q| &q.name == a.get_ref()) {
                let names: Vec<&str> = processes
                    .iter()
                    .filter(|q| q.name != p.name)
                    .map(|q| q.name.as_str())
                    .collect();
                return Err(src.error_at(
                    a.span(),
                    format!("process[{}].after", p.name),
                    format!(
                        "{:?} is not another process of this file: expected one of {:?}",
                        a.get_ref(),
                        names
                    ),
                ));
            }
        }
    }
    // A cycle in `after` leaves processes that can never start.
    let mut started: Vec<&str> = Vec::new();
    loop {
        let next = processes.iter().find(|p| {
            !started.contains(&p.name.as_str())
                && p.after.iter().all(|a| started.contains(&a.as_str()))
        });
        match next {
            Some(p) => started.push(&p.name),
            None => break,
        }
    }
    if let Some((r, p)) = raw
        .iter()
        .zip(processes)
        .find(|(_, p)| !started.contains(&p.name.as_str()))
    {
        return Err(src.error_at(
            r.name.span(),
            format!("process[{}].after", p.name),
            "the `after` lists form a cycle: no start order exists",
        ));
    }
    let owners: Vec<(&RawProcess, &ProcessConfig)> = raw
        .iter()
        .zip(processes)
        .filter(|(_, p)| p.owns_cycle)
        .collect();
    if owners.len() > 1 {
        return Err(src.error_at(
            owners[1].0.role.span(),
            format!("process[{}].role", owners[1].1.name),
            format!(
                "a second cycle owner ({}): exactly one process owns the cycle (already {:?})",
                owners[1].1.role, owners[0].1.name
            ),
        ));
    }
    Ok(())
}
