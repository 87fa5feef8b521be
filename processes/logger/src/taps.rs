//! The reader side: one deep subscriber per topic, drained into the writer's queue without
//! blocking, with per-topic drop counts.

use crossbeam::channel::{Sender, TrySendError};
use stance_ipc::{Deadline, Ipc, IpcError, ReceiveError, Subscriber, WaitStrategy};
use stance_msgs::{
    CanFrame, Command, ControllerDiag, Force, Health, Sample, SensorsRaw, SimTruth, State, topic,
};
use stance_record::{AnySample, Recordable, can_topic};

/// What the reader hands the writer.
// Nearly every message is a sample: boxing it to shrink the rare `Finish` would allocate once
// per sample.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum ToWriter {
    /// A sample on topic number `.0` (index into [`Taps::topics`]).
    Sample(u16, AnySample),
    /// The run is over: the final drop counts per topic; finish the file.
    Finish(Vec<(String, u64)>),
}

/// Per-topic counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TapCounts {
    /// Samples taken from the subscriber.
    pub taken: u64,
    /// Samples the full queue refused.
    pub queue_full: u64,
    /// Sequence gaps (not counted for `health`).
    pub seq_gaps: u64,
}

impl TapCounts {
    /// Samples that are not in the file.
    pub fn dropped(&self) -> u64 {
        self.queue_full + self.seq_gaps
    }
}

/// One subscribed topic, type-erased.
trait Tap {
    fn drain(&mut self, index: u16, tx: &Sender<ToWriter>) -> Result<bool, ReceiveError>;
    /// The newest `seq` taken.
    fn newest(&self) -> Option<u64>;
    fn wait(&mut self, index: u16, tx: &Sender<ToWriter>, ns: u64) -> Result<(), ReceiveError>;
    fn counts(&self) -> TapCounts;
    fn like(&self) -> AnySample;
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
    /// Wait for room in the writer's queue instead of dropping (lockstep: the cycle owner
    /// waits for the logger's acknowledgements, so the logger may make it wait).
    block: bool,
    newest: Option<u64>,
}

impl<T: Recordable + Into<AnySample>> TapOf<T> {
    fn offer(&mut self, index: u16, tx: &Sender<ToWriter>, s: T) {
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
        let msg = ToWriter::Sample(index, s.into());
        let sent = if self.block {
            tx.send(msg).is_ok()
        } else {
            match tx.try_send(msg) {
                Ok(()) => true,
                Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => false,
            }
        };
        if !sent {
            self.counts.queue_full += 1;
        }
    }
}

impl<T: Recordable + Into<AnySample>> Tap for TapOf<T> {
    fn drain(&mut self, index: u16, tx: &Sender<ToWriter>) -> Result<bool, ReceiveError> {
        let mut any = false;
        while let Some(s) = self.sub.try_next()? {
            self.offer(index, tx, s);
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

    fn wait(&mut self, index: u16, tx: &Sender<ToWriter>, ns: u64) -> Result<(), ReceiveError> {
        if let Some(s) = self.sub.wait_next(Deadline::In(ns))? {
            self.offer(index, tx, s);
        }
        Ok(())
    }

    fn counts(&self) -> TapCounts {
        self.counts
    }

    fn like(&self) -> AnySample {
        T::default().into()
    }
}

/// Most passes over the topics per drain.
const MAX_PASSES: usize = 8;

/// Every subscribed topic of the run.
pub struct Taps {
    topics: Vec<String>,
    taps: Vec<Box<dyn Tap>>,
    block: bool,
}

impl core::fmt::Debug for Taps {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Taps")
            .field("topics", &self.topics)
            .finish()
    }
}

impl Taps {
    /// Subscribes to every topic of `stance-msgs` and to `can/<bus>` for each of `buses`,
    /// `depth` samples deep. `sensors/raw` comes first: the reader waits on it. With `block`
    /// (lockstep), a full writer queue is waited for instead of dropping the sample.
    pub fn subscribe(
        ipc: &Ipc,
        depth: usize,
        strategy: WaitStrategy,
        buses: &[String],
        block: bool,
    ) -> Result<Self, IpcError> {
        let mut taps = Taps {
            topics: Vec::new(),
            taps: Vec::new(),
            block,
        };
        taps.add::<SensorsRaw>(ipc, SensorsRaw::TOPIC, depth, strategy, Gaps::Seq)?;
        // Only the first one waits: the others need no listener.
        let poll = WaitStrategy::Spin;
        taps.add::<State>(ipc, State::TOPIC, depth, poll, Gaps::Seq)?;
        taps.add::<Force>(ipc, Force::TOPIC, depth, poll, Gaps::Seq)?;
        taps.add::<Command>(ipc, Command::TOPIC, depth, poll, Gaps::Seq)?;
        taps.add::<ControllerDiag>(ipc, topic::DIAG_CONTROLLER, depth, poll, Gaps::Seq)?;
        taps.add::<SimTruth>(ipc, SimTruth::TOPIC, depth, poll, Gaps::Seq)?;
        taps.add::<Health>(ipc, Health::TOPIC, depth, poll, Gaps::Uncounted)?;
        for bus in buses {
            taps.add::<CanFrame>(ipc, &can_topic(bus), depth, poll, Gaps::PerSender)?;
        }
        Ok(taps)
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
            block: self.block,
            newest: None,
        }));
        Ok(())
    }

    /// Topic names, indexed as in [`ToWriter::Sample`].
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

    /// Waits up to `ns` for the next `sensors/raw` (event-driven with a blocking strategy),
    /// then drains every topic.
    pub fn wait_and_drain(&mut self, tx: &Sender<ToWriter>, ns: u64) -> Result<(), ReceiveError> {
        if let Some(first) = self.taps.first_mut() {
            first.wait(0, tx, ns)?;
        }
        self.drain(tx)
    }

    /// Takes everything that is waiting on every topic.
    pub fn drain(&mut self, tx: &Sender<ToWriter>) -> Result<(), ReceiveError> {
        // Repeat while a pass finds something, so that samples arriving during a pass over
        // later topics are not left for the next wake-up; bounded, so that a publisher that
        // never pauses (lockstep without a controller) cannot keep the reader from its
        // termination check.
        for _ in 0..MAX_PASSES {
            let mut any = false;
            for (i, tap) in self.taps.iter_mut().enumerate() {
                any |= tap.drain(i as u16, tx)?;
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
