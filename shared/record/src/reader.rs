//! Reads a recording back: a streaming pass over the records ([`RecordReader`]) and the
//! whole file in memory, grouped by topic ([`Recording`]).
//!
//! Both read the file front to back with the mcap crate's linear reader and need neither
//! the summary nor the footer, so a file whose writer was killed (SIGKILL, power loss) reads
//! up to its last complete chunk: the reader stops at the first record it cannot take (a
//! half-written chunk) and reports the file as incomplete instead of failing.

use std::collections::{BTreeMap, HashMap};
use std::io::{ErrorKind, Read};
use std::sync::Arc;

use mcap::records::Record;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use crate::topics::{AnySample, Recordable};
use crate::{DecodeError, ReadError, codec, topics::can_topic};

/// Longest record the reader takes (bytes): far above a chunk (256 KiB) or an attachment.
const RECORD_LIMIT: usize = 1 << 30;

/// A channel of the file: one topic.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelInfo {
    /// Topic name.
    pub topic: String,
    /// Message encoding (`json`).
    pub message_encoding: String,
    /// Schema name (`stance.<Type>`).
    pub schema_name: String,
    /// Schema encoding (`jsonschema`).
    pub schema_encoding: String,
    /// Schema text.
    pub schema: Arc<[u8]>,
    /// Channel metadata.
    pub metadata: BTreeMap<String, String>,
}

/// One message as stored.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawMessage {
    /// Its channel.
    pub channel: Arc<ChannelInfo>,
    /// Log time: the sample's `header.publish_ns` (CLOCK_MONOTONIC ns).
    pub log_time: u64,
    /// Publish time: the sample's `header.origin_ns`, the stamp of its cycle (ns).
    pub publish_time: u64,
    /// Index of the message in its channel, from 0.
    pub sequence: u32,
    /// The JSON text.
    pub data: Vec<u8>,
}

impl RawMessage {
    /// Decodes the message as `T`.
    pub fn decode<T: Recordable>(&self) -> Result<T, DecodeError> {
        if self.channel.schema_name != T::SCHEMA_NAME {
            return Err(DecodeError::WrongType {
                topic: self.channel.topic.clone(),
                has: self.channel.schema_name.clone(),
                asked: T::SCHEMA_NAME,
            });
        }
        codec::decode(&self.data).map_err(|error| DecodeError::Json {
            schema: T::SCHEMA_NAME.to_owned(),
            error,
        })
    }

    /// Decodes the message as whatever its schema names.
    pub fn decode_any(&self) -> Result<AnySample, DecodeError> {
        AnySample::decode(&self.channel.schema_name, &self.data)
    }
}

/// An attachment (a file stored in the recording).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AttachmentEntry {
    /// File name.
    pub name: String,
    /// Media type (`application/toml`, …).
    pub media_type: String,
    /// Time stamp (ns).
    pub log_time: u64,
    /// Content.
    pub data: Vec<u8>,
}

/// What a pass over the file yields, in file order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Entry {
    /// A message.
    Message(RawMessage),
    /// A metadata record.
    Metadata {
        /// Record name.
        name: String,
        /// Its key–value pairs.
        entries: BTreeMap<String, String>,
    },
    /// An attachment.
    Attachment(AttachmentEntry),
}

/// A streaming pass over the records of a file read from `R`.
pub struct RecordReader<R: Read> {
    source: R,
    linear: LinearReader,
    schemas: Schemas,
    channels: HashMap<u16, Arc<ChannelInfo>>,
    done: bool,
    footer: bool,
    stopped: Option<String>,
}

impl<R: Read> core::fmt::Debug for RecordReader<R> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("RecordReader")
            .field("channels", &self.channels.len())
            .field("footer", &self.footer)
            .field("stopped", &self.stopped)
            .finish()
    }
}

impl<R: Read> RecordReader<R> {
    /// A pass over `source`, which must start at the file's magic.
    pub fn new(source: R) -> Self {
        let options = LinearReaderOptions::default()
            .with_skip_end_magic(true)
            // A chunk yields nothing until its CRC checks: a half-written chunk gives no
            // messages rather than some.
            .with_prevalidate_chunk_crcs(true)
            // The writer's placeholder length of an unfinished chunk is u64::MAX: refuse it
            // instead of waiting for that much data.
            .with_record_length_limit(RECORD_LIMIT);
        Self {
            source,
            linear: LinearReader::new_with_options(options),
            schemas: HashMap::new(),
            channels: HashMap::new(),
            done: false,
            footer: false,
            stopped: None,
        }
    }

