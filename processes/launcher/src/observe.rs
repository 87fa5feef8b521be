//! The launcher's observer: a thread that takes every `diag/controller`, `force`, `state` and
//! `sim/truth` sample of the run (deep buffers, event wake-ups) and feeds the walking metrics
//! of the summary. In real time the loop never waits for it, and what it could not take is
//! counted; in lockstep it acknowledges on `ack` how far it has read, and the cycle owner
//! does not run further ahead than it can take (the summary is then complete).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;

use stance_ipc::{Deadline, Ipc, MAX_BUFFER, RunId, WaitStrategy};
use stance_metrics::{WalkMetrics, WalkSettings, WalkSummary};
use stance_msgs::{ControllerDiag, Force, Role, SimTruth, State};

/// The metrics' settings of a run: the human's cadence, the controller's torque limits, the
/// cycle period, the window of a `swing-knee-push` fault.
pub fn walk_settings(config: &stance_config::RunConfig) -> WalkSettings {
    WalkSettings {
        cadence_spm: config.sim.as_ref().map(|s| s.human.cadence_spm),
        torque_limit: config.controller.law.idclf.torque_limit,
        period_s: config.loop_.period_ns as f64 * 1e-9,
        recovery_window_s: config.sim.as_ref().and_then(|s| s.recovery_window_s()),
    }
}

/// Wake-up when nothing arrives, to look at the stop flag (ns).
const IDLE_NS: u64 = 20_000_000;

/// What the observer saw.
#[derive(Debug, Clone, Copy, Default)]
pub struct Observed {
    /// The metrics.
    pub walk: WalkSummary,
    /// `diag/controller` samples received.
    pub diag_samples: u64,
    /// Samples the observer missed (sequence gaps it saw on diag and force).
    pub missed: u64,
}

/// A running observer.
pub struct Observer {
    stop: Arc<AtomicBool>,
    handle: JoinHandle<anyhow::Result<Observed>>,
}

impl Observer {
    /// Subscribes (before any process starts, so nothing is missed) and starts the thread,
    /// at SCHED_FIFO `priority` when given (below every process of the loop, so it never
    /// delays the loop but is not starved by ordinary load either: a free-running lockstep
    /// walk on a busy machine otherwise outran its buffers).
    pub fn start(
        run: &RunId,
        settings: WalkSettings,
        warmup_ns: u64,
        priority: Option<u8>,
    ) -> anyhow::Result<Self> {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let run = run.clone();
        // iceoryx2 ports are not Send: the thread opens its own node and says when it has
        // subscribed.
        let (ready_tx, ready_rx) = std::sync::mpsc::channel::<Result<(), String>>();
        let handle = std::thread::Builder::new()
            .name("observer".into())
            .spawn(move || {
                // This thread only, as the supervisor's; a refusal is one warning and the
                // observer runs on the normal scheduler.
                let _rt = priority.and_then(|p| {
                    stance_rt::ThreadFifo::raise(p)
                        .inspect_err(|e| {
                            tracing::warn!("real-time setting not applied, continuing: {e}")
                        })
                        .ok()
                });
                let opened = (|| -> anyhow::Result<_> {
                    let ipc = Ipc::open(&run, "launcher-observer")?;
                    let diags =
                        ipc.subscriber::<ControllerDiag>(MAX_BUFFER, WaitStrategy::Event)?;
                    let forces = ipc.subscriber::<Force>(MAX_BUFFER, WaitStrategy::Spin)?;
                    let states = ipc.subscriber::<State>(MAX_BUFFER, WaitStrategy::Spin)?;
                    let truths = ipc.subscriber::<SimTruth>(MAX_BUFFER, WaitStrategy::Spin)?;
                    let mut acks = stance_process::AckPublisher::new(&ipc, Role::Launcher)?;
                    acks.announce();
                    Ok((ipc, diags, forces, states, truths, acks))
                })();
                let (_ipc, mut diags, mut forces, mut states, mut truths, mut acks) = match opened {
                    Ok(v) => {
                        let _ = ready_tx.send(Ok(()));
                        v
                    }
                    Err(e) => {
                        let _ = ready_tx.send(Err(format!("{e:#}")));
                        return Err(e);
                    }
                };
                let mut m = WalkMetrics::with_settings(settings, warmup_ns);
                let mut diag_samples = 0u64;
                loop {
                    let stopping = flag.load(Ordering::Acquire);
                    // Drain forces first: a force sample k precedes diag k.
                    while let Ok(Some(f)) = forces.try_next() {
                        m.push_force(&f);
                    }
                    let d = if stopping {
                        diags.try_next()
                    } else {
                        diags.wait_next(Deadline::In(IDLE_NS))
                    };
                    match d {
                        Ok(Some(d)) => {
                            diag_samples += 1;
                            m.push_diag(&d);
                            // Take everything else that is in: a reader that fell behind
                            // catches up here instead of one sample per wake-up.
                            while let Ok(Some(d)) = diags.try_next() {
                                diag_samples += 1;
                                m.push_diag(&d);
                            }
                        }
                        _ if stopping => break,
                        _ => {}
                    }
                    // The truth of cycle k is published last in cycle k: take the states
                    // first, then the truths, and acknowledge the newest truth.
                    while let Ok(Some(s)) = states.try_next() {
                        m.push_state(&s);
                    }
                    let mut newest = None;
                    while let Ok(Some(t)) = truths.try_next() {
                        newest = Some(t.header.seq);
                        m.push_truth(&t);
                    }
                    match newest {
                        Some(k) => acks.ack(k),
                        None => acks.remind(),
                    }
                }
                Ok(Observed {
                    walk: m.summary(),
                    diag_samples,
                    missed: diags.stats().seq_gaps
                        + forces.stats().seq_gaps
                        + states.stats().seq_gaps
                        + truths.stats().seq_gaps,
                })
            })?;
        match ready_rx.recv() {
            Ok(Ok(())) => Ok(Self { stop, handle }),
            Ok(Err(e)) => anyhow::bail!("observer: {e}"),
            Err(_) => anyhow::bail!("observer thread ended before subscribing"),
        }
    }

    /// Takes what is left in the buffers, stops, and returns what was seen.
    pub fn finish(self) -> Observed {
        self.stop.store(true, Ordering::Release);
        match self.handle.join() {
            Ok(Ok(o)) => o,
            Ok(Err(e)) => {
                tracing::warn!("observer: {e:#}");
                Observed::default()
            }
            Err(_) => {
                tracing::warn!("observer thread panicked; no walking metrics");
                Observed::default()
            }
        }
    }
}
