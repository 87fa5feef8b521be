//! A drive's own watch on its host (CiA 301 / CiA 402), so that a host that dies costs at
//! most a configured time-out:
//!
//! - **RPDO deadline monitoring**: for an RPDO, sub-index 5 of its communication parameter
//!   (0x1400 + k − 1, "event timer", u16 ms) is the longest gap between two RPDOs; 0 = off.
//! - **Heartbeat consumer** 0x1016 sub 1…n (u32): bits 23–16 the producer's node id, bits
//!   15–0 the consumer time (ms); a node id of 0 or above 127, or a time of 0, leaves the
//!   entry unused. Monitoring starts with the first heartbeat received (CiA 301). The host
//!   then produces its heartbeat 0x700 + its node id, one byte (its NMT state).
//! - **Abort connection option code** 0x6007 (i16, CiA 402): what the drive does when
//!   either expires — 0 nothing, 1 fault, 2 disable voltage, 3 quick stop.
//!
//! Sources: CiA 301 (objects 0x1016 and 0x1400–0x15FF; "for RPDOs the event timer is used
//! for deadline monitoring") and CiA 402 (0x6007), as device manuals quote them (e.g.
//! Axiomatic's and Pepperl+Fuchs's CANopen object tables); the 0x1016 entry layout as
//! CODESYS's `DecodeHeartbeatConsumerSettings` documents it, with its example frame.

use super::{NodeId, PdoNum};

/// Consumer heartbeat time (CiA 301).
pub const CONSUMER_HEARTBEAT: u16 = 0x1016;
/// Sub-index of an RPDO communication parameter holding its event timer (deadline, ms).
pub const EVENT_TIMER_SUB: u8 = 5;
/// Abort connection option code (CiA 402).
pub const ABORT_CONNECTION: u16 = 0x6007;

/// Index of RPDO `k`'s communication parameter (0x1400 + k − 1).
pub const fn rpdo_communication(k: PdoNum) -> u16 {
    0x1400 + k.get() as u16 - 1
}

/// A 0x1016 entry: watch `producer`'s heartbeat, expire after `timeout_ms`.
pub const fn consumer_heartbeat_entry(producer: NodeId, timeout_ms: u16) -> u32 {
    ((producer.get() as u32) << 16) | timeout_ms as u32
}

/// A 0x1016 entry back: (producer node id, consumer time in ms), or `None` for an unused
/// entry.
pub const fn decode_consumer_heartbeat_entry(entry: u32) -> Option<(u8, u16)> {
    let node = (entry >> 16) as u8;
    let ms = entry as u16;
    if node == 0 || node > 127 || ms == 0 || entry >> 24 != 0 {
        None
    } else {
        Some((node, ms))
    }
}

/// What a drive does when its host's RPDOs or heartbeat stop (0x6007).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AbortConnection {
    /// 0: nothing (the drive keeps its last target).
    NoAction,
    /// 1: fault (the fault reaction, then fault; a fault reset clears it).
    Fault,
    /// 2: disable voltage (power stage off, switch on disabled).
    DisableVoltage,
    /// 3: quick stop (the quick-stop ramp, then switch on disabled).
    QuickStop,
}

impl AbortConnection {
    /// The 0x6007 value.
    pub const fn code(self) -> i16 {
        match self {
            Self::NoAction => 0,
            Self::Fault => 1,
            Self::DisableVoltage => 2,
            Self::QuickStop => 3,
        }
    }

    /// From a 0x6007 value (manufacturer-specific negative codes are `None`).
    pub const fn from_code(c: i16) -> Option<Self> {
        match c {
            0 => Some(Self::NoAction),
            1 => Some(Self::Fault),
            2 => Some(Self::DisableVoltage),
            3 => Some(Self::QuickStop),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_codesys_example_entry_watches_node_127_for_300_ms() {
        // CODESYS writes 0x1016:01 = 2c 01 7f 00 (little endian) to watch node 127, 300 ms.
        let e = u32::from_le_bytes([0x2c, 0x01, 0x7f, 0x00]);
        assert_eq!(decode_consumer_heartbeat_entry(e), Some((127, 300)));
        assert_eq!(consumer_heartbeat_entry(NodeId::new(127).unwrap(), 300), e);
    }

    #[test]
    fn unused_entries_and_indices() {
        assert_eq!(decode_consumer_heartbeat_entry(0), None);
        assert_eq!(decode_consumer_heartbeat_entry(0x0000_0064), None);
        assert_eq!(decode_consumer_heartbeat_entry(0x0080_0064), None);
        assert_eq!(decode_consumer_heartbeat_entry(0x0005_0000), None);
        assert_eq!(rpdo_communication(super::super::PDO1), 0x1400);
        assert_eq!(rpdo_communication(PdoNum::new(4).unwrap()), 0x1403);
        for c in 0..4 {
            assert_eq!(AbortConnection::from_code(c).unwrap().code(), c);
        }
        assert_eq!(AbortConnection::from_code(-1), None);
    }
}
