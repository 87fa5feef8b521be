//! Test support shared by stance's crates (a dev-dependency only).
//!
//! [`CountingAllocator`] is the proof of the no-allocation rule: a test binary installs it as
//! its global allocator, and [`allocations_in`] counts the allocations (including zeroed
//! allocations and reallocations) that the *current thread* makes while a closure runs.
//! Other threads (the test harness) are not counted.
//!
//! ```ignore
//! #[global_allocator]
//! static GLOBAL: stance_testkit::CountingAllocator = stance_testkit::CountingAllocator;
//!
//! assert_eq!(stance_testkit::allocations_in(|| per_cycle_step()), 0);
//! ```

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    // `None`: not counting on this thread.
    static COUNT: Cell<Option<u64>> = const { Cell::new(None) };
}

/// A global allocator that forwards to the system allocator and counts, per thread, while
/// [`allocations_in`] runs.
#[derive(Debug, Clone, Copy, Default)]
pub struct CountingAllocator;

fn bump() {
    // try_with: the thread-local may already be gone while a thread is torn down.
    let _ = COUNT.try_with(|c| {
        if let Some(n) = c.get() {
            c.set(Some(n + 1));
        }
    });
}

// SAFETY: forwards every call to the system allocator unchanged; the counter is a
// thread-local `Cell`, which never allocates.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        bump();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        bump();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        bump();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Allocations the current thread makes while `f` runs. Only meaningful in a test binary
/// whose global allocator is [`CountingAllocator`] (otherwise it returns 0).
pub fn allocations_in(f: impl FnOnce()) -> u64 {
    COUNT.with(|c| c.set(Some(0)));
    f();
    COUNT.with(|c| c.take()).unwrap_or(0)
}

/// A shipped run configuration's text made loadable without the built binaries: every
/// `binary = …` line points at `stand_in` (e.g. `/bin/true`), `[record]`'s
/// `enabled = true` becomes false and `[bridge]`'s `foxglove = …` becomes "off" (the logger
/// and the bridge they add are looked up by name).
pub fn with_stand_in_binaries(text: &str, stand_in: &str) -> String {
    text.lines()
        .map(|l| {
            if l.starts_with("binary = ") {
                format!("binary = {stand_in:?}")
            } else if l.starts_with("enabled = true") {
                "enabled = false".to_string()
            } else if l.starts_with("foxglove = ") {
                "foxglove = \"off\"".to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}
