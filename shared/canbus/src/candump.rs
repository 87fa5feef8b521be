//! The candump log format of can-utils (`candump -l` / `-L`):
//! `(1699999999.123456) can0 123#DEADBEEF`. Standard ids are 3 hex digits, extended 8;
//! `123#R` is a remote frame (`123#R4` with its length), `123##1DEAD` an FD frame with its
//! flags nibble, and error frames carry `CAN_ERR_FLAG` (0x20000000) in an 8-digit id.
//! A line may end in a direction, ` T` (sent) or ` R` (received), as `candump -l -x` and
//! python-can's `CanutilsLogWriter` write; [`write_line`] writes none (plain `-l`).
//!
//! Written here beside the socketcan crate's `dump` module, which the tests use as the
//! independent reference (`tests/it/candump_socketcan.rs`: each reads what the other writes):
//! its reader yields socketcan's own frame types and an owned interface name per record, and
//! its writer formats socketcan frames; these parse into `stance_can::CanFrame` without
//! allocating (the frame log formats every frame off the cycle thread, `stance can decode`
//! and replay read whole files) and name what was wrong and what is allowed.

use core::fmt::{self, Write};

use stance_can::CanFrame;

/// `CAN_ERR_FLAG` of linux/can.h, as candump prints it in an error frame's id.
pub const CAN_ERR_FLAG: u32 = 0x2000_0000;

/// Writes one log line (without the newline) for `frame` received at `t_ns` (ns since
/// the epoch of the log's clock) on `interface`. Allocation-free.
pub fn write_line(
    out: &mut impl Write,
    t_ns: u64,
    interface: &str,
    frame: &CanFrame,
) -> fmt::Result {
    write!(
        out,
        "({}.{:06}) {interface} ",
        t_ns / 1_000_000_000,
        (t_ns % 1_000_000_000) / 1000
    )?;
    if frame.is_error() {
        write!(out, "{:08X}#", frame.id() | CAN_ERR_FLAG)?;
    } else if frame.is_extended() {
        write!(out, "{:08X}#", frame.id())?;
    } else {
        write!(out, "{:03X}#", frame.id())?;
    }
    if frame.is_remote() {
        out.write_char('R')?;
        if !frame.is_empty() {
            write!(out, "{}", frame.len())?;
        }
        return Ok(());
    }
    if frame.is_fd() {
        // Flags nibble: no BRS / ESI recorded.
        out.write_str("#0")?;
    }
    for b in frame.data() {
        write!(out, "{b:02X}")?;
    }
    Ok(())
}

/// The direction a line may carry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// `T`: sent by the logging node.
    Tx,
    /// `R`: received.
    Rx,
}

/// One parsed log line.
#[derive(Debug, Clone, PartialEq)]
pub struct LogLine<'a> {
    /// Time stamp (ns).
    pub t_ns: u64,
    /// Interface name.
    pub interface: &'a str,
    /// The frame.
    pub frame: CanFrame,
    /// The direction, when the line gives one.
    pub direction: Option<Direction>,
}

/// Why a log line could not be parsed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParseError {
    /// Not `(sec.usec) iface frame`.
    Layout,
    /// The time stamp is not `digits.digits`.
    Time,
    /// The id is not 3 or 8 hex digits, or does not fit.
    Id,
    /// The data is not pairs of hex digits, or too long.
    Data,
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Layout => "not a candump line: expected `(seconds.micros) interface ID#DATA` with an optional ` T` / ` R`",
            Self::Time => "bad time stamp: expected `(digits.digits)` with at most 9 fraction digits",
            Self::Id => "bad identifier: expected 3 hex digits (standard) or 8 (extended / error frame), within 11 / 29 bits",
            Self::Data => "bad data: expected pairs of hex digits, at most 8 bytes (classic) or a CAN FD length up to 64 (`ID##<flags><data>`), or `R[len]` for a remote frame",
        })
    }
}

impl std::error::Error for ParseError {}

/// A line of a log file that did not parse: which file, which line (1-based), why.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{file}:{line}: {error}: {text:?}")]
pub struct LineError {
    /// The file, as given.
    pub file: String,
    /// Line number, from 1.
    pub line: usize,
    /// Why.
    pub error: ParseError,
    /// The line (at most 80 characters of it).
    pub text: String,
}

