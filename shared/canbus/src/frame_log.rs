//! The frame log: every frame can-io sends and receives (drive commands and replies, sensor
//! frames, error frames, unknown ids), written in the candump `-l` format of can-utils.
//!
//! The cycle must not wait for a disk, format text or allocate, so the work is split:
//! [`LoggingBus`] wraps the back end and, for every frame that went out or came in, pushes a
//! [`LoggedFrame`] (`Copy`, ~80 bytes) into a bounded lock-free queue
//! ([`crossbeam::queue::ArrayQueue`], preallocated). A writer thread pops, formats with
//! [`crate::candump::write_line`] and writes through a buffer. When the queue is full the
//! frame is dropped and counted ([`FrameRecorder::dropped`]); can-io adds the count to its
//! `health.dropped_samples` and prints it at exit.
//!
//! Time stamps are the back end's stamp of each frame ([`Bus::last_frame_ns`]: on the
//! virtual bus the wire header's publish time, which the logger's `can/<bus>` channel also
//! records) or its clock (CLOCK_MONOTONIC on real back ends), shifted by the run's time base
//! (`stance_rt::time_base`, CLOCK_REALTIME − CLOCK_MONOTONIC measured once by the launcher),
//! so the log reads in wall-clock seconds like candump's, the intervals stay monotonic, and
//! its lines match the run's MCAP recording to the microsecond.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use crossbeam::queue::ArrayQueue;
use stance_can::CanFrame;
use stance_can::config::CanConfig;

use crate::bus::{Bus, BusError};
use crate::candump::write_line;

/// One frame handed from the cycle to the writer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LoggedFrame {
    /// When it was sent or received, on the back end's clock (ns).
    pub t_ns: u64,
    /// The frame.
    pub frame: CanFrame,
}

#[derive(Debug)]
struct Shared {
    queue: ArrayQueue<LoggedFrame>,
    dropped: AtomicU64,
    stop: AtomicBool,
}

/// The cycle's side of the log: pushes frames, never blocks, never allocates.
#[derive(Debug, Clone)]
pub struct FrameRecorder {
    shared: Arc<Shared>,
}

impl FrameRecorder {
    /// Queues `frame` seen at `t_ns`; counts it as dropped when the queue is full.
    pub fn record(&self, t_ns: u64, frame: &CanFrame) {
        let f = LoggedFrame {
            t_ns,
            frame: *frame,
        };
        if self.shared.queue.push(f).is_err() {
            self.shared.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// Frames the queue could not take since the log was opened.
    pub fn dropped(&self) -> u64 {
        self.shared.dropped.load(Ordering::Relaxed)
    }
}

/// What the writer did, returned by [`FrameLog::finish`].
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct FrameLogStats {
    /// Lines written.
    pub written: u64,
    /// Frames the queue could not take (the cycle produced them faster than the writer).
    pub dropped: u64,
    /// Frames lost after a write error (the writer keeps draining so the cycle never
    /// notices); the first error is in `error`.
    pub lost_to_io: u64,
    /// The first write error, if any.
    pub error: Option<String>,
}

/// Why a frame log could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum FrameLogError {
    /// The file or its directory could not be created.
    #[error("can.log: cannot create {path}: {source}")]
    Create {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: io::Error,
    },
    /// The writer thread could not be started.
    #[error("can.log: cannot start the writer thread: {0}")]
    Thread(io::Error),
}

/// The writer's side: owns the thread; [`FrameLog::finish`] drains the queue and closes.
#[derive(Debug)]
pub struct FrameLog {
    shared: Arc<Shared>,
    writer: Option<JoinHandle<FrameLogStats>>,
    path: Option<PathBuf>,
}

/// How long the writer sleeps when the queue is empty. A 1 kHz leg produces a few frames
/// per millisecond, so with the default queue this is far from a drop.
const IDLE: Duration = Duration::from_millis(2);

impl FrameLog {
    /// Starts a writer that formats frames onto `out` as bus `interface`, shifting every
    /// time stamp by `offset_ns`; `capacity` frames may wait in the queue.
    pub fn spawn<W: Write + Send + 'static>(
        out: W,
        interface: &str,
        capacity: usize,
        offset_ns: i64,
    ) -> Result<(Self, FrameRecorder), FrameLogError> {
        let shared = Arc::new(Shared {
            queue: ArrayQueue::new(capacity.max(1)),
            dropped: AtomicU64::new(0),
            stop: AtomicBool::new(false),
        });
        let s = Arc::clone(&shared);
        let interface = interface.to_string();
        let writer = std::thread::Builder::new()
            .name("can-frame-log".into())
            .spawn(move || write_loop(&s, BufWriter::new(out), &interface, offset_ns))
            .map_err(FrameLogError::Thread)?;
        let recorder = FrameRecorder {
            shared: Arc::clone(&shared),
        };
        Ok((
            Self {
                shared,
                writer: Some(writer),
                path: None,
            },
            recorder,
        ))
    }

