//! Typed subscriber with the configured wait strategy and sequence-gap accounting.

use std::time::Duration;

use iceoryx2::port::listener::Listener;
use iceoryx2::port::subscriber::Subscriber as RawSubscriber;
use iceoryx2::prelude::*;
use stance_msgs::Sample;
use stance_rt::MonotonicClock;

use crate::publisher::{EventService, SampleService};
use crate::{ReceiveError, WaitStrategy};

/// What a subscriber has seen, counted from the samples' sequence numbers.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ReceiveStats {
    /// Samples taken out of the buffer.
    pub received: u64,
    /// Sequence numbers skipped between consecutive samples (lost upstream, overwritten in a
    /// full buffer, or skipped by a publisher that missed a cycle).
    pub seq_gaps: u64,
    /// Samples taken but superseded by a newer one in the same call (`*_latest`) or rejected
    /// by the caller's predicate (`wait_until`).
    pub discarded: u64,
    /// Times the sequence went backwards (a publisher restarted).
    pub seq_resets: u64,
    /// Last sequence number seen.
    pub last_seq: Option<u64>,
}

/// Receives samples of `T` from one topic of the run.
pub struct Subscriber<T: Sample> {
    subscriber: RawSubscriber<ipc::Service, T, ()>,
    listener: Option<Listener<ipc::Service>>,
    strategy: WaitStrategy,
    stats: ReceiveStats,
    _samples: SampleService<T>,
    _events: EventService,
}

impl<T: Sample> core::fmt::Debug for Subscriber<T> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Subscriber")
            .field("type", &core::any::type_name::<T>())
            .field("strategy", &self.strategy)
            .field("stats", &self.stats)
            .finish()
    }
}

impl<T: Sample> Subscriber<T> {
    pub(crate) fn new(
        subscriber: RawSubscriber<ipc::Service, T, ()>,
        listener: Option<Listener<ipc::Service>>,
        strategy: WaitStrategy,
        samples: SampleService<T>,
        events: EventService,
    ) -> Self {
        Self {
            subscriber,
            listener,
            strategy,
            stats: ReceiveStats::default(),
            _samples: samples,
            _events: events,
        }
    }

    /// The wait strategy.
    pub const fn strategy(&self) -> WaitStrategy {
        self.strategy
    }

    /// Counters.
    pub const fn stats(&self) -> &ReceiveStats {
        &self.stats
    }

    /// The oldest sample in the buffer, if any. Never blocks.
    pub fn try_next(&mut self) -> Result<Option<T>, ReceiveError> {
        let sample = match self.subscriber.receive() {
            Ok(Some(s)) => *s.payload(),
            Ok(None) => return Ok(None),
            Err(_) => return Err(ReceiveError::Connection),
        };
        self.account(&sample);
        Ok(Some(sample))
    }

    /// The newest sample in the buffer, if any; older ones are discarded (and counted).
    pub fn try_latest(&mut self) -> Result<Option<T>, ReceiveError> {
        let mut newest = None;
        while let Some(s) = self.try_next()? {
            if newest.replace(s).is_some() {
                self.stats.discarded += 1;
            }
        }
        Ok(newest)
    }

    /// Waits until a sample is available or `deadline_ns` (CLOCK_MONOTONIC) passes, and
    /// returns the newest one (`None` on time-out).
    pub fn wait_latest(&mut self, deadline_ns: u64) -> Result<Option<T>, ReceiveError> {
        self.wait_with(deadline_ns, Self::try_latest)
    }

    /// Waits until a sample is available or `deadline_ns` passes, and returns the oldest one.
    pub fn wait_next(&mut self, deadline_ns: u64) -> Result<Option<T>, ReceiveError> {
        self.wait_with(deadline_ns, Self::try_next)
    }

    /// Waits for the first sample that `accept` takes (for example `seq == k`), discarding
    /// (and counting) the ones it rejects, until `deadline_ns`.
    pub fn wait_until(
        &mut self,
        deadline_ns: u64,
        mut accept: impl FnMut(&T) -> bool,
    ) -> Result<Option<T>, ReceiveError> {
        self.wait_with(deadline_ns, |me| {
            while let Some(s) = me.try_next()? {
                if accept(&s) {
                    return Ok(Some(s));
                }
                me.stats.discarded += 1;
            }
            Ok(None)
        })
    }

    fn wait_with(
        &mut self,
        deadline_ns: u64,
        mut take: impl FnMut(&mut Self) -> Result<Option<T>, ReceiveError>,
    ) -> Result<Option<T>, ReceiveError> {
        let start = MonotonicClock::now();
        // Notifications that arrived while we were not waiting say nothing about the next
        // sample; drop them so the listener's queue stays bounded.
        if let Some(l) = &self.listener {
            let _ = l.try_wait(|_| {});
        }
        let spin_until = match self.strategy {
            WaitStrategy::Spin => u64::MAX,
            WaitStrategy::Event => start,
            WaitStrategy::Hybrid { spin_ns } => start.saturating_add(spin_ns),
        };
        loop {
            if let Some(s) = take(self)? {
                return Ok(Some(s));
            }
            let now = MonotonicClock::now();
            if now >= deadline_ns {
                return Ok(None);
            }
            if now < spin_until {
                core::hint::spin_loop();
                continue;
            }
            let Some(listener) = &self.listener else {
                core::hint::spin_loop();
                continue;
            };
            // Block until the publisher's notification (sent after the sample) or the
            // deadline. A sample published between `take` and here has left a notification
            // behind, so it cannot be missed.
            let result = if deadline_ns == u64::MAX {
                listener.blocking_wait(|_| {})
            } else {
                listener.timed_wait(|_| {}, block_for(deadline_ns - now))
            };
            if result.is_err() {
                return Err(ReceiveError::Wait);
            }
        }
    }

    fn account(&mut self, sample: &T) {
        let seq = sample.header().seq;
        self.stats.received += 1;
        match self.stats.last_seq {
            Some(last) if seq > last => self.stats.seq_gaps += seq - last - 1,
            Some(last) if seq < last => self.stats.seq_resets += 1,
            _ => {}
        }
        self.stats.last_seq = Some(seq);
    }
}

/// The time-out handed to the listener for `remaining_ns`, rounded *up* to whole
/// microseconds. iceoryx2 0.10's Unix-datagram listener waits with `SO_RCVTIMEO`, which has
/// microsecond resolution and treats zero as "no time-out": a remaining time below 1 µs
/// truncated to zero would block forever (seen as a hung hybrid wait in `tests/no_alloc.rs`).
fn block_for(remaining_ns: u64) -> Duration {
    Duration::from_micros(remaining_ns.div_ceil(1000).max(1))
}

#[cfg(test)]
mod tests {
    use super::block_for;
    use std::time::Duration;

    #[test]
    fn listener_timeouts_never_round_to_zero() {
        assert_eq!(block_for(1), Duration::from_micros(1));
        assert_eq!(block_for(999), Duration::from_micros(1));
        assert_eq!(block_for(1000), Duration::from_micros(1));
        assert_eq!(block_for(1001), Duration::from_micros(2));
        assert_eq!(
            block_for(u64::MAX / 2).as_nanos() >= u128::from(u64::MAX / 2),
            true
        );
    }
}
