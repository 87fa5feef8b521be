//! What the launcher knows about each process: its incarnations, their health, restarts.

use std::time::Instant;

use stance_config::ProcessConfig;
use stance_msgs::{Health, ProcessState};

use crate::child::Reaped;

/// One process of the set, across restarts.
#[derive(Debug)]
pub struct Managed {
    /// Its configuration.
    pub cfg: ProcessConfig,
    /// The live child's pid.
    pub pid: Option<u32>,
    /// When the live child was started.
    pub started: Option<Instant>,
    /// The last health sample of the live child.
    pub health: Option<Health>,
    /// The live child has reported a working state at least once (latched: a lockstep
    /// owner can run its whole run and report `stopping` before a starved launcher looks).
    pub reported_running: bool,
    /// The last health sample of the incarnation that ended last.
    pub last_ended_health: Option<Health>,
    /// When that sample arrived.
    pub last_beat: Option<Instant>,
    /// A stopped heartbeat has been reported (and not yet resumed).
    pub beat_lost: bool,
    /// Restarts so far.
    pub restarts: u32,
    /// How earlier incarnations ended.
    pub exits: Vec<String>,
    /// CPU time of the ended incarnations (ns).
    pub cpu_ns: u64,
    /// Wall time the incarnations lived (s).
    pub alive_s: f64,
    /// Health totals of ended incarnations, plus the live one at the end.
    pub totals: Totals,
    /// Gave up on it (no restarts left, or never restarted).
    pub given_up: bool,
}

/// Counters summed over incarnations.
#[derive(Debug, Clone, Copy, Default)]
pub struct Totals {
    /// Cycles.
    pub cycles: u64,
    /// Deadline misses.
    pub deadline_misses: u64,
    /// Rejected inputs.
    pub rejected_inputs: u64,
    /// Dropped samples.
    pub dropped_samples: u64,
    /// Safe-mode entries.
    pub safe_entries: u64,
}

impl Totals {
    fn add(&mut self, h: &Health) {
        self.cycles += h.cycles;
        self.deadline_misses += h.deadline_misses;
        self.rejected_inputs += h.rejected_inputs;
        self.dropped_samples += h.dropped_samples;
        self.safe_entries += h.safe_entries;
    }
}

impl Managed {
    /// A process not started yet.
    pub fn new(cfg: ProcessConfig) -> Self {
        Self {
            cfg,
            pid: None,
            started: None,
            health: None,
            reported_running: false,
            last_ended_health: None,
            last_beat: None,
            beat_lost: false,
            restarts: 0,
            exits: Vec::new(),
            cpu_ns: 0,
            alive_s: 0.0,
            totals: Totals::default(),
            given_up: false,
        }
    }

    /// A child was started.
    pub fn started(&mut self, pid: u32) {
        self.pid = Some(pid);
        self.started = Some(Instant::now());
        self.health = None;
        self.reported_running = false;
        self.last_beat = None;
        self.beat_lost = false;
    }

    /// Whether `reaped` is the end of the run rather than a failure: the cycle owner decides
    /// when the run is over (e.g. `sim.stop_after_s`) and ended without failure.
    pub fn finished_the_run(&self, reaped: &Reaped) -> bool {
        self.cfg.owns_cycle && !reaped.exit.is_failure()
    }

    /// The live child has reported `running` (or `degraded`, `safe`): it finished its
    /// start-up, whatever it reported since.
    pub fn has_reported_running(&self) -> bool {
        self.reported_running
    }

    /// Takes a health sample if it is the live child's.
    pub fn offer(&mut self, h: &Health, now: Instant) -> bool {
        if self.pid != Some(h.pid) {
            return false;
        }
        self.health = Some(*h);
        self.reported_running |= h.state().is_some_and(|s| {
            matches!(
                s,
                ProcessState::Running | ProcessState::Degraded | ProcessState::Safe
            )
        });
        self.last_beat = Some(now);
        if self.beat_lost {
            self.beat_lost = false;
            tracing::info!("process {:?}: heartbeat resumed", self.cfg.name);
        }
        true
    }

    /// The last health sample of the latest incarnation, live or ended.
    pub fn last_health_seen(&self) -> Option<Health> {
        self.health.or(self.last_ended_health)
    }

    /// The live child ended.
    pub fn ended(&mut self, reaped: Reaped) {
        self.cpu_ns += reaped.cpu_ns;
        if let Some(t) = self.started {
            self.alive_s += t.elapsed().as_secs_f64();
        }
        if let Some(h) = &self.health {
            self.totals.add(h);
            self.last_ended_health = Some(*h);
        }
        self.exits.push(reaped.exit.to_string());
        self.pid = None;
        self.started = None;
        self.health = None;
        self.reported_running = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> ProcessConfig {
        let text = "[run]\nname = \"t\"\n[loop]\nperiod_us = 1000\n[[process]]\nname = \"plant\"\nrole = \"bench-cycle\"\nbinary = \"/bin/sh\"\n";
        let bins = stance_config::BinarySearch { dirs: vec![] };
        stance_config::load_str(std::path::Path::new("t.toml"), text, &bins)
            .expect("a one-process file")
            .processes
            .remove(0)
    }

    fn beat(pid: u32, state: ProcessState) -> Health {
        Health {
            pid,
            state: state as u32,
            ..Health::default()
        }
    }

    /// A lockstep owner that ran its whole run while the launcher was starved: its queued
    /// samples end in `stopping`, and it has still finished its start-up (before, the
    /// launcher looked at the last sample only and called that a start-up failure).
    #[test]
    fn a_child_that_reported_running_once_has_started_whatever_it_reports_since() {
        let mut m = Managed::new(cfg());
        m.started(42);
        let now = Instant::now();
        assert!(m.offer(&beat(42, ProcessState::Starting), now));
        assert!(!m.has_reported_running());
        assert!(m.offer(&beat(42, ProcessState::Running), now));
        assert!(m.offer(&beat(42, ProcessState::Stopping), now));
        assert!(m.has_reported_running());
        // Another pid's sample is not this child's; a restart starts over.
        assert!(!m.offer(&beat(7, ProcessState::Running), now));
        m.started(43);
        assert!(!m.has_reported_running());
        assert!(m.offer(&beat(43, ProcessState::Safe), now));
        assert!(m.has_reported_running());
    }
}
