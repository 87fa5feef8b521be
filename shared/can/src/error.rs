//! The one error type of every per-frame codec: small, `Copy`, allocation-free.

use core::fmt;

/// Why a frame could not be built or decoded. Returned by every per-frame function;
/// never allocates, so it can travel through the real-time loop into a status sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CodecError {
    /// The frame's data length is not what the protocol requires.
    WrongLength {
        /// The length (or minimum length) the protocol requires, in bytes.
        expected: u8,
        /// The length received, in bytes.
        got: u8,
    },
    /// The frame's identifier is not the one this decoder expects.
    WrongId {
        /// The identifier expected.
        expected: u32,
        /// The identifier received.
        got: u32,
    },
    /// The frame carries an 11-bit identifier where a 29-bit one is required, or the reverse.
    WrongIdFormat,
    /// A remote (RTR) or error frame was given where a data frame is required.
    NotDataFrame,
    /// A command or state byte that the protocol does not define.
    UnknownCommand(u8),
    /// A CAN identifier that does not fit 11 bits (standard) or 29 bits (extended).
    IdOutOfRange(u32),
    /// A data length that no CAN (FD) frame can carry: more than 8 bytes classic, more
    /// than 64 bytes FD, or an FD length that is not one of 0–8, 12, 16, 20, 24, 32, 48, 64.
    LengthOutOfRange(usize),
    /// An input value is NaN or infinite.
    NotFinite,
    /// A CANopen node id outside 1–127.
    InvalidNodeId(u8),
    /// A PDO number outside 1–4.
    InvalidPdoNumber(u8),
    /// A statusword that matches no CiA 402 state.
    UnknownStatusword(u16),
    /// An SDO response that names another object than the request.
    SdoObjectMismatch {
        /// The object index in the response.
        index: u16,
        /// The subindex in the response.
        subindex: u8,
    },
    /// An SDO transfer that is not expedited (segmented or block): not supported here.
    SdoNotExpedited,
    /// An SDO transfer was aborted by the peer (raw CiA 301 abort code; see
    /// [`crate::canopen::SdoAbortCode`] for its meaning).
    SdoAborted(u32),
    /// No message of the DBC codec has this frame's identifier.
    UnknownMessage(u32),
    /// A value the encoder needs was not supplied.
    MissingValue,
    /// A caller-supplied handle or index that does not exist.
    InvalidHandle,
}

impl fmt::Display for CodecError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::WrongLength { expected, got } => {
                write!(f, "wrong data length: expected {expected} bytes, got {got}")
            }
            Self::WrongId { expected, got } => {
                write!(f, "wrong CAN id: expected {expected:#x}, got {got:#x}")
            }
            Self::WrongIdFormat => write!(f, "wrong CAN id format (standard vs extended)"),
            Self::NotDataFrame => write!(f, "remote or error frame where a data frame is needed"),
            Self::UnknownCommand(c) => write!(f, "unknown command or state byte {c:#04x}"),
            Self::IdOutOfRange(id) => write!(f, "CAN id {id:#x} does not fit its format"),
            Self::LengthOutOfRange(n) => write!(f, "no CAN frame carries {n} data bytes"),
            Self::NotFinite => write!(f, "input value is NaN or infinite"),
            Self::InvalidNodeId(n) => write!(f, "CANopen node id {n} outside 1-127"),
            Self::InvalidPdoNumber(n) => write!(f, "PDO number {n} outside 1-4"),
            Self::UnknownStatusword(s) => write!(f, "statusword {s:#06x} matches no CiA 402 state"),
            Self::SdoObjectMismatch { index, subindex } => write!(
                f,
                "SDO response names object {index:#06x}:{subindex:02x}, not the one requested"
            ),
            Self::SdoNotExpedited => write!(f, "SDO transfer is not expedited (not supported)"),
            Self::SdoAborted(code) => write!(f, "SDO transfer aborted with code {code:#010x}"),
            Self::UnknownMessage(id) => write!(f, "no DBC message with CAN id {id:#x}"),
            Self::MissingValue => write!(f, "a value needed for encoding was not supplied"),
            Self::InvalidHandle => write!(f, "handle or index does not exist"),
        }
    }
}

impl std::error::Error for CodecError {}
