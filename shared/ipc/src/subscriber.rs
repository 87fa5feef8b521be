//! Typed subscriber with the configured wait strategy and sequence-gap accounting.

use iceoryx2::port::listener::Listener;
use iceoryx2::port::subscriber::Subscriber as RawSubscriber;
use iceoryx2::prelude::*;
use stance_msgs::Sample;
use stance_rt::MonotonicClock;

use crate::publisher::{EventService, SampleService};
use crate::schedule::{ArrivalSchedule, WaitWindow};
use crate::{ReceiveError, WaitStrategy};

/// When a wait gives up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Deadline {
    /// At this CLOCK_MONOTONIC time (ns).
    At(u64),
    /// This long after the wait found nothing at once (ns). Resolved lazily, so a wait that
    /// finds its sample at once never reads the clock.
    In(u64),
    /// Never.
    Never,
}

impl Deadline {
    fn resolve(self, now_ns: u64) -> u64 {
        match self {
            Deadline::At(t) => t,
            Deadline::In(dt) => now_ns.saturating_add(dt),
            Deadline::Never => u64::MAX,
        }
    }
}

impl From<u64> for Deadline {
    /// An absolute CLOCK_MONOTONIC time (ns).
    fn from(t: u64) -> Self {
        Deadline::At(t)
    }
}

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
    /// `scheduled` waits whose input was published before the wake-up time (it woke the
    /// wait through the event service, as `event` would).
    pub early_inputs: u64,
    /// `scheduled` waits whose input came inside the spin window (taken by polling).
    pub on_time_inputs: u64,
    /// `scheduled` waits whose spin window passed without the input: they blocked until it
    /// came (late) or the deadline (missing).
    pub fallbacks: u64,
}

