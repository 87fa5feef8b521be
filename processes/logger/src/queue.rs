//! The reader → writer queue: what the taps hand the writer thread.

use crossbeam::channel::{Sender, TrySendError};
use stance_record::AnySample;
use stance_tap::Sink;

/// What the reader hands the writer.
// Nearly every message is a sample: boxing it to shrink the rare `Finish` would allocate once
// per sample.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum ToWriter {
    /// A sample on topic number `.0` (index into `Taps::topics`).
    Sample(u16, AnySample),
    /// The run is over: the final drop counts per topic; finish the file.
    Finish(Vec<(String, u64)>),
}

/// The taps' sink: the writer's bounded queue.
#[derive(Debug)]
pub struct Queue<'a> {
    /// The writer's queue.
    pub tx: &'a Sender<ToWriter>,
    /// Wait for room instead of dropping (lockstep: the cycle owner waits for the logger's
    /// acknowledgements, so the logger may make it wait).
    pub block: bool,
}

impl Sink for Queue<'_> {
    fn offer(&mut self, topic: u16, sample: AnySample) -> bool {
        let msg = ToWriter::Sample(topic, sample);
        if self.block {
            self.tx.send(msg).is_ok()
        } else {
            match self.tx.try_send(msg) {
                Ok(()) => true,
                Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => false,
            }
        }
    }
}
