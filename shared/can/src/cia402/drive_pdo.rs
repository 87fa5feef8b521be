//! The PDO set as a CiA 402 drive holds it (CiA 301 §7.5.2.35–38, seen from the drive):
//! four RPDOs and four TPDOs, each with its communication parameters (0x1400–0x1403 /
//! 0x1800–0x1803: COB-ID, transmission type, for an RPDO its deadline in sub 5) and its
//! mapping (0x1600–0x1603 / 0x1A00–0x1A03), read and written through the drive's SDO
//! server. A map is changed only while its PDO is invalid and its sub 0 is 0 (else
//! 0x0604_0043), with objects of cyclic synchronous torque at their own length (else
//! 0x0604_0041), at most 64 bits (else 0x0604_0042); a valid PDO's COB-ID cannot change.
//!
//! Pure and allocation-free; used by the emulated drives of `stance-plant`.

use core::cmp::Ordering;

use super::object;
use crate::canopen::{NodeId, SdoAbortCode};

/// Bit 31 of a COB-ID entry: the PDO is not valid.
const NOT_VALID: u32 = 0x8000_0000;

/// One PDO's communication and mapping parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DrivePdo {
    /// COB-ID; bit 31 set = not valid.
    pub cob_id: u32,
    /// Transmission type (1–240: every n-th SYNC; 255: event-driven).
    pub transmission: u8,
    /// Sub 5 (ms): for an RPDO its deadline, 0 = none.
    pub event_timer_ms: u16,
    map: [u32; 8],
    n: u8,
}

impl DrivePdo {
    /// A PDO on `cob_id`, valid or not, event-driven, mapping `first` if given.
    pub fn new(cob_id: u32, valid: bool, first: Option<u32>) -> Self {
        let mut map = [0; 8];
        if let Some(e) = first {
            map[0] = e;
        }
        Self {
            cob_id: if valid { cob_id } else { cob_id | NOT_VALID },
            transmission: 255,
            event_timer_ms: 0,
            map,
            n: u8::from(first.is_some()),
        }
    }

    /// Whether the PDO is valid (bit 31 of its COB-ID clear).
    pub fn valid(&self) -> bool {
        self.cob_id & NOT_VALID == 0
    }

    /// The mapped entries (index << 16 | sub << 8 | bits).
    pub fn entries(&self) -> &[u32] {
        self.map.get(..usize::from(self.n)).unwrap_or(&[])
    }

    /// The frame length its map gives (bytes).
    pub fn bytes(&self) -> usize {
        self.entries()
            .iter()
            .map(|e| usize::from(*e as u8) / 8)
            .sum()
    }
}

/// Whether `entry` (index << 16 | sub << 8 | bits) can be mapped into an RPDO (`rpdo`) or a
/// TPDO of a drive in cyclic synchronous torque.
pub fn mappable(rpdo: bool, entry: u32) -> bool {
    let (index, sub, bits) = ((entry >> 16) as u16, (entry >> 8) as u8, entry as u8);
    if sub != 0 {
        return false;
    }
    let want = match index {
        object::CONTROLWORD | object::TARGET_TORQUE => rpdo.then_some(16),
        object::MODES_OF_OPERATION => rpdo.then_some(8),
        object::STATUSWORD | object::TORQUE_ACTUAL | object::ERROR_CODE => (!rpdo).then_some(16),
        object::POSITION_ACTUAL | object::VELOCITY_ACTUAL => (!rpdo).then_some(32),
        object::MODES_OF_OPERATION_DISPLAY => (!rpdo).then_some(8),
        _ => None,
    };
    want == Some(bits)
}

/// Which PDO parameter object `index` is: (is an RPDO, is a mapping, number 0–3).
fn pdo_object(index: u16) -> Option<(bool, bool, usize)> {
    let k = usize::from(index & 0x3);
    match index & !0x3 {
        0x1400 => Some((true, false, k)),
        0x1600 => Some((true, true, k)),
        0x1800 => Some((false, false, k)),
        0x1A00 => Some((false, true, k)),
        _ => None,
    }
}

/// A drive's four RPDOs and four TPDOs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DrivePdos {
    /// RPDO1–4.
    pub rpdo: [DrivePdo; 4],
    /// TPDO1–4.
    pub tpdo: [DrivePdo; 4],
}

