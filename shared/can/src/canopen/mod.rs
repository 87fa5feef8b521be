//! CANopen (CiA 301): node ids and COB-IDs, NMT, SYNC, heartbeat, EMCY, expedited SDO,
//! PDO mapping and packing for a CiA 402 drive in cyclic synchronous torque, the device side
//! every node shares ([`server`]: NMT transitions, the SDO server) and the drive's own watch
//! on its host ([`watchdog`]).

mod abort;
mod emcy;
pub mod nmt;
pub mod pdo;
pub mod sdo;
pub mod server;
pub mod watchdog;

pub use abort::SdoAbortCode;
pub use emcy::{Emcy, EmcyClass};
pub use nmt::{
    NmtCommand, NmtState, decode_heartbeat, decode_nmt, heartbeat_frame, nmt_frame, sync_frame,
};
pub use pdo::{
    CST_RPDO_MAP, CST_TPDO_MAP, CstRpdo, CstTpdo1, CstTpdo2, MapEntry, PdoConfigError, PdoKind,
    PdoStep, cst_tpdo_maps, remap_sequence, split_mapping,
};
pub use sdo::{SdoRequest, SdoResponse, parse_request, parse_response};

use crate::CodecError;

/// A CANopen node id, 1–127.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct NodeId(u8);

impl NodeId {
    /// A node id, or [`CodecError::InvalidNodeId`] outside 1–127.
    pub const fn new(n: u8) -> Result<Self, CodecError> {
        if n >= 1 && n <= 127 {
            Ok(Self(n))
        } else {
            Err(CodecError::InvalidNodeId(n))
        }
    }

    /// The raw id.
    pub const fn get(self) -> u8 {
        self.0
    }

    const fn plus(self, base: u32) -> u32 {
        base + self.0 as u32
    }
}

/// A PDO number, 1–4 (the default connection set).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct PdoNum(u8);

impl PdoNum {
    /// A PDO number, or [`CodecError::InvalidPdoNumber`] outside 1–4.
    pub const fn new(n: u8) -> Result<Self, CodecError> {
        if n >= 1 && n <= 4 {
            Ok(Self(n))
        } else {
            Err(CodecError::InvalidPdoNumber(n))
        }
    }

    /// The raw number, 1–4.
    pub const fn get(self) -> u8 {
        self.0
    }

    const fn offset(self) -> u32 {
        (self.0 as u32 - 1) * 0x100
    }
}

/// PDO 1.
pub const PDO1: PdoNum = PdoNum(1);
/// PDO 2.
pub const PDO2: PdoNum = PdoNum(2);

/// COB-IDs of the CiA 301 predefined connection set.
pub mod cob {
    use super::{NodeId, PdoNum};

    /// NMT (network management), broadcast.
    pub const NMT: u32 = 0x000;
    /// SYNC.
    pub const SYNC: u32 = 0x080;
    /// Emergency messages of node `n`: 0x080 + n.
    pub const fn emcy(n: NodeId) -> u32 {
        n.plus(0x080)
    }
    /// Transmit PDO `k` of node `n` (drive → host): 0x180/0x280/0x380/0x480 + n.
    pub const fn tpdo(k: PdoNum, n: NodeId) -> u32 {
        n.plus(0x180 + k.offset())
    }
    /// Receive PDO `k` of node `n` (host → drive): 0x200/0x300/0x400/0x500 + n.
    pub const fn rpdo(k: PdoNum, n: NodeId) -> u32 {
        n.plus(0x200 + k.offset())
    }
    /// SDO request to node `n` (client → server): 0x600 + n.
    pub const fn sdo_request(n: NodeId) -> u32 {
        n.plus(0x600)
    }
    /// SDO response from node `n` (server → client): 0x580 + n.
    pub const fn sdo_response(n: NodeId) -> u32 {
        n.plus(0x580)
    }
    /// Heartbeat / boot-up of node `n`: 0x700 + n.
    pub const fn heartbeat(n: NodeId) -> u32 {
        n.plus(0x700)
    }
}

/// Checks a frame's 11-bit id.
pub(crate) fn expect_id(frame: &crate::CanFrame, id: u32) -> Result<(), CodecError> {
    if frame.id() == id {
        Ok(())
    } else {
        Err(CodecError::WrongId {
            expected: id,
            got: frame.id(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cob_ids_of_node_5() {
        let n = NodeId::new(5).unwrap();
        assert_eq!(cob::emcy(n), 0x085);
        assert_eq!(cob::tpdo(PDO1, n), 0x185);
        assert_eq!(cob::tpdo(PdoNum::new(4).unwrap(), n), 0x485);
        assert_eq!(cob::rpdo(PDO1, n), 0x205);
        assert_eq!(cob::rpdo(PdoNum::new(4).unwrap(), n), 0x505);
        assert_eq!(cob::sdo_request(n), 0x605);
        assert_eq!(cob::sdo_response(n), 0x585);
        assert_eq!(cob::heartbeat(n), 0x705);
        let top = NodeId::new(127).unwrap();
        assert_eq!(cob::heartbeat(top), 0x77F);
    }

    #[test]
    fn ids_validated() {
        assert!(NodeId::new(0).is_err());
        assert!(NodeId::new(128).is_err());
        assert!(PdoNum::new(0).is_err());
        assert!(PdoNum::new(5).is_err());
    }
}
