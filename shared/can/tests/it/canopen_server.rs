//! The device side of CANopen (`stance_can::canopen::server`) against the CiA 301 layouts
//! of `shared/PROTOCOLS.md`, bytes by hand: SDO answers from a small object dictionary, the
//! NMT slave's transitions, and which NMT frames a node takes.

use stance_can::canopen::server::{NmtTransition, ObjectDictionary, nmt_command_for, serve_sdo};
use stance_can::canopen::{NmtCommand, NmtState, NodeId, SdoAbortCode, SdoRequest};
use stance_can::{CanFrame, CodecError};

fn n5() -> NodeId {
    NodeId::new(5).unwrap()
}

fn bytes(f: &CanFrame) -> (u32, Vec<u8>) {
    (f.id(), f.data().to_vec())
}

/// Four objects of 1–4 bytes at 0x2000 sub 1–4, writable; 0x1000 sub 0 read-only; 0x2100
/// reports a size of 5 bytes (a broken dictionary).
struct Dictionary {
    values: [u32; 4],
    writes: Vec<(u16, u8, [u8; 4], u8)>,
}

impl Dictionary {
    fn new() -> Self {
        Self {
            values: [0xAB, 0xBEEF, 0x00C0_FFEE, 0x1234_5678],
            writes: Vec::new(),
        }
    }
}

impl ObjectDictionary for Dictionary {
    fn read(&self, index: u16, sub: u8) -> Result<(u32, u8), SdoAbortCode> {
        match (index, sub) {
            (0x1000, 0) => Ok((0x0002_0192, 4)),
            (0x2000, 1..=4) => Ok((self.values[usize::from(sub - 1)], sub)),
            (0x2000, _) => Err(SdoAbortCode::NoSubindex),
            (0x2100, 0) => Ok((0, 5)),
            _ => Err(SdoAbortCode::NoObject),
        }
    }

    fn write(&mut self, index: u16, sub: u8, data: [u8; 4], len: u8) -> Result<(), SdoAbortCode> {
        match (index, sub) {
            (0x1000, 0) => Err(SdoAbortCode::ReadOnly),
            (0x2000, 1..=4) => {
                self.writes.push((index, sub, data, len));
                Ok(())
            }
            _ => Err(SdoAbortCode::NoObject),
        }
    }
}

fn upload(index: u16, subindex: u8) -> SdoRequest {
    SdoRequest::Upload { index, subindex }
}

#[test]
fn an_upload_answers_with_the_size_coded_command_on_0x580_plus_n() {
    let mut od = Dictionary::new();
    // Expedited upload response, size indicated: 0x4F (1 byte), 0x4B (2), 0x47 (3), 0x43 (4);
    // bytes 1–2 the index (little endian), 3 the subindex, 4–7 the data (unused bytes zero).
    let cases = [
        (1, vec![0x4F, 0x00, 0x20, 0x01, 0xAB, 0, 0, 0]),
        (2, vec![0x4B, 0x00, 0x20, 0x02, 0xEF, 0xBE, 0, 0]),
        (3, vec![0x47, 0x00, 0x20, 0x03, 0xEE, 0xFF, 0xC0, 0]),
        (4, vec![0x43, 0x00, 0x20, 0x04, 0x78, 0x56, 0x34, 0x12]),
    ];
    for (sub, want) in cases {
        let reply = serve_sdo(n5(), &upload(0x2000, sub), &mut od).unwrap();
        assert_eq!(bytes(&reply), (0x585, want), "sub {sub}");
    }
}

#[test]
fn a_download_is_written_and_acknowledged_with_0x60() {
    let mut od = Dictionary::new();
    let req = SdoRequest::Download {
        index: 0x2000,
        subindex: 2,
        data: [0x34, 0x12, 0, 0],
        len: 2,
    };
    let reply = serve_sdo(n5(), &req, &mut od).unwrap();
    assert_eq!(
        bytes(&reply),
        (0x585, vec![0x60, 0x00, 0x20, 0x02, 0, 0, 0, 0])
    );
    assert_eq!(od.writes, vec![(0x2000, 2, [0x34, 0x12, 0, 0], 2)]);
}

