//! PDO mapping (configured over SDO at set-up) and the cyclic synchronous torque (CST)
//! process data of a CiA 402 drive.
//!
//! Map: RPDO1 = controlword 0x6040 (16 bit) + target torque 0x6071 (16 bit), 4 bytes.
//! The transmit side — statusword 0x6041 (16), position actual 0x6064 (32), velocity
//! actual 0x606C (32), torque actual 0x6077 (16) — is 96 bits, more than the 64 bits of
//! one classic PDO, so it is split in order over two TPDOs:
//! TPDO1 = statusword + position (6 bytes), TPDO2 = velocity + torque (6 bytes).

use super::{NodeId, PDO1, PDO2, PdoNum, cob, expect_id, sdo};
use crate::{CanFrame, CodecError};
use thiserror::Error;

/// One mapping entry `0xIIIISSLL`: object index, subindex, length in bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MapEntry {
    /// Object index.
    pub index: u16,
    /// Subindex.
    pub subindex: u8,
    /// Length in bits.
    pub bits: u8,
}

impl MapEntry {
    /// An entry.
    pub const fn new(index: u16, subindex: u8, bits: u8) -> Self {
        Self {
            index,
            subindex,
            bits,
        }
    }

    /// The 32-bit value written to the mapping object.
    pub const fn raw(self) -> u32 {
        (self.index as u32) << 16 | (self.subindex as u32) << 8 | self.bits as u32
    }

    /// The entry of a 32-bit mapping value.
    pub const fn from_raw(v: u32) -> Self {
        Self::new((v >> 16) as u16, (v >> 8) as u8, v as u8)
    }
}

/// Receive (host → drive) or transmit (drive → host) PDO.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PdoKind {
    /// Receive PDO: communication 0x1400 + k − 1, mapping 0x1600 + k − 1.
    Rpdo,
    /// Transmit PDO: communication 0x1800 + k − 1, mapping 0x1A00 + k − 1.
    Tpdo,
}

impl PdoKind {
    fn name(self) -> &'static str {
        match self {
            Self::Rpdo => "RPDO",
            Self::Tpdo => "TPDO",
        }
    }
}

/// The CST receive map: controlword + target torque.
pub const CST_RPDO_MAP: [MapEntry; 2] =
    [MapEntry::new(0x6040, 0, 16), MapEntry::new(0x6071, 0, 16)];
/// The CST transmit objects, in order: statusword, position, velocity, torque actual.
pub const CST_TPDO_MAP: [MapEntry; 4] = [
    MapEntry::new(0x6041, 0, 16),
    MapEntry::new(0x6064, 0, 32),
    MapEntry::new(0x606C, 0, 32),
    MapEntry::new(0x6077, 0, 16),
];

/// A PDO map that cannot be configured.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum PdoConfigError {
    /// No entries.
    #[error("{kind}{num} map is empty; give at least one object")]
    Empty {
        /// RPDO or TPDO.
        kind: &'static str,
        /// PDO number.
        num: u8,
    },
    /// More than 64 bits.
    #[error(
        "{kind}{num} map is {bits} bits; a classic PDO carries at most 64 (split it with split_mapping)"
    )]
    TooLong {
        /// RPDO or TPDO.
        kind: &'static str,
        /// PDO number.
        num: u8,
        /// Total length asked for.
        bits: u32,
    },
    /// An entry whose length is not 8, 16 or 32 bits.
    #[error(
        "object {index:#06x}:{subindex:02x} is mapped with {bits} bits; only 8, 16 or 32 are supported"
    )]
    BadLength {
        /// Object index.
        index: u16,
        /// Subindex.
        subindex: u8,
        /// Length given.
        bits: u8,
    },
}

fn check_entry(e: &MapEntry) -> Result<(), PdoConfigError> {
    if matches!(e.bits, 8 | 16 | 32) {
        Ok(())
    } else {
        Err(PdoConfigError::BadLength {
            index: e.index,
            subindex: e.subindex,
            bits: e.bits,
        })
    }
}