    /// Creates `path` (and its directory), truncating an old file, and starts the writer
    /// with wall-clock time stamps.
    pub fn create(
        path: &Path,
        interface: &str,
        capacity: usize,
    ) -> Result<(Self, FrameRecorder), FrameLogError> {
        let err = |source| FrameLogError::Create {
            path: path.to_path_buf(),
            source,
        };
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(err)?;
        }
        let file = File::create(path).map_err(err)?;
        // The run's time base, so that the log lines up with the run's MCAP recording.
        let (offset, _) = stance_rt::time_base::run_offset_ns();
        let (mut log, rec) = Self::spawn(file, interface, capacity, offset)?;
        log.path = Some(path.to_path_buf());
        Ok((log, rec))
    }

    /// The log `can.log` asks for in run `run_id`, or `None` when it is off.
    pub fn open_configured(
        can: &CanConfig,
        run_id: &str,
    ) -> Result<Option<(Self, FrameRecorder)>, FrameLogError> {
        can.log
            .as_ref()
            .map(|l| Self::create(&l.path_for(run_id), &can.bus, l.queue))
            .transpose()
    }

    /// The file, when created by [`Self::create`].
    pub fn path(&self) -> Option<&Path> {
        self.path.as_deref()
    }

    /// Frames dropped so far.
    pub fn dropped(&self) -> u64 {
        self.shared.dropped.load(Ordering::Relaxed)
    }

    /// Writes what is still queued, flushes and stops the writer. Frames recorded after
    /// this call are dropped (counted).
    pub fn finish(mut self) -> FrameLogStats {
        self.stop_writer()
    }

    fn stop_writer(&mut self) -> FrameLogStats {
        self.shared.stop.store(true, Ordering::Release);
        let mut stats = match self.writer.take().map(JoinHandle::join) {
            Some(Ok(s)) => s,
            Some(Err(_)) => FrameLogStats {
                error: Some("the writer thread panicked".into()),
                ..FrameLogStats::default()
            },
            None => FrameLogStats::default(),
        };
        stats.dropped = self.dropped();
        stats
    }
}

impl Drop for FrameLog {
    fn drop(&mut self) {
        if self.writer.is_some() {
            let _ = self.stop_writer();
        }
    }
}

fn write_loop<W: Write>(
    s: &Shared,
    mut out: BufWriter<W>,
    interface: &str,
    offset_ns: i64,
) -> FrameLogStats {
    let mut stats = FrameLogStats::default();
    let mut line = String::with_capacity(256);
    let mut reported_drops = 0u64;
    let mut unflushed = false;
    loop {
        // Read the flag before draining: whatever was pushed before `finish` is written.
        let stopping = s.stop.load(Ordering::Acquire);
        while let Some(f) = s.queue.pop() {
            if stats.error.is_some() {
                stats.lost_to_io += 1;
                continue;
            }
            line.clear();
            let t = (i128::from(f.t_ns) + i128::from(offset_ns)).clamp(0, u64::MAX as i128);
            // Writing into a String cannot fail.
            let _ = write_line(&mut line, t as u64, interface, &f.frame);
            line.push('\n');
            match out.write_all(line.as_bytes()) {
                Ok(()) => {
                    stats.written += 1;
                    unflushed = true;
                }
                Err(e) => {
                    tracing::error!("can-io: frame log: write failed, frames are lost: {e}");
                    stats.error = Some(e.to_string());
                    stats.lost_to_io += 1;
                }
            }
        }
        let dropped = s.dropped.load(Ordering::Relaxed);
        if dropped > reported_drops {
            tracing::warn!(
                "can-io: frame log: {} frames dropped (queue full; {dropped} in total): raise can.log_queue",
                dropped - reported_drops
            );
            reported_drops = dropped;
        }
        if unflushed && stats.error.is_none() {
            if let Err(e) = out.flush() {
                tracing::error!("can-io: frame log: flush failed: {e}");
                stats.error = Some(e.to_string());
            }
            unflushed = false;
        }
        if stopping {
            return stats;
        }
        std::thread::sleep(IDLE);
    }
}

/// A back end whose traffic is recorded: every frame sent successfully and every frame
/// received goes to the [`FrameRecorder`] (when there is one) with the back end's time.
#[derive(Debug)]
pub struct LoggingBus<B> {
    inner: B,
    recorder: Option<FrameRecorder>,
}

impl<B: Bus> LoggingBus<B> {
    /// Wraps `inner`; `None` records nothing.
    pub fn new(inner: B, recorder: Option<FrameRecorder>) -> Self {
        Self { inner, recorder }
    }

    /// The wrapped back end.
    pub fn inner_mut(&mut self) -> &mut B {
        &mut self.inner
    }

    /// The back end's stamp of the frame just sent or received, else its clock now.
    fn frame_time(&self) -> u64 {
        self.inner
            .last_frame_ns()
            .unwrap_or_else(|| self.inner.now_ns())
    }

    /// Frames the log could not take (0 without a log).
    pub fn log_dropped(&self) -> u64 {
        self.recorder.as_ref().map_or(0, FrameRecorder::dropped)
    }
}

impl<B: Bus> Bus for LoggingBus<B> {
    fn send(&mut self, frame: &CanFrame) -> Result<(), BusError> {
        let r = self.inner.send(frame);
        if let (Ok(()), Some(rec)) = (&r, &self.recorder) {
            rec.record(self.frame_time(), frame);
        }
        r
    }

    fn recv_until(&mut self, deadline_ns: u64) -> Result<Option<CanFrame>, BusError> {
        let r = self.inner.recv_until(deadline_ns);
        if let (Ok(Some(f)), Some(rec)) = (&r, &self.recorder) {
            rec.record(self.frame_time(), f);
        }
        r
    }

    fn now_ns(&self) -> u64 {
        self.inner.now_ns()
    }

    fn last_frame_ns(&self) -> Option<u64> {
        self.inner.last_frame_ns()
    }
}
