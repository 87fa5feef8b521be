//! Repairs a recording whose writer died (SIGKILL, power loss) so that every MCAP reader
//! opens it, as `mcap recover` does: everything up to the last complete chunk is copied into
//! a new file that has its summary section and footer, plus a `recovery` metadata record
//! that says the recording ended early and when.
//!
//! Without the repair only a linear reader gets through such a file (this crate's reader
//! does); a seeking reader (the Python `mcap` package's `make_reader`, Foxglove) reads the
//! footer first and fails on the half-written chunk it finds there. The caller opens the
//! files (the launcher repairs its logger's file when the logger dies).

use std::collections::{BTreeMap, HashMap};
use std::io::{Read, Seek, SeekFrom, Write};
use std::sync::Arc;

use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, MAGIC};

use crate::reader::{ChannelInfo, Entry, RecordReader};
use crate::writer::{WriterOptions, mcap_options};
use crate::{ReadError, WriteError};

/// Name of the metadata record a repaired file carries.
pub const RECOVERY_RECORD: &str = "recovery";

/// Bytes of a footer record: opcode, length, summary start, summary offset start, CRC.
const FOOTER_RECORD_BYTES: usize = 1 + 8 + 8 + 8 + 4;
/// Opcode of the footer record.
const FOOTER_OPCODE: u8 = 0x02;

/// What a repair kept.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Recovery {
    /// Messages copied.
    pub messages: u64,
    /// Log time of the earliest message kept (CLOCK_MONOTONIC ns), if any.
    pub first_log_time: Option<u64>,
    /// Log time of the latest message kept: where the recording now ends.
    pub last_log_time: Option<u64>,
    /// Why reading the damaged file stopped (the first record it could not take); `None`
    /// if the file simply ended between records.
    pub stopped_by: Option<String>,
}

/// The repair failed.
#[derive(Debug, thiserror::Error)]
pub enum RecoverError {
    /// The damaged file could not be read.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// The repaired file could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
}

/// Whether the file at `source` ends with a footer record and the closing magic, i.e. its
/// writer finished it (a cheap look at the last 37 bytes).
pub fn is_finished<R: Read + Seek>(mut source: R) -> std::io::Result<bool> {
    let tail = (FOOTER_RECORD_BYTES + MAGIC.len()) as i64;
    let len = source.seek(SeekFrom::End(0))?;
    if len < tail as u64 + MAGIC.len() as u64 {
        return Ok(false);
    }
    source.seek(SeekFrom::End(-tail))?;
    let mut buf = [0u8; FOOTER_RECORD_BYTES + 8];
    source.read_exact(&mut buf)?;
    let length = u64::from_le_bytes(buf[1..9].try_into().unwrap_or_default());
    Ok(buf[0] == FOOTER_OPCODE
        && length == (FOOTER_RECORD_BYTES - 9) as u64
        && buf[FOOTER_RECORD_BYTES..] == MAGIC[..])
}

/// Copies everything `source` holds up to its first damaged record into a finished file on
/// `out`, adding the `recovery` metadata record with `note`'s entries (who died, how).
pub fn recover<R: Read, W: Write + Seek>(
    source: R,
    out: W,
    options: WriterOptions,
    note: &BTreeMap<String, String>,
) -> Result<Recovery, RecoverError> {
    let mut reader = RecordReader::new(source);
    let mut writer = mcap_options(options)
        .create(out)
        .map_err(WriteError::from)?;
    let mut ids = Ids::default();
    let mut kept = Recovery::default();
    while let Some(entry) = reader.next_entry()? {
        match entry {
            Entry::Message(m) => {
                let channel_id = ids.channel(&mut writer, &m.channel)?;
                let header = MessageHeader {
                    channel_id,
                    sequence: m.sequence,
                    log_time: m.log_time,
                    publish_time: m.publish_time,
                };
                writer
                    .write_to_known_channel(&header, &m.data)
                    .map_err(WriteError::from)?;
                kept.messages += 1;
                kept.first_log_time = Some(
                    kept.first_log_time
                        .map_or(m.log_time, |t| t.min(m.log_time)),
                );
                kept.last_log_time =
                    Some(kept.last_log_time.map_or(m.log_time, |t| t.max(m.log_time)));
            }
            Entry::Metadata { name, entries } => writer
                .write_metadata(&Metadata {
                    name,
                    metadata: entries,
                })
                .map_err(WriteError::from)?,
            Entry::Attachment(a) => writer
                .attach(&Attachment {
                    log_time: a.log_time,
                    create_time: a.log_time,
                    name: a.name,
                    media_type: a.media_type,
                    data: a.data.into(),
                })
                .map_err(WriteError::from)?,
        }
    }
    // Channels that never carried a message are still declared, as the writer had them.
    let silent: Vec<Arc<ChannelInfo>> = reader.channels().cloned().collect();
    for channel in &silent {
        ids.channel(&mut writer, channel)?;
    }
    kept.stopped_by = reader.stopped_by().map(str::to_owned);
    let mut entries = note.clone();
    entries.insert("ended_early".into(), "true".into());
    entries.insert("messages_kept".into(), kept.messages.to_string());
    if let Some(t) = kept.last_log_time {
        entries.insert("last_log_time_ns".into(), t.to_string());
    }
    if let Some(why) = &kept.stopped_by {
        entries.insert("stopped_by".into(), why.clone());
    }
    writer
        .write_metadata(&Metadata {
            name: RECOVERY_RECORD.into(),
            metadata: entries,
        })
        .map_err(WriteError::from)?;
    writer.finish().map_err(WriteError::from)?;
    Ok(kept)
}

/// Schema and channel ids of the new file, by the old file's names.
#[derive(Default)]
struct Ids {
    schemas: HashMap<(String, String), u16>,
    channels: HashMap<String, u16>,
}

impl Ids {
    fn channel<W: Write + Seek>(
        &mut self,
        writer: &mut mcap::Writer<W>,
        c: &ChannelInfo,
    ) -> Result<u16, WriteError> {
        if let Some(&id) = self.channels.get(&c.topic) {
            return Ok(id);
        }
        let schema_id = if c.schema_name.is_empty() {
            0
        } else {
            let key = (c.schema_name.clone(), c.schema_encoding.clone());
            match self.schemas.get(&key) {
                Some(&id) => id,
                None => {
                    let id = writer.add_schema(&c.schema_name, &c.schema_encoding, &c.schema)?;
                    self.schemas.insert(key, id);
                    id
                }
            }
        };
        let id = writer.add_channel(schema_id, &c.topic, &c.message_encoding, &c.metadata)?;
        self.channels.insert(c.topic.clone(), id);
        Ok(id)
    }
}
