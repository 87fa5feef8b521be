//! Who has the machine. The integration tests are one binary (issue 15), and the harness runs
//! its tests two at a time: a lockstep walk runs its chain as fast as the CPUs allow, so a
//! real-time walk next to it misses its bounds (the logger fell more than 1 s behind in CI).
//! When the tests were one binary per file, cargo ran the files one after another and a
//! real-time test only ever shared the machine with the tests of its own file.
//!
//! So every test that starts processes says how it uses the machine: [`shared`] (lockstep
//! walks, command-line tools, launcher stand-ins) or [`alone`] (a walk on the wall clock whose
//! assertions count cycles or seconds). [`crate::bin`] refuses a test thread that holds
//! neither, so a new test cannot forget.

use std::cell::Cell;
use std::sync::{RwLock, RwLockReadGuard, RwLockWriteGuard};

static MACHINE: RwLock<()> = RwLock::new(());

thread_local! {
    static HELD: Cell<u32> = const { Cell::new(0) };
}

/// The machine, held by a test until it is dropped.
#[must_use = "the machine is released when the guard is dropped"]
pub struct Machine {
    _guard: Held,
}

enum Held {
    // Only held: releasing it on drop is the point.
    Shared(#[allow(dead_code)] RwLockReadGuard<'static, ()>),
    Alone(#[allow(dead_code)] RwLockWriteGuard<'static, ()>),
}

impl Drop for Machine {
    fn drop(&mut self) {
        HELD.with(|h| h.set(h.get().saturating_sub(1)));
    }
}

fn held(guard: Held) -> Machine {
    HELD.with(|h| h.set(h.get() + 1));
    Machine { _guard: guard }
}

/// The machine shared with the other tests that share it. A poisoned lock (a test that
/// panicked holding it) is still a lock: the panic is that test's failure, not this one's.
pub fn shared() -> Machine {
    held(Held::Shared(
        MACHINE.read().unwrap_or_else(|e| e.into_inner()),
    ))
}

/// The machine to this test alone: waits until no other test holds it. std's `RwLock` lets no
/// new reader in while a writer waits, so this does not wait for ever.
pub fn alone() -> Machine {
    held(Held::Alone(
        MACHINE.write().unwrap_or_else(|e| e.into_inner()),
    ))
}

/// Whether this thread holds the machine (shared or alone).
pub fn is_held() -> bool {
    HELD.with(|h| h.get() > 0)
}
