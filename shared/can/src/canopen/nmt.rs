//! NMT commands, SYNC and heartbeat (CiA 301).

use super::{NodeId, cob, expect_id};
use crate::{CanFrame, CodecError};

/// NMT node-control commands (byte 0 of an NMT frame).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NmtCommand {
    /// 0x01: start remote node (→ operational).
    Start,
    /// 0x02: stop remote node (→ stopped).
    Stop,
    /// 0x80: enter pre-operational.
    EnterPreOperational,
    /// 0x81: reset node (application and communication).
    ResetNode,
    /// 0x82: reset communication.
    ResetCommunication,
}

impl NmtCommand {
    /// The command byte.
    pub fn code(self) -> u8 {
        match self {
            Self::Start => 0x01,
            Self::Stop => 0x02,
            Self::EnterPreOperational => 0x80,
            Self::ResetNode => 0x81,
            Self::ResetCommunication => 0x82,
        }
    }

    /// The command of a byte, or `None`.
    pub fn from_code(c: u8) -> Option<Self> {
        match c {
            0x01 => Some(Self::Start),
            0x02 => Some(Self::Stop),
            0x80 => Some(Self::EnterPreOperational),
            0x81 => Some(Self::ResetNode),
            0x82 => Some(Self::ResetCommunication),
            _ => None,
        }
    }
}

/// An NMT frame: id 0x000, data `[command, node]`; `node = None` addresses all nodes (0).
pub fn nmt_frame(cmd: NmtCommand, node: Option<NodeId>) -> CanFrame {
    CanFrame::standard_known(cob::NMT, &[cmd.code(), node.map_or(0, NodeId::get)])
}

/// Drive side: decodes an NMT frame into its command and target (`None` = all nodes).
pub fn decode_nmt(frame: &CanFrame) -> Result<(NmtCommand, Option<NodeId>), CodecError> {
    let [c, n] = frame.standard_array::<2>()?;
    expect_id(frame, cob::NMT)?;
    let cmd = NmtCommand::from_code(c).ok_or(CodecError::UnknownCommand(c))?;
    let node = if n == 0 { None } else { Some(NodeId::new(n)?) };
    Ok((cmd, node))
}

/// A SYNC frame: id 0x080, no data (the optional counter byte is not used).
pub fn sync_frame() -> CanFrame {
    CanFrame::standard_known(cob::SYNC, &[])
}

/// NMT states as a heartbeat reports them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NmtState {
    /// 0x00: boot-up (sent once after initialisation).
    BootUp,
    /// 0x04: stopped.
    Stopped,
    /// 0x05: operational.
    Operational,
    /// 0x7F: pre-operational.
    PreOperational,
}

impl NmtState {
    /// The heartbeat byte.
    pub fn code(self) -> u8 {
        match self {
            Self::BootUp => 0x00,
            Self::Stopped => 0x04,
            Self::Operational => 0x05,
            Self::PreOperational => 0x7F,
        }
    }
}

/// Decodes a heartbeat (id 0x700 + n, one byte) into the node and its state.
pub fn decode_heartbeat(frame: &CanFrame) -> Result<(NodeId, NmtState), CodecError> {
    let [s] = frame.standard_array::<1>()?;
    let id = frame.id();
    if !(0x701..=0x77F).contains(&id) {
        return Err(CodecError::WrongId {
            expected: 0x700,
            got: id,
        });
    }
    let node = NodeId::new((id - 0x700) as u8)?;
    let state = match s {
        0x00 => NmtState::BootUp,
        0x04 => NmtState::Stopped,
        0x05 => NmtState::Operational,
        0x7F => NmtState::PreOperational,
        c => return Err(CodecError::UnknownCommand(c)),
    };
    Ok((node, state))
}

/// Drive side: the heartbeat frame of `node` in `state`.
pub fn heartbeat_frame(node: NodeId, state: NmtState) -> CanFrame {
    CanFrame::standard_known(cob::heartbeat(node), &[state.code()])
}
