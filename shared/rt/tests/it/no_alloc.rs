//! The periodic loop and the statistics allocate nothing after construction.

use stance_testkit::allocations_in;

#[test]
fn periodic_loop_and_stats_do_not_allocate() {
    let clock = stance_rt::ManualClock::new(0);
    let mut lp = stance_rt::PeriodicLoop::new(&clock, 1_000_000);
    let mut stats = stance_rt::LatencyStats::new();
    lp.wait_next(); // warm-up
    let n = allocations_in(|| {
        for i in 0..10_000u64 {
            let t = lp.wait_next();
            stats.record(t.wake_latency_ns() + i);
            if i % 1000 == 0 {
                clock.advance(5_000_000); // an overrun now and then
                core::hint::black_box(stats.summary());
            }
        }
    });
    assert_eq!(n, 0, "the loop allocated {n} times after warm-up");
    // The counter works: an allocation in the measured section is seen.
    assert!(allocations_in(|| drop(core::hint::black_box(vec![1u8; 16]))) >= 1);
}

#[test]
fn real_clock_loop_does_not_allocate() {
    let mut lp = stance_rt::PeriodicLoop::new(stance_rt::MonotonicClock, 100_000);
    lp.wait_next();
    let n = allocations_in(|| {
        for _ in 0..200 {
            core::hint::black_box(lp.wait_next());
        }
    });
    assert_eq!(n, 0);
}
