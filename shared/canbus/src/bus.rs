//! The one thing the cycle needs from a CAN back end: send a frame, receive frames until a
//! deadline. SocketCAN, the virtual bus and the tests' scripted bus implement it.

use stance_can::CanFrame;

/// Why a bus operation failed (small and `Copy`, for the cycle).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BusError {
    /// The controller is bus-off: nothing can be sent until it recovers.
    BusOff,
    /// The transmit queue is full; the frame was not sent.
    TxFull,
    /// An operating-system error (raw errno), or 0 when there is none.
    Io(i32),
}

impl core::fmt::Display for BusError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::BusOff => write!(f, "bus-off"),
            Self::TxFull => write!(f, "transmit queue full"),
            Self::Io(e) => write!(f, "I/O error (errno {e})"),
        }
    }
}

impl std::error::Error for BusError {}

/// A CAN back end. Implementations must not allocate in `send` or `recv_until`.
pub trait Bus {
    /// Sends one frame (does not wait for it to leave the controller).
    fn send(&mut self, frame: &CanFrame) -> Result<(), BusError>;

    /// The next received frame, waiting until `deadline_ns` (CLOCK_MONOTONIC, or the
    /// back end's own clock in tests) at the latest; `Ok(None)` when the deadline passed.
    /// Frames this node sent itself are not returned.
    fn recv_until(&mut self, deadline_ns: u64) -> Result<Option<CanFrame>, BusError>;

    /// The back end's clock (ns): CLOCK_MONOTONIC for real back ends.
    fn now_ns(&self) -> u64;

    /// The back end's own time stamp of the frame last sent or received (ns, the clock of
    /// [`Bus::now_ns`]), when it has one (the virtual bus: the wire header's publish time);
    /// the frame log uses it so that its lines match other records of the same frame.
    fn last_frame_ns(&self) -> Option<u64> {
        None
    }
}
