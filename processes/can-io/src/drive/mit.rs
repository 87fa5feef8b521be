//! Bringing MIT drives up: "enter motor mode" to each, one after the other, each with a
//! time-out. A drive that does not answer is named in the error with its id and what was
//! expected of it. Set-up only (allocates in errors).

use stance_can::mit::{MitCommand, MitReply, SpecialCommand};
use stance_msgs::N_JOINTS;

use stance_can::joint::{JOINT_NAMES, JointMap};
use stance_can::mit::MitCodec;
use stance_canbus::bus::{Bus, BusError};

/// One MIT drive and its joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MitDrive {
    /// Codec: the motor's CAN id and scaling ranges.
    pub codec: MitCodec,
    /// Joint ↔ drive coordinates.
    pub map: JointMap,
    /// Temperature at or above which the drive counts as over-temperature (°C).
    pub max_temperature_c: f64,
}

/// Why a drive could not be brought up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StartupError {
    /// No valid reply before the time-out.
    #[error(
        "{joint} drive (MIT, CAN id {node_id:#04x}) did not answer \"enter motor mode\" within {timeout_ms} ms: expected an MIT reply on CAN id {reply_id:#05x} with byte 0 = {node_id:#04x}"
    )]
    NoAnswer {
        /// Joint name.
        joint: &'static str,
        /// The drive's CAN id.
        node_id: u8,
        /// The id replies were expected on.
        reply_id: u32,
        /// The time-out (ms).
        timeout_ms: u64,
    },
    /// The drive answered with a fault code.
    #[error("{joint} drive (MIT, CAN id {node_id:#04x}) answered with fault {code}: {meaning}")]
    Fault {
        /// Joint name.
        joint: &'static str,
        /// The drive's CAN id.
        node_id: u8,
        /// Fault code.
        code: u8,
        /// Its meaning.
        meaning: &'static str,
    },
    /// The bus refused the frame.
    #[error(
        "{joint} drive (MIT, CAN id {node_id:#04x}): cannot send \"enter motor mode\": {error}"
    )]
    Bus {
        /// Joint name.
        joint: &'static str,
        /// The drive's CAN id.
        node_id: u8,
        /// The bus error.
        error: BusError,
    },
}

/// Sends "enter motor mode" to one drive and waits (at most `timeout_ns`) for its reply.
/// Frames from other devices met while waiting are dropped.
pub fn enter_motor_mode_one<B: Bus>(
    bus: &mut B,
    joint: &'static str,
    d: &MitDrive,
    reply_id: u32,
    timeout_ns: u64,
) -> Result<MitReply, StartupError> {
    let node_id = d.codec.motor_id();
    bus.send(&d.codec.special(SpecialCommand::EnterMotorMode))
        .map_err(|error| StartupError::Bus {
            joint,
            node_id,
            error,
        })?;
    let deadline = bus.now_ns().saturating_add(timeout_ns);
    let mut reply = None;
    while let Ok(Some(f)) = bus.recv_until(deadline) {
        if f.is_error() || f.is_extended() || f.id() != reply_id {
            continue;
        }
        if let Ok(r) = d.codec.decode_reply(&f) {
            reply = Some(r);
            break;
        }
    }
    let Some(r) = reply else {
        return Err(StartupError::NoAnswer {
            joint,
            node_id,
            reply_id,
            timeout_ms: timeout_ns / 1_000_000,
        });
    };
    if let Some(f) = r.fault.filter(|f| f.is_fault()) {
        return Err(StartupError::Fault {
            joint,
            node_id,
            code: f.code(),
            meaning: f.meaning(),
        });
    }
    Ok(r)
}

/// Sends "enter motor mode" to every drive and waits for each one's reply (at most
/// `timeout_ns` each), then a zero-torque command so the first cycle has readings.
/// Frames from other devices met while waiting are dropped. (A set with CiA 402 drives
/// is brought up by [`crate::drive::bring_up`].)
pub fn enter_motor_mode<B: Bus>(
    bus: &mut B,
    drives: &[MitDrive; N_JOINTS],
    reply_id: u32,
    timeout_ns: u64,
) -> Result<[MitReply; N_JOINTS], StartupError> {
    let mut out = [MitReply {
        motor_id: 0,
        position: 0.0,
        velocity: 0.0,
        torque: 0.0,
        temperature: None,
        fault: None,
    }; N_JOINTS];
    for (j, (d, o)) in drives.iter().zip(out.iter_mut()).enumerate() {
        let joint = JOINT_NAMES.get(j).copied().unwrap_or("joint");
        *o = enter_motor_mode_one(bus, joint, d, reply_id, timeout_ns)?;
    }
    for d in drives {
        if let Ok((f, _)) = d.codec.encode_command(&MitCommand::torque(0.0)) {
            let _ = bus.send(&f);
        }
    }
    Ok(out)
}
