//! The device (server) side of a CANopen node, the part that does not depend on what the
//! device is (CiA 301): which NMT frames are the node's, the NMT state a command leads to,
//! and answering an expedited SDO request from the node's object dictionary. A device
//! (the plant's emulated CiA 402 drive, or a node's firmware) supplies its object dictionary
//! and reacts to the transitions with its own application.
//!
//! Pure and allocation-free.

use super::sdo::{self, SdoRequest};
use super::{NmtCommand, NmtState, NodeId, SdoAbortCode, decode_nmt};
use crate::{CanFrame, CodecError};

/// A node's object dictionary as its SDO server reads and writes it.
pub trait ObjectDictionary {
    /// The value of `index:sub` (little endian in the low `len` bytes, zero-extended) and
    /// its size in bytes (1–4), or why it cannot be read.
    fn read(&self, index: u16, sub: u8) -> Result<(u32, u8), SdoAbortCode>;

    /// Writes the first `len` (1–4) bytes of `data` (little endian) to `index:sub`.
    fn write(&mut self, index: u16, sub: u8, data: [u8; 4], len: u8) -> Result<(), SdoAbortCode>;
}

/// Answers `req` from `od` (on the node's response id 0x580 + n): an upload with the
/// object's value (0x4F / 0x4B / 0x47 / 0x43 for 1–4 bytes), a download with 0x60, either
/// with an abort (0x80 and the code) when the dictionary refuses. A value whose size is not
/// 1–4 bytes aborts with 0x0800_0000 (general error). A client's abort is not answered:
/// `None`.
pub fn serve_sdo(
    node: NodeId,
    req: &SdoRequest,
    od: &mut impl ObjectDictionary,
) -> Option<CanFrame> {
    let reply = match *req {
        SdoRequest::Upload { index, subindex } => match od.read(index, subindex) {
            Ok((value, len)) => {
                let bytes = value.to_le_bytes();
                bytes
                    .get(..usize::from(len))
                    .and_then(|data| sdo::upload_response(node, index, subindex, data).ok())
                    .unwrap_or_else(|| {
                        sdo::abort_response(node, index, subindex, SdoAbortCode::General)
                    })
            }
            Err(code) => sdo::abort_response(node, index, subindex, code),
        },
        SdoRequest::Download {
            index,
            subindex,
            data,
            len,
        } => match od.write(index, subindex, data, len) {
            Ok(()) => sdo::download_ack(node, index, subindex),
            Err(code) => sdo::abort_response(node, index, subindex, code),
        },
        SdoRequest::Abort { .. } => return None,
    };
    Some(reply)
}

/// What an NMT command does to a node (CiA 301, the NMT slave's state diagram: every command
/// is taken in every state once the node has booted).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NmtTransition {
    /// The node goes to this state: operational, stopped or pre-operational.
    Enter(NmtState),
    /// The node re-initialises, sends its boot-up message and is then pre-operational.
    /// `application`: reset node (the application's objects go back to their power-on
    /// values too); otherwise reset communication (only the communication objects).
    Reset {
        /// Whether the application's objects are reset too.
        application: bool,
    },
}

impl NmtTransition {
    /// The transition of `cmd`.
    pub const fn of(cmd: NmtCommand) -> Self {
        match cmd {
            NmtCommand::Start => Self::Enter(NmtState::Operational),
            NmtCommand::Stop => Self::Enter(NmtState::Stopped),
            NmtCommand::EnterPreOperational => Self::Enter(NmtState::PreOperational),
            NmtCommand::ResetNode => Self::Reset { application: true },
            NmtCommand::ResetCommunication => Self::Reset { application: false },
        }
    }

    /// The state the node is in afterwards (after the boot-up message of a reset).
    pub const fn state_after(self) -> NmtState {
        match self {
            Self::Enter(s) => s,
            Self::Reset { .. } => NmtState::PreOperational,
        }
    }
}

/// The NMT command of `f` if it addresses `node` (its own id, or 0: every node); `Ok(None)`
/// for a command to another node; an error for a frame on the NMT id that is not a valid
/// command (wrong length, unknown command byte, node id above 127).
pub fn nmt_command_for(f: &CanFrame, node: NodeId) -> Result<Option<NmtCommand>, CodecError> {
    let (cmd, target) = decode_nmt(f)?;
    Ok(target.is_none_or(|n| n == node).then_some(cmd))
}