/// Every non-blank line of a log file's text, with its 1-based number, parsed. `file` names
/// the file in errors.
pub fn parse_log<'a>(
    file: &'a str,
    text: &'a str,
) -> impl Iterator<Item = (usize, Result<LogLine<'a>, LineError>)> + 'a {
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(move |(i, l)| {
            let r = parse_line(l).map_err(|error| LineError {
                file: file.to_string(),
                line: i + 1,
                error,
                text: l.chars().take(80).collect(),
            });
            (i + 1, r)
        })
}

fn hex_u32(s: &str) -> Option<u32> {
    if s.is_empty() || !s.bytes().all(|b| b.is_ascii_hexdigit()) {
        return None;
    }
    u32::from_str_radix(s, 16).ok()
}

/// Parses one line written by candump (or by [`write_line`]).
pub fn parse_line(line: &str) -> Result<LogLine<'_>, ParseError> {
    let mut parts = line.split_ascii_whitespace();
    let (Some(t), Some(interface), Some(f), dir, None) = (
        parts.next(),
        parts.next(),
        parts.next(),
        parts.next(),
        parts.next(),
    ) else {
        return Err(ParseError::Layout);
    };
    let direction = match dir {
        None => None,
        Some("T" | "t") => Some(Direction::Tx),
        Some("R" | "r") => Some(Direction::Rx),
        Some(_) => return Err(ParseError::Layout),
    };
    let t = t
        .strip_prefix('(')
        .and_then(|t| t.strip_suffix(')'))
        .ok_or(ParseError::Layout)?;
    let (sec, frac) = t.split_once('.').ok_or(ParseError::Time)?;
    let sec: u64 = sec.parse().map_err(|_| ParseError::Time)?;
    if frac.is_empty() || frac.len() > 9 || !frac.bytes().all(|b| b.is_ascii_digit()) {
        return Err(ParseError::Time);
    }
    let frac_ns: u64 =
        frac.parse::<u64>().map_err(|_| ParseError::Time)? * 10u64.pow(9 - frac.len() as u32);
    let t_ns = sec
        .checked_mul(1_000_000_000)
        .and_then(|s| s.checked_add(frac_ns))
        .ok_or(ParseError::Time)?;
    let (id_s, rest) = f.split_once('#').ok_or(ParseError::Layout)?;
    let raw_id = hex_u32(id_s).ok_or(ParseError::Id)?;
    let extended = match id_s.len() {
        3 => false,
        8 => true,
        _ => return Err(ParseError::Id),
    };
    let error = extended && raw_id & CAN_ERR_FLAG != 0;
    let (id, extended) = if error {
        (raw_id & 0x1FFF_FFFF, false)
    } else {
        (raw_id, extended)
    };
    let mut data = [0u8; 64];
    if let Some(r) = rest.strip_prefix('R') {
        let len = if r.is_empty() {
            0
        } else {
            r.parse::<u8>().map_err(|_| ParseError::Data)?
        };
        let frame = CanFrame::new_remote(id, extended, len).map_err(|e| match e {
            stance_can::CodecError::IdOutOfRange(_) => ParseError::Id,
            _ => ParseError::Data,
        })?;
        return Ok(LogLine {
            t_ns,
            interface,
            frame,
            direction,
        });
    }
    let (fd, hex) = match rest.strip_prefix('#') {
        // The flags nibble (BRS, ESI) is one hex digit; it is not kept.
        Some(r) if r.bytes().next().is_some_and(|b| b.is_ascii_hexdigit()) => {
            (true, r.get(1..).ok_or(ParseError::Data)?)
        }
        Some(_) => return Err(ParseError::Data),
        None => (false, rest),
    };
    if hex.len() % 2 != 0 || hex.len() / 2 > 64 {
        return Err(ParseError::Data);
    }
    let n = hex.len() / 2;
    for (i, d) in data.iter_mut().take(n).enumerate() {
        let pair = hex.get(2 * i..2 * i + 2).ok_or(ParseError::Data)?;
        *d = u8::try_from(hex_u32(pair).ok_or(ParseError::Data)?).map_err(|_| ParseError::Data)?;
    }
    let frame =
        CanFrame::from_parts(id, extended, false, error, fd, &data[..n]).map_err(|e| match e {
            stance_can::CodecError::IdOutOfRange(_) => ParseError::Id,
            _ => ParseError::Data,
        })?;
    Ok(LogLine {
        t_ns,
        interface,
        frame,
        direction,
    })
}
