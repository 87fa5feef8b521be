//! `stance-tap`: the readers off the real-time path — the logger, the live bridge and
//! `stance echo` — subscribe to a run's topics through one type: one deep subscriber per
//! topic, drained into a [`Sink`] without blocking, with per-topic drop counts.
//!
//! # Never blocking the publishers
//!
//! The topics are iceoryx2 services with *safe overflow* (`stance-ipc`): a publisher whose
//! sample finds a reader's buffer full overwrites the oldest sample in it instead of waiting.
//! A reader that falls behind therefore loses samples; the taps count them as sequence gaps.
//! What the sink refuses (its queue is full) is counted too, so nothing is lost silently.
//!
//! # Counting gaps
//!
//! `health` has several publishers whose `seq` is their last cycle, so its gaps say nothing
//! and are not counted. A CAN bus `can/<bus>` has a publisher per node, each numbering its
//! own frames: its gaps are counted per sender (header source and instance). Every other
//! topic has one publisher: the subscriber's own count.
//!
//! A subscriber counts gaps from the first sample it takes. A reader that started before the
//! cycle owner (the logger) knows that every cycle-numbered topic starts at cycle 0, so with
//! [`Taps::counting_from_cycle_zero`] the samples before its first are lost too, and
//! counted: a reader starved at the start of a run (its buffer overflowed before it took
//! anything) otherwise loses the run's first seconds with no gap to show for it.

use stance_ipc::{Deadline, Ipc, IpcError, ReceiveError, Subscriber, WaitStrategy};
use stance_msgs::{
    CanFrame, Command, ControllerDiag, Force, Health, Sample, SensorsRaw, SimTruth, State, topic,
};
use stance_record::{AnySample, Recordable, can_topic};

/// Where the taps put what they take.
pub trait Sink {
    /// Offers one sample of topic number `topic` (an index into [`Taps::topics`]); `false`
    /// if it was not taken, which is counted as a drop of that topic.
    fn offer(&mut self, topic: u16, sample: AnySample) -> bool;
}

impl<F: FnMut(u16, AnySample) -> bool> Sink for F {
    fn offer(&mut self, topic: u16, sample: AnySample) -> bool {
        self(topic, sample)
    }
}

/// Subscribing failed.
#[derive(Debug, thiserror::Error)]
pub enum TapError {
    /// The transport refused the subscriber.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The topic name is not one of stance's.
    #[error(
        "unknown topic {0:?}: one of sensors/raw, state, force, command, diag/controller, sim/truth, health, can/<bus>"
    )]
    UnknownTopic(String),
}

/// The topics of `stance-msgs` in the logger's order (`sensors/raw` first: the cycle
/// owner's topic, one notification per cycle), without the CAN buses.
pub const TOPICS: [&str; 7] = [
    topic::SENSORS_RAW,
    topic::STATE,
    topic::FORCE,
    topic::COMMAND,
    topic::DIAG_CONTROLLER,
    topic::SIM_TRUTH,
    topic::HEALTH,
];

/// Per-topic counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TapCounts {
    /// Samples taken from the subscriber.
    pub taken: u64,
    /// Samples the sink refused (its queue was full).
    pub refused: u64,
    /// Sequence gaps (not counted for `health`).
    pub seq_gaps: u64,
    /// Samples before the first one taken, from cycle 0 (only with
    /// [`Taps::counting_from_cycle_zero`], and only where gaps are counted by `seq`).
    pub before_first: u64,
}

impl TapCounts {
    /// Samples the reader lost: refused or never seen.
    pub fn dropped(&self) -> u64 {
        self.refused + self.seq_gaps + self.before_first
    }
}

/// One subscribed topic, type-erased.
trait Tap {
    fn drain(&mut self, index: u16, sink: &mut dyn Sink) -> Result<bool, ReceiveError>;
    /// The newest `seq` taken.
    fn newest(&self) -> Option<u64>;
    fn wait(&mut self, index: u16, sink: &mut dyn Sink, ns: u64) -> Result<(), ReceiveError>;
    fn counts(&self) -> TapCounts;
    fn like(&self) -> AnySample;
    fn count_from_cycle_zero(&mut self);
}

