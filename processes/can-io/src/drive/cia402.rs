//! Bringing CiA 402 drives up for cyclic synchronous torque, over expedited SDO with every
//! response checked (each step waits at most the start-up time-out):
//!
//! 1. [`configure`]: NMT pre-operational; device type 0x1000 must name profile 402; the PDO
//!    map — RPDO1 = controlword + target torque, TPDO1 = statusword + position, TPDO2 =
//!    velocity + torque, all on every SYNC (transmission type 1) — written with the CiA 301
//!    remap sequence; modes of operation 0x6060 = 10 (CST); the rated torque 0x6076 read
//!    into the drive's torque scale; the drive's watch on can-io ([`HostWatch`]): RPDO1's
//!    deadline 0x1400 sub 5, the heartbeat consumer 0x1016 sub 1 and the abort connection
//!    option code 0x6007, each write acknowledged and read back.
//! 2. [`enable`]: NMT start; controlword 0x6040 written step by step (shutdown → switch on →
//!    enable operation, a fault reset first when the drive is in fault) until the
//!    statusword 0x6041 says "operation enabled"; then the mode display 0x6061 must be CST.
//!
//! A drive that does not answer, aborts, or answers something else is named in the error
//! with its node id, the step and what was expected. Set-up only (allocates in errors).

use stance_can::CanFrame;
use stance_can::canopen::sdo::{self, SdoResponse};
use stance_can::canopen::{
    CST_RPDO_MAP, CstRpdo, CstTpdo1, CstTpdo2, NmtCommand, NodeId, PDO1, PDO2, PdoKind, PdoNum,
    SdoAbortCode, cob, cst_tpdo_maps, nmt_frame, remap_sequence, sync_frame,
};
use stance_can::cia402::{
    DriveState, ModeOfOperation, TorqueScale, controlword as cw, decode_statusword,
    next_controlword, object,
};
use stance_can::{CodecError, canopen::MapEntry};
use stance_msgs::N_JOINTS;

use crate::drive::Drive;
use crate::host_watch::HostWatch;
use stance_can::canopen::watchdog;
use stance_can::joint::JointMap;
use stance_canbus::bus::{Bus, BusError};

/// One CiA 402 drive and its joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cia402Drive {
    /// CANopen node id (1–127).
    pub node: NodeId,
    /// Joint ↔ drive coordinates (the drive's shaft, radians).
    pub map: JointMap,
    /// Position increments per revolution of the drive shaft (> 0).
    pub counts_per_rev: u32,
    /// Per mille ↔ N·m at the drive, from the rated torque 0x6076 read at start-up;
    /// `None` before start-up (the cycle then sends zero torque).
    pub torque: Option<TorqueScale>,
}

impl Cia402Drive {
    /// Drive shaft angle (rad) of increments.
    pub fn radians(&self, counts: i32) -> f64 {
        f64::from(counts) * core::f64::consts::TAU / f64::from(self.counts_per_rev.max(1))
    }

    /// RPDO1 for a joint torque (N·m): controlword `cw` and the target torque in per mille
    /// of the rated torque, through gear ratio and direction. A torque that cannot be
    /// scaled (no rated torque yet, not finite) is sent as zero.
    pub fn rpdo(&self, cw: u16, joint_torque: f64) -> CanFrame {
        let pm = self
            .torque
            .and_then(|s| s.to_per_mille(self.map.motor_torque(joint_torque)).ok())
            .map_or(0, |(pm, _)| pm);
        CstRpdo {
            controlword: cw,
            target_torque: pm,
        }
        .encode(self.node)
    }

    /// Joint angle (rad) of TPDO1.
    pub fn joint_position(&self, t: &CstTpdo1) -> f64 {
        self.map.position(self.radians(t.position))
    }