    /// Whether the pass reached the footer (the writer finished the file).
    pub fn complete(&self) -> bool {
        self.footer
    }

    /// Why the pass stopped before the footer (a truncated or damaged file), if it did.
    pub fn stopped_by(&self) -> Option<&str> {
        self.stopped.as_deref()
    }

    /// The channels seen so far.
    pub fn channels(&self) -> impl Iterator<Item = &Arc<ChannelInfo>> {
        self.channels.values()
    }

    /// The next entry; `Ok(None)` at the end of the file or at the first damaged record of
    /// a truncated file (see [`RecordReader::stopped_by`]). Errors are I/O errors of the
    /// source and records that contradict the format (a message on an unknown channel).
    pub fn next_entry(&mut self) -> Result<Option<Entry>, ReadError> {
        while !self.done {
            let Some(event) = self.linear.next_event() else {
                self.done = true;
                break;
            };
            let event = match event {
                Ok(e) => e,
                Err(e) => {
                    self.stop(e.to_string());
                    break;
                }
            };
            match event {
                LinearReadEvent::ReadRequest(need) => {
                    let n = loop {
                        match self.source.read(self.linear.insert(need)) {
                            Ok(n) => break n,
                            Err(e) if e.kind() == ErrorKind::Interrupted => continue,
                            Err(e) => return Err(ReadError::Io(e)),
                        }
                    };
                    self.linear.notify_read(n);
                }
                LinearReadEvent::Record { opcode, data } => {
                    let record = match mcap::parse_record(opcode, data) {
                        Ok(r) => r,
                        Err(e) => {
                            let why = format!("record 0x{opcode:02x}: {e}");
                            self.stop(why);
                            break;
                        }
                    };
                    if let Some(entry) = take(
                        &mut self.schemas,
                        &mut self.channels,
                        &mut self.footer,
                        record,
                    )? {
                        return Ok(Some(entry));
                    }
                }
            }
        }
        Ok(None)
    }

    fn stop(&mut self, why: String) {
        self.done = true;
        if !self.footer {
            self.stopped = Some(why);
        }
    }
}

type Schemas = HashMap<u16, (String, String, Arc<[u8]>)>;

/// Files a schema or channel away, or turns a record into an entry.
fn take(
    schemas: &mut Schemas,
    channels: &mut HashMap<u16, Arc<ChannelInfo>>,
    footer: &mut bool,
    record: Record<'_>,
) -> Result<Option<Entry>, ReadError> {
    match record {
        Record::Schema { header, data } => {
            schemas.insert(header.id, (header.name, header.encoding, data.into()));
        }
        Record::Channel(c) => {
            let (schema_name, schema_encoding, schema) = match schemas.get(&c.schema_id) {
                Some((n, e, d)) => (n.clone(), e.clone(), d.clone()),
                None if c.schema_id == 0 => (String::new(), String::new(), Arc::from([])),
                None => {
                    return Err(ReadError::Format(format!(
                        "channel {} ({}) names schema {}, which comes nowhere before it",
                        c.id, c.topic, c.schema_id
                    )));
                }
            };
            channels.entry(c.id).or_insert_with(|| {
                Arc::new(ChannelInfo {
                    topic: c.topic,
                    message_encoding: c.message_encoding,
                    schema_name,
                    schema_encoding,
                    schema,
                    metadata: c.metadata,
                })
            });
        }
        Record::Message { header, data } => {
            let Some(channel) = channels.get(&header.channel_id) else {
                return Err(ReadError::Format(format!(
                    "a message on channel {}, which comes nowhere before it",
                    header.channel_id
                )));
            };
            return Ok(Some(Entry::Message(RawMessage {
                channel: channel.clone(),
                log_time: header.log_time,
                publish_time: header.publish_time,
                sequence: header.sequence,
                data: data.into_owned(),
            })));
        }
        Record::Metadata(m) => {
            return Ok(Some(Entry::Metadata {
                name: m.name,
                entries: m.metadata,
            }));
        }
        Record::Attachment { header, data, .. } => {
            return Ok(Some(Entry::Attachment(AttachmentEntry {
                name: header.name,
                media_type: header.media_type,
                log_time: header.log_time,
                data: data.into_owned(),
            })));
        }
        Record::Footer(_) => {
            *footer = true;
        }
        _ => {}
    }
    Ok(None)
}