/// How a topic's sequence gaps are counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Gaps {
    /// One publisher: the subscriber's own count.
    Seq,
    /// Several publishers, each numbering its samples (a CAN bus: every node its frames):
    /// gaps per (source, instance) of the header.
    PerSender,
    /// Several publishers whose `seq` is not a sample count (`health`): not counted.
    Uncounted,
}

struct TapOf<T: Recordable> {
    sub: Subscriber<T>,
    counts: TapCounts,
    gaps: Gaps,
    /// With [`Gaps::PerSender`]: the newest seq of each (source, instance).
    senders: Vec<((u32, u32), u64)>,
    newest: Option<u64>,
    /// Whether the samples before the first one taken count as lost (from cycle 0).
    from_cycle_zero: bool,
}

impl<T: Recordable + Into<AnySample>> TapOf<T> {
    fn offer(&mut self, index: u16, sink: &mut dyn Sink, s: T) {
        if self.counts.taken == 0 && self.from_cycle_zero && self.gaps == Gaps::Seq {
            self.counts.before_first = s.header().seq;
        }
        self.counts.taken += 1;
        self.newest = Some(s.header().seq);
        if self.gaps == Gaps::PerSender {
            let h = s.header();
            let key = (h.source, h.instance);
            match self.senders.iter_mut().find(|(k, _)| *k == key) {
                Some((_, last)) => {
                    self.counts.seq_gaps += h.seq.saturating_sub(*last + 1);
                    *last = (*last).max(h.seq);
                }
                None => self.senders.push((key, h.seq)),
            }
        }
        if !sink.offer(index, s.into()) {
            self.counts.refused += 1;
        }
    }
}

impl<T: Recordable + Into<AnySample>> Tap for TapOf<T> {
    fn drain(&mut self, index: u16, sink: &mut dyn Sink) -> Result<bool, ReceiveError> {
        let mut any = false;
        while let Some(s) = self.sub.try_next()? {
            self.offer(index, sink, s);
            any = true;
        }
        if self.gaps == Gaps::Seq {
            self.counts.seq_gaps = self.sub.stats().seq_gaps;
        }
        Ok(any)
    }

    fn newest(&self) -> Option<u64> {
        self.newest
    }

    fn wait(&mut self, index: u16, sink: &mut dyn Sink, ns: u64) -> Result<(), ReceiveError> {
        if let Some(s) = self.sub.wait_next(Deadline::In(ns))? {
            self.offer(index, sink, s);
        }
        Ok(())
    }

    fn counts(&self) -> TapCounts {
        self.counts
    }

    fn like(&self) -> AnySample {
        T::default().into()
    }

    fn count_from_cycle_zero(&mut self) {
        self.from_cycle_zero = true;
    }
}

/// Most passes over the topics per drain.
const MAX_PASSES: usize = 8;

/// The subscribed topics of a run.
pub struct Taps {
    topics: Vec<String>,
    taps: Vec<Box<dyn Tap>>,
}

impl core::fmt::Debug for Taps {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Taps")
            .field("topics", &self.topics)
            .finish()
    }
}

impl Taps {
    /// Subscribes to every topic of `stance-msgs` ([`TOPICS`]) and to `can/<bus>` for each of
    /// `buses`, `depth` samples deep. `sensors/raw` comes first: the reader waits on it.
    pub fn subscribe(
        ipc: &Ipc,
        depth: usize,
        strategy: WaitStrategy,
        buses: &[String],
    ) -> Result<Self, TapError> {
        let names: Vec<String> = TOPICS
            .iter()
            .map(|t| (*t).to_owned())
            .chain(buses.iter().map(|b| can_topic(b)))
            .collect();
        Self::subscribe_to(ipc, depth, strategy, &names)
    }