/// Splits objects, in order, over as few PDOs of ≤ 64 bits as an in-order fill allows.
pub fn split_mapping(entries: &[MapEntry]) -> Result<Vec<Vec<MapEntry>>, PdoConfigError> {
    let mut out: Vec<Vec<MapEntry>> = Vec::new();
    let mut bits = 0u32;
    for e in entries {
        check_entry(e)?;
        let b = u32::from(e.bits);
        match out.last_mut() {
            Some(cur) if bits + b <= 64 => {
                cur.push(*e);
                bits += b;
            }
            _ => {
                out.push(vec![*e]);
                bits = b;
            }
        }
    }
    Ok(out)
}

/// The CST transmit objects split over TPDO1 and TPDO2.
pub fn cst_tpdo_maps() -> Vec<Vec<MapEntry>> {
    // The constant map has valid lengths, so the split cannot fail.
    split_mapping(&CST_TPDO_MAP).unwrap_or_default()
}

/// One SDO write of a remap sequence, with the object it writes so the caller can match
/// the drive's acknowledgement ([`sdo::parse_response`]) before sending the next.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PdoStep {
    /// Object index written.
    pub index: u16,
    /// Subindex written.
    pub subindex: u8,
    /// The SDO download request.
    pub frame: CanFrame,
}

impl PdoStep {
    /// Checks the drive's answer to this step: `Ok` on the download acknowledgement,
    /// [`CodecError::SdoAborted`] with the drive's abort code, another error otherwise.
    pub fn check_response(&self, frame: &CanFrame, node: NodeId) -> Result<(), CodecError> {
        match sdo::parse_response(frame, node, self.index, self.subindex)? {
            sdo::SdoResponse::Downloaded => Ok(()),
            sdo::SdoResponse::Aborted(code) => Err(CodecError::SdoAborted(code.code())),
            sdo::SdoResponse::Uploaded { .. } => Err(CodecError::UnknownCommand(
                frame.data().first().copied().unwrap_or(0),
            )),
        }
    }
}

/// The ordered SDO writes that remap PDO `num` of `node` to `entries` (CiA 301 procedure):
/// 1. invalidate: COB-ID (comm. sub 1) with bit 31 set;
/// 2. optionally the transmission type (comm. sub 2; e.g. 1 = on every SYNC);
/// 3. mapping sub 0 = 0 (disables the map);
/// 4. mapping sub 1..n = entries `0xIIIISSLL`;
/// 5. mapping sub 0 = n;
/// 6. re-validate: COB-ID with bit 31 clear (the default id 0x180/0x200 … + node).
///
/// Most drives accept this only in NMT pre-operational.
pub fn remap_sequence(
    node: NodeId,
    kind: PdoKind,
    num: PdoNum,
    entries: &[MapEntry],
    transmission_type: Option<u8>,
) -> Result<Vec<PdoStep>, PdoConfigError> {
    let k = u16::from(num.get() - 1);
    let (comm, map, cob_id) = match kind {
        PdoKind::Rpdo => (0x1400 + k, 0x1600 + k, cob::rpdo(num, node)),
        PdoKind::Tpdo => (0x1800 + k, 0x1A00 + k, cob::tpdo(num, node)),
    };
    if entries.is_empty() {
        return Err(PdoConfigError::Empty {
            kind: kind.name(),
            num: num.get(),
        });
    }
    let mut bits = 0u32;
    for e in entries {
        check_entry(e)?;
        bits += u32::from(e.bits);
    }
    if bits > 64 {
        return Err(PdoConfigError::TooLong {
            kind: kind.name(),
            num: num.get(),
            bits,
        });
    }
    let step = |index: u16, subindex: u8, frame: CanFrame| PdoStep {
        index,
        subindex,
        frame,
    };
    let mut out = Vec::with_capacity(entries.len() + 5);
    out.push(step(
        comm,
        1,
        sdo::download_u32(node, comm, 1, cob_id | 0x8000_0000),
    ));
    if let Some(t) = transmission_type {
        out.push(step(comm, 2, sdo::download_u8(node, comm, 2, t)));
    }
    out.push(step(map, 0, sdo::download_u8(node, map, 0, 0)));
    for (i, e) in entries.iter().enumerate() {
        // At most 8 entries fit 64 bits, so i + 1 fits a u8.
        let sub = (i + 1) as u8;
        out.push(step(map, sub, sdo::download_u32(node, map, sub, e.raw())));
    }
    let n = entries.len() as u8;
    out.push(step(map, 0, sdo::download_u8(node, map, 0, n)));
    out.push(step(comm, 1, sdo::download_u32(node, comm, 1, cob_id)));
    Ok(out)
}