    /// Joint velocity (rad/s) and torque (N·m) of TPDO2; the torque is `None` before the
    /// rated torque is known.
    pub fn joint_velocity_torque(&self, t: &CstTpdo2) -> (f64, Option<f64>) {
        let v = self.map.velocity(self.radians(t.velocity));
        (v, self.torque.map(|s| self.map.torque(s.to_nm(t.torque))))
    }
}

/// CiA 402 in the low 16 bits of the device type 0x1000.
const PROFILE_402: u32 = 402;
/// Controlword writes allowed before giving up on reaching operation enabled (a normal
/// walk from fault needs five: reset edge 0x00/0x80, shutdown, switch on, enable).
const MAX_CONTROLWORDS: usize = 10;

/// Why a CiA 402 drive could not be brought up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Cia402StartupError {
    /// No SDO response before the time-out.
    #[error(
        "{joint} drive (CiA 402, node {node:#04x}) did not answer {step} within {timeout_ms} ms: expected an SDO response on CAN id {response_id:#05x}"
    )]
    NoAnswer {
        /// Joint name.
        joint: &'static str,
        /// Node id.
        node: u8,
        /// The step.
        step: String,
        /// The id the response was expected on (0x580 + node).
        response_id: u32,
        /// The time-out (ms).
        timeout_ms: u64,
    },
    /// The drive aborted the transfer.
    #[error(
        "{joint} drive (CiA 402, node {node:#04x}) refused {step}: SDO abort {code:#010x} ({meaning})"
    )]
    Aborted {
        /// Joint name.
        joint: &'static str,
        /// Node id.
        node: u8,
        /// The step.
        step: String,
        /// The CiA 301 abort code.
        code: u32,
        /// Its meaning.
        meaning: &'static str,
    },
    /// The drive answered, but not what the step needs.
    #[error(
        "{joint} drive (CiA 402, node {node:#04x}) answered {step} with {got}: expected {expected}"
    )]
    Unexpected {
        /// Joint name.
        joint: &'static str,
        /// Node id.
        node: u8,
        /// The step.
        step: String,
        /// What came.
        got: String,
        /// What was expected.
        expected: String,
    },
    /// The drive did not reach operation enabled.
    #[error(
        "{joint} drive (CiA 402, node {node:#04x}) did not reach \"operation enabled\": still {state:?} (statusword {statusword:#06x}) after {controlwords} controlwords{hint}"
    )]
    NotEnabled {
        /// Joint name.
        joint: &'static str,
        /// Node id.
        node: u8,
        /// The last state.
        state: DriveState,
        /// The last statusword.
        statusword: u16,
        /// Controlwords written.
        controlwords: usize,
        /// What it likely means.
        hint: &'static str,
    },
    /// The bus refused a frame.
    #[error("{joint} drive (CiA 402, node {node:#04x}): cannot send {step}: {error}")]
    Bus {
        /// Joint name.
        joint: &'static str,
        /// Node id.
        node: u8,
        /// The step.
        step: String,
        /// The bus error.
        error: BusError,
    },
}

/// One drive's start-up context.
struct Link<'a, B: Bus> {
    bus: &'a mut B,
    joint: &'static str,
    drive: Cia402Drive,
    timeout_ns: u64,
}