    /// Subscribes to the topics named (`sensors/raw`, …, `can/<bus>`), `depth` samples deep,
    /// in that order. The first is waited on with `strategy`; the others are polled when it
    /// wakes up.
    pub fn subscribe_to(
        ipc: &Ipc,
        depth: usize,
        strategy: WaitStrategy,
        names: &[String],
    ) -> Result<Self, TapError> {
        let mut taps = Taps {
            topics: Vec::new(),
            taps: Vec::new(),
        };
        for (i, name) in names.iter().enumerate() {
            // Only the first one waits: the others need no listener.
            let strategy = if i == 0 { strategy } else { WaitStrategy::Spin };
            taps.add_named(ipc, name, depth, strategy)?;
        }
        Ok(taps)
    }

    fn add_named(
        &mut self,
        ipc: &Ipc,
        name: &str,
        depth: usize,
        strategy: WaitStrategy,
    ) -> Result<(), TapError> {
        let s = strategy;
        match name {
            topic::SENSORS_RAW => self.add::<SensorsRaw>(ipc, name, depth, s, Gaps::Seq),
            topic::STATE => self.add::<State>(ipc, name, depth, s, Gaps::Seq),
            topic::FORCE => self.add::<Force>(ipc, name, depth, s, Gaps::Seq),
            topic::COMMAND => self.add::<Command>(ipc, name, depth, s, Gaps::Seq),
            topic::DIAG_CONTROLLER => self.add::<ControllerDiag>(ipc, name, depth, s, Gaps::Seq),
            topic::SIM_TRUTH => self.add::<SimTruth>(ipc, name, depth, s, Gaps::Seq),
            topic::HEALTH => self.add::<Health>(ipc, name, depth, s, Gaps::Uncounted),
            bus if bus.len() > topic::CAN_PREFIX.len() && bus.starts_with(topic::CAN_PREFIX) => {
                self.add::<CanFrame>(ipc, name, depth, s, Gaps::PerSender)
            }
            other => return Err(TapError::UnknownTopic(other.to_owned())),
        }
        .map_err(TapError::Ipc)
    }

    fn add<T: Recordable + Into<AnySample>>(
        &mut self,
        ipc: &Ipc,
        topic: &str,
        depth: usize,
        strategy: WaitStrategy,
        gaps: Gaps,
    ) -> Result<(), IpcError> {
        let sub = ipc.subscriber_on::<T>(topic, depth, strategy)?;
        self.topics.push(topic.to_owned());
        self.taps.push(Box::new(TapOf {
            sub,
            counts: TapCounts::default(),
            gaps,
            senders: Vec::new(),
            newest: None,
            from_cycle_zero: false,
        }));
        Ok(())
    }

    /// For a reader started before the cycle owner: every topic counted by `seq` starts at
    /// cycle 0, and the samples before the first one taken count as dropped
    /// ([`TapCounts::before_first`]).
    pub fn counting_from_cycle_zero(mut self) -> Self {
        for tap in &mut self.taps {
            tap.count_from_cycle_zero();
        }
        self
    }

    /// Topic names, indexed as [`Sink::offer`]'s `topic`.
    pub fn topics(&self) -> &[String] {
        &self.topics
    }

    /// Topic names with a sample of their type, for declaring the channels up front.
    pub fn declared(&self) -> Vec<(String, AnySample)> {
        self.topics
            .iter()
            .cloned()
            .zip(self.taps.iter().map(|t| t.like()))
            .collect()
    }

    /// Waits up to `ns` for the next sample of the first topic (event-driven with a blocking
    /// strategy), then drains every topic.
    pub fn wait_and_drain(&mut self, sink: &mut dyn Sink, ns: u64) -> Result<(), ReceiveError> {
        if let Some(first) = self.taps.first_mut() {
            first.wait(0, sink, ns)?;
        }
        self.drain(sink)
    }

