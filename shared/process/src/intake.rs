//! The cycle owner's side of the command stream, shared by every cycle owner (the bench
//! cycle, `sim-plant`, `can-io`): wait for the command of cycle k until the deadline and
//! record the end-to-end latency or count a miss ([`CommandWait`]); decide through the
//! [`CommandGate`] ([`CommandIntake`], where the owner has no safety authority of its own);
//! copy the counters into the health sample. Allocation-free after construction.

use stance_config::LoopConfig;
use stance_ipc::{Ipc, IpcError, Subscriber, WaitStrategy};
use stance_msgs::Command;
use stance_rt::{CommandGate, GateDecision, LatencyStats, MonotonicClock};

use crate::HealthReporter;

/// Percentiles are recomputed every this many cycles (the HDR query walks the histogram).
const SUMMARY_EVERY: u64 = 256;

/// The wait for the command of cycle k and its end-to-end latency, without a gate: what
/// every cycle owner needs. `sim-plant` and the bench cycle put the [`CommandGate`] after it
/// ([`CommandIntake`]); can-io puts its own safety authority after it.
#[derive(Debug)]
pub struct CommandWait {
    commands: Subscriber<Command>,
    e2e: LatencyStats,
    misses: u64,
    last_latency_ns: u64,
}

impl CommandWait {
    /// Subscribes to `command`.
    pub fn new(ipc: &Ipc, strategy: WaitStrategy) -> Result<Self, IpcError> {
        Ok(Self {
            commands: ipc.subscriber::<Command>(4, strategy)?,
            e2e: LatencyStats::new(),
            misses: 0,
            last_latency_ns: 0,
        })
    }

    /// Waits for the command with `seq == k` until `deadline_ns` (none is awaited when the
    /// cycle's sensors could not be published), records command taken − `t_k` or counts a
    /// miss. Commands for other cycles are discarded.
    pub fn wait(&mut self, k: u64, t_k: u64, deadline_ns: u64, published: bool) -> Option<Command> {
        let cmd = if published {
            self.commands
                .wait_until(deadline_ns, |c| c.header.seq == k)
                .ok()
                .flatten()
        } else {
            None
        };
        match cmd {
            Some(_) => {
                self.last_latency_ns = MonotonicClock::now().saturating_sub(t_k);
                self.e2e.record(self.last_latency_ns);
            }
            None => self.misses += 1,
        }
        cmd
    }

    /// Cycles without their command so far.
    pub fn misses(&self) -> u64 {
        self.misses
    }

    /// End-to-end latency statistics.
    pub fn e2e(&self) -> &LatencyStats {
        &self.e2e
    }

    /// Commands for other cycles discarded, and sequence gaps seen, so far.
    pub fn discarded_and_gaps(&self) -> (u64, u64) {
        let s = self.commands.stats();
        (s.discarded, s.seq_gaps)
    }

    /// The latency into the health sample after `cycles` cycles: the percentiles every few
    /// hundred cycles, the last latency every cycle. The caller publishes.
    pub fn fill_latency(&self, health: &mut HealthReporter, cycles: u64) {
        if cycles.is_multiple_of(SUMMARY_EVERY) {
            health.set_latency(self.last_latency_ns, &self.e2e);
        } else {
            health.health_mut().last_latency_ns = self.last_latency_ns;
        }
    }

    /// Final percentiles into the health sample, before the last heartbeat.
    pub fn finish(&self, health: &mut HealthReporter) {
        health.set_latency(self.last_latency_ns, &self.e2e);
    }
}

/// Commands in, decisions out: the [`CommandWait`] and the hold-then-safe [`CommandGate`],
/// with the statistics the launcher's summary reads.
#[derive(Debug)]
pub struct CommandIntake {
    wait: CommandWait,
    gate: CommandGate<Command>,
}

impl CommandIntake {
    /// Subscribes to `command` and sets the miss policy from `[loop]`.
    pub fn new(ipc: &Ipc, strategy: WaitStrategy, loop_: &LoopConfig) -> Result<Self, IpcError> {
        Ok(Self {
            wait: CommandWait::new(ipc, strategy)?,
            gate: CommandGate::new(loop_.hold_cycles, loop_.rearm_cycles),
        })
    }

    /// [`CommandWait::wait`], then the gate's decision.
    pub fn take(
        &mut self,
        k: u64,
        t_k: u64,
        deadline_ns: u64,
        published: bool,
    ) -> GateDecision<Command> {
        let cmd = self.wait.wait(k, t_k, deadline_ns, published);
        self.gate.on_cycle(cmd)
    }

    /// Whether the gate is in safe mode.
    pub fn is_safe(&self) -> bool {
        self.gate.is_safe()
    }

    /// Deadline misses so far.
    pub fn misses(&self) -> u64 {
        self.wait.misses()
    }

    /// End-to-end latency statistics.
    pub fn e2e(&self) -> &LatencyStats {
        self.wait.e2e()
    }

    /// Copies cycle `k`'s counters into the health sample (percentiles every few hundred
    /// cycles, the last latency every cycle). The caller publishes.
    pub fn fill_health(&self, health: &mut HealthReporter, k: u64, cycles: u64) {
        let (discarded, gaps) = self.wait.discarded_and_gaps();
        let h = health.health_mut();
        h.header.seq = k;
        h.cycles = cycles;
        h.deadline_misses = self.wait.misses();
        h.safe_entries = self.gate.safe_entries();
        h.dropped_samples = gaps;
        h.rejected_inputs = discarded;
        self.wait.fill_latency(health, cycles);
    }

    /// Final percentiles into the health sample, before the last heartbeat.
    pub fn finish(&self, health: &mut HealthReporter) {
        self.wait.finish(health);
    }
}