impl<B: Bus> Link<'_, B> {
    fn node(&self) -> u8 {
        self.drive.node.get()
    }

    fn send(&mut self, f: &CanFrame, step: &str) -> Result<(), Cia402StartupError> {
        self.bus.send(f).map_err(|error| Cia402StartupError::Bus {
            joint: self.joint,
            node: self.drive.node.get(),
            step: step.to_string(),
            error,
        })
    }

    fn unexpected(&self, step: &str, got: String, expected: String) -> Cia402StartupError {
        Cia402StartupError::Unexpected {
            joint: self.joint,
            node: self.node(),
            step: step.to_string(),
            got,
            expected,
        }
    }

    /// One expedited transfer about `index:sub`: sends `req`, waits for the matching
    /// response (other frames are dropped), turns an abort into an error naming it.
    fn transfer(
        &mut self,
        req: &CanFrame,
        index: u16,
        sub: u8,
        step: &str,
    ) -> Result<SdoResponse, Cia402StartupError> {
        self.send(req, step)?;
        let node = self.drive.node;
        let response_id = cob::sdo_response(node);
        let deadline = self.bus.now_ns().saturating_add(self.timeout_ns);
        while let Ok(Some(f)) = self.bus.recv_until(deadline) {
            if f.is_error() || f.is_extended() || f.id() != response_id {
                continue;
            }
            return match sdo::parse_response(&f, node, index, sub) {
                Ok(SdoResponse::Aborted(code)) => Err(Cia402StartupError::Aborted {
                    joint: self.joint,
                    node: node.get(),
                    step: step.to_string(),
                    code: code.code(),
                    meaning: code.text(),
                }),
                Ok(r) => Ok(r),
                // A late answer to an earlier request: keep waiting for this one.
                Err(CodecError::SdoObjectMismatch { .. }) => continue,
                Err(e) => Err(self.unexpected(
                    step,
                    format!("an SDO frame it cannot parse ({e}: {:02x?})", f.data()),
                    format!("an expedited response about {index:#06x}:{sub:02x}"),
                )),
            };
        }
        Err(Cia402StartupError::NoAnswer {
            joint: self.joint,
            node: node.get(),
            step: step.to_string(),
            response_id,
            timeout_ms: self.timeout_ns / 1_000_000,
        })
    }

    fn write(
        &mut self,
        req: &CanFrame,
        index: u16,
        sub: u8,
        step: &str,
    ) -> Result<(), Cia402StartupError> {
        match self.transfer(req, index, sub, step)? {
            SdoResponse::Downloaded => Ok(()),
            other => Err(self.unexpected(
                step,
                format!("{other:?}"),
                "a download acknowledgement (0x60)".into(),
            )),
        }
    }

    fn read(&mut self, index: u16, sub: u8, step: &str) -> Result<SdoResponse, Cia402StartupError> {
        let req = sdo::upload_request(self.drive.node, index, sub);
        match self.transfer(&req, index, sub, step)? {
            r @ SdoResponse::Uploaded { .. } => Ok(r),
            other => Err(self.unexpected(
                step,
                format!("{other:?}"),
                "an upload response with the value".into(),
            )),
        }
    }

    fn remap(
        &mut self,
        kind: PdoKind,
        num: PdoNum,
        entries: &[MapEntry],
    ) -> Result<(), Cia402StartupError> {
        let name = match kind {
            PdoKind::Rpdo => "RPDO",
            PdoKind::Tpdo => "TPDO",
        };
        let steps = remap_sequence(self.drive.node, kind, num, entries, Some(1)).map_err(|e| {
            self.unexpected(
                &format!("the {name}{} map", num.get()),
                e.to_string(),
                "a map of at most 64 bits".into(),
            )
        })?;
        for s in steps {
            let d = s.frame.data();
            let value = u32::from_le_bytes([d[4], d[5], d[6], d[7]]);
            let step = format!(
                "SDO write {:#06x}:{:02x} = {value:#x} ({name}{} mapping)",
                s.index,
                s.subindex,
                num.get()
            );
            self.write(&s.frame, s.index, s.subindex, &step)?;
        }
        Ok(())
    }

    /// Writes `index:sub` and reads it back: a drive that acknowledges a time-out and
    /// keeps another would leave the leg unguarded.
    fn write_checked(
        &mut self,
        req: &CanFrame,
        index: u16,
        sub: u8,
        value: u32,
        what: &str,
    ) -> Result<(), Cia402StartupError> {
        let step = format!("SDO write {index:#06x}:{sub:02x} = {value:#x} ({what})");
        self.write(req, index, sub, &step)?;
        let step = format!("SDO read back of {index:#06x}:{sub:02x} ({what})");
        let got = self.read(index, sub, &step)?.value_u32().unwrap_or(0);
        if got != value {
            return Err(self.unexpected(&step, format!("{got:#x}"), format!("{value:#x}")));
        }
        Ok(())
    }

    /// The drive's watch on can-io: RPDO1 deadline, heartbeat consumer, reaction.
    fn watch_host(&mut self, w: &HostWatch) -> Result<(), Cia402StartupError> {
        let node = self.drive.node;
        let index = watchdog::rpdo_communication(PDO1);
        self.write_checked(
            &sdo::download_u16(node, index, watchdog::EVENT_TIMER_SUB, w.rpdo_timeout_ms),
            index,
            watchdog::EVENT_TIMER_SUB,
            u32::from(w.rpdo_timeout_ms),
            "RPDO1 deadline, ms",
        )?;
        let entry = watchdog::consumer_heartbeat_entry(w.host_node, w.heartbeat_timeout_ms);
        self.write_checked(
            &sdo::download_u32(node, watchdog::CONSUMER_HEARTBEAT, 1, entry),
            watchdog::CONSUMER_HEARTBEAT,
            1,
            entry,
            "heartbeat consumer: can-io's node id, ms",
        )?;
        let code = w.on_timeout.code();
        self.write_checked(
            &sdo::download_i16(node, watchdog::ABORT_CONNECTION, 0, code),
            watchdog::ABORT_CONNECTION,
            0,
            u32::from(code as u16),
            "abort connection option code",
        )
    }

    fn statusword(&mut self) -> Result<(u16, DriveState), Cia402StartupError> {
        let step = "SDO read of the statusword 0x6041";
        let sw = self
            .read(object::STATUSWORD, 0, step)?
            .value_u32()
            .unwrap_or(0) as u16;
        let state = decode_statusword(sw).map_err(|_| {
            self.unexpected(
                step,
                format!("statusword {sw:#06x}"),
                "a statusword of a CiA 402 state".into(),
            )
        })?;
        Ok((sw, state))
    }
}

