//! The health heartbeat of one process.

use stance_ipc::{Ipc, IpcError, Publisher};
use stance_msgs::{Header, Health, HealthDetail, ProcessState, Role};
use stance_rt::{LatencyStats, MonotonicClock};

/// Heartbeats at most this often when nothing changes (ns).
const BEAT_INTERVAL_NS: u64 = 10_000_000;

/// A cycle owner's counters after one cycle, as its health sample carries them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CycleCounts {
    /// Cycles whose input did not come in time.
    pub deadline_misses: u64,
    /// Inputs refused (malformed, implausible, forged).
    pub rejected_inputs: u64,
    /// Samples or frames lost (not received, or not taken by a full queue).
    pub dropped_samples: u64,
    /// Entries into the safe command.
    pub safe_entries: u64,
}

/// Publishes this process's [`Health`].
#[derive(Debug)]
pub struct HealthReporter {
    publisher: Publisher<Health>,
    health: Health,
    last_beat_ns: u64,
}

impl HealthReporter {
    /// A reporter for `role`, starting in `starting`.
    pub fn new(ipc: &Ipc, role: Role, instance: u32) -> Result<Self, IpcError> {
        let publisher = ipc.publisher::<Health>()?;
        let mut health = Health {
            pid: std::process::id(),
            ..Health::default()
        };
        health.header = Header::new(0, 0, role);
        health.header.instance = instance;
        health.state = ProcessState::Starting.to_raw();
        Ok(Self {
            publisher,
            health,
            last_beat_ns: 0,
        })
    }

    /// The sample as it stands (to update counters in place).
    pub fn health_mut(&mut self) -> &mut Health {
        &mut self.health
    }

    /// Copies a cycle owner's counters after cycle `k` (0-based) into the sample. The caller
    /// publishes.
    pub fn set_cycle(&mut self, k: u64, counts: CycleCounts) {
        let h = &mut self.health;
        h.header.seq = k;
        h.cycles = k + 1;
        h.deadline_misses = counts.deadline_misses;
        h.rejected_inputs = counts.rejected_inputs;
        h.dropped_samples = counts.dropped_samples;
        h.safe_entries = counts.safe_entries;
    }

    /// The current state.
    pub fn state(&self) -> ProcessState {
        self.health.state().unwrap_or(ProcessState::Failed)
    }

    /// Sets state and detail and publishes at once if either changed.
    pub fn set_state(&mut self, state: ProcessState, detail: HealthDetail) {
        let changed = self.health.state != state.to_raw() || self.health.detail != detail.to_raw();
        self.health.state = state.to_raw();
        self.health.detail = detail.to_raw();
        if changed {
            self.publish(MonotonicClock::now());
        }
    }

    /// Copies the percentiles of `stats` into the sample (allocation-free).
    pub fn set_latency(&mut self, last_ns: u64, stats: &LatencyStats) {
        let s = stats.summary();
        self.health.last_latency_ns = last_ns;
        self.health.latency_p50_ns = s.p50_ns;
        self.health.latency_p99_ns = s.p99_ns;
        self.health.latency_p999_ns = s.p999_ns;
        self.health.latency_max_ns = s.max_ns;
    }

    /// Publishes now. A failed publication is counted by the publisher, never fatal.
    pub fn publish(&mut self, now_ns: u64) {
        self.health.header.publish_ns = now_ns;
        self.health.header.origin_ns = now_ns;
        let _ = self.publisher.publish(&self.health);
        self.last_beat_ns = now_ns;
    }

    /// Publishes if the last heartbeat is older than the beat interval.
    pub fn beat_if_due(&mut self, now_ns: u64) -> bool {
        if now_ns.saturating_sub(self.last_beat_ns) >= BEAT_INTERVAL_NS {
            self.publish(now_ns);
            true
        } else {
            false
        }
    }
}
