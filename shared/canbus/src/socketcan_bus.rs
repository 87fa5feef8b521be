//! The SocketCAN back end (`can0`, `vcan0`): a CAN FD raw socket that also receives
//! error frames, so bus-off and controller problems reach the cycle's counters. The socket is
//! non-blocking: a send never waits, a receive waits only in `ppoll` up to its deadline.

use std::os::fd::AsRawFd;

use socketcan::{
    CanAnyFrame, CanDataFrame, CanFdFrame, CanFdSocket, CanRemoteFrame, EmbeddedFrame, ExtendedId,
    Frame, Id, Socket, SocketOptions, StandardId,
};
use stance_can::CanFrame;
use stance_rt::{MonotonicClock, wait_readable};

use crate::bus::{Bus, BusError};

/// A SocketCAN interface.
pub struct SocketCanBus {
    socket: CanFdSocket,
}

impl core::fmt::Debug for SocketCanBus {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("SocketCanBus").finish_non_exhaustive()
    }
}

impl SocketCanBus {
    /// Opens `interface` (e.g. `can0`, `vcan0`) for classic and FD frames and error frames.
    pub fn open(interface: &str) -> std::io::Result<Self> {
        let socket = CanFdSocket::open(interface)?;
        socket.set_error_filter_accept_all()?;
        socket.set_nonblocking(true)?;
        Ok(Self { socket })
    }
}

fn id_of(frame: &CanFrame) -> Option<Id> {
    if frame.is_extended() {
        ExtendedId::new(frame.id()).map(Id::Extended)
    } else {
        u16::try_from(frame.id())
            .ok()
            .and_then(StandardId::new)
            .map(Id::Standard)
    }
}

/// The socket frame for one of ours (`None` for an error frame, which is never sent).
pub fn to_socket(frame: &CanFrame) -> Option<CanAnyFrame> {
    let id = id_of(frame)?;
    if frame.is_error() {
        return None;
    }
    if frame.is_fd() {
        return CanFdFrame::new(id, frame.data()).map(CanAnyFrame::Fd);
    }
    if frame.is_remote() {
        return CanRemoteFrame::new_remote(id, frame.len()).map(CanAnyFrame::Remote);
    }
    CanDataFrame::new(id, frame.data()).map(CanAnyFrame::Normal)
}

/// Ours for a socket frame (an error frame keeps its error class bits as the id).
pub fn from_socket(frame: &CanAnyFrame) -> Option<CanFrame> {
    match frame {
        CanAnyFrame::Normal(f) => {
            CanFrame::from_parts(f.raw_id(), f.is_extended(), false, false, false, f.data()).ok()
        }
        CanAnyFrame::Remote(f) => {
            CanFrame::new_remote(f.raw_id(), f.is_extended(), f.dlc() as u8).ok()
        }
        CanAnyFrame::Error(f) => {
            CanFrame::from_parts(f.error_bits() & 0x7FF, false, false, true, false, f.data()).ok()
        }
        CanAnyFrame::Fd(f) => CanFrame::new_fd(f.raw_id(), f.is_extended(), f.data()).ok(),
    }
}

fn errno(e: &std::io::Error) -> i32 {
    e.raw_os_error().unwrap_or(0)
}

impl Bus for SocketCanBus {
    fn send(&mut self, frame: &CanFrame) -> Result<(), BusError> {
        let Some(f) = to_socket(frame) else {
            return Err(BusError::Io(0));
        };
        match self.socket.write_frame(&f) {
            Ok(()) => Ok(()),
            // Non-blocking socket: a full transmit queue is EAGAIN (or ENOBUFS), never a wait.
            Err(e) if errno(&e) == libc_enobufs() || e.kind() == std::io::ErrorKind::WouldBlock => {
                Err(BusError::TxFull)
            }
            Err(e) if errno(&e) == libc_enetdown() => Err(BusError::BusOff),
            Err(e) => Err(BusError::Io(errno(&e))),
        }
    }

    fn recv_until(&mut self, deadline_ns: u64) -> Result<Option<CanFrame>, BusError> {
        loop {
            // What is queued first (the socket is non-blocking), then wait in ppoll: the
            // socketcan crate's own timed read polls in whole milliseconds, which turns a
            // 100 µs reply window into no wait at all.
            match self.socket.read_frame() {
                Ok(f) => match from_socket(&f) {
                    Some(f) => return Ok(Some(f)),
                    None => continue,
                },
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {}
                Err(e) if errno(&e) == libc_enetdown() => return Err(BusError::BusOff),
                Err(e) => return Err(BusError::Io(errno(&e))),
            }
            let now = MonotonicClock::now();
            if now >= deadline_ns {
                return Ok(None);
            }
            if let Err(e) = wait_readable(self.socket.as_raw_fd(), Some(deadline_ns - now)) {
                return Err(BusError::Io(e.0));
            }
        }
    }

    fn now_ns(&self) -> u64 {
        MonotonicClock::now()
    }
}

/// `ENOBUFS` (Linux): the transmit queue is full.
const fn libc_enobufs() -> i32 {
    105
}

/// `ENETDOWN` (Linux): the interface is down (or bus-off without auto restart).
const fn libc_enetdown() -> i32 {
    100
}
