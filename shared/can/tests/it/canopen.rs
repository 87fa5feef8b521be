//! CANopen frames against the CiA 301 layouts of `shared/PROTOCOLS.md`, bytes by hand.

use stance_can::canopen::nmt::{
    decode_heartbeat, decode_nmt, heartbeat_frame, nmt_frame, sync_frame,
};
use stance_can::canopen::pdo::{
    CST_RPDO_MAP, CST_TPDO_MAP, CstRpdo, CstTpdo1, CstTpdo2, MapEntry, PdoConfigError, PdoKind,
    cst_tpdo_maps, remap_sequence, split_mapping,
};
use stance_can::canopen::sdo::{self, SdoRequest, SdoResponse, parse_request, parse_response};
use stance_can::canopen::{
    Emcy, EmcyClass, NmtCommand, NmtState, NodeId, PDO1, PDO2, SdoAbortCode,
};
use stance_can::{CanFrame, CodecError};

fn n5() -> NodeId {
    NodeId::new(5).unwrap()
}

fn bytes(f: &CanFrame) -> (u32, Vec<u8>) {
    (f.id(), f.data().to_vec())
}

#[test]
fn nmt_frames() {
    assert_eq!(
        bytes(&nmt_frame(NmtCommand::Start, Some(n5()))),
        (0x000, vec![0x01, 0x05])
    );
    assert_eq!(
        bytes(&nmt_frame(NmtCommand::Stop, Some(n5()))),
        (0x000, vec![0x02, 0x05])
    );
    assert_eq!(
        bytes(&nmt_frame(NmtCommand::EnterPreOperational, None)),
        (0x000, vec![0x80, 0x00])
    );
    assert_eq!(
        bytes(&nmt_frame(NmtCommand::ResetNode, Some(n5()))),
        (0x000, vec![0x81, 0x05])
    );
    assert_eq!(
        bytes(&nmt_frame(NmtCommand::ResetCommunication, Some(n5()))),
        (0x000, vec![0x82, 0x05])
    );
    let f = CanFrame::new_standard(0x000, &[0x01, 0x05]).unwrap();
    assert_eq!(decode_nmt(&f), Ok((NmtCommand::Start, Some(n5()))));
    let f = CanFrame::new_standard(0x000, &[0x03, 0x05]).unwrap();
    assert_eq!(decode_nmt(&f), Err(CodecError::UnknownCommand(3)));
    assert_eq!(bytes(&sync_frame()), (0x080, vec![]));
}

#[test]
fn heartbeats() {
    let hb = |id: u32, s: u8| decode_heartbeat(&CanFrame::new_standard(id, &[s]).unwrap());
    assert_eq!(hb(0x705, 0x05), Ok((n5(), NmtState::Operational)));
    assert_eq!(hb(0x705, 0x00), Ok((n5(), NmtState::BootUp)));
    assert_eq!(hb(0x705, 0x04), Ok((n5(), NmtState::Stopped)));
    assert_eq!(hb(0x705, 0x7F), Ok((n5(), NmtState::PreOperational)));
    assert_eq!(hb(0x705, 0x03), Err(CodecError::UnknownCommand(3)));
    assert!(matches!(hb(0x700, 0x05), Err(CodecError::WrongId { .. })));
    assert!(matches!(hb(0x605, 0x05), Err(CodecError::WrongId { .. })));
    let two = CanFrame::new_standard(0x705, &[5, 0]).unwrap();
    assert!(matches!(
        decode_heartbeat(&two),
        Err(CodecError::WrongLength { .. })
    ));
    assert_eq!(
        bytes(&heartbeat_frame(n5(), NmtState::Operational)),
        (0x705, vec![0x05])
    );
}

