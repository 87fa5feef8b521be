//! Clocks: time as nanoseconds of CLOCK_MONOTONIC, or of a manual clock in tests.

use core::cell::Cell;

/// A source of monotonic time that can also wait until an absolute time.
pub trait Clock {
    /// Current time (ns).
    fn now_ns(&self) -> u64;
    /// Blocks until `deadline_ns` (absolute). Returns at once if it has passed.
    fn sleep_until_ns(&self, deadline_ns: u64);
}

/// CLOCK_MONOTONIC, with `clock_nanosleep(TIMER_ABSTIME)` for absolute waits.
#[derive(Debug, Clone, Copy, Default)]
pub struct MonotonicClock;

impl MonotonicClock {
    /// Current CLOCK_MONOTONIC time (ns). Free function form for code without a clock value.
    pub fn now() -> u64 {
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC always exists on Linux.
        unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
        (ts.tv_sec as u64) * 1_000_000_000 + ts.tv_nsec as u64
    }
}

impl Clock for MonotonicClock {
    fn now_ns(&self) -> u64 {
        Self::now()
    }

    fn sleep_until_ns(&self, deadline_ns: u64) {
        let ts = libc::timespec {
            tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
            tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
        };
        loop {
            // SAFETY: `ts` is a valid timespec; the remainder pointer may be null with
            // TIMER_ABSTIME.
            let rc = unsafe {
                libc::clock_nanosleep(
                    libc::CLOCK_MONOTONIC,
                    libc::TIMER_ABSTIME,
                    &ts,
                    core::ptr::null_mut(),
                )
            };
            // EINTR: a signal arrived; the deadline is absolute, so just sleep again.
            if rc != libc::EINTR {
                return;
            }
        }
    }
}

/// A clock that only moves when told to: `sleep_until_ns` jumps to the deadline, and tests
/// can add lateness with [`ManualClock::advance`]. Deterministic.
#[derive(Debug, Default)]
pub struct ManualClock {
    now: Cell<u64>,
}

impl ManualClock {
    /// A manual clock starting at `start_ns`.
    pub fn new(start_ns: u64) -> Self {
        Self {
            now: Cell::new(start_ns),
        }
    }

    /// Moves time forward by `dt_ns`.
    pub fn advance(&self, dt_ns: u64) {
        self.now.set(self.now.get().saturating_add(dt_ns));
    }

    /// Sets the time (must not go backwards; earlier values are ignored).
    pub fn set(&self, t_ns: u64) {
        if t_ns > self.now.get() {
            self.now.set(t_ns);
        }
    }
}

impl Clock for ManualClock {
    fn now_ns(&self) -> u64 {
        self.now.get()
    }

    fn sleep_until_ns(&self, deadline_ns: u64) {
        self.set(deadline_ns);
    }
}

impl<C: Clock + ?Sized> Clock for &C {
    fn now_ns(&self) -> u64 {
        (**self).now_ns()
    }
    fn sleep_until_ns(&self, deadline_ns: u64) {
        (**self).sleep_until_ns(deadline_ns)
    }
}