/// RPDO1 in CST: what the host sends every cycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CstRpdo {
    /// Controlword 0x6040.
    pub controlword: u16,
    /// Target torque 0x6071, per mille of rated torque 0x6076.
    pub target_torque: i16,
}

impl CstRpdo {
    /// The RPDO1 frame (id 0x200 + n, 4 bytes little endian).
    pub fn encode(&self, node: NodeId) -> CanFrame {
        let [a, b] = self.controlword.to_le_bytes();
        let [c, d] = self.target_torque.to_le_bytes();
        CanFrame::standard_known(cob::rpdo(PDO1, node), &[a, b, c, d])
    }

    /// Drive side: decodes RPDO1 of `node`.
    pub fn decode(frame: &CanFrame, node: NodeId) -> Result<Self, CodecError> {
        let b = frame.standard_array::<4>()?;
        expect_id(frame, cob::rpdo(PDO1, node))?;
        Ok(Self {
            controlword: u16::from_le_bytes([b[0], b[1]]),
            target_torque: i16::from_le_bytes([b[2], b[3]]),
        })
    }
}

/// TPDO1 in CST: statusword and position.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CstTpdo1 {
    /// Statusword 0x6041.
    pub statusword: u16,
    /// Position actual value 0x6064, drive position units (encoder increments).
    pub position: i32,
}

impl CstTpdo1 {
    /// Drive side: the TPDO1 frame (id 0x180 + n, 6 bytes little endian).
    pub fn encode(&self, node: NodeId) -> CanFrame {
        let [a, b] = self.statusword.to_le_bytes();
        let [c, d, e, f] = self.position.to_le_bytes();
        CanFrame::standard_known(cob::tpdo(PDO1, node), &[a, b, c, d, e, f])
    }

    /// Decodes TPDO1 of `node`.
    pub fn decode(frame: &CanFrame, node: NodeId) -> Result<Self, CodecError> {
        let b = frame.standard_array::<6>()?;
        expect_id(frame, cob::tpdo(PDO1, node))?;
        Ok(Self {
            statusword: u16::from_le_bytes([b[0], b[1]]),
            position: i32::from_le_bytes([b[2], b[3], b[4], b[5]]),
        })
    }
}

/// TPDO2 in CST: velocity and torque.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CstTpdo2 {
    /// Velocity actual value 0x606C, drive velocity units.
    pub velocity: i32,
    /// Torque actual value 0x6077, per mille of rated torque.
    pub torque: i16,
}

impl CstTpdo2 {
    /// Drive side: the TPDO2 frame (id 0x280 + n, 6 bytes little endian).
    pub fn encode(&self, node: NodeId) -> CanFrame {
        let [a, b, c, d] = self.velocity.to_le_bytes();
        let [e, f] = self.torque.to_le_bytes();
        CanFrame::standard_known(cob::tpdo(PDO2, node), &[a, b, c, d, e, f])
    }

    /// Decodes TPDO2 of `node`.
    pub fn decode(frame: &CanFrame, node: NodeId) -> Result<Self, CodecError> {
        let b = frame.standard_array::<6>()?;
        expect_id(frame, cob::tpdo(PDO2, node))?;
        Ok(Self {
            velocity: i32::from_le_bytes([b[0], b[1], b[2], b[3]]),
            torque: i16::from_le_bytes([b[4], b[5]]),
        })
    }
}
