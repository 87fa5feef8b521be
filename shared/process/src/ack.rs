//! Lockstep back-pressure: the readers off the real-time path (the logger, the launcher's
//! observer) say how far they have taken the run's samples on `ack`, and a lockstep cycle
//! owner does not run more than [`ACK_LAG`] cycles ahead of the slowest of them. In real
//! time nobody waits: a reader that falls behind drops, and counts what it dropped.
//!
//! A reader announces itself when it starts ([`AckPublisher::announce`], before the first
//! cycle), then acknowledges the newest cycle it has taken everything of. Readers start
//! before the owner, and a sample published before a subscriber exists never reaches it, so
//! the owner does not learn its readers from what they say alone: every publisher on `ack`
//! when the owner's gate opens is a reader, known by its process id (iceoryx2's publisher
//! table), having taken nothing yet; a reader that starts later is known by its
//! announcement. A reader that is slow or silent — on two CPUs the
//! lockstep chain's SCHED_FIFO processes, or a second run's, can starve a logger at normal
//! priority for seconds before its first word — is waited for as long as its process lives
//! (up to the gate's patience, [`ACK_PATIENCE_NS`]); a reader whose process is gone (a
//! killed logger) is given up on at once and no longer awaited, so a dead logger costs one
//! wait, not the run. (Until 2026-12-24 a reader was known only once it had spoken, and a
//! silent one was waited for one time-out: a logger SIGSTOPped for 2.5 s as the owner
//! started lost the first 2 000 cycles of its recording, with no gap to show for it.)
//! Allocation-free after construction (a fixed table of readers; the publisher table, whose
//! reading allocates, is read once in [`AckGate::new`]).

use stance_ipc::{Ipc, IpcError, Publisher, Subscriber, WaitStrategy};
use stance_msgs::{Ack, Header, Role};
use stance_rt::MonotonicClock;

/// How many cycles a lockstep owner may run ahead of its slowest reader. Well below the
/// readers' buffer depth (`stance_ipc::MAX_BUFFER` per topic), so that no sample is lost.
pub const ACK_LAG: u64 = 32;
/// Readers a cycle owner tells apart.
const MAX_READERS: usize = 8;
/// Longest the owner waits for a reader whose process still lives (ns): a reader that hangs
/// must not hang the run.
pub const ACK_PATIENCE_NS: u64 = 60_000_000_000;

/// How often a reader that has acknowledged nothing yet repeats its announcement (ns).
const REMIND_EVERY_NS: u64 = 1_000_000;
/// Reminders at most (a run without `sim/truth` never acknowledges: it stops reminding).
const MAX_REMINDERS: u32 = 1000;

/// The reader's side.
#[derive(Debug)]
pub struct AckPublisher {
    publisher: Publisher<Ack>,
    sample: Ack,
    reminders: u32,
}

impl AckPublisher {
    /// A publisher for the reader of `role` (its process id names it).
    pub fn new(ipc: &Ipc, role: Role) -> Result<Self, IpcError> {
        let sample = Ack {
            header: Header::new(0, 0, role),
            reader: std::process::id(),
            ..Ack::default()
        };
        Ok(Self {
            publisher: ipc.publisher::<Ack>()?,
            sample,
            reminders: 0,
        })
    }

    /// Says that this reader exists and has taken nothing yet.
    pub fn announce(&mut self) {
        self.sample.has_cycle = 0;
        self.send();
    }

    /// Until the first acknowledgement: repeats the announcement (at most every
    /// millisecond, at most [`MAX_REMINDERS`] times), in case the owner was not yet
    /// listening. Call it on every pass of the reader's loop.
    pub fn remind(&mut self) {
        if self.sample.has_cycle == 0
            && self.reminders < MAX_REMINDERS
            && MonotonicClock::now().saturating_sub(self.sample.header.publish_ns)
                >= REMIND_EVERY_NS
        {
            self.reminders += 1;
            self.send();
        }
    }

    /// Says that every sample up to and including cycle `cycle` has been taken (only when it
    /// changed: a cycle owner that restarts counts from 0 again, and its new gate must hear
    /// the readers from there, not once they pass the old owner's last cycle).
    pub fn ack(&mut self, cycle: u64) {
        if self.sample.has_cycle == 1 && cycle == self.sample.cycle {
            return;
        }
        self.sample.has_cycle = 1;
        self.sample.cycle = cycle;
        self.send();
    }

    fn send(&mut self) {
        self.sample.header.seq += 1;
        self.sample.header.publish_ns = MonotonicClock::now();
        // A lost acknowledgement costs the owner a wait, never a sample: the next one says
        // more.
        let _ = self.publisher.publish(&self.sample);
    }
}

/// One reader as the owner knows it.
#[derive(Debug, Clone, Copy)]
struct Reader {
    id: u32,
    /// Newest acknowledged cycle + 1 (0: none yet).
    next: u64,
}

/// What a wait ended with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AckWait {
    /// Every known reader is within [`ACK_LAG`] cycles.
    Ready,
    /// A reader did not acknowledge in time and is no longer awaited (its process id).
    GaveUp(u32),
    /// The owner was told to stop while it waited ([`AckGate::wait_unless`]): it ends the
    /// run there, and the reader it waited for is still a reader.
    Stopped,
}