#[test]
fn emcy_decode() {
    // 0x2310 continuous over-current, little endian [10 23]; error register 0x03
    // (generic + current); manufacturer bytes 01..05.
    let f = CanFrame::new_standard(0x085, &[0x10, 0x23, 0x03, 1, 2, 3, 4, 5]).unwrap();
    let e = Emcy::decode(&f).unwrap();
    assert_eq!(e.node, n5());
    assert_eq!(e.error_code, 0x2310);
    assert_eq!(e.error_register, 0x03);
    assert_eq!(e.manufacturer, [1, 2, 3, 4, 5]);
    assert_eq!(e.class(), EmcyClass::Current);
    assert_eq!(bytes(&e.encode()), bytes(&f));
    let reset = CanFrame::new_standard(0x085, &[0; 8]).unwrap();
    assert_eq!(Emcy::decode(&reset).unwrap().class(), EmcyClass::NoError);
    let sync = CanFrame::new_standard(0x080, &[0; 8]).unwrap();
    assert!(Emcy::decode(&sync).is_err());
}

#[test]
fn sdo_download_command_bytes() {
    // 1 byte: 0x2F — modes of operation 0x6060:00 = 10 (CST)
    let f = sdo::download_i8(n5(), 0x6060, 0, 10);
    assert_eq!(
        bytes(&f),
        (0x605, vec![0x2F, 0x60, 0x60, 0x00, 0x0A, 0, 0, 0])
    );
    // 2 bytes: 0x2B — controlword 0x6040:00 = 0x000F
    let f = sdo::download_u16(n5(), 0x6040, 0, 0x000F);
    assert_eq!(
        bytes(&f),
        (0x605, vec![0x2B, 0x40, 0x60, 0x00, 0x0F, 0x00, 0, 0])
    );
    // 3 bytes: 0x27
    let f = sdo::download(n5(), 0x2000, 1, &[0xAA, 0xBB, 0xCC]).unwrap();
    assert_eq!(
        bytes(&f),
        (0x605, vec![0x27, 0x00, 0x20, 0x01, 0xAA, 0xBB, 0xCC, 0])
    );
    // 4 bytes: 0x23 — mapping entry 0x60400010 to 0x1600:01, little endian
    let f = sdo::download_u32(n5(), 0x1600, 1, 0x6040_0010);
    assert_eq!(
        bytes(&f),
        (0x605, vec![0x23, 0x00, 0x16, 0x01, 0x10, 0x00, 0x40, 0x60])
    );
    assert_eq!(
        sdo::download(n5(), 0x2000, 1, &[]),
        Err(CodecError::LengthOutOfRange(0))
    );
    assert_eq!(
        sdo::download(n5(), 0x2000, 1, &[0; 5]),
        Err(CodecError::LengthOutOfRange(5))
    );
}

#[test]
fn sdo_upload_and_responses() {
    let f = sdo::upload_request(n5(), 0x6041, 0);
    assert_eq!(bytes(&f), (0x605, vec![0x40, 0x41, 0x60, 0x00, 0, 0, 0, 0]));
    let resp = |d: [u8; 8]| CanFrame::new_standard(0x585, &d).unwrap();
    // 0x4B: expedited, size indicated, n = 2 unused bytes → 2 data bytes.
    let r = parse_response(
        &resp([0x4B, 0x41, 0x60, 0x00, 0x37, 0x02, 0xEE, 0xEE]),
        n5(),
        0x6041,
        0,
    );
    assert_eq!(
        r,
        Ok(SdoResponse::Uploaded {
            data: [0x37, 0x02, 0, 0],
            len: 2
        })
    );
    assert_eq!(r.unwrap().value_u32(), Some(0x0237));
    // 0x4F: one byte, signed −3 (modes display of a manufacturer mode)
    let r = parse_response(
        &resp([0x4F, 0x61, 0x60, 0x00, 0xFD, 0, 0, 0]),
        n5(),
        0x6061,
        0,
    )
    .unwrap();
    assert_eq!(r.value_i32(), Some(-3));
    // 0x43: four bytes
    let r = parse_response(
        &resp([0x43, 0x64, 0x60, 0x00, 0x78, 0x56, 0x34, 0x12]),
        n5(),
        0x6064,
        0,
    );
    assert_eq!(r.unwrap().value_u32(), Some(0x1234_5678));
    // 0x60: download acknowledged
    let r = parse_response(&resp([0x60, 0x40, 0x60, 0x00, 0, 0, 0, 0]), n5(), 0x6040, 0);
    assert_eq!(r, Ok(SdoResponse::Downloaded));
    // 0x80: abort 0x06020000, little endian [00 00 02 06]
    let r = parse_response(
        &resp([0x80, 0x40, 0x60, 0x00, 0x00, 0x00, 0x02, 0x06]),
        n5(),
        0x6040,
        0,
    );
    assert_eq!(r, Ok(SdoResponse::Aborted(SdoAbortCode::NoObject)));
    // Response about another object, from another node, segmented, unknown command.
    let r = parse_response(&resp([0x60, 0x41, 0x60, 0x00, 0, 0, 0, 0]), n5(), 0x6040, 0);
    assert_eq!(
        r,
        Err(CodecError::SdoObjectMismatch {
            index: 0x6041,
            subindex: 0
        })
    );
    let other = CanFrame::new_standard(0x586, &[0x60, 0x40, 0x60, 0, 0, 0, 0, 0]).unwrap();
    assert!(matches!(
        parse_response(&other, n5(), 0x6040, 0),
        Err(CodecError::WrongId { .. })
    ));
    let r = parse_response(
        &resp([0x41, 0x08, 0x10, 0x00, 20, 0, 0, 0]),
        n5(),
        0x1008,
        0,
    );
    assert_eq!(r, Err(CodecError::SdoNotExpedited));
    let r = parse_response(&resp([0x20, 0x40, 0x60, 0x00, 0, 0, 0, 0]), n5(), 0x6040, 0);
    assert_eq!(r, Err(CodecError::UnknownCommand(0x20)));
}

