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

/// The calling thread runs at SCHED_FIFO until this is dropped (back to SCHED_OTHER, nice
/// unchanged). `SCHED_RESET_ON_FORK` is set with it, so every process and thread started
/// meanwhile begins on the normal scheduler and chooses its own priority.
///
/// Not `Send`: the policy belongs to the thread that set it, and only that thread may put
/// it back.
#[derive(Debug)]
#[must_use = "the thread returns to the normal scheduler when the guard is dropped"]
pub struct ThreadFifo {
    priority: u8,
    _this_thread: PhantomData<*const ()>,
}

impl ThreadFifo {
    /// Raises the calling thread to SCHED_FIFO `priority` (1..=99).
    pub fn raise(priority: u8) -> Result<Self, RtError> {
        if !(1..=99).contains(&priority) {
            return Err(RtError::PriorityRange(priority));
        }
        set_policy(
            libc::SCHED_FIFO | libc::SCHED_RESET_ON_FORK,
            i32::from(priority),
        )
        .map_err(|source| RtError::Priority { priority, source })?;
        Ok(Self {
            priority,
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
        // Lowering one's own policy needs no privilege and cannot fail for a live thread.
        let _ = set_policy(libc::SCHED_OTHER, 0);
    }
}

fn set_policy(policy: i32, priority: i32) -> std::io::Result<()> {
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: pid 0 is the calling thread (Linux schedules threads); `param` is a valid
    // sched_param.
    if unsafe { libc::sched_setscheduler(0, policy, &param) } != 0 {
        return Err(std::io::Error::last_os_error());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// (policy with its flags, priority) of the calling thread.
    fn this_thread() -> (i32, i32) {
        let mut param = libc::sched_param { sched_priority: -1 };
        // SAFETY: pid 0 is the calling thread; `param` is writable.
        let policy = unsafe { libc::sched_getscheduler(0) };
        // SAFETY: as above.
        assert_eq!(unsafe { libc::sched_getparam(0, &mut param) }, 0);
        (policy, param.sched_priority)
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
            assert_eq!(before.0, libc::SCHED_OTHER);
            let guard = match ThreadFifo::raise(3) {
                Ok(g) => g,
                // Not root here: nothing more to see (CI and the prosthesis computer are).
                Err(RtError::Priority { .. }) => return,
                Err(e) => panic!("{e}"),
            };
            assert_eq!(guard.priority(), 3);
            assert_eq!(
                this_thread(),
                (libc::SCHED_FIFO | libc::SCHED_RESET_ON_FORK, 3)
            );
            let started = std::thread::spawn(this_thread).join().unwrap();
            assert_eq!(
                started,
                (libc::SCHED_OTHER, 0),
                "a new thread inherited FIFO"
            );
            drop(guard);
            assert_eq!(this_thread(), before);
        })
        .join()
        .unwrap();
    }
}
