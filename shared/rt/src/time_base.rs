//! The run's one time base: CLOCK_MONOTONIC stamps (every sample header) mapped to Unix
//! epoch nanoseconds by one offset, CLOCK_REALTIME − CLOCK_MONOTONIC, measured once per run
//! by the launcher and handed to its processes in [`TIME_BASE_ENV`]. The recordings (MCAP
//! log and publish times, the candump frame log) add it, so their times read as dates and
//! two files of one run line up exactly; the samples themselves stay monotonic.

use crate::MonotonicClock;

/// The environment variable that carries the run's offset (decimal ns) to its processes.
pub const TIME_BASE_ENV: &str = "STANCE_TIME_BASE_NS";

/// CLOCK_REALTIME − CLOCK_MONOTONIC now (ns): add it to a monotonic stamp to get Unix epoch
/// ns. Read from the two clocks back to back (the wall clock read between two monotonic
/// reads, their midpoint taken), so the mapping is good to a microsecond or so.
pub fn measure_unix_offset_ns() -> i64 {
    let mut wall = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    let a = MonotonicClock::now();
    // SAFETY: `wall` is a valid, writable timespec; CLOCK_REALTIME always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_REALTIME, &mut wall) };
    let b = MonotonicClock::now();
    let wall_ns = wall.tv_sec as i128 * 1_000_000_000 + wall.tv_nsec as i128;
    let mono = (a as i128 + b as i128) / 2;
    (wall_ns - mono).clamp(i64::MIN as i128, i64::MAX as i128) as i64
}

/// Where a process's offset came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimeBaseSource {
    /// The launcher's, one for the whole run.
    Run,
    /// Measured by the process itself (started by hand, or the variable was unusable).
    Own,
}

impl TimeBaseSource {
    /// `run` or `own`, for the recordings' metadata.
    pub fn name(self) -> &'static str {
        match self {
            Self::Run => "run",
            Self::Own => "own",
        }
    }
}

/// The offset of `value` (the variable's text), or the process's own measurement when it is
/// absent or not a number.
pub fn offset_from(value: Option<&str>) -> (i64, TimeBaseSource) {
    match value.and_then(|v| v.trim().parse::<i64>().ok()) {
        Some(ns) => (ns, TimeBaseSource::Run),
        None => (measure_unix_offset_ns(), TimeBaseSource::Own),
    }
}

/// The run's offset from the environment ([`TIME_BASE_ENV`]), or the process's own.
pub fn run_offset_ns() -> (i64, TimeBaseSource) {
    offset_from(std::env::var(TIME_BASE_ENV).ok().as_deref())
}

/// `stamp_ns` (CLOCK_MONOTONIC) in Unix epoch ns with `offset_ns` (0 for a stamp that would
/// fall before 1970, which no real offset gives).
pub fn to_unix_ns(stamp_ns: u64, offset_ns: i64) -> u64 {
    (stamp_ns as i128 + offset_ns as i128).clamp(0, u64::MAX as i128) as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The offset maps "now" on the monotonic clock to "now" on the wall clock.
    #[test]
    fn the_offset_maps_monotonic_now_to_the_wall_clock() {
        let off = measure_unix_offset_ns();
        let unix = to_unix_ns(MonotonicClock::now(), off);
        let wall = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_nanos() as u64;
        assert!(unix.abs_diff(wall) < 5_000_000, "{unix} vs {wall}");
        // A date after 2020 (1.58e18 ns).
        assert!(unix > 1_580_000_000_000_000_000);
    }

    #[test]
    fn a_given_offset_is_taken_as_the_runs_and_a_bad_one_is_measured() {
        assert_eq!(offset_from(Some("12345")), (12345, TimeBaseSource::Run));
        assert_eq!(offset_from(Some(" -7 ")), (-7, TimeBaseSource::Run));
        assert_eq!(offset_from(Some("soon")).1, TimeBaseSource::Own);
        assert_eq!(offset_from(None).1, TimeBaseSource::Own);
        assert_eq!(to_unix_ns(10, -20), 0);
        assert_eq!(to_unix_ns(10, 5), 15);
    }
}
