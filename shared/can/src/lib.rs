//! `stance-can`: pure CAN codecs for the stance prosthesis runtime.
//!
//! Codecs see frames, never sockets: everything here turns values into [`CanFrame`]s and
//! back, with no I/O, no clock and no allocation per frame. Three families:
//!
//! - [`mit`]: CubeMars / T-Motor AK series "MIT mode" commands, replies, special frames.
//! - [`canopen`] (CiA 301) and [`cia402`] (the drive profile): NMT, SYNC, heartbeat, EMCY,
//!   expedited SDO, PDO mapping and packing for cyclic synchronous torque, the drive
//!   state machine seen from the host and, for simulators, from the drive.
//! - [`dbc`]: sensor frames described by DBC files (load cell, IMU, insole), decoded and
//!   encoded by a codec built once at set-up.
//!
//! [`config`] holds the validated `[can]` section the CAN side is built from (read and
//! checked by `stance-config`).
//!
//! Per-frame functions never panic on any input: they return [`CodecError`], a small
//! `Copy` enum. Set-up functions (model names, DBC text, PDO maps) may allocate and fail
//! with a descriptive `thiserror` error.

pub mod canopen;
pub mod cia402;
pub mod config;
pub mod dbc;
mod error;
mod frame;
pub mod joint;
pub mod mit;

pub use error::CodecError;
pub use frame::{CanFrame, FD_LENGTHS, MAX_EXTENDED_ID, MAX_STANDARD_ID};