impl<R: Read> Iterator for RecordReader<R> {
    type Item = Result<Entry, ReadError>;
    fn next(&mut self) -> Option<Self::Item> {
        self.next_entry().transpose()
    }
}

/// A sample with the times it was logged under.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timed<T> {
    /// Log time (`header.publish_ns`, ns; plus the file's `time_base` offset when it has one:
    /// Unix epoch ns).
    pub log_time: u64,
    /// Publish time (`header.origin_ns`, ns; on the same base).
    pub publish_time: u64,
    /// The sample.
    pub sample: T,
}

/// A whole recording in memory, messages grouped by topic in publish order.
#[derive(Debug, Clone, Default)]
pub struct Recording {
    /// Channels by topic.
    pub channels: BTreeMap<String, Arc<ChannelInfo>>,
    /// Messages by topic, ordered by log time (= publish time of the sample; stable, so
    /// messages of equal time keep their file order).
    pub messages: BTreeMap<String, Vec<RawMessage>>,
    /// Metadata records in file order.
    pub metadata: Vec<(String, BTreeMap<String, String>)>,
    /// Attachments in file order.
    pub attachments: Vec<AttachmentEntry>,
    /// Whether the file was finished (footer present).
    pub complete: bool,
    /// Why reading stopped early (truncated file), if it did.
    pub stopped_by: Option<String>,
}

impl Recording {
    /// Reads a whole file from `source`; a truncated file gives what it holds, with
    /// `complete == false`.
    pub fn read<R: Read>(source: R) -> Result<Self, ReadError> {
        let mut reader = RecordReader::new(source);
        let mut rec = Recording::default();
        while let Some(entry) = reader.next_entry()? {
            match entry {
                Entry::Message(m) => rec
                    .messages
                    .entry(m.channel.topic.clone())
                    .or_default()
                    .push(m),
                Entry::Metadata { name, entries } => rec.metadata.push((name, entries)),
                Entry::Attachment(a) => rec.attachments.push(a),
            }
        }
        for ch in reader.channels() {
            rec.channels.insert(ch.topic.clone(), ch.clone());
        }
        for list in rec.messages.values_mut() {
            list.sort_by_key(|m| m.log_time);
        }
        rec.complete = reader.complete();
        rec.stopped_by = reader.stopped_by().map(str::to_owned);
        Ok(rec)
    }

    /// Topics with a channel in the file.
    pub fn topics(&self) -> impl Iterator<Item = &str> {
        self.channels.keys().map(String::as_str)
    }

    /// Messages on `topic` (empty if none).
    pub fn raw(&self, topic: &str) -> &[RawMessage] {
        self.messages.get(topic).map(Vec::as_slice).unwrap_or(&[])
    }

    /// The samples of `T` on its topic, in publish order.
    pub fn samples<T: Recordable>(&self) -> Result<Vec<Timed<T>>, DecodeError> {
        self.samples_on(T::TOPIC)
    }

    /// The samples of `T` on `topic`, in publish order.
    pub fn samples_on<T: Recordable>(&self, topic: &str) -> Result<Vec<Timed<T>>, DecodeError> {
        self.raw(topic)
            .iter()
            .map(|m| {
                Ok(Timed {
                    log_time: m.log_time,
                    publish_time: m.publish_time,
                    sample: m.decode::<T>()?,
                })
            })
            .collect()
    }

    /// The frames of CAN bus `bus`, in publish order.
    pub fn can_frames(&self, bus: &str) -> Result<Vec<Timed<stance_msgs::CanFrame>>, DecodeError> {
        self.samples_on(&can_topic(bus))
    }

    /// The first metadata record called `name`.
    pub fn metadata(&self, name: &str) -> Option<&BTreeMap<String, String>> {
        self.metadata
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, m)| m)
    }

    /// The first attachment called `name`.
    pub fn attachment(&self, name: &str) -> Option<&AttachmentEntry> {
        self.attachments.iter().find(|a| a.name == name)
    }
}