impl DrivePdos {
    /// The map out of the box (and after an NMT reset): RPDO1 = controlword, TPDO1 =
    /// statusword, both event-driven on their pre-defined COB-IDs; the others invalid. A
    /// host that does not remap gets no torque process data.
    pub fn out_of_the_box(node: NodeId) -> Self {
        let n = |k| u32::from(node.get()) + k;
        Self {
            rpdo: [
                DrivePdo::new(n(0x200), true, Some(0x6040_0010)),
                DrivePdo::new(n(0x300), false, None),
                DrivePdo::new(n(0x400), false, None),
                DrivePdo::new(n(0x500), false, None),
            ],
            tpdo: [
                DrivePdo::new(n(0x180), true, Some(0x6041_0010)),
                DrivePdo::new(n(0x280), false, None),
                DrivePdo::new(n(0x380), false, None),
                DrivePdo::new(n(0x480), false, None),
            ],
        }
    }

    /// The valid RPDO on COB-ID `id`, if any.
    pub fn rpdo_on(&self, id: u32) -> Option<&DrivePdo> {
        self.rpdo.iter().find(|p| p.valid() && p.cob_id == id)
    }

    /// Reads `index:sub` if it is a PDO parameter object: the value (zero-extended) and its
    /// size in bytes, or the abort code; `None` for any other object.
    pub fn read(&self, index: u16, sub: u8) -> Option<Result<(u32, u8), SdoAbortCode>> {
        use SdoAbortCode as A;
        let (rx, mapping, k) = pdo_object(index)?;
        let Some(p) = if rx { &self.rpdo } else { &self.tpdo }.get(k) else {
            return Some(Err(A::NoObject));
        };
        Some(match (mapping, sub) {
            (false, 0) => Ok((if rx { 5 } else { 2 }, 1)),
            (false, 1) => Ok((p.cob_id, 4)),
            (false, 2) => Ok((u32::from(p.transmission), 1)),
            (false, 5) if rx => Ok((u32::from(p.event_timer_ms), 2)),
            (true, 0) => Ok((u32::from(p.n), 1)),
            (true, 1..=8) => Ok((p.map.get(usize::from(sub - 1)).copied().unwrap_or(0), 4)),
            _ => Err(A::NoSubindex),
        })
    }

    /// Writes `len` bytes of `v` to `index:sub` if it is a PDO parameter object; `None` for
    /// any other object.
    pub fn write(
        &mut self,
        index: u16,
        sub: u8,
        v: u32,
        len: u8,
    ) -> Option<Result<(), SdoAbortCode>> {
        let (rx, mapping, k) = pdo_object(index)?;
        Some(self.write_pdo(rx, mapping, k, sub, v, len))
    }

