//! Safety transitions, reported off the cycle thread. The cycle must not format or write,
//! so it pushes a `Copy` [`Transition`] (the cycle, the new state and why, every drive's
//! status) into a bounded lock-free queue ([`crossbeam::queue::ArrayQueue`], preallocated)
//! and goes on; a reporter thread pops, names the drives at fault ([`crate::cycle::drive_report`])
//! and logs. A full queue drops the record and counts it: the state itself is in every
//! `health` sample either way.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use crossbeam::queue::ArrayQueue;
use stance_msgs::{HealthDetail, N_JOINTS, ProcessState};

use crate::cycle::{CycleSettings, DriveStatus, drive_report};
use crate::drive::Drive;

/// One change of can-io's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    /// The cycle it happened in.
    pub k: u64,
    /// State before.
    pub from: ProcessState,
    /// State after.
    pub to: ProcessState,
    /// Why.
    pub detail: HealthDetail,
    /// Every drive's status in that cycle.
    pub drives: [DriveStatus; N_JOINTS],
}

/// Records the queue holds (a burst of flicker between holding and armed fits).
const CAPACITY: usize = 1024;
/// How often the reporter looks at the queue when it is empty.
const IDLE: Duration = Duration::from_millis(20);

#[derive(Debug)]
struct Shared {
    queue: ArrayQueue<Transition>,
    dropped: AtomicU64,
    stop: AtomicBool,
}

/// The cycle's side: never blocks, never allocates.
#[derive(Debug, Clone)]
pub struct TransitionSender {
    shared: Arc<Shared>,
}

impl TransitionSender {
    /// Queues `t`; counts it as dropped when the queue is full.
    pub fn send(&self, t: Transition) {
        if self.shared.queue.push(t).is_err() {
            self.shared.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }
}

/// The reporter thread.
#[derive(Debug)]
pub struct TransitionReporter {
    shared: Arc<Shared>,
    handle: Option<JoinHandle<u64>>,
}

impl TransitionReporter {
    /// Starts the reporter for these drives (set-up; allocates and spawns).
    pub fn start(
        drives: [Drive; N_JOINTS],
        settings: CycleSettings,
    ) -> std::io::Result<(Self, TransitionSender)> {
        let shared = Arc::new(Shared {
            queue: ArrayQueue::new(CAPACITY),
            dropped: AtomicU64::new(0),
            stop: AtomicBool::new(false),
        });
        let s = shared.clone();
        let handle = std::thread::Builder::new()
            .name("can-io-report".into())
            .spawn(move || {
                let mut logged = 0u64;
                loop {
                    let stopping = s.stop.load(Ordering::Acquire);
                    while let Some(t) = s.queue.pop() {
                        log(&t, &drives, &settings);
                        logged += 1;
                    }
                    if stopping {
                        return logged;
                    }
                    std::thread::sleep(IDLE);
                }
            })?;
        let sender = TransitionSender {
            shared: shared.clone(),
        };
        Ok((
            Self {
                shared,
                handle: Some(handle),
            },
            sender,
        ))
    }

    /// Logs what is left, stops the thread, returns (logged, dropped).
    pub fn finish(mut self) -> (u64, u64) {
        self.shared.stop.store(true, Ordering::Release);
        let logged = self.handle.take().and_then(|h| h.join().ok()).unwrap_or(0);
        (logged, self.shared.dropped.load(Ordering::Relaxed))
    }
}

fn log(t: &Transition, drives: &[Drive; N_JOINTS], settings: &CycleSettings) {
    let report = drive_report(drives, settings, &t.drives).unwrap_or_default();
    if t.to == ProcessState::Safe && t.from != ProcessState::Safe {
        tracing::warn!(
            "can-io: cycle {}: safe mode ({}) {report}",
            t.k,
            t.detail.name()
        );
    } else {
        tracing::info!(
            "can-io: cycle {}: {} ({}) {report}",
            t.k,
            t.to.name(),
            t.detail.name()
        );
    }
}
