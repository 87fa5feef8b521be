//! SCHED_FIFO for one thread of a process that is not itself in the loop (the launcher's
//! supervisor), for as long as a guard lives, without handing it to the processes and
//! threads it starts.
//!
//! [`crate::RtSettings`] sets a whole process up for the loop; this is the narrower tool a
//! supervisor needs. Beside a real-time load that fills every CPU, an ordinary thread runs
//! only in the kernel's fair-server slices (50 ms in each second), so a supervisor on the
//! normal scheduler notices exits and lost heartbeats up to a second late.

use std::marker::PhantomData;

use crate::RtError;
use crate::settings::{set_fifo, set_scheduler};

/// The calling thread runs at SCHED_FIFO until this is dropped, then returns to the policy
/// and priority it had. `SCHED_RESET_ON_FORK` is set with it, so every process and thread
/// started meanwhile begins on the normal scheduler and chooses its own priority. The flag
/// stays set after the drop: the kernel lets only a privileged thread clear it, and it only
/// keeps what the thread starts from inheriting a priority.
///
/// Not `Send`: the policy belongs to the thread that set it, and only that thread may put
/// it back.
#[derive(Debug)]
#[must_use = "the thread returns to its scheduler when the guard is dropped"]
pub struct ThreadFifo {
    priority: u8,
    before: (i32, i32),
    _this_thread: PhantomData<*const ()>,
}

impl ThreadFifo {
    /// Raises the calling thread to SCHED_FIFO `priority` (1..=99).
    pub fn raise(priority: u8) -> Result<Self, RtError> {
        let before = this_thread();
        set_fifo(priority, libc::SCHED_RESET_ON_FORK)?;
        Ok(Self {
            priority,
            before,
            _this_thread: PhantomData,
        })
    }

    /// The priority the thread runs at.
    pub fn priority(&self) -> u8 {
        self.priority
    }
}

impl Drop for ThreadFifo {
    fn drop(&mut self) {
        let (policy, priority) = self.before;
        if let Err(e) = set_scheduler(policy | libc::SCHED_RESET_ON_FORK, priority) {
            tracing::warn!(
                "cannot return this thread from SCHED_FIFO {} to its scheduler: {e}",
                self.priority
            );
        }
    }
}

/// The calling thread's policy (without its flags) and priority.
fn this_thread() -> (i32, i32) {
    let mut param = libc::sched_param { sched_priority: 0 };
    // SAFETY: pid 0 is the calling thread; `param` is writable.
    let policy = unsafe { libc::sched_getscheduler(0) };
    // SAFETY: as above.
    if unsafe { libc::sched_getparam(0, &mut param) } != 0 {
        param.sched_priority = 0;
    }
    (
        policy.max(0) & !libc::SCHED_RESET_ON_FORK,
        param.sched_priority,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The calling thread's policy with its flags, and its priority.
    fn with_flags() -> (i32, i32) {
        // SAFETY: pid 0 is the calling thread.
        let policy = unsafe { libc::sched_getscheduler(0) };
        (policy, this_thread().1)
    }

    #[test]
    fn out_of_range_priorities_are_refused_before_the_kernel_is_asked() {
        for p in [0, 100] {
            assert!(matches!(
                ThreadFifo::raise(p),
                Err(RtError::PriorityRange(q)) if q == p
            ));
        }
    }

    #[test]
    fn the_thread_is_fifo_while_the_guard_lives_and_what_it_starts_is_not() {
        // Its own thread: the test harness's threads keep their policy whatever happens.
        std::thread::spawn(|| {
            let before = this_thread();
            assert_eq!(before, (libc::SCHED_OTHER, 0));
            let guard = match ThreadFifo::raise(3) {
                Ok(g) => g,
                // Not root here: nothing more to see (CI and the prosthesis computer are).
                Err(RtError::Priority { .. }) => return,
                Err(e) => panic!("{e}"),
            };
            assert_eq!(guard.priority(), 3);
            assert_eq!(
                with_flags(),
                (libc::SCHED_FIFO | libc::SCHED_RESET_ON_FORK, 3)
            );
            let started = std::thread::spawn(with_flags).join().unwrap();
            assert_eq!(
                started,
                (libc::SCHED_OTHER, 0),
                "a new thread inherited FIFO"
            );
            drop(guard);
            assert_eq!(
                with_flags(),
                (libc::SCHED_OTHER | libc::SCHED_RESET_ON_FORK, 0)
            );
        })
        .join()
        .unwrap();
    }
}
