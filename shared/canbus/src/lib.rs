//! # stance-canbus — the CAN back ends and their records
//!
//! What every node of a CAN bus shares, whichever process it is (can-io, the emulated drives
//! of sim-plant, the launcher's `stance can` tools):
//!
//! - [`bus`]: the [`bus::Bus`] trait (send a frame, receive frames until a deadline);
//! - [`virtual_bus`]: `can/<bus>` over the run's shared memory, one port type joined with a
//!   role and an instance;
//! - [`socketcan_bus`]: the SocketCAN back end (a kernel `can0` / `vcan0`);
//! - [`candump`]: the candump `-l` line format, read and written;
//! - [`frame_log`]: every frame of a bus into a candump log, off the cycle thread.
//!
//! The I/O of a CAN bus lives here, at the edge; the codecs are in `stance-can`.

pub mod bus;
pub mod candump;
pub mod frame_log;
pub mod socketcan_bus;
pub mod virtual_bus;
