//! The periodic loop and the statistics allocate nothing after construction.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

// SAFETY: forwards to the system allocator; the counters are thread-local `Cell`s, which do
// not allocate.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_in(f: impl FnOnce()) -> u64 {
    COUNT.with(|c| c.set(0));
    COUNTING.with(|c| c.set(true));
    f();
    COUNTING.with(|c| c.set(false));
    COUNT.with(Cell::get)
}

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