#[test]
fn sdo_server_side_round_trip() {
    let req = sdo::download_u16(n5(), 0x6040, 0, 0x0006);
    assert_eq!(
        parse_request(&req, n5()),
        Ok(SdoRequest::Download {
            index: 0x6040,
            subindex: 0,
            data: [0x06, 0, 0, 0],
            len: 2
        })
    );
    let req = sdo::upload_request(n5(), 0x6041, 0);
    assert_eq!(
        parse_request(&req, n5()),
        Ok(SdoRequest::Upload {
            index: 0x6041,
            subindex: 0
        })
    );
    let ans = sdo::upload_response(n5(), 0x6041, 0, &[0x37, 0x02]).unwrap();
    assert_eq!(
        bytes(&ans),
        (0x585, vec![0x4B, 0x41, 0x60, 0x00, 0x37, 0x02, 0, 0])
    );
    let ack = sdo::download_ack(n5(), 0x6040, 0);
    assert_eq!(
        bytes(&ack),
        (0x585, vec![0x60, 0x40, 0x60, 0x00, 0, 0, 0, 0])
    );
    let ab = sdo::abort_response(n5(), 0x6040, 0, SdoAbortCode::ValueRange);
    assert_eq!(
        bytes(&ab),
        (0x585, vec![0x80, 0x40, 0x60, 0x00, 0x30, 0x00, 0x09, 0x06])
    );
    let ab = sdo::abort_request(n5(), 0x6040, 0, SdoAbortCode::Timeout);
    assert_eq!(
        parse_request(&ab, n5()),
        Ok(SdoRequest::Abort {
            index: 0x6040,
            subindex: 0,
            code: SdoAbortCode::Timeout
        })
    );
}

#[test]
fn abort_codes_have_cia301_meanings() {
    let cases = [
        (0x0503_0000, SdoAbortCode::ToggleBit, "toggle"),
        (0x0504_0000, SdoAbortCode::Timeout, "timed out"),
        (
            0x0601_0000,
            SdoAbortCode::UnsupportedAccess,
            "unsupported access",
        ),
        (0x0602_0000, SdoAbortCode::NoObject, "does not exist"),
        (0x0604_0041, SdoAbortCode::CannotMap, "cannot be mapped"),
        (
            0x0607_0010,
            SdoAbortCode::LengthMismatch,
            "length of service parameter does not match",
        ),
        (
            0x0609_0011,
            SdoAbortCode::NoSubindex,
            "sub-index does not exist",
        ),
        (0x0609_0030, SdoAbortCode::ValueRange, "value range"),
        (0x0800_0000, SdoAbortCode::General, "general error"),
    ];
    for (code, a, words) in cases {
        assert_eq!(SdoAbortCode::from_code(code), a);
        assert_eq!(a.code(), code);
        assert!(a.text().contains(words), "{a:?}: {}", a.text());
    }
}

