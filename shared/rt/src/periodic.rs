//! The absolute-deadline periodic loop.
//!
//! Release times are `start + k·period`, computed from the start, never from the last wake-up,
//! so that lateness never accumulates as drift. A cycle whose work ran past the next release
//! is an overrun: releases whose whole period is already past are skipped and counted (the
//! loop never runs a burst of catch-up cycles); the release whose period is under way runs at
//! once, late, and its lateness shows in the wake-up latency.

use crate::{Clock, LatencyStats};

/// One release of the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tick {
    /// Cycle number k (counts releases, including skipped ones).
    pub k: u64,
    /// Scheduled release time t_k (ns).
    pub release_ns: u64,
    /// When the loop actually woke (ns).
    pub woke_ns: u64,
    /// Releases skipped before this one because the previous cycle overran.
    pub skipped: u64,
}

impl Tick {
    /// Wake-up latency: woke − scheduled (ns).
    pub const fn wake_latency_ns(&self) -> u64 {
        self.woke_ns.saturating_sub(self.release_ns)
    }
}

/// An absolute-deadline periodic loop over a [`Clock`].
#[derive(Debug)]
pub struct PeriodicLoop<C: Clock> {
    clock: C,
    period_ns: u64,
    start_ns: u64,
    next_k: u64,
    overruns: u64,
    skipped: u64,
    wake_latency: LatencyStats,
}

impl<C: Clock> PeriodicLoop<C> {
    /// A loop whose first release is one period after now. `period_ns` must be > 0 (a zero
    /// period is raised to 1 ns rather than dividing by zero).
    pub fn new(clock: C, period_ns: u64) -> Self {
        let start_ns = clock.now_ns();
        Self::starting_at(clock, period_ns, start_ns.saturating_add(period_ns.max(1)))
    }

    /// A loop whose release 0 is at `first_release_ns`.
    pub fn starting_at(clock: C, period_ns: u64, first_release_ns: u64) -> Self {
        Self {
            clock,
            period_ns: period_ns.max(1),
            start_ns: first_release_ns,
            next_k: 0,
            overruns: 0,
            skipped: 0,
            wake_latency: LatencyStats::new(),
        }
    }

    /// The clock.
    pub fn clock(&self) -> &C {
        &self.clock
    }

    /// The period (ns).
    pub const fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// Release time of cycle `k` (ns).
    pub const fn release_of(&self, k: u64) -> u64 {
        self.start_ns
            .saturating_add(k.saturating_mul(self.period_ns))
    }

    /// Sleeps until the next release and returns it. If that release has already passed by
    /// more than a period (the last cycle overran), the missed releases are skipped and
    /// counted, and the loop waits for the next future one.
    pub fn wait_next(&mut self) -> Tick {
        let now = self.clock.now_ns();
        let mut k = self.next_k;
        let mut skipped = 0;
        let release = self.release_of(k);
        if now > release {
            // Behind schedule: how many whole releases are already in the past?
            let behind = (now - release) / self.period_ns;
            if behind > 0 {
                skipped = behind;
                k += behind;
                self.overruns += 1;
                self.skipped += behind;
            }
        }
        let release_ns = self.release_of(k);
        self.clock.sleep_until_ns(release_ns);
        let woke_ns = self.clock.now_ns();
        self.next_k = k + 1;
        let tick = Tick {
            k,
            release_ns,
            woke_ns,
            skipped,
        };
        self.wake_latency.record(tick.wake_latency_ns());
        tick
    }

    /// Cycles that overran (each may have skipped several releases).
    pub const fn overruns(&self) -> u64 {
        self.overruns
    }

    /// Releases skipped because of overruns.
    pub const fn skipped(&self) -> u64 {
        self.skipped
    }

    /// Wake-up latency statistics.
    pub fn wake_latency(&self) -> &LatencyStats {
        &self.wake_latency
    }
}