/// The lockstep cycle owner's side.
#[derive(Debug)]
pub struct AckGate {
    acks: Subscriber<Ack>,
    readers: [Option<Reader>; MAX_READERS],
    given_up: [Option<u32>; MAX_READERS],
    /// Longest wait for a living reader, in all (ns).
    patience_ns: u64,
}

impl AckGate {
    /// Subscribes to `ack` (deep enough for every reader's acknowledgements of a few cycles)
    /// and takes every publisher on it for a reader: the readers start before the owner, so
    /// they are all there now, and one that starts later announces itself to a gate that
    /// already listens. Reading iceoryx2's publisher table allocates, so it is read here,
    /// before the loop, and never again.
    pub fn new(ipc: &Ipc) -> Result<Self, IpcError> {
        let mut gate = Self {
            acks: ipc.subscriber::<Ack>(64, WaitStrategy::Event)?,
            readers: [None; MAX_READERS],
            given_up: [None; MAX_READERS],
            patience_ns: ACK_PATIENCE_NS,
        };
        let mut pids = [0u32; MAX_READERS];
        let mut n = 0;
        gate.acks.publisher_pids(|pid| {
            if n < MAX_READERS {
                pids[n] = pid;
                n += 1;
            }
        });
        for &pid in &pids[..n] {
            gate.enrol(pid);
        }
        Ok(gate)
    }

    /// The same gate with another patience (ns) in place of [`ACK_PATIENCE_NS`] (tests).
    pub fn with_patience(mut self, patience_ns: u64) -> Self {
        self.patience_ns = patience_ns;
        self
    }

    /// Adds reader `id` (having taken nothing) unless it is known or was given up on.
    fn enrol(&mut self, id: u32) {
        if self.given_up.contains(&Some(id)) || self.readers.iter().flatten().any(|r| r.id == id) {
            return;
        }
        if let Some(slot) = self.readers.iter_mut().find(|r| r.is_none()) {
            *slot = Some(Reader { id, next: 0 });
        }
    }

    fn take(&mut self, a: &Ack) {
        if self.given_up.contains(&Some(a.reader)) {
            return;
        }
        self.enrol(a.reader);
        let next = if a.has_cycle == 1 {
            a.cycle.saturating_add(1)
        } else {
            0
        };
        if let Some(r) = self.readers.iter_mut().flatten().find(|r| r.id == a.reader) {
            r.next = r.next.max(next);
        }
    }

    fn drain(&mut self) {
        while let Ok(Some(a)) = self.acks.try_next() {
            self.take(&a);
        }
    }

    /// The slowest reader that is more than [`ACK_LAG`] cycles behind cycle `k`.
    fn laggard(&self, k: u64) -> Option<u32> {
        self.readers
            .iter()
            .flatten()
            .filter(|r| r.next.saturating_add(ACK_LAG) < k)
            .min_by_key(|r| r.next)
            .map(|r| r.id)
    }

    /// Readers known so far (spoken or not).
    pub fn readers(&self) -> usize {
        self.readers.iter().flatten().count()
    }

    /// Before cycle `k`: waits until every reader — every publisher on `ack` — has
    /// acknowledged cycle k − 1 − lag. After `timeout_ns` without progress, a reader whose
    /// process is gone is given up on; one that lives is waited for again, up to the
    /// patience in all.
    pub fn wait(&mut self, k: u64, timeout_ns: u64) -> AckWait {
        self.wait_unless(k, timeout_ns, || false)
    }

    /// [`Self::wait`], which also ends, with [`AckWait::Stopped`], at the first time-out
    /// after `stop()` turns true. An owner told to stop (SIGTERM) while a living reader lags
    /// used to keep waiting for it, up to the patience, and was killed by the launcher 3 s
    /// later: can-io then sent no shutdown frames.
    pub fn wait_unless(&mut self, k: u64, timeout_ns: u64, stop: impl Fn() -> bool) -> AckWait {
        self.drain();
        let start = MonotonicClock::now();
        let mut deadline = start.saturating_add(timeout_ns);
        loop {
            let Some(id) = self.laggard(k) else {
                return AckWait::Ready;
            };
            let got = self.acks.wait_next(stance_ipc::Deadline::At(deadline));
            match got {
                Ok(Some(a)) => {
                    self.take(&a);
                    self.drain();
                }
                // Only a time-out is waited past: on a receive error no acknowledgement can
                // come, and waiting again would spin.
                Ok(None) if stop() => return AckWait::Stopped,
                Ok(None)
                    if stance_rt::process_alive(id)
                        && MonotonicClock::now().saturating_sub(start) < self.patience_ns =>
                {
                    deadline = MonotonicClock::now().saturating_add(timeout_ns);
                }
                _ => {
                    if let Some(slot) = self
                        .readers
                        .iter_mut()
                        .find(|r| r.is_some_and(|r| r.id == id))
                    {
                        *slot = None;
                    }
                    if let Some(slot) = self.given_up.iter_mut().find(|g| g.is_none()) {
                        *slot = Some(id);
                    }
                    return AckWait::GaveUp(id);
                }
            }
        }
    }
}
