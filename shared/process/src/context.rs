//! Start-up of a process: everything before its loop.

use anyhow::{Context, bail};
use stance_config::{BinarySearch, ProcessConfig, RunConfig, Wait};
use stance_ipc::{Ipc, RunId, WaitStrategy};
use stance_msgs::{HealthDetail, ProcessState, Role};
use stance_rt::{RtGuard, RtSettings, TerminationFlag};

use crate::{HealthReporter, ProcessArgs, init_logging};

/// What a started process has: its configuration, transport, health reporter and the
/// termination flag.
#[derive(Debug)]
pub struct ProcessContext {
    /// The whole run configuration.
    pub run: RunConfig,
    /// This process's entry.
    pub me: ProcessConfig,
    /// The transport.
    pub ipc: Ipc,
    /// The heartbeat.
    pub health: HealthReporter,
    /// Raised by SIGINT / SIGTERM.
    pub term: TerminationFlag,
    rt: Option<RtGuard>,
}

/// The transport's wait strategy for a configured wait, in a loop of `period_ns`.
pub fn wait_strategy(wait: Wait, period_ns: u64) -> WaitStrategy {
    match wait {
        Wait::Event => WaitStrategy::Event,
        Wait::Spin => WaitStrategy::Spin,
        Wait::Hybrid { spin_ns } => WaitStrategy::Hybrid { spin_ns },
        Wait::Scheduled { margin_ns, spin_ns } => WaitStrategy::Scheduled {
            period_ns,
            margin_ns,
            spin_ns,
        },
    }
}

impl ProcessContext {
    /// Starts a process of `role`: logging, signals, configuration, transport, health
    /// (`starting`). Real-time settings come separately ([`ProcessContext::apply_rt`]) so the
    /// process can finish allocating first.
    pub fn start(args: &ProcessArgs, role: Role) -> anyhow::Result<Self> {
        init_logging(&args.name);
        let term =
            stance_rt::install_termination_flag().context("installing SIGINT/SIGTERM handlers")?;
        let run = stance_config::load_with_overrides(
            &args.config,
            &BinarySearch::from_environment(),
            &args.overrides()?,
        )?;
        let Some(me) = run.process(&args.name).cloned() else {
            bail!(
                "{}: no [[process]] named {:?}",
                args.config.display(),
                args.name
            );
        };
        if me.role != role {
            bail!(
                "process {:?} is configured as {}, but this binary is a {}",
                me.name,
                me.role,
                role
            );
        }
        let run_id = RunId::new(&args.run_id)?;
        let ipc = Ipc::open(&run_id, &me.name)?;
        let health = HealthReporter::new(&ipc, role, 0)?;
        let mut ctx = Self {
            run,
            me,
            ipc,
            health,
            term,
            rt: None,
        };
        ctx.health
            .set_state(ProcessState::Starting, HealthDetail::None);
        Ok(ctx)
    }

    /// The configured wait strategy.
    pub fn wait_strategy(&self) -> WaitStrategy {
        wait_strategy(self.me.wait, self.run.loop_.period_ns)
    }

    /// Applies the configured real-time settings (priority, CPU, mlockall, DMA latency).
    /// Settings that cannot be applied are warned about once, unless required.
    pub fn apply_rt(&mut self) -> anyhow::Result<()> {
        let settings = RtSettings {
            priority: self.me.priority,
            cpu: self.me.cpu,
            lock_memory: self.me.lock_memory,
            dma_latency: self.me.dma_latency,
            spinning: self.me.wait.spins(),
            required: self.me.rt_required,
        };
        let guard = settings
            .apply()
            .with_context(|| {
                format!(
                    "{}: [[process]] {:?}: real-time settings (priority, cpu; [rt] lock_memory, dma_latency, required)",
                    self.run.path.display(),
                    self.me.name
                )
            })?;
        if !guard.applied.is_empty() {
            tracing::info!(
                "{}: real-time settings applied: {}",
                self.me.name,
                guard.applied.join(", ")
            );
        }
        self.rt = Some(guard);
        Ok(())
    }

    /// Reports `running`.
    pub fn running(&mut self, detail: HealthDetail) {
        self.health.set_state(ProcessState::Running, detail);
        tracing::info!("{}: running", self.me.name);
    }

    /// Reports `stopping`.
    pub fn stopping(&mut self) {
        self.health
            .set_state(ProcessState::Stopping, HealthDetail::None);
        tracing::info!("{}: stopping", self.me.name);
    }
}