/// (index, subindex, command, 4 data bytes) of each SDO request of a sequence.
fn steps(seq: &[stance_can::canopen::pdo::PdoStep]) -> Vec<(u32, [u8; 8])> {
    seq.iter()
        .map(|s| (s.frame.id(), s.frame.data().try_into().unwrap()))
        .collect()
}

#[test]
fn rpdo1_remap_for_cst() {
    let seq = remap_sequence(n5(), PdoKind::Rpdo, PDO1, &CST_RPDO_MAP, None).unwrap();
    let id = 0x605;
    assert_eq!(
        steps(&seq),
        vec![
            // 0x1400:01 = 0x80000205 (COB-ID 0x205, bit 31 = not valid)
            (id, [0x23, 0x00, 0x14, 0x01, 0x05, 0x02, 0x00, 0x80]),
            // 0x1600:00 = 0
            (id, [0x2F, 0x00, 0x16, 0x00, 0x00, 0, 0, 0]),
            // 0x1600:01 = 0x60400010 controlword, 16 bit
            (id, [0x23, 0x00, 0x16, 0x01, 0x10, 0x00, 0x40, 0x60]),
            // 0x1600:02 = 0x60710010 target torque, 16 bit
            (id, [0x23, 0x00, 0x16, 0x02, 0x10, 0x00, 0x71, 0x60]),
            // 0x1600:00 = 2
            (id, [0x2F, 0x00, 0x16, 0x00, 0x02, 0, 0, 0]),
            // 0x1400:01 = 0x00000205 valid
            (id, [0x23, 0x00, 0x14, 0x01, 0x05, 0x02, 0x00, 0x00]),
        ]
    );
    assert_eq!((seq[0].index, seq[0].subindex), (0x1400, 1));
    assert_eq!((seq[2].index, seq[2].subindex), (0x1600, 1));
}

#[test]
fn tpdo_split_and_remap_for_cst() {
    // 16 + 32 + 32 + 16 = 96 bits > 64: split in order into 48 + 48.
    let total: u32 = CST_TPDO_MAP.iter().map(|e| u32::from(e.bits)).sum();
    assert_eq!(total, 96);
    let maps = cst_tpdo_maps();
    assert_eq!(
        maps,
        vec![
            vec![MapEntry::new(0x6041, 0, 16), MapEntry::new(0x6064, 0, 32)],
            vec![MapEntry::new(0x606C, 0, 32), MapEntry::new(0x6077, 0, 16)],
        ]
    );
    let seq = remap_sequence(n5(), PdoKind::Tpdo, PDO1, &maps[0], Some(1)).unwrap();
    assert_eq!(
        steps(&seq),
        vec![
            (0x605, [0x23, 0x00, 0x18, 0x01, 0x85, 0x01, 0x00, 0x80]),
            // transmission type 1: on every SYNC
            (0x605, [0x2F, 0x00, 0x18, 0x02, 0x01, 0, 0, 0]),
            (0x605, [0x2F, 0x00, 0x1A, 0x00, 0x00, 0, 0, 0]),
            (0x605, [0x23, 0x00, 0x1A, 0x01, 0x10, 0x00, 0x41, 0x60]),
            (0x605, [0x23, 0x00, 0x1A, 0x02, 0x20, 0x00, 0x64, 0x60]),
            (0x605, [0x2F, 0x00, 0x1A, 0x00, 0x02, 0, 0, 0]),
            (0x605, [0x23, 0x00, 0x18, 0x01, 0x85, 0x01, 0x00, 0x00]),
        ]
    );
    let seq = remap_sequence(n5(), PdoKind::Tpdo, PDO2, &maps[1], None).unwrap();
    let s = steps(&seq);
    assert_eq!(s[0].1, [0x23, 0x01, 0x18, 0x01, 0x85, 0x02, 0x00, 0x80]);
    assert_eq!(s[2].1, [0x23, 0x01, 0x1A, 0x01, 0x20, 0x00, 0x6C, 0x60]);
    assert_eq!(s[3].1, [0x23, 0x01, 0x1A, 0x02, 0x10, 0x00, 0x77, 0x60]);
}