    /// Takes everything that is waiting on every topic.
    pub fn drain(&mut self, sink: &mut dyn Sink) -> Result<(), ReceiveError> {
        // Repeat while a pass finds something, so that samples arriving during a pass over
        // later topics are not left for the next wake-up; bounded, so that a publisher that
        // never pauses (lockstep without a controller) cannot keep the reader from its
        // termination check.
        for _ in 0..MAX_PASSES {
            let mut any = false;
            for (i, tap) in self.taps.iter_mut().enumerate() {
                any |= tap.drain(i as u16, sink)?;
            }
            if !any {
                break;
            }
        }
        Ok(())
    }

    /// The newest cycle of `sim/truth` taken (the last sample of a cycle): with [`drain`]
    /// done, everything up to it has been taken.
    ///
    /// [`drain`]: Taps::drain
    pub fn newest_cycle(&self) -> Option<u64> {
        self.topics
            .iter()
            .position(|t| t == SimTruth::TOPIC)
            .and_then(|i| self.taps[i].newest())
    }

    /// Counters per topic.
    pub fn counts(&self) -> Vec<(String, TapCounts)> {
        self.topics
            .iter()
            .cloned()
            .zip(self.taps.iter().map(|t| t.counts()))
            .collect()
    }

    /// Samples taken and dropped, summed over the topics.
    pub fn totals(&self) -> (u64, u64) {
        self.taps.iter().fold((0, 0), |(t, d), tap| {
            let c = tap.counts();
            (t + c.taken, d + c.dropped())
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use stance_ipc::RunId;

    /// Takes everything and remembers the `seq`s of `sensors/raw`.
    #[derive(Default)]
    struct Seqs(Vec<u64>);

    impl Sink for Seqs {
        fn offer(&mut self, _topic: u16, sample: AnySample) -> bool {
            if let AnySample::SensorsRaw(s) = sample {
                self.0.push(s.header.seq);
            }
            true
        }
    }

    /// A reader subscribed 16 deep that takes nothing until the owner has published cycles
    /// 0–99 (a starved logger), then keeps up with cycles 100–109.
    fn starved_reader(from_cycle_zero: bool) -> (Seqs, TapCounts) {
        let run = RunId::generate(if from_cycle_zero { "tap-zero" } else { "tap" });
        let ipc = Ipc::open(&run, "tap-reader").unwrap();
        let owner = Ipc::open(&run, "tap-owner").unwrap();
        let names = [SensorsRaw::TOPIC.to_owned()];
        let mut taps = Taps::subscribe_to(&ipc, 16, WaitStrategy::Spin, &names).unwrap();
        if from_cycle_zero {
            taps = taps.counting_from_cycle_zero();
        }
        let mut publisher = owner.publisher::<SensorsRaw>().unwrap();
        let mut sink = Seqs::default();
        let mut raw = SensorsRaw::default();
        for k in 0..110 {
            raw.header.seq = k;
            publisher.publish(&raw).unwrap();
            if k >= 99 {
                taps.drain(&mut sink).unwrap();
            }
        }
        let counts = taps.counts()[0].1;
        (sink, counts)
    }

    #[test]
    fn a_reader_starved_from_the_start_counts_the_cycles_it_never_saw() {
        let (sink, c) = starved_reader(true);
        // The buffer kept the newest 16 of cycles 0–99: 84 were lost before the first taken.
        assert_eq!(sink.0.first(), Some(&84));
        assert_eq!(sink.0.last(), Some(&109));
        assert_eq!(c.taken, 26);
        assert_eq!(c.before_first, 84);
        assert_eq!(c.seq_gaps, 0);
        assert_eq!(c.dropped(), 84);
        assert_eq!(
            c.taken + c.dropped(),
            110,
            "every cycle is taken or counted"
        );
    }

    #[test]
    fn a_reader_that_may_start_late_counts_from_its_first_sample() {
        // `stance echo` and the bridge attach to a run at any time: what came before they
        // started is not theirs to lose.
        let (sink, c) = starved_reader(false);
        assert_eq!(sink.0.first(), Some(&84));
        assert_eq!(c.before_first, 0);
        assert_eq!(c.dropped(), 0);
    }
}
