//! Writes samples into an MCAP file: one channel per topic, one JSON Schema per sample type,
//! chunked and compressed.

use std::collections::{BTreeMap, HashMap};
use std::io::{Seek, Write};

use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, Compression, WriteOptions};

use crate::topics::{AnySample, Recordable, with_sample};
use crate::{MESSAGE_ENCODING, SCHEMA_ENCODING, WriteError, codec, schema};

/// How the file is chunked and compressed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WriterOptions {
    /// Compression of the chunks.
    pub compression: Codec,
    /// A chunk is closed once it holds this many uncompressed bytes. Everything up to the
    /// last closed chunk survives a crash of the writer, so keep it small.
    pub chunk_bytes: u64,
}

impl Default for WriterOptions {
    fn default() -> Self {
        Self {
            compression: Codec::Zstd,
            chunk_bytes: 256 * 1024,
        }
    }
}

/// Chunk compression.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Codec {
    /// No compression.
    None,
    /// Zstandard (best ratio).
    Zstd,
    /// LZ4 (fastest).
    Lz4,
}

/// The mcap crate's options for `options` (shared with [`crate::recover`]).
pub(crate) fn mcap_options(options: WriterOptions) -> WriteOptions {
    let compression = match options.compression {
        Codec::None => None,
        Codec::Zstd => Some(Compression::Zstd),
        Codec::Lz4 => Some(Compression::Lz4),
    };
    WriteOptions::new()
        .compression(compression)
        .chunk_size(Some(options.chunk_bytes))
        .profile("")
        .library(concat!("stance-record ", env!("CARGO_PKG_VERSION")))
        // Compress on the writer's own thread: the machine's other CPU belongs to the loop.
        .compression_threads(0)
}

/// An MCAP file being written.
pub struct RecordWriter<W: Write + Seek> {
    mcap: mcap::Writer<W>,
    schemas: HashMap<&'static str, u16>,
    channels: HashMap<String, Channel>,
    buf: Vec<u8>,
    /// Added to the monotonic header stamps for the MCAP log and publish times (ns; 0 keeps
    /// them on CLOCK_MONOTONIC). See [`RecordWriter::set_time_base`].
    time_base_ns: i64,
}

/// Name of the metadata record that gives a file's time base.
pub const TIME_BASE_RECORD: &str = "time_base";

struct Channel {
    id: u16,
    schema: &'static str,
    next_sequence: u32,
    count: u64,
}

impl<W: Write + Seek> core::fmt::Debug for RecordWriter<W> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("RecordWriter")
            .field("channels", &self.channels.len())
            .finish()
    }
}

impl<W: Write + Seek> RecordWriter<W> {
    /// Starts a file on `out` (header record written at once).
    pub fn new(out: W, options: WriterOptions) -> Result<Self, WriteError> {
        Ok(Self {
            mcap: mcap_options(options).create(out)?,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            buf: Vec::with_capacity(4096),
            time_base_ns: 0,
        })
    }

    /// Puts the MCAP log and publish times on the Unix epoch: every header stamp (CLOCK_MONOTONIC
    /// ns) plus `offset_ns` (CLOCK_REALTIME − CLOCK_MONOTONIC of the run), so that viewers show
    /// dates and two files of one run line up. Writes the [`TIME_BASE_RECORD`] metadata record
    /// (`unix_minus_monotonic_ns`, and `source` as given). Call before the first channel; the
    /// samples themselves keep their monotonic stamps.
    pub fn set_time_base(&mut self, offset_ns: i64, source: &str) -> Result<(), WriteError> {
        self.time_base_ns = offset_ns;
        self.metadata(
            TIME_BASE_RECORD,
            BTreeMap::from([
                ("unix_minus_monotonic_ns".to_owned(), offset_ns.to_string()),
                ("source".to_owned(), source.to_owned()),
                (
                    "mapping".to_owned(),
                    "log_time = header.publish_ns + offset, publish_time = header.origin_ns + offset"
                        .to_owned(),
                ),
            ]),
        )
    }

    fn on_time_base(&self, stamp_ns: u64) -> u64 {
        (stamp_ns as i128 + self.time_base_ns as i128).clamp(0, u64::MAX as i128) as u64
    }

    /// Declares the channel of `topic` carrying `T` (done by the first write otherwise), so
    /// that the file lists it even if nothing arrives on it.
    pub fn add_channel<T: Recordable>(&mut self, topic: &str) -> Result<(), WriteError> {
        self.channel::<T>(topic).map(|_| ())
    }

    /// Declares the channel of `topic` carrying the type of `like`.
    pub fn add_channel_like(&mut self, topic: &str, like: &AnySample) -> Result<(), WriteError> {
        fn add<W: Write + Seek, T: Recordable>(
            w: &mut RecordWriter<W>,
            topic: &str,
            _: &T,
        ) -> Result<(), WriteError> {
            w.add_channel::<T>(topic)
        }
        with_sample!(like, s => add(self, topic, s))
    }

