//! Expedited SDO transfers (≤ 4 data bytes): byte 0 command, bytes 1–2 index (little
//! endian), byte 3 subindex, bytes 4–7 data. Client side (host) and server side (drive
//! emulators). Segmented and block transfers are not supported.

use super::{NodeId, SdoAbortCode, cob, expect_id};
use crate::{CanFrame, CodecError};

/// Download (write) initiate, expedited, size indicated: 0x23 (4 bytes), 0x27 (3),
/// 0x2B (2), 0x2F (1).
const fn download_command(len: usize) -> u8 {
    0x23 | (((4 - len) as u8) << 2)
}
/// Upload (read) initiate request.
const UPLOAD_REQUEST: u8 = 0x40;
/// Download initiate response.
const DOWNLOAD_ACK: u8 = 0x60;
/// Abort transfer.
const ABORT: u8 = 0x80;

fn frame(id: u32, cmd: u8, index: u16, sub: u8, data: [u8; 4]) -> CanFrame {
    let [lo, hi] = index.to_le_bytes();
    CanFrame::standard_known(id, &[cmd, lo, hi, sub, data[0], data[1], data[2], data[3]])
}

fn pad(data: &[u8]) -> Result<[u8; 4], CodecError> {
    if data.is_empty() || data.len() > 4 {
        return Err(CodecError::LengthOutOfRange(data.len()));
    }
    let mut d = [0u8; 4];
    d[..data.len()].copy_from_slice(data);
    Ok(d)
}

/// Client: write 1–4 bytes (little endian, as CANopen stores integers) to `index:sub`.
pub fn download(node: NodeId, index: u16, sub: u8, data: &[u8]) -> Result<CanFrame, CodecError> {
    let d = pad(data)?;
    let cmd = download_command(data.len());
    Ok(frame(cob::sdo_request(node), cmd, index, sub, d))
}

/// Client: write a u8 (command 0x2F).
pub fn download_u8(node: NodeId, index: u16, sub: u8, v: u8) -> CanFrame {
    frame(
        cob::sdo_request(node),
        download_command(1),
        index,
        sub,
        [v, 0, 0, 0],
    )
}

/// Client: write a u16 (command 0x2B).
pub fn download_u16(node: NodeId, index: u16, sub: u8, v: u16) -> CanFrame {
    let [a, b] = v.to_le_bytes();
    frame(
        cob::sdo_request(node),
        download_command(2),
        index,
        sub,
        [a, b, 0, 0],
    )
}

/// Client: write a u32 (command 0x23).
pub fn download_u32(node: NodeId, index: u16, sub: u8, v: u32) -> CanFrame {
    frame(
        cob::sdo_request(node),
        download_command(4),
        index,
        sub,
        v.to_le_bytes(),
    )
}

/// Client: write an i8 (command 0x2F), e.g. modes of operation 0x6060.
pub fn download_i8(node: NodeId, index: u16, sub: u8, v: i8) -> CanFrame {
    download_u8(node, index, sub, v as u8)
}

/// Client: write an i16 (command 0x2B).
pub fn download_i16(node: NodeId, index: u16, sub: u8, v: i16) -> CanFrame {
    download_u16(node, index, sub, v as u16)
}

/// Client: write an i32 (command 0x23).
pub fn download_i32(node: NodeId, index: u16, sub: u8, v: i32) -> CanFrame {
    download_u32(node, index, sub, v as u32)
}

/// Client: read `index:sub` (command 0x40).
pub fn upload_request(node: NodeId, index: u16, sub: u8) -> CanFrame {
    frame(cob::sdo_request(node), UPLOAD_REQUEST, index, sub, [0; 4])
}

/// Client: abort a transfer with `code` (sent on the request id 0x600 + n).
pub fn abort_request(node: NodeId, index: u16, sub: u8, code: SdoAbortCode) -> CanFrame {
    frame(
        cob::sdo_request(node),
        ABORT,
        index,
        sub,
        code.code().to_le_bytes(),
    )
}

/// What a server answered.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SdoResponse {
    /// The write was accepted (0x60).
    Downloaded,
    /// The read returned `len` (1–4) bytes; bytes past `len` are zero.
    Uploaded {
        /// The data, little endian.
        data: [u8; 4],
        /// How many bytes are valid.
        len: u8,
    },
    /// The server aborted the transfer.
    Aborted(SdoAbortCode),
}

impl SdoResponse {
    /// The uploaded value zero-extended to u32 (`None` unless `Uploaded`).
    pub fn value_u32(&self) -> Option<u32> {
        match *self {
            Self::Uploaded { data, .. } => Some(u32::from_le_bytes(data)),
            _ => None,
        }
    }

    /// The uploaded value as a signed integer of its own width, sign-extended to i32.
    pub fn value_i32(&self) -> Option<i32> {
        match *self {
            Self::Uploaded { data, len } => Some(match len {
                1 => i32::from(data[0] as i8),
                2 => i32::from(i16::from_le_bytes([data[0], data[1]])),
                3 => i32::from_le_bytes([data[0], data[1], data[2], 0]) << 8 >> 8,
                _ => i32::from_le_bytes(data),
            }),
            _ => None,
        }
    }
}