/// Step 1 for one drive: pre-operational, device type, PDO map, CST, rated torque (into
/// `drive.torque`).
pub fn configure<B: Bus>(
    bus: &mut B,
    joint: &'static str,
    drive: &mut Cia402Drive,
    host_watch: Option<&HostWatch>,
    timeout_ns: u64,
) -> Result<(), Cia402StartupError> {
    let mut l = Link {
        bus,
        joint,
        drive: *drive,
        timeout_ns,
    };
    let node = drive.node;
    l.send(
        &nmt_frame(NmtCommand::EnterPreOperational, Some(node)),
        "NMT \"enter pre-operational\"",
    )?;
    let step = "SDO read of the device type 0x1000";
    let dt = l.read(0x1000, 0, step)?.value_u32().unwrap_or(0);
    if dt & 0xFFFF != PROFILE_402 {
        return Err(l.unexpected(
            step,
            format!("device type {dt:#010x} (profile {})", dt & 0xFFFF),
            "profile 402 (drives and motion control) in the low 16 bits".into(),
        ));
    }
    l.remap(PdoKind::Rpdo, PDO1, &CST_RPDO_MAP)?;
    let tpdo = cst_tpdo_maps();
    for (num, entries) in [PDO1, PDO2].into_iter().zip(&tpdo) {
        l.remap(PdoKind::Tpdo, num, entries)?;
    }
    let cst = ModeOfOperation::CyclicSyncTorque.code();
    l.write(
        &sdo::download_i8(node, object::MODES_OF_OPERATION, 0, cst),
        object::MODES_OF_OPERATION,
        0,
        "SDO write of modes of operation 0x6060 = 10 (cyclic synchronous torque)",
    )?;
    let step = "SDO read of the rated torque 0x6076";
    let rated = l
        .read(object::RATED_TORQUE, 0, step)?
        .value_u32()
        .unwrap_or(0);
    let scale = TorqueScale::new(rated)
        .map_err(|e| l.unexpected(step, e.to_string(), "a rated torque > 0 mN·m".into()))?;
    drive.torque = Some(scale);
    if let Some(w) = host_watch {
        l.watch_host(w)?;
    }
    Ok(())
}

