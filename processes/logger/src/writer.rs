//! The writer side: takes samples off the queue and writes the MCAP file, closing a chunk at
//! least every [`crate::CHUNK_PERIOD_NS`] so that a crash loses at most that much.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::Context;
use crossbeam::channel::{Receiver, RecvTimeoutError};
use stance_record::{AnySample, RecordWriter, WriterOptions};

use crate::queue::ToWriter;

/// What goes into the file besides the samples.
#[derive(Debug, Clone, Default)]
pub struct RunInfo {
    /// Metadata record `versions` (stance version, git revision if known, …).
    pub versions: BTreeMap<String, String>,
    /// Metadata record `run` (run id, configuration path, process name, …).
    pub run: BTreeMap<String, String>,
    /// The configuration file: name and text (an attachment).
    pub config: Option<(String, String)>,
    /// Time stamp of the attachment (CLOCK_MONOTONIC ns).
    pub start_ns: u64,
    /// The run's time base (CLOCK_REALTIME − CLOCK_MONOTONIC, ns) and where it came from
    /// (`run`: the launcher's; `own`): the file's log and publish times are on the Unix epoch.
    pub time_base: Option<(i64, &'static str)>,
}

/// What the writer did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct WriterReport {
    /// Messages written per topic.
    pub written: BTreeMap<String, u64>,
    /// Whether the file was finished (summary and footer written).
    pub finished: bool,
}

/// An open recording.
pub struct FileWriter {
    path: PathBuf,
    writer: RecordWriter<BufWriter<File>>,
    topics: Vec<String>,
    chunk_period: Duration,
}

impl core::fmt::Debug for FileWriter {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("FileWriter")
            .field("path", &self.path)
            .finish()
    }
}

impl FileWriter {
    /// Creates `path` (and its directory), declares a channel per topic, writes the metadata
    /// and the configuration attachment.
    pub fn create(
        path: &Path,
        declared: &[(String, AnySample)],
        info: &RunInfo,
        chunk_period: Duration,
    ) -> anyhow::Result<Self> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("creating the directory {}", dir.display()))?;
        }
        let file = File::create(path).with_context(|| format!("creating {}", path.display()))?;
        let mut writer = RecordWriter::new(BufWriter::new(file), WriterOptions::default())?;
        if let Some((offset, source)) = info.time_base {
            writer.set_time_base(offset, source)?;
        }
        for (topic, like) in declared {
            writer.add_channel_like(topic, like)?;
        }
        writer.metadata("versions", info.versions.clone())?;
        writer.metadata("run", info.run.clone())?;
        if let Some((name, text)) = &info.config {
            let at = info.time_base.map_or(info.start_ns, |(offset, _)| {
                stance_rt::time_base::to_unix_ns(info.start_ns, offset)
            });
            writer.attach(name, "application/toml", at, text.as_bytes())?;
        }
        // Channels, metadata and configuration reach the disk at once.
        writer.close_chunk()?;
        Ok(Self {
            path: path.to_path_buf(),
            writer,
            topics: declared.iter().map(|(t, _)| t.clone()).collect(),
            chunk_period,
        })
    }

    /// Writes what arrives on `rx` until [`ToWriter::Finish`] (or the reader is gone), then
    /// the `drops` metadata, summary and footer.
    pub fn run(mut self, rx: &Receiver<ToWriter>) -> anyhow::Result<WriterReport> {
        let mut last_close = Instant::now();
        let mut dirty = false;
        let mut drops = None;
        loop {
            let wait = self.chunk_period.saturating_sub(last_close.elapsed());
            match rx.recv_timeout(wait) {
                Ok(ToWriter::Sample(i, sample)) => {
                    let topic = self
                        .topics
                        .get(usize::from(i))
                        .with_context(|| format!("topic number {i} was never declared"))?;
                    self.writer.write_any(topic, &sample)?;
                    dirty = true;
                }
                Ok(ToWriter::Finish(d)) => {
                    drops = Some(d);
                    break;
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => break,
            }
            if last_close.elapsed() >= self.chunk_period {
                if dirty {
                    self.writer.close_chunk()?;
                    dirty = false;
                }
                last_close = Instant::now();
            }
        }
        let written = self.writer.counts();
        let entries = drops
            .unwrap_or_default()
            .into_iter()
            .map(|(t, n)| (t, n.to_string()))
            .collect();
        self.writer.metadata("drops", entries)?;
        let out = self
            .writer
            .finish()
            .with_context(|| format!("finishing {}", self.path.display()))?;
        let file = out
            .into_inner()
            .map_err(|e| e.into_error())
            .with_context(|| format!("flushing {}", self.path.display()))?;
        file.sync_all()
            .with_context(|| format!("syncing {}", self.path.display()))?;
        Ok(WriterReport {
            written,
            finished: true,
        })
    }
}
