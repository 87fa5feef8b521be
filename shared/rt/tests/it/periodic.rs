//! The periodic loop against a manual clock: releases on the absolute grid, overruns skipped
//! and counted, statistics that match the recorded values.

use stance_rt::{Clock, LatencyStats, ManualClock, PeriodicLoop};

const PERIOD: u64 = 1_000_000;

#[test]
fn releases_follow_the_absolute_grid() {
    let clock = ManualClock::new(5_000);
    let mut lp = PeriodicLoop::new(&clock, PERIOD);
    for k in 0..100u64 {
        // Work of varying length that stays inside the period must not shift later releases.
        let tick = lp.wait_next();
        assert_eq!(tick.k, k);
        assert_eq!(tick.release_ns, 5_000 + (k + 1) * PERIOD);
        assert_eq!(tick.skipped, 0);
        clock.advance((k * 7_919) % (PERIOD - 1));
    }
    assert_eq!(lp.overruns(), 0);
    assert_eq!(lp.skipped(), 0);
}

#[test]
fn an_overrun_skips_missed_releases_and_is_counted() {
    let clock = ManualClock::new(0);
    let mut lp = PeriodicLoop::starting_at(&clock, PERIOD, PERIOD);
    let t0 = lp.wait_next();
    assert_eq!(t0.release_ns, PERIOD);
    // This cycle's work takes 3.5 periods (now = 4.5 P): the periods of releases 1 and 2 are
    // wholly past and skipped; release 3's period is the current one and runs at once, late.
    clock.advance(3 * PERIOD + PERIOD / 2);
    let t = lp.wait_next();
    assert_eq!(t.skipped, 2);
    assert_eq!(t.k, 3);
    assert_eq!(t.release_ns, 4 * PERIOD);
    assert_eq!(t.wake_latency_ns(), PERIOD / 2);
    assert_eq!(lp.overruns(), 1);
    assert_eq!(lp.skipped(), 2);
    // Back on schedule afterwards.
    let t = lp.wait_next();
    assert_eq!((t.k, t.skipped, t.release_ns), (4, 0, 5 * PERIOD));
}

#[test]
fn a_late_cycle_inside_one_period_is_not_an_overrun() {
    let clock = ManualClock::new(0);
    let mut lp = PeriodicLoop::starting_at(&clock, PERIOD, PERIOD);
    lp.wait_next();
    // Finish 0.6 periods after the next release was due: that release is late, not skipped.
    clock.advance(PERIOD + 600_000);
    let t = lp.wait_next();
    assert_eq!((t.k, t.skipped), (1, 0));
    assert_eq!(t.wake_latency_ns(), 600_000);
    assert_eq!(lp.overruns(), 0);
}

#[test]
fn wake_latency_statistics_match_the_injected_lateness() {
    // A clock that wakes 10 µs late on every sleep, plus 1 ms on every 100th.
    struct LateClock {
        inner: ManualClock,
        n: std::cell::Cell<u64>,
    }
    impl Clock for LateClock {
        fn now_ns(&self) -> u64 {
            self.inner.now_ns()
        }
        fn sleep_until_ns(&self, deadline: u64) {
            let n = self.n.get() + 1;
            self.n.set(n);
            let extra = if n.is_multiple_of(100) {
                1_000_000
            } else {
                10_000
            };
            self.inner.set(deadline + extra);
        }
    }
    let clock = LateClock {
        inner: ManualClock::new(0),
        n: 0.into(),
    };
    let mut lp = PeriodicLoop::starting_at(&clock, 2 * PERIOD, 2 * PERIOD);
    for _ in 0..1000 {
        lp.wait_next();
    }
    let s = lp.wake_latency().summary();
    assert_eq!(s.count, 1000);
    // HDR histogram with 3 significant digits: within 0.1 %.
    assert!((s.p50_ns as f64 - 10_000.0).abs() <= 10.0, "{s:?}");
    assert!((s.max_ns as f64 - 1_000_000.0).abs() <= 1_000.0, "{s:?}");
    assert!((s.p999_ns as f64 - 1_000_000.0).abs() <= 1_000.0, "{s:?}");
    assert!((s.p99_ns as f64 - 10_000.0).abs() <= 10.0, "{s:?}");
}

#[test]
fn latency_stats_percentiles_of_a_known_distribution() {
    let mut stats = LatencyStats::new();
    for v in 1..=10_000u64 {
        stats.record(v * 100);
    }
    let s = stats.summary();
    assert_eq!(s.count, 10_000);
    assert_eq!(s.min_ns, 100);
    let close = |got: u64, want: f64| (got as f64 - want).abs() / want < 2e-3;
    assert!(close(s.p50_ns, 500_000.0), "{s:?}");
    assert!(close(s.p99_ns, 990_000.0), "{s:?}");
    assert!(close(s.p999_ns, 999_000.0), "{s:?}");
    assert!(close(s.max_ns, 1_000_000.0), "{s:?}");
    stats.record(u64::MAX);
    assert_eq!(stats.clamped(), 1);
}

#[test]
fn monotonic_clock_sleeps_until_an_absolute_time() {
    let clock = stance_rt::MonotonicClock;
    let t0 = clock.now_ns();
    let deadline = t0 + 2_000_000;
    clock.sleep_until_ns(deadline);
    assert!(clock.now_ns() >= deadline);
    // A deadline in the past returns at once (no assertion on how fast: no timing tests).
    clock.sleep_until_ns(t0);
}
