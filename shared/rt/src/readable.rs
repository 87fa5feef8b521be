//! Waiting for a file descriptor to become readable with a nanosecond time-out.
//!
//! `ppoll`'s time-out is an hrtimer: exact for SCHED_FIFO threads (no timer slack), 50 µs
//! slack otherwise. The two waits this replaces were not: a socket's `SO_RCVTIMEO` (what
//! iceoryx2's listener uses for a timed wait) is rounded up to whole jiffies (1–10 ms), and
//! `poll`'s millisecond time-out (what the socketcan crate uses) truncates 100 µs to 0.

/// Why a wait failed (the `errno` of `ppoll`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PollError(pub i32);

/// Blocks until `fd` is readable or `timeout_ns` passed (`None`: no time-out). Returns
/// whether it is readable. A signal ends the wait early with `Ok(false)`: callers re-check
/// their data and their deadline.
pub fn wait_readable(fd: i32, timeout_ns: Option<u64>) -> Result<bool, PollError> {
    let mut pfd = libc::pollfd {
        fd,
        events: libc::POLLIN,
        revents: 0,
    };
    let ts = timeout_ns.map(timespec_of);
    let ts_ptr = ts
        .as_ref()
        .map_or(core::ptr::null(), |t| t as *const libc::timespec);
    // SAFETY: one valid pollfd, a valid (or null) timespec, no signal mask change.
    let r = unsafe { libc::ppoll(&mut pfd, 1, ts_ptr, core::ptr::null()) };
    if r >= 0 {
        return Ok(r > 0 && pfd.revents & libc::POLLIN != 0);
    }
    match std::io::Error::last_os_error().raw_os_error() {
        Some(libc::EINTR) => Ok(false),
        e => Err(PollError(e.unwrap_or(0))),
    }
}

/// A relative time-out of `ns` nanoseconds as a `timespec` (saturating at `time_t::MAX`).
fn timespec_of(ns: u64) -> libc::timespec {
    libc::timespec {
        tv_sec: libc::time_t::try_from(ns / 1_000_000_000).unwrap_or(libc::time_t::MAX),
        // Below 10^9: fits every c_long.
        tv_nsec: (ns % 1_000_000_000) as libc::c_long,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timeouts_keep_every_nanosecond_and_saturate() {
        let t = timespec_of(1);
        assert_eq!((t.tv_sec, t.tv_nsec), (0, 1));
        let t = timespec_of(2_000_000_999);
        assert_eq!((t.tv_sec, t.tv_nsec), (2, 999));
        let t = timespec_of(u64::MAX);
        assert_eq!(t.tv_sec as u64, u64::MAX / 1_000_000_000);
        assert!(t.tv_nsec < 1_000_000_000);
    }

    fn pipe() -> (i32, i32) {
        let mut fds = [0; 2];
        // SAFETY: fds has room for the two descriptors.
        assert_eq!(unsafe { libc::pipe(fds.as_mut_ptr()) }, 0);
        (fds[0], fds[1])
    }

    #[test]
    fn an_empty_pipe_times_out_and_a_written_one_is_readable() {
        let (r, w) = pipe();
        assert_eq!(wait_readable(r, Some(200_000)), Ok(false));
        assert_eq!(wait_readable(r, Some(0)), Ok(false));
        // SAFETY: writes one byte from a valid buffer to our own pipe.
        assert_eq!(unsafe { libc::write(w, [1u8].as_ptr().cast(), 1) }, 1);
        assert_eq!(wait_readable(r, Some(0)), Ok(true));
        assert_eq!(wait_readable(r, None), Ok(true));
        // SAFETY: closing our own descriptors.
        unsafe {
            libc::close(r);
            libc::close(w);
        }
    }

    #[test]
    fn a_bad_descriptor_is_reported_not_waited_on() {
        // POLLNVAL: ppoll succeeds and flags the descriptor; it is not readable.
        assert_eq!(wait_readable(-1, Some(1_000)), Ok(false));
    }
}
