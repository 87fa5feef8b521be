//! The forwarder: one Foxglove channel per topic (the recording's schema), and the thread
//! that encodes samples for the channels a viewer subscribes to.

use std::sync::Arc;

use anyhow::Context;
use crossbeam::channel::{Receiver, Sender, TrySendError};
use foxglove::{ChannelBuilder, PartialMetadata, RawChannel, Schema};
use stance_record::{AnySample, MESSAGE_ENCODING, SCHEMA_ENCODING};
use stance_tap::Sink;

/// One Foxglove channel per topic, indexed like the taps' topics.
pub struct Channels {
    channels: Vec<Arc<RawChannel>>,
}

impl core::fmt::Debug for Channels {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Channels")
            .field("channels", &self.channels.len())
            .finish()
    }
}

impl Channels {
    /// Declares a channel for each `(topic, sample of its type)`: message encoding `json`,
    /// schema `stance.<Type>` in `jsonschema`, the same as the MCAP file's.
    pub fn declare(declared: &[(String, AnySample)]) -> anyhow::Result<Self> {
        let mut channels = Vec::with_capacity(declared.len());
        for (topic, like) in declared {
            let schema = like
                .schema_json()
                .with_context(|| format!("the schema of {topic}"))?;
            let ch = ChannelBuilder::new(topic.as_str())
                .message_encoding(MESSAGE_ENCODING)
                .schema(Schema::new(like.schema_name(), SCHEMA_ENCODING, schema))
                .build_raw()
                .with_context(|| format!("declaring the Foxglove channel {topic}"))?;
            channels.push(ch);
        }
        Ok(Self { channels })
    }

    /// Encodes and logs what arrives on `rx` until the reader is gone; log time is the
    /// sample's `publish_ns` on the run's time base (Unix epoch ns, as in the recording).
    /// Returns the samples served (encoded for at least one viewer).
    pub fn forward(&self, rx: &Receiver<(u16, AnySample)>, time_base_ns: i64) -> u64 {
        let mut buf = Vec::with_capacity(4096);
        let mut served = 0;
        while let Ok((i, sample)) = rx.recv() {
            let Some(ch) = self.channels.get(usize::from(i)) else {
                continue;
            };
            if !ch.has_sinks() {
                continue;
            }
            buf.clear();
            if sample.encode_json(&mut buf).is_err() {
                continue;
            }
            let log_time =
                stance_rt::time_base::to_unix_ns(sample.header().publish_ns, time_base_ns);
            ch.log_with_meta(
                &buf,
                PartialMetadata {
                    log_time: Some(log_time),
                },
            );
            served += 1;
        }
        served
    }
}

/// The queue from the reader to a forwarder: (topic number, sample).
pub type ToForwarder = Sender<(u16, AnySample)>;

/// The taps' sink: the forwarders' bounded queues, never waited on. A sample goes to the
/// Foxglove forwarder, and to the Zenoh forwarder if its topic is selected; it counts as
/// dropped if a queue that should take it is full.
#[derive(Debug)]
pub struct Fanout<'a> {
    /// The Foxglove forwarder's queue.
    pub foxglove: Option<&'a ToForwarder>,
    /// The Zenoh forwarder's queue, and which topics it takes.
    pub zenoh: Option<(&'a ToForwarder, &'a [bool])>,
}

fn offer_to(tx: &ToForwarder, topic: u16, sample: AnySample) -> bool {
    match tx.try_send((topic, sample)) {
        Ok(()) => true,
        Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => false,
    }
}

impl Sink for Fanout<'_> {
    fn offer(&mut self, topic: u16, sample: AnySample) -> bool {
        let mut taken = true;
        if let Some(tx) = self.foxglove {
            taken &= offer_to(tx, topic, sample);
        }
        if let Some((tx, selected)) = self.zenoh
            && selected.get(usize::from(topic)).copied().unwrap_or(false)
        {
            taken &= offer_to(tx, topic, sample);
        }
        taken
    }
}