#[test]
fn a_refusal_aborts_with_0x80_and_the_code_little_endian() {
    let mut od = Dictionary::new();
    let write_read_only = SdoRequest::Download {
        index: 0x1000,
        subindex: 0,
        data: [1, 0, 0, 0],
        len: 1,
    };
    let cases = [
        // 0x0601_0002: attempt to write a read-only object.
        (write_read_only, [0x02, 0x00, 0x01, 0x06], 0x1000u16, 0u8),
        // 0x0602_0000: object does not exist.
        (upload(0x3000, 0), [0x00, 0x00, 0x02, 0x06], 0x3000, 0),
        // 0x0609_0011: subindex does not exist.
        (upload(0x2000, 9), [0x11, 0x00, 0x09, 0x06], 0x2000, 9),
        // 0x0800_0000: general error (the dictionary gave a size that is not 1–4 bytes).
        (upload(0x2100, 0), [0x00, 0x00, 0x00, 0x08], 0x2100, 0),
    ];
    for (req, code, index, sub) in cases {
        let reply = serve_sdo(n5(), &req, &mut od).unwrap();
        let [lo, hi] = index.to_le_bytes();
        let mut want = vec![0x80, lo, hi, sub];
        want.extend_from_slice(&code);
        assert_eq!(bytes(&reply), (0x585, want), "{req:?}");
    }
    assert!(od.writes.is_empty(), "nothing refused was written");
}

#[test]
fn a_clients_abort_is_not_answered() {
    let mut od = Dictionary::new();
    let req = SdoRequest::Abort {
        index: 0x2000,
        subindex: 1,
        code: SdoAbortCode::General,
    };
    assert_eq!(serve_sdo(n5(), &req, &mut od), None);
}

#[test]
fn nmt_commands_lead_to_the_slave_states_of_cia_301() {
    use NmtTransition::{Enter, Reset};
    let cases = [
        (NmtCommand::Start, Enter(NmtState::Operational)),
        (NmtCommand::Stop, Enter(NmtState::Stopped)),
        (
            NmtCommand::EnterPreOperational,
            Enter(NmtState::PreOperational),
        ),
        (NmtCommand::ResetNode, Reset { application: true }),
        (NmtCommand::ResetCommunication, Reset { application: false }),
    ];
    for (cmd, want) in cases {
        let t = NmtTransition::of(cmd);
        assert_eq!(t, want, "{cmd:?}");
    }
    // A reset ends in pre-operational (after the boot-up message).
    for (cmd, after) in [
        (NmtCommand::Start, NmtState::Operational),
        (NmtCommand::Stop, NmtState::Stopped),
        (NmtCommand::EnterPreOperational, NmtState::PreOperational),
        (NmtCommand::ResetNode, NmtState::PreOperational),
        (NmtCommand::ResetCommunication, NmtState::PreOperational),
    ] {
        assert_eq!(NmtTransition::of(cmd).state_after(), after, "{cmd:?}");
    }
}

#[test]
fn a_node_takes_nmt_commands_to_itself_and_to_all_nodes() {
    let frame = |data: &[u8]| CanFrame::new_standard(0x000, data).unwrap();
    // [command, node]: 0 addresses every node.
    assert_eq!(
        nmt_command_for(&frame(&[0x01, 0x05]), n5()),
        Ok(Some(NmtCommand::Start))
    );
    assert_eq!(
        nmt_command_for(&frame(&[0x81, 0x00]), n5()),
        Ok(Some(NmtCommand::ResetNode))
    );
    assert_eq!(nmt_command_for(&frame(&[0x01, 0x06]), n5()), Ok(None));
    // Not a command: an unknown byte, a short frame, a node id above 127.
    assert_eq!(
        nmt_command_for(&frame(&[0x03, 0x05]), n5()),
        Err(CodecError::UnknownCommand(0x03))
    );
    assert!(nmt_command_for(&frame(&[0x01]), n5()).is_err());
    assert!(nmt_command_for(&frame(&[0x01, 0x80]), n5()).is_err());
}