#[test]
fn bad_maps_are_refused() {
    let e = remap_sequence(n5(), PdoKind::Tpdo, PDO1, &CST_TPDO_MAP, None).unwrap_err();
    assert_eq!(
        e,
        PdoConfigError::TooLong {
            kind: "TPDO",
            num: 1,
            bits: 96
        }
    );
    assert!(e.to_string().contains("96 bits"));
    let e = remap_sequence(n5(), PdoKind::Rpdo, PDO1, &[], None).unwrap_err();
    assert!(matches!(e, PdoConfigError::Empty { .. }));
    let odd = [MapEntry::new(0x2000, 1, 12)];
    assert!(matches!(
        split_mapping(&odd),
        Err(PdoConfigError::BadLength { bits: 12, .. })
    ));
    assert_eq!(
        MapEntry::from_raw(0x6064_0020),
        MapEntry::new(0x6064, 0, 32)
    );
}

#[test]
fn cst_pdo_packing() {
    // controlword 0x000F, target torque −250 ‰ = 0xFF06 → [0F 00 06 FF] on 0x205
    let f = CstRpdo {
        controlword: 0x000F,
        target_torque: -250,
    }
    .encode(n5());
    assert_eq!(bytes(&f), (0x205, vec![0x0F, 0x00, 0x06, 0xFF]));
    assert_eq!(
        CstRpdo::decode(&f, n5()),
        Ok(CstRpdo {
            controlword: 0x000F,
            target_torque: -250
        })
    );
    let t1 = CanFrame::new_standard(0x185, &[0x37, 0x02, 0x78, 0x56, 0x34, 0x12]).unwrap();
    assert_eq!(
        CstTpdo1::decode(&t1, n5()),
        Ok(CstTpdo1 {
            statusword: 0x0237,
            position: 0x1234_5678
        })
    );
    let t2 = CanFrame::new_standard(0x285, &[0xFE, 0xFF, 0xFF, 0xFF, 0x2C, 0x01]).unwrap();
    assert_eq!(
        CstTpdo2::decode(&t2, n5()),
        Ok(CstTpdo2 {
            velocity: -2,
            torque: 300
        })
    );
    assert_eq!(
        bytes(
            &CstTpdo2 {
                velocity: -2,
                torque: 300
            }
            .encode(n5())
        ),
        bytes(&t2)
    );
    // Wrong PDO, wrong length.
    assert!(matches!(
        CstTpdo1::decode(&t2, n5()),
        Err(CodecError::WrongId { .. })
    ));
    let short = CanFrame::new_standard(0x185, &[0x37, 0x02]).unwrap();
    assert_eq!(
        CstTpdo1::decode(&short, n5()),
        Err(CodecError::WrongLength {
            expected: 6,
            got: 2
        })
    );
    // The packed lengths are the mapped lengths.
    let maps = cst_tpdo_maps();
    let len = |m: &[MapEntry]| m.iter().map(|e| usize::from(e.bits) / 8).sum::<usize>();
    assert_eq!(len(&maps[0]), t1.len());
    assert_eq!(len(&maps[1]), t2.len());
    assert_eq!(len(&CST_RPDO_MAP), f.len());
}

/// A drive's PDO object dictionary that enforces the CiA 301 rules for remapping
/// independently of the crate: mapping entries and sub 0 may change only while the PDO
/// COB-ID is invalid (bit 31), entries only while sub 0 is 0, and a count is accepted only
/// if the mapped objects fit 64 bits.
struct FakeOd {
    od: std::collections::HashMap<(u16, u8), u32>,
}