/// Splits an 8-byte SDO frame into (command, index, subindex, data).
fn split(frame: &CanFrame) -> Result<(u8, u16, u8, [u8; 4]), CodecError> {
    let b = frame.standard_array::<8>()?;
    Ok((
        b[0],
        u16::from_le_bytes([b[1], b[2]]),
        b[3],
        [b[4], b[5], b[6], b[7]],
    ))
}

/// Length of expedited data from the `n` bits (2–3) when `s` (bit 0) is set, else 4.
fn expedited_len(cmd: u8) -> u8 {
    if cmd & 0x01 != 0 {
        4 - ((cmd >> 2) & 0x03)
    } else {
        4
    }
}

/// Client: parses the server's answer to a request about `index:sub` of `node`.
pub fn parse_response(
    frame: &CanFrame,
    node: NodeId,
    index: u16,
    sub: u8,
) -> Result<SdoResponse, CodecError> {
    let (cmd, idx, s, data) = split(frame)?;
    expect_id(frame, cob::sdo_response(node))?;
    if (idx, s) != (index, sub) {
        return Err(CodecError::SdoObjectMismatch {
            index: idx,
            subindex: s,
        });
    }
    match cmd >> 5 {
        // scs 3: download initiate response; the low bits must be zero.
        3 if cmd == DOWNLOAD_ACK => Ok(SdoResponse::Downloaded),
        // scs 2: upload initiate response; bit 1 = expedited.
        2 if cmd & 0x10 == 0 => {
            if cmd & 0x02 == 0 {
                return Err(CodecError::SdoNotExpedited);
            }
            let len = expedited_len(cmd);
            let mut d = [0u8; 4];
            d[..usize::from(len)].copy_from_slice(&data[..usize::from(len)]);
            Ok(SdoResponse::Uploaded { data: d, len })
        }
        4 if cmd == ABORT => Ok(SdoResponse::Aborted(SdoAbortCode::from_code(
            u32::from_le_bytes(data),
        ))),
        _ => Err(CodecError::UnknownCommand(cmd)),
    }
}

/// What a client asked (server side, for drive emulators).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SdoRequest {
    /// Write `len` (1–4) bytes to `index:subindex`.
    Download {
        /// Object index.
        index: u16,
        /// Subindex.
        subindex: u8,
        /// Data, little endian; bytes past `len` are zero.
        data: [u8; 4],
        /// How many bytes are valid.
        len: u8,
    },
    /// Read `index:subindex`.
    Upload {
        /// Object index.
        index: u16,
        /// Subindex.
        subindex: u8,
    },
    /// The client aborted a transfer.
    Abort {
        /// Object index.
        index: u16,
        /// Subindex.
        subindex: u8,
        /// Why.
        code: SdoAbortCode,
    },
}

/// Server: parses a request sent to `node`.
pub fn parse_request(frame: &CanFrame, node: NodeId) -> Result<SdoRequest, CodecError> {
    let (cmd, index, subindex, data) = split(frame)?;
    expect_id(frame, cob::sdo_request(node))?;
    match cmd >> 5 {
        // ccs 1: download initiate; bit 4 must be zero, bit 1 = expedited.
        1 if cmd & 0x10 == 0 => {
            if cmd & 0x02 == 0 {
                return Err(CodecError::SdoNotExpedited);
            }
            let len = expedited_len(cmd);
            let mut d = [0u8; 4];
            d[..usize::from(len)].copy_from_slice(&data[..usize::from(len)]);
            Ok(SdoRequest::Download {
                index,
                subindex,
                data: d,
                len,
            })
        }
        2 if cmd == UPLOAD_REQUEST => Ok(SdoRequest::Upload { index, subindex }),
        4 if cmd == ABORT => Ok(SdoRequest::Abort {
            index,
            subindex,
            code: SdoAbortCode::from_code(u32::from_le_bytes(data)),
        }),
        _ => Err(CodecError::UnknownCommand(cmd)),
    }
}

/// Server: acknowledge a write (0x60).
pub fn download_ack(node: NodeId, index: u16, sub: u8) -> CanFrame {
    frame(cob::sdo_response(node), DOWNLOAD_ACK, index, sub, [0; 4])
}

/// Server: answer a read with 1–4 bytes (0x4F / 0x4B / 0x47 / 0x43).
pub fn upload_response(
    node: NodeId,
    index: u16,
    sub: u8,
    data: &[u8],
) -> Result<CanFrame, CodecError> {
    let d = pad(data)?;
    let cmd = 0x43 | (((4 - data.len()) as u8) << 2);
    Ok(frame(cob::sdo_response(node), cmd, index, sub, d))
}

/// Server: abort a transfer (sent on the response id 0x580 + n).
pub fn abort_response(node: NodeId, index: u16, sub: u8, code: SdoAbortCode) -> CanFrame {
    frame(
        cob::sdo_response(node),
        ABORT,
        index,
        sub,
        code.code().to_le_bytes(),
    )
}
