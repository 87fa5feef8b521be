//! One joint's drive: MIT mode ([`MitDrive`]) or CANopen CiA 402 in cyclic synchronous
//! torque ([`Cia402Drive`]), the per-cycle frames of a CiA 402 drive, bringing a mixed set
//! up ([`bring_up`]) and the frames that put a drive down at shutdown. Each kind has its
//! module: [`mit`] (the drive, motor-mode start-up) and [`cia402`] (the drive, SDO
//! configuration, enable sequence).
//!
//! CiA 402 units: position actual 0x6064 in increments, velocity actual 0x606C in
//! increments/s, `counts_per_rev` increments per revolution of the drive shaft; torques
//! in per mille of the rated torque 0x6076, which start-up reads from the drive.

use stance_can::CanFrame;
use stance_can::canopen::{NmtCommand, nmt_frame, sync_frame};
use stance_can::cia402::controlword;
use stance_can::mit::{MitCommand, SpecialCommand};
use stance_msgs::N_JOINTS;

use crate::host_watch::HostWatch;
use stance_can::joint::{JOINT_NAMES, JointMap};

pub mod cia402;
pub mod mit;

pub use cia402::{Cia402Drive, Cia402StartupError, configure, enable, first_cycle_frames};
pub use mit::{MitDrive, StartupError, enter_motor_mode, enter_motor_mode_one};
use stance_canbus::bus::Bus;

/// A joint's drive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Drive {
    /// CubeMars / T-Motor AK in MIT mode.
    Mit(MitDrive),
    /// CANopen CiA 402, cyclic synchronous torque.
    Cia402(Cia402Drive),
}

impl From<MitDrive> for Drive {
    fn from(d: MitDrive) -> Self {
        Self::Mit(d)
    }
}

impl From<Cia402Drive> for Drive {
    fn from(d: Cia402Drive) -> Self {
        Self::Cia402(d)
    }
}

impl Drive {
    /// Joint ↔ drive coordinates.
    pub fn map(&self) -> &JointMap {
        match self {
            Self::Mit(d) => &d.map,
            Self::Cia402(d) => &d.map,
        }
    }

    /// The drive's id on the bus: MIT motor id or CANopen node id.
    pub fn id(&self) -> u8 {
        match self {
            Self::Mit(d) => d.codec.motor_id(),
            Self::Cia402(d) => d.node.get(),
        }
    }

    /// The protocol's name, for reports.
    pub fn protocol_name(&self) -> &'static str {
        match self {
            Self::Mit(_) => "MIT",
            Self::Cia402(_) => "CiA 402",
        }
    }

    /// The MIT drive, if it is one.
    pub fn as_mit(&self) -> Option<&MitDrive> {
        match self {
            Self::Mit(d) => Some(d),
            Self::Cia402(_) => None,
        }
    }

    /// The CiA 402 drive, if it is one.
    pub fn as_cia402(&self) -> Option<&Cia402Drive> {
        match self {
            Self::Mit(_) => None,
            Self::Cia402(d) => Some(d),
        }
    }

    /// The frames that put the drive down at shutdown, in order: MIT zero torque and
    /// "exit motor mode"; CiA 402 zero torque with "disable voltage" (taken at the SYNC
    /// that follows), then NMT stop. `send` gets each frame.
    pub fn shutdown_frames(&self, mut send: impl FnMut(&CanFrame)) {
        match self {
            Self::Mit(d) => {
                if let Ok((f, _)) = d.codec.encode_command(&MitCommand::torque(0.0)) {
                    send(&f);
                }
                send(&d.codec.special(SpecialCommand::ExitMotorMode));
            }
            Self::Cia402(d) => {
                send(&d.rpdo(controlword::DISABLE_VOLTAGE, 0.0));
                send(&sync_frame());
                send(&nmt_frame(NmtCommand::Stop, Some(d.node)));
            }
        }
    }
}

/// Why a drive set could not be brought up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BringUpError {
    /// An MIT drive.
    #[error(transparent)]
    Mit(#[from] StartupError),
    /// A CiA 402 drive.
    #[error(transparent)]
    Cia402(#[from] Cia402StartupError),
}

/// Brings every drive up, each step with `timeout_ns`: MIT drives enter motor mode; CiA 402
/// drives are configured (pre-operational, PDO mapping, CST, rated torque read into
/// [`Cia402Drive::torque`]), then started and enabled one after the other, so that no
/// enabled drive waits long for its first RPDO. Ends with one zero-torque command per
/// drive (and a SYNC when there are CiA 402 drives) so the first cycle has readings.
pub fn bring_up<B: Bus>(
    bus: &mut B,
    drives: &mut [Drive; N_JOINTS],
    reply_id: u32,
    host_watch: Option<&HostWatch>,
    timeout_ns: u64,
) -> Result<(), BringUpError> {
    for (j, d) in drives.iter_mut().enumerate() {
        let joint = JOINT_NAMES.get(j).copied().unwrap_or("joint");
        match d {
            Drive::Mit(m) => {
                enter_motor_mode_one(bus, joint, m, reply_id, timeout_ns)?;
            }
            Drive::Cia402(c) => configure(bus, joint, c, host_watch, timeout_ns)?,
        }
    }
    for (j, d) in drives.iter().enumerate() {
        let joint = JOINT_NAMES.get(j).copied().unwrap_or("joint");
        if let Drive::Cia402(c) = d {
            enable(bus, joint, c, timeout_ns)?;
        }
    }
    first_cycle_frames(bus, drives);
    Ok(())
}