/// Receives samples of `T` from one topic of the run.
pub struct Subscriber<T: Sample> {
    topic: String,
    subscriber: RawSubscriber<ipc::Service, T, ()>,
    listener: Option<Listener<ipc::Service>>,
    strategy: WaitStrategy,
    stats: ReceiveStats,
    schedule: ArrivalSchedule,
    undrained: u32,
    depth: usize,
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
        topic: &str,
        subscriber: RawSubscriber<ipc::Service, T, ()>,
        listener: Option<Listener<ipc::Service>>,
        strategy: WaitStrategy,
        samples: SampleService<T>,
        events: EventService,
    ) -> Self {
        let depth = subscriber.buffer_size();
        Self {
            topic: topic.into(),
            subscriber,
            listener,
            strategy,
            stats: ReceiveStats::default(),
            schedule: ArrivalSchedule::new(),
            undrained: 0,
            depth,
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

    /// The learned arrival offset of the input after the cycle's start (`scheduled` only,
    /// once enough inputs were seen; ns).
    pub const fn arrival_offset_ns(&self) -> Option<u64> {
        self.schedule.offset_ns()
    }

    /// Publishers connected to the topic now (every process of the run that opened one,
    /// until it ends or dead-node clean-up removes a killed one).
    pub fn publishers(&self) -> usize {
        self._samples.dynamic_config().number_of_publishers()
    }

    /// Calls `each` with the process id of every publisher connected to the topic now (as
    /// [`Self::publishers`] counts them; a publisher whose process id cannot be read is
    /// left out). Allocates (iceoryx2 copies its table's state): not for a real-time loop.
    pub fn publisher_pids(&self, mut each: impl FnMut(u32)) {
        self._samples.dynamic_config().list_publishers(|p| {
            if let Ok(pid) = p.node_id.pid::<ipc::Service>()
                && let Ok(pid) = u32::try_from(pid.value())
            {
                each(pid);
            }
            CallbackProgression::Continue
        });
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
        // With a buffer of one (safe overflow keeps the newest), the first sample is the
        // newest: skip the extra, empty receive.
        if self.depth == 1 {
            return self.try_next();
        }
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
    pub fn wait_latest(
        &mut self,
        deadline: impl Into<Deadline>,
    ) -> Result<Option<T>, ReceiveError> {
        self.wait_with(deadline.into(), Self::try_latest)
    }

    /// Waits until a sample is available or `deadline_ns` passes, and returns the oldest one.
    pub fn wait_next(&mut self, deadline: impl Into<Deadline>) -> Result<Option<T>, ReceiveError> {
        self.wait_with(deadline.into(), Self::try_next)
    }

    /// Waits for the first sample that `accept` takes (for example `seq == k`), discarding
    /// (and counting) the ones it rejects, until `deadline_ns`.
    pub fn wait_until(
        &mut self,
        deadline: impl Into<Deadline>,
        mut accept: impl FnMut(&T) -> bool,
    ) -> Result<Option<T>, ReceiveError> {
        self.wait_with(deadline.into(), |me| {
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
        deadline: Deadline,
        mut take: impl FnMut(&mut Self) -> Result<Option<T>, ReceiveError>,
    ) -> Result<Option<T>, ReceiveError> {
        // Fast path without touching the clock (a clock read costs as much as a poll).
        if let Some(s) = take(self)? {
            self.note_wait_without_blocking();
            return Ok(Some(s));
        }
        let start = MonotonicClock::now();
        let deadline_ns = deadline.resolve(start);
        // Block until `sleep_until` (woken early by a notification), spin until `spin_until`,
        // then block until the deadline.
        let mut window = None;
        let (sleep_until, spin_until) = match self.strategy {
            WaitStrategy::Spin => (start, u64::MAX),
            WaitStrategy::Event => (start, start),
            WaitStrategy::Hybrid { spin_ns } => (start, start.saturating_add(spin_ns)),
            WaitStrategy::Scheduled {
                period_ns,
                margin_ns,
                spin_ns,
            } => {
                window = self.schedule.window(start, period_ns, margin_ns, spin_ns);
                window.map_or((start, start), |w| (w.wake_ns, w.spin_end_ns))
            }
        };
        let mut spinning = start >= sleep_until && start < spin_until;
        let mut polls = 0u32;
        loop {
            if let Some(s) = take(self)? {
                self.note_wait_without_blocking();
                self.note_scheduled(window, &s);
                return Ok(Some(s));
            }
            // While spinning, read the clock only every few polls: it costs as much as a poll.
            polls = polls.wrapping_add(1);
            if spinning && !polls.is_multiple_of(CLOCK_EVERY) {
                pause(window.is_some());
                continue;
            }
            let now = MonotonicClock::now();
            if now >= deadline_ns {
                if window.is_some() {
                    self.stats.fallbacks += 1;
                }
                return Ok(None);
            }
            spinning = now >= sleep_until && now < spin_until;
            if spinning {
                pause(window.is_some());
                continue;
            }
            let Some(listener) = &self.listener else {
                core::hint::spin_loop();
                continue;
            };
            // About to block: drop notifications of samples already taken, then look once
            // more. Every publication notifies *after* its sample is visible, so a sample
            // published from here on leaves a fresh notification: no wake-up can be lost.
            let _ = listener.try_wait(|_| {});
            self.undrained = 0;
            if let Some(s) = take(self)? {
                self.note_scheduled(window, &s);
                return Ok(Some(s));
            }
            let Some(listener) = &self.listener else {
                continue;
            };
            // Block in ppoll on the listener's socket rather than in the listener's own
            // timed wait: that one sets SO_RCVTIMEO, which the kernel rounds up to whole
            // jiffies (1–10 ms), so a 100 µs deadline overran by milliseconds. ppoll's
            // time-out is an hrtimer (no slack for SCHED_FIFO threads). The notification
            // itself is taken by the `try_wait` above on the next round.
            let until = if now < sleep_until {
                sleep_until.min(deadline_ns)
            } else {
                deadline_ns
            };
            let remaining = (until != u64::MAX).then(|| until - now);
            if poll_readable(listener, remaining).is_err() {
                return Err(ReceiveError::Wait);
            }
        }
    }

    /// Counts how a `scheduled` wait's input came, by its own publication time against the
    /// window (not by when this process woke, which the scheduler decides).
    fn note_scheduled(&mut self, window: Option<WaitWindow>, sample: &T) {
        let Some(w) = window else { return };
        let published = sample.header().publish_ns;
        if published < w.wake_ns {
            self.stats.early_inputs += 1;
        } else if published < w.spin_end_ns {
            self.stats.on_time_inputs += 1;
        } else {
            self.stats.fallbacks += 1;
        }
    }

    /// A wait that found its sample without blocking leaves the notification of that sample
    /// in the listener's socket. Draining costs a system call, so it is done only before
    /// blocking and, to keep the socket from filling up, every `DRAIN_EVERY` such waits.
    fn note_wait_without_blocking(&mut self) {
        let Some(listener) = &self.listener else {
            return;
        };
        self.undrained += 1;
        if self.undrained >= DRAIN_EVERY {
            let _ = listener.try_wait(|_| {});
            self.undrained = 0;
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
        if let WaitStrategy::Scheduled { period_ns, .. } = self.strategy {
            let h = sample.header();
            self.schedule.observe(h.origin_ns, h.publish_ns, period_ns);
        }
    }
}

impl<T: Sample> Drop for Subscriber<T> {
    /// A `scheduled` subscriber reports what it learned and how its waits went, once, when
    /// the process lets go of it (never in the loop).
    fn drop(&mut self) {
        if let WaitStrategy::Scheduled { .. } = self.strategy {
            let s = &self.stats;
            tracing::info!(
                "{} (scheduled wait): arrival {} after the cycle's start; inputs early {}, on time {}, fallbacks {} (late or missing)",
                self.topic,
                self.arrival_offset_ns()
                    .map_or("not learned".to_string(), |o| format!(
                        "{:.1} µs",
                        o as f64 / 1e3
                    )),
                s.early_inputs,
                s.on_time_inputs,
                s.fallbacks
            );
        }
    }
}

/// Between two polls. A `scheduled` spin yields the CPU: the stages' windows overlap (their
/// inputs are microseconds apart, the timer's wake-up tens of microseconds), and on fewer
/// CPUs than spinners a SCHED_FIFO spinner that never yields keeps the stage that would
/// produce its input off the CPU until its window ends (measured: p50 130 µs against event's
/// 96 µs in the pipeline bench without the yield).
fn pause(yield_cpu: bool) {
    if yield_cpu {
        std::thread::yield_now();
    } else {
        core::hint::spin_loop();
    }
}

/// Polls between clock reads while spinning: a deadline may be overshot by this many polls
/// (a few microseconds at most), and the clock, which costs as much as a poll (~80 ns in a
/// VM), stays off the hot path.
const CLOCK_EVERY: u32 = 32;

/// Waits that may end without blocking before the listener is drained anyway (well below
/// the default Unix datagram queue length, so a notifier never finds the socket full).
const DRAIN_EVERY: u32 = 32;

/// Blocks until `listener`'s socket is readable (a notification arrived) or
/// `remaining_ns` passed (`None`: no time-out).
fn poll_readable(listener: &Listener<ipc::Service>, remaining_ns: Option<u64>) -> Result<(), ()> {
    // SAFETY: the descriptor stays owned by the listener, which outlives this call; it is
    // only polled, never closed or read here.
    let fd = unsafe { listener.file_descriptor().native_handle() };
    stance_rt::wait_readable(fd, remaining_ns)
        .map(|_| ())
        .map_err(|_| ())
}
