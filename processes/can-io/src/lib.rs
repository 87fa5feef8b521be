//! `stance-can-io`: the hardware process of stance. It owns the cycle on the prosthesis
//! computer: each period it sends the drives their commands, collects replies and sensor
//! frames until the reply deadline, and publishes `sensors/raw`. Between the controller's
//! command and the drives sits the [`safety`] authority, the last line of safety.
//!
//! Drives are MIT-mode actuators or CANopen CiA 402 drives in cyclic synchronous torque
//! ([`drive`]), brought up by [`drive::mit`] and [`drive::cia402`].
//!
//! The per-cycle logic is driven through the `stance_canbus::bus::Bus` trait, so it runs
//! the same over SocketCAN, over the project's virtual bus (both in `shared/canbus`), and
//! over a scripted bus in tests.

pub mod cycle;
mod cycle_state;
pub mod drive;
mod drive_report;
pub mod host_watch;
pub mod plausibility;
pub mod safety;
pub mod sensors;
pub mod setup;
pub mod transitions;
