//! The MCAP recording of stance samples (`stance-record`).
//!
//! # Format
//!
//! - One channel per topic (`sensors/raw`, `state`, …, `can/<bus>`), message encoding
//!   [`MESSAGE_ENCODING`] (`json`): each message is the sample's serde JSON, field names as in
//!   `stance-msgs`, wire enums as their raw integers, non-finite floats as `null`.
//! - One schema per sample type, named `stance.<Type>`, encoding [`SCHEMA_ENCODING`]
//!   (`jsonschema`): a JSON Schema (draft 2020-12) generated from the type's own
//!   serialisation ([`schema_of`]), so that it follows the wire types field for field.
//! - Log time = the header's `publish_ns` (when the sample was published); publish time = the
//!   header's `origin_ns` (the stamp of the cycle it belongs to). Both are CLOCK_MONOTONIC
//!   nanoseconds. The MCAP `sequence` counts a channel's messages from 0; the cycle number is
//!   `header.seq` inside the message.
//! - Chunked (small chunks, so a crash loses little), zstd or lz4 compressed; metadata and
//!   attachments (the run's configuration, versions, drop counts) as MCAP records.
//!
//! JSON-schema + JSON MCAP opens in Foxglove without plug-ins or converters: "For JSON data,
//! use schema encoding `jsonschema` and message encoding `json`" (Foxglove, *Custom schema
//! encodings*, <https://docs.foxglove.dev/docs/getting-started/custom/custom-schema-encodings>;
//! both names are well-known encodings of the MCAP registry, <https://mcap.dev/spec/registry>).
//! PlotJuggler (3.6 and later) loads MCAP files with its built-in `DataLoadMCAP` plug-in and
//! picks a message parser by the channel's encoding; JSON is among its built-in parsers
//! (<https://github.com/facontidavide/PlotJuggler>, release notes of 3.6.0). Not checked
//! here by opening a file in either program: the format conformance this crate tests is
//! against the `mcap` and `jsonschema` Python packages (`scripts/mcap_fixture.py`).
//!
//! # Reading
//!
//! [`Recording::read`] takes a whole file into memory and hands out typed samples per topic in
//! publish order ([`Recording::samples`]); [`RecordReader`] streams entries. Neither needs the
//! summary or footer: a file whose writer was killed reads up to its last complete chunk.
//! [`recover`] copies such a file into a finished one that every MCAP reader opens.
//!
//! The crate does no I/O of its own: it writes to a `Write + Seek` and reads from a `Read`
//! that the caller opens.

mod codec;
mod reader;
mod recover;
mod schema;
mod topics;
mod writer;

pub use codec::{decode, encode};
pub use reader::{AttachmentEntry, ChannelInfo, Entry, RawMessage, RecordReader, Recording, Timed};
pub use recover::{RECOVERY_RECORD, RecoverError, Recovery, is_finished, recover};
pub use schema::{SchemaError, schema_of};
pub use topics::{AnySample, Recordable, can_topic};
pub use writer::{Codec, RecordWriter, TIME_BASE_RECORD, WriterOptions};

/// MCAP message encoding of every channel.
pub const MESSAGE_ENCODING: &str = "json";
/// MCAP schema encoding of every schema.
pub const SCHEMA_ENCODING: &str = "jsonschema";

/// Writing failed.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// The MCAP writer failed (I/O of the output, or a format error).
    #[error("writing the MCAP file: {0}")]
    Mcap(#[from] mcap::McapError),
    /// A sample could not be encoded as JSON.
    #[error("encoding a sample as JSON: {0}")]
    Encode(serde_json::Error),
    /// The schema of a type could not be generated.
    #[error(transparent)]
    Schema(#[from] SchemaError),
    /// A topic written with two different types.
    #[error("topic {topic:?} carries {has}, not {got}")]
    TypeMismatch {
        /// The topic.
        topic: String,
        /// Its type.
        has: &'static str,
        /// The type written.
        got: &'static str,
    },
    /// Internal: a channel vanished.
    #[error("topic {0:?} has no channel")]
    Topic(String),
}

/// Reading failed (a truncated file is not a failure: see [`Recording::complete`]).
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The source could not be read.
    #[error("reading the MCAP file: {0}")]
    Io(#[from] std::io::Error),
    /// The file contradicts the MCAP format.
    #[error("malformed MCAP file: {0}")]
    Format(String),
}

/// A message could not be decoded.
#[derive(Debug, thiserror::Error)]
pub enum DecodeError {
    /// The JSON does not match the type.
    #[error("message of {schema} does not decode: {error}")]
    Json {
        /// Schema name.
        schema: String,
        /// What serde said.
        error: serde_json::Error,
    },
    /// The topic carries another type.
    #[error("topic {topic:?} carries {has}, not {asked}")]
    WrongType {
        /// The topic.
        topic: String,
        /// Its schema.
        has: String,
        /// The type asked for.
        asked: &'static str,
    },
    /// A schema name this crate does not know.
    #[error(
        "unknown schema {0:?} (known: stance.SensorsRaw, stance.State, stance.Force, stance.Command, stance.ControllerDiag, stance.SimTruth, stance.Health, stance.CanFrame)"
    )]
    UnknownSchema(String),
}