impl FakeOd {
    fn new(comm: u16, map: u16, cob: u32) -> Self {
        let mut od = std::collections::HashMap::new();
        od.insert((comm, 1), cob);
        od.insert((map, 0), 1);
        od.insert((map, 1), 0x1234_5610);
        Self { od }
    }

    fn write(&mut self, index: u16, sub: u8, v: u32) -> Result<(), SdoAbortCode> {
        // Mapping 0x1600/0x1A00 + k belongs to communication 0x1400/0x1800 + k.
        let comm = index.wrapping_sub(0x200);
        let is_map = (0x1600..0x1800).contains(&index) || (0x1A00..0x1C00).contains(&index);
        if is_map {
            let invalid = self.od.get(&(comm, 1)).copied().unwrap_or(0) & 0x8000_0000 != 0;
            if !invalid {
                return Err(SdoAbortCode::DeviceState);
            }
            let count = self.od.get(&(index, 0)).copied().unwrap_or(0);
            if sub != 0 && count != 0 {
                return Err(SdoAbortCode::DeviceState);
            }
            if sub == 0 && v != 0 {
                let bits: u32 = (1..=v as u8)
                    .map(|k| self.od.get(&(index, k)).copied().unwrap_or(0) & 0xFF)
                    .sum();
                if bits > 64 {
                    return Err(SdoAbortCode::PdoTooLong);
                }
            }
        }
        self.od.insert((index, sub), v);
        Ok(())
    }
}

fn run_sequence(
    od: &mut FakeOd,
    seq: &[stance_can::canopen::pdo::PdoStep],
) -> Result<(), CodecError> {
    for step in seq {
        let req = parse_request(&step.frame, n5())?;
        let SdoRequest::Download {
            index,
            subindex,
            data,
            ..
        } = req
        else {
            panic!("remap sequence sent a non-download: {req:?}");
        };
        assert_eq!((index, subindex), (step.index, step.subindex));
        let answer = match od.write(index, subindex, u32::from_le_bytes(data)) {
            Ok(()) => sdo::download_ack(n5(), index, subindex),
            Err(code) => sdo::abort_response(n5(), index, subindex, code),
        };
        step.check_response(&answer, n5())?;
    }
    Ok(())
}

#[test]
fn remap_sequences_satisfy_a_drive_enforcing_cia301() {
    let mut od = FakeOd::new(0x1400, 0x1600, 0x205);
    let seq = remap_sequence(n5(), PdoKind::Rpdo, PDO1, &CST_RPDO_MAP, Some(0xFF)).unwrap();
    run_sequence(&mut od, &seq).unwrap();
    assert_eq!(od.od[&(0x1600, 0)], 2);
    assert_eq!(od.od[&(0x1600, 1)], 0x6040_0010);
    assert_eq!(od.od[&(0x1600, 2)], 0x6071_0010);
    assert_eq!(od.od[&(0x1400, 1)], 0x205);
    assert_eq!(od.od[&(0x1400, 2)], 0xFF);

    for (k, map) in cst_tpdo_maps().iter().enumerate() {
        let num = if k == 0 { PDO1 } else { PDO2 };
        let (comm, mapi) = (0x1800 + k as u16, 0x1A00 + k as u16);
        let cob = 0x185 + 0x100 * k as u32;
        let mut od = FakeOd::new(comm, mapi, cob);
        let seq = remap_sequence(n5(), PdoKind::Tpdo, num, map, Some(1)).unwrap();
        run_sequence(&mut od, &seq).unwrap();
        assert_eq!(od.od[&(mapi, 0)], map.len() as u32);
        assert_eq!(od.od[&(comm, 1)], cob);
    }

    // Skipping the invalidation is refused by the drive and reported as its abort code.
    let mut od = FakeOd::new(0x1400, 0x1600, 0x205);
    let seq = remap_sequence(n5(), PdoKind::Rpdo, PDO1, &CST_RPDO_MAP, None).unwrap();
    assert_eq!(
        run_sequence(&mut od, &seq[1..]),
        Err(CodecError::SdoAborted(0x0800_0022))
    );
}