    fn write_pdo(
        &mut self,
        rx: bool,
        mapping: bool,
        k: usize,
        sub: u8,
        v: u32,
        len: u8,
    ) -> Result<(), SdoAbortCode> {
        use SdoAbortCode as A;
        let p = if rx { &mut self.rpdo } else { &mut self.tpdo }
            .get_mut(k)
            .ok_or(A::NoObject)?;
        let need = |want: u8| match len.cmp(&want) {
            Ordering::Equal => Ok(()),
            Ordering::Greater => Err(A::LengthTooHigh),
            Ordering::Less => Err(A::LengthTooLow),
        };
        match (mapping, sub) {
            (false, 0) => Err(A::ReadOnly),
            (false, 1) => {
                need(4)?;
                let stays_valid = p.valid() && v & NOT_VALID == 0;
                if stays_valid && v != p.cob_id {
                    // A valid PDO's id cannot change (CiA 301): invalidate it first.
                    return Err(A::ValueRange);
                }
                if v & NOT_VALID == 0 && p.n == 0 {
                    return Err(A::ParameterIncompatible);
                }
                p.cob_id = v;
                Ok(())
            }
            (false, 2) => {
                need(1)?;
                p.transmission = v as u8;
                Ok(())
            }
            (false, 5) if rx => {
                need(2)?;
                p.event_timer_ms = v as u16;
                Ok(())
            }
            (true, 0) => {
                need(1)?;
                if p.valid() {
                    return Err(A::ParameterIncompatible);
                }
                let n = v as u8;
                let entries = p.map.get(..usize::from(n)).ok_or(A::PdoTooLong)?;
                let bits: u32 = entries.iter().map(|e| u32::from(*e as u8)).sum();
                if bits > 64 {
                    return Err(A::PdoTooLong);
                }
                if entries.iter().any(|e| !mappable(rx, *e)) {
                    return Err(A::CannotMap);
                }
                p.n = n;
                Ok(())
            }
            (true, 1..=8) => {
                need(4)?;
                if p.valid() || p.n != 0 {
                    return Err(A::ParameterIncompatible);
                }
                if !mappable(rx, v) {
                    return Err(A::CannotMap);
                }
                if let Some(slot) = p.map.get_mut(usize::from(sub - 1)) {
                    *slot = v;
                }
                Ok(())
            }
            _ => Err(A::NoSubindex),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use SdoAbortCode as A;

    fn node() -> NodeId {
        NodeId::new(3).unwrap()
    }

    #[test]
    fn out_of_the_box_rpdo1_is_the_controlword_and_tpdo1_the_statusword() {
        let p = DrivePdos::out_of_the_box(node());
        assert_eq!(p.read(0x1400, 1), Some(Ok((0x203, 4))));
        assert_eq!(p.read(0x1600, 0), Some(Ok((1, 1))));
        assert_eq!(p.read(0x1600, 1), Some(Ok((0x6040_0010, 4))));
        assert_eq!(p.read(0x1A00, 1), Some(Ok((0x6041_0010, 4))));
        assert_eq!(p.read(0x1401, 1), Some(Ok((0x8000_0303, 4))));
        assert_eq!(p.rpdo_on(0x203).map(DrivePdo::bytes), Some(2));
        assert_eq!(p.rpdo_on(0x303), None);
        assert_eq!(p.read(0x6040, 0), None);
    }

    #[test]
    fn a_map_changes_only_while_its_pdo_is_invalid_and_empty() {
        let mut p = DrivePdos::out_of_the_box(node());
        // Valid RPDO1: its map is locked.
        assert_eq!(
            p.write(0x1600, 0, 0, 1),
            Some(Err(A::ParameterIncompatible))
        );
        assert_eq!(p.write(0x1400, 1, 0x8000_0203, 4), Some(Ok(())));
        assert_eq!(
            p.write(0x1600, 1, 0x6071_0010, 4),
            Some(Err(A::ParameterIncompatible))
        );
        assert_eq!(p.write(0x1600, 0, 0, 1), Some(Ok(())));
        assert_eq!(p.write(0x1600, 1, 0x6071_0010, 4), Some(Ok(())));
        assert_eq!(p.write(0x1600, 2, 0x6040_0010, 4), Some(Ok(())));
        // A TPDO object cannot go into an RPDO; a wrong length is refused.
        assert_eq!(p.write(0x1600, 3, 0x6041_0010, 4), Some(Err(A::CannotMap)));
        assert_eq!(p.write(0x1600, 3, 0x6071_0020, 4), Some(Err(A::CannotMap)));
        assert_eq!(p.write(0x1600, 0, 2, 1), Some(Ok(())));
        assert_eq!(p.write(0x1400, 1, 0x203, 4), Some(Ok(())));
        assert_eq!(p.rpdo_on(0x203).map(DrivePdo::bytes), Some(4));
        // A valid PDO's COB-ID cannot change.
        assert_eq!(p.write(0x1400, 1, 0x204, 4), Some(Err(A::ValueRange)));
    }

    #[test]
    fn more_than_64_bits_is_too_long() {
        let mut p = DrivePdos::out_of_the_box(node());
        assert_eq!(p.write(0x1A01, 0, 0, 1), Some(Ok(())));
        for sub in 1..=3 {
            assert_eq!(p.write(0x1A01, sub, 0x6064_0020, 4), Some(Ok(())));
        }
        assert_eq!(p.write(0x1A01, 0, 3, 1), Some(Err(A::PdoTooLong)));
        assert_eq!(p.write(0x1A01, 0, 2, 1), Some(Ok(())));
        assert_eq!(p.write(0x1A01, 0, 9, 1), Some(Err(A::PdoTooLong)));
    }
}
