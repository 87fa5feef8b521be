//! The bookkeeping of a periodic absolute-time wake-up (what a 1 kHz cycle owner does), apart
//! from the clock so that it is tested without one: given each tick's deadline and the time
//! the thread actually woke, the wake-up latency, the late wake-ups past fixed thresholds and
//! the ticks a late wake-up skipped. `stance-host-bench` feeds it from `clock_nanosleep`.

use serde::Serialize;
use stance_rt::LatencyStats;

/// Late-wake-up thresholds counted (µs): half a 1 kHz period, one period, and three periods
/// (can-io's rule: three cycles without a drive's reply is a drive fault, safe mode).
pub const LATE_THRESHOLDS_US: [u64; 3] = [500, 1000, 3000];

/// The wake-ups of one thread.
#[derive(Debug, Clone)]
pub struct TickCounter {
    period_ns: u64,
    next_ns: u64,
    latency: LatencyStats,
    late: [u64; LATE_THRESHOLDS_US.len()],
    skipped: u64,
    ticks: u64,
}

/// What [`TickCounter`] counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct TickCounts {
    /// Wake-ups recorded.
    pub ticks: u64,
    /// Wake-ups later than each of [`LATE_THRESHOLDS_US`].
    pub late: [u64; LATE_THRESHOLDS_US.len()],
    /// Deadlines that had passed when the thread woke for an earlier one (not slept for).
    pub skipped: u64,
}

impl TickCounter {
    /// Ticks every `period_ns` from `first_deadline_ns`.
    pub fn new(first_deadline_ns: u64, period_ns: u64) -> Self {
        Self {
            period_ns: period_ns.max(1),
            next_ns: first_deadline_ns,
            latency: LatencyStats::new(),
            late: [0; LATE_THRESHOLDS_US.len()],
            skipped: 0,
            ticks: 0,
        }
    }

    /// The deadline to sleep until next (ns).
    pub fn deadline_ns(&self) -> u64 {
        self.next_ns
    }

    /// The thread woke at `woke_ns` for the current deadline: records its latency and moves
    /// to the first deadline still ahead of `woke_ns` (a cycle owner does not replay the
    /// cycles a stall swallowed).
    pub fn woke(&mut self, woke_ns: u64) {
        let late_ns = woke_ns.saturating_sub(self.next_ns);
        self.latency.record(late_ns);
        self.ticks += 1;
        for (n, t) in self.late.iter_mut().zip(LATE_THRESHOLDS_US) {
            if late_ns > t * 1000 {
                *n += 1;
            }
        }
        self.next_ns += self.period_ns;
        if self.next_ns <= woke_ns {
            let behind = (woke_ns - self.next_ns) / self.period_ns + 1;
            self.skipped += behind;
            self.next_ns += behind * self.period_ns;
        }
    }

    /// The latencies recorded.
    pub fn latency(&self) -> &LatencyStats {
        &self.latency
    }

    /// The counts so far.
    pub fn counts(&self) -> TickCounts {
        TickCounts {
            ticks: self.ticks,
            late: self.late,
            skipped: self.skipped,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn on_time_wake_ups_count_nothing_late_and_tick_by_the_period() {
        let mut c = TickCounter::new(10 * MS, MS);
        for k in 0..5 {
            assert_eq!(c.deadline_ns(), (10 + k) * MS);
            c.woke(c.deadline_ns() + 20_000);
        }
        let n = c.counts();
        assert_eq!(n.ticks, 5);
        assert_eq!(n.late, [0, 0, 0]);
        assert_eq!(n.skipped, 0);
        assert_eq!(c.latency().summary().max_ns / 1000, 20);
    }

    #[test]
    fn a_stall_is_counted_past_each_threshold_it_exceeds_and_skips_the_ticks_it_swallowed() {
        let mut c = TickCounter::new(MS, MS);
        // 9.1 ms late (the vCPU freeze seen in the sim-can trace of 2026-12-24): later
        // than all three thresholds; deadlines 2..=10 ms had passed, the next is 11 ms.
        c.woke(MS + 9_100_000);
        assert_eq!(c.counts().late, [1, 1, 1]);
        assert_eq!(c.counts().skipped, 9);
        assert_eq!(c.deadline_ns(), 11 * MS);
        // 0.7 ms late: past half a period only; no deadline passed.
        c.woke(11 * MS + 700_000);
        assert_eq!(c.counts().late, [2, 1, 1]);
        assert_eq!(c.counts().skipped, 9);
        assert_eq!(c.deadline_ns(), 12 * MS);
        // Exactly one period late: the next deadline has just come, so it is skipped too.
        c.woke(13 * MS);
        assert_eq!(c.counts().late, [3, 1, 1]);
        assert_eq!(c.counts().skipped, 10);
        assert_eq!(c.deadline_ns(), 14 * MS);
    }

    #[test]
    fn an_early_return_counts_as_zero_latency() {
        let mut c = TickCounter::new(5 * MS, MS);
        c.woke(5 * MS - 1);
        // The histogram's floor is 1 ns.
        assert!(c.latency().summary().max_ns <= 1);
        assert_eq!(c.deadline_ns(), 6 * MS);
    }
}