    fn channel<T: Recordable>(&mut self, topic: &str) -> Result<&mut Channel, WriteError> {
        if !self.channels.contains_key(topic) {
            let schema_id = match self.schemas.get(T::SCHEMA_NAME) {
                Some(&id) => id,
                None => {
                    let text = schema::schema_text::<T>()?;
                    let id = self
                        .mcap
                        .add_schema(T::SCHEMA_NAME, SCHEMA_ENCODING, &text)?;
                    self.schemas.insert(T::SCHEMA_NAME, id);
                    id
                }
            };
            let clock = if self.time_base_ns == 0 {
                "CLOCK_MONOTONIC"
            } else {
                "Unix epoch: CLOCK_MONOTONIC + the time_base record's offset"
            };
            let metadata = BTreeMap::from([
                ("log_time".to_owned(), "header.publish_ns".to_owned()),
                ("publish_time".to_owned(), "header.origin_ns".to_owned()),
                ("clock".to_owned(), clock.to_owned()),
            ]);
            let id = self
                .mcap
                .add_channel(schema_id, topic, MESSAGE_ENCODING, &metadata)?;
            self.channels.insert(
                topic.to_owned(),
                Channel {
                    id,
                    schema: T::SCHEMA_NAME,
                    next_sequence: 0,
                    count: 0,
                },
            );
        }
        let ch = self
            .channels
            .get_mut(topic)
            .ok_or_else(|| WriteError::Topic(topic.to_owned()))?;
        if ch.schema != T::SCHEMA_NAME {
            return Err(WriteError::TypeMismatch {
                topic: topic.to_owned(),
                has: ch.schema,
                got: T::SCHEMA_NAME,
            });
        }
        Ok(ch)
    }

    /// Writes one sample on `topic` (`T::TOPIC`, or `can/<bus>` for frames). Log time is the
    /// header's `publish_ns`, publish time its `origin_ns` (the cycle's stamp), both
    /// CLOCK_MONOTONIC ns plus the time base ([`RecordWriter::set_time_base`]); the MCAP sequence counts the channel's messages from 0 (the
    /// cycle number is `header.seq` inside the message).
    pub fn write<T: Recordable>(&mut self, topic: &str, sample: &T) -> Result<(), WriteError> {
        let mut buf = core::mem::take(&mut self.buf);
        buf.clear();
        let encoded = codec::encode(sample, &mut buf).map_err(WriteError::Encode);
        let result = encoded.and_then(|()| {
            let h = sample.header();
            let (log_time, publish_time) = (
                self.on_time_base(h.publish_ns),
                self.on_time_base(h.origin_ns),
            );
            let ch = self.channel::<T>(topic)?;
            let header = MessageHeader {
                channel_id: ch.id,
                sequence: ch.next_sequence,
                log_time,
                publish_time,
            };
            ch.next_sequence = ch.next_sequence.wrapping_add(1);
            ch.count += 1;
            self.mcap.write_to_known_channel(&header, &buf)?;
            Ok(())
        });
        self.buf = buf;
        result
    }

    /// Writes any sample on `topic`.
    pub fn write_any(&mut self, topic: &str, sample: &AnySample) -> Result<(), WriteError> {
        with_sample!(sample, s => self.write(topic, s))
    }

    /// Messages written per topic so far.
    pub fn counts(&self) -> BTreeMap<String, u64> {
        self.channels
            .iter()
            .map(|(t, c)| (t.clone(), c.count))
            .collect()
    }

    /// Writes a metadata record (closes the open chunk first).
    pub fn metadata(
        &mut self,
        name: &str,
        entries: BTreeMap<String, String>,
    ) -> Result<(), WriteError> {
        self.mcap.write_metadata(&Metadata {
            name: name.to_owned(),
            metadata: entries,
        })?;
        Ok(())
    }

    /// Writes an attachment (a file: the run's configuration, say) stamped `log_time_ns`.
    pub fn attach(
        &mut self,
        name: &str,
        media_type: &str,
        log_time_ns: u64,
        data: &[u8],
    ) -> Result<(), WriteError> {
        self.mcap.attach(&Attachment {
            log_time: log_time_ns,
            create_time: log_time_ns,
            name: name.to_owned(),
            media_type: media_type.to_owned(),
            data: data.into(),
        })?;
        Ok(())
    }

    /// Closes the open chunk and flushes the output, so that everything written so far can
    /// be read back even if the process dies before [`RecordWriter::finish`].
    pub fn close_chunk(&mut self) -> Result<(), WriteError> {
        self.mcap.flush()?;
        Ok(())
    }

    /// Writes the summary section (schemas, channels, statistics, chunk, metadata and
    /// attachment indexes) and the footer, and hands back the output.
    pub fn finish(mut self) -> Result<W, WriteError> {
        self.mcap.finish()?;
        Ok(self.mcap.into_inner())
    }
}
