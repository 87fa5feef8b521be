//! When a stage's input arrives within the cycle, learned from the samples' own headers, for
//! the `scheduled` wait. Pure: times come in as arguments.
//!
//! Every sample of cycle k carries the cycle's start `origin_ns` and its publisher's
//! `publish_ns`; their difference is where in the cycle the input becomes available,
//! independent of when the subscriber happened to wake (learning from the wake-up time
//! instead would feed a late wake-up back into a later schedule). The schedule keeps the last
//! [`WINDOW`] offsets and uses a low percentile of them, so that an occasional early input is
//! waited for by spinning and a late one falls back to the event wait.

/// Offsets kept, one per received sample.
pub const WINDOW: usize = 64;
/// Samples before the first estimate.
const MIN_SAMPLES: usize = 16;
/// The percentile is recomputed every this many samples (a selection over [`WINDOW`]).
const UPDATE_EVERY: u32 = 16;
/// The percentile used, as an index into the sorted window: the 10th.
const PERCENTILE: f64 = 0.10;

/// The learned arrival offset within the cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ArrivalSchedule {
    offsets: [u64; WINDOW],
    len: usize,
    next: usize,
    since_update: u32,
    offset_ns: Option<u64>,
    last_origin_ns: Option<u64>,
}

/// Where the next wait sleeps, spins and blocks (CLOCK_MONOTONIC, ns).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WaitWindow {
    /// Stop sleeping here (the due time − margin).
    pub wake_ns: u64,
    /// The input is due here (the cycle's start + the learned offset).
    pub due_ns: u64,
    /// Stop spinning here and block until the deadline.
    pub spin_end_ns: u64,
}

impl Default for ArrivalSchedule {
    fn default() -> Self {
        Self::new()
    }
}

impl ArrivalSchedule {
    /// Nothing learned yet.
    pub const fn new() -> Self {
        Self {
            offsets: [0; WINDOW],
            len: 0,
            next: 0,
            since_update: 0,
            offset_ns: None,
            last_origin_ns: None,
        }
    }

    /// Learns from one received sample. Offsets outside `[0, period)` are not learned: a
    /// sample without a cycle origin (a CAN frame), another clock, or an input later than a
    /// whole period says nothing about the next cycle.
    pub fn observe(&mut self, origin_ns: u64, publish_ns: u64, period_ns: u64) {
        let Some(offset) = publish_ns.checked_sub(origin_ns).filter(|o| *o < period_ns) else {
            return;
        };
        self.last_origin_ns = Some(self.last_origin_ns.map_or(origin_ns, |l| l.max(origin_ns)));
        self.offsets[self.next] = offset;
        self.next = (self.next + 1) % WINDOW;
        self.len = (self.len + 1).min(WINDOW);
        self.since_update += 1;
        if self.len >= MIN_SAMPLES
            && (self.offset_ns.is_none() || self.since_update >= UPDATE_EVERY)
        {
            self.since_update = 0;
            let mut sorted = self.offsets;
            let window = &mut sorted[..self.len];
            let i = ((self.len as f64 - 1.0) * PERCENTILE) as usize;
            let (_, nth, _) = window.select_nth_unstable(i);
            self.offset_ns = Some(*nth);
        }
    }

    /// The learned offset of the input after the cycle's start (ns), once there is one.
    pub const fn offset_ns(&self) -> Option<u64> {
        self.offset_ns
    }

    /// The window of a wait starting at `now_ns` for the cycle after the newest one seen:
    /// `None` (wait like `event`) before anything is learned, when that cycle's input is
    /// overdue already (`now` past the window: the publisher is late or gone), or when it is
    /// due more than a period ahead (a clock that is not the loop's, as in lockstep).
    pub fn window(
        &self,
        now_ns: u64,
        period_ns: u64,
        margin_ns: u64,
        spin_ns: u64,
    ) -> Option<WaitWindow> {
        let due_ns = self
            .last_origin_ns?
            .checked_add(period_ns)?
            .checked_add(self.offset_ns?)?;
        let spin_end_ns = due_ns.saturating_add(spin_ns);
        if now_ns >= spin_end_ns || due_ns > now_ns.saturating_add(period_ns) {
            return None;
        }
        Some(WaitWindow {
            wake_ns: due_ns.saturating_sub(margin_ns),
            due_ns,
            spin_end_ns,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: u64 = 1_000_000;

    fn learned(offsets: impl IntoIterator<Item = u64>) -> (ArrivalSchedule, u64) {
        let mut s = ArrivalSchedule::new();
        let mut origin = 10 * P;
        for o in offsets {
            origin += P;
            s.observe(origin, origin + o, P);
        }
        (s, origin)
    }

    #[test]
    fn nothing_is_scheduled_before_enough_samples() {
        let (s, origin) = learned([30_000; MIN_SAMPLES - 1]);
        assert_eq!(s.offset_ns(), None);
        assert_eq!(s.window(origin + 100_000, P, 20_000, 50_000), None);
    }

    #[test]
    fn the_offset_is_a_low_percentile_of_the_recent_arrivals() {
        // 64 arrivals at 30..=93 µs: the 10th percentile is the 7th smallest (index 6).
        let (s, origin) = learned((0..64).map(|i| 30_000 + 1_000 * i));
        assert_eq!(s.offset_ns(), Some(36_000));
        let w = s.window(origin + 200_000, P, 20_000, 50_000).unwrap();
        assert_eq!(w.due_ns, origin + P + 36_000);
        assert_eq!(w.wake_ns, origin + P + 16_000);
        assert_eq!(w.spin_end_ns, origin + P + 86_000);
    }

    #[test]
    fn old_arrivals_leave_the_window() {
        let (mut s, mut origin) = learned([500_000; 64]);
        for _ in 0..WINDOW {
            origin += P;
            s.observe(origin, origin + 40_000, P);
        }
        assert_eq!(s.offset_ns(), Some(40_000));
    }

    #[test]
    fn implausible_offsets_are_not_learned() {
        let (mut s, origin) = learned([30_000; 32]);
        // Published before its cycle began, a whole period late, or without an origin.
        s.observe(origin + P, origin + P - 1, P);
        s.observe(origin + P, origin + 2 * P, P);
        s.observe(0, origin + 2 * P, P);
        assert_eq!(s.offset_ns(), Some(30_000));
        assert_eq!(
            s.window(origin + 100_000, P, 0, 0).unwrap().due_ns,
            origin + P + 30_000
        );
    }

    #[test]
    fn an_overdue_or_far_input_is_not_scheduled() {
        let (s, origin) = learned([30_000; 32]);
        let due = origin + P + 30_000;
        // Past the spin window: the input is late, wait like `event`.
        assert_eq!(s.window(due + 50_000, P, 20_000, 50_000), None);
        assert!(s.window(due + 49_999, P, 20_000, 50_000).is_some());
        // More than a period ahead (now is behind the clock the origins follow).
        assert_eq!(s.window(due - P - 1, P, 20_000, 50_000), None);
        assert!(s.window(due - P, P, 20_000, 50_000).is_some());
    }

    #[test]
    fn a_restarted_publisher_moves_the_schedule_to_its_cycles() {
        let (mut s, origin) = learned([30_000; 32]);
        // The new publisher starts its cycles 0.4 periods later in phase.
        let restart = origin + 5 * P + 400_000;
        s.observe(restart, restart + 30_000, P);
        assert_eq!(
            s.window(restart + 100_000, P, 0, 50_000).unwrap().due_ns,
            restart + P + 30_000
        );
    }
}