fn command_name(c: u16) -> &'static str {
    match c {
        cw::SHUTDOWN => "shutdown",
        cw::SWITCH_ON => "switch on",
        cw::ENABLE_OPERATION => "enable operation",
        cw::FAULT_RESET => "fault reset",
        cw::DISABLE_VOLTAGE => "disable voltage",
        _ => "controlword",
    }
}

/// Step 2 for one drive: NMT start, then controlwords until "operation enabled", then
/// the mode display must be CST.
pub fn enable<B: Bus>(
    bus: &mut B,
    joint: &'static str,
    drive: &Cia402Drive,
    timeout_ns: u64,
) -> Result<(), Cia402StartupError> {
    let mut l = Link {
        bus,
        joint,
        drive: *drive,
        timeout_ns,
    };
    let node = drive.node;
    l.send(
        &nmt_frame(NmtCommand::Start, Some(node)),
        "NMT \"start remote node\"",
    )?;
    let mut previous = cw::DISABLE_VOLTAGE;
    let mut written = 0;
    let mut resets = 0;
    loop {
        let (sw, state) = l.statusword()?;
        if state == DriveState::OperationEnabled {
            break;
        }
        if state == DriveState::Fault && previous & cw::FAULT_RESET_BIT != 0 {
            resets += 1;
        }
        if written >= MAX_CONTROLWORDS || resets >= 2 {
            return Err(Cia402StartupError::NotEnabled {
                joint,
                node: node.get(),
                state,
                statusword: sw,
                controlwords: written,
                hint: if state == DriveState::Fault {
                    ": the fault persists after fault reset (check the drive's error code 0x603F)"
                } else {
                    ""
                },
            });
        }
        let c = next_controlword(state, previous);
        let step = format!(
            "SDO write of the controlword 0x6040 = {c:#06x} ({}) in {state:?}",
            command_name(c)
        );
        l.write(
            &sdo::download_u16(node, object::CONTROLWORD, 0, c),
            object::CONTROLWORD,
            0,
            &step,
        )?;
        previous = c;
        written += 1;
    }
    let step = "SDO read of the modes of operation display 0x6061";
    let mode = l
        .read(object::MODES_OF_OPERATION_DISPLAY, 0, step)?
        .value_i32()
        .unwrap_or(0);
    if mode != i32::from(ModeOfOperation::CyclicSyncTorque.code()) {
        return Err(l.unexpected(
            step,
            format!("mode {mode}"),
            "10 (cyclic synchronous torque)".into(),
        ));
    }
    Ok(())
}

/// After start-up: a zero-torque command to every drive (RPDO1 with "enable operation" to
/// CiA 402 drives), then one SYNC when there are CiA 402 drives, so the first cycle has
/// readings. Send errors are left to the cycle's counters.
pub fn first_cycle_frames<B: Bus>(bus: &mut B, drives: &[Drive; N_JOINTS]) {
    let mut sync = false;
    for d in drives {
        match d {
            Drive::Mit(m) => {
                if let Ok((f, _)) = m
                    .codec
                    .encode_command(&stance_can::mit::MitCommand::torque(0.0))
                {
                    let _ = bus.send(&f);
                }
            }
            Drive::Cia402(c) => {
                let _ = bus.send(&c.rpdo(cw::ENABLE_OPERATION, 0.0));
                sync = true;
            }
        }
    }
    if sync {
        let _ = bus.send(&sync_frame());
    }
}

/// The abort code's meaning (for callers that hold a raw code).
pub fn abort_meaning(code: u32) -> &'static str {
    SdoAbortCode::from_code(code).text()
}
