//! What a drive in trouble is named with: its kind and id, what it reported (MIT fault,
//! CiA 402 state, heartbeat, EMCY) and replies not believed — for the transition log.

use stance_can::canopen::NmtState;
use stance_can::cia402::DriveState;
use stance_msgs::N_JOINTS;

use crate::cycle_state::{CycleSettings, DriveStatus};
use crate::drive::{Cia402Drive, Drive, MitDrive};
use crate::plausibility::ReplyRejection;
use stance_can::joint::JOINT_NAMES;

/// "N replies not believed lately (reason counts since start)" for a drive in trouble.
fn rejection_report(who: &str, s: &DriveStatus, lines: &mut Vec<String>) {
    if !s.implausible {
        return;
    }
    lines.push(format!(
        "{who} sends replies that cannot be believed (forged, garbage or a second sender on its id): {} rejected since start ({}), last: {}",
        s.rejections.total(),
        s.rejections.reasons(),
        s.rejections.last.map_or("?", ReplyRejection::name)
    ));
}

fn cia402_report(name: &str, c: &Cia402Drive, s: &DriveStatus, lines: &mut Vec<String>) {
    let n = c.node.get();
    let who = format!("{name} drive (CiA 402, node {n:#04x})");
    rejection_report(&who, s, lines);
    if s.lost {
        lines.push(format!(
            "{who} stopped answering: TPDO1 {:#05x} and TPDO2 {:#05x} not both in for {} cycles (expected both after every SYNC)",
            0x180 + u32::from(n),
            0x280 + u32::from(n),
            s.missing_in_row
        ));
    }
    if let Some((sw, state)) = s.statusword
        && state != Some(DriveState::OperationEnabled)
    {
        let st = state.map_or_else(|| "no CiA 402 state".to_string(), |st| format!("{st:?}"));
        lines.push(format!(
            "{who} left \"operation enabled\": statusword {sw:#06x} ({st}); held disabled until can-io restarts"
        ));
    }
    if let Some(state) = s.nmt.filter(|st| *st != NmtState::Operational) {
        lines.push(format!(
            "{who} heartbeat reports NMT {state:?} (expected operational); held disabled until can-io restarts"
        ));
    }
    if let Some((e, count)) = s.emcy.filter(|(e, _)| e.error_code != 0) {
        lines.push(format!(
            "{who} sent EMCY {:#06x} ({}, error register {:#04x}), {count} since start",
            e.error_code,
            e.class().text(),
            e.error_register
        ));
    }
}

/// A report naming every drive in trouble (lost, faulted, hot, left "operation enabled")
/// from the drives' status, or `None`. Allocates: for logs, off the cycle thread.
pub fn drive_report(
    drives: &[Drive; N_JOINTS],
    settings: &CycleSettings,
    status: &[DriveStatus; N_JOINTS],
) -> Option<String> {
    let mut lines = Vec::new();
    for (j, (d, s)) in drives.iter().zip(status).enumerate() {
        let name = JOINT_NAMES.get(j).copied().unwrap_or("joint");
        match d {
            Drive::Mit(m) => mit_report(name, m, s, settings.reply_id, &mut lines),
            Drive::Cia402(c) => cia402_report(name, c, s, &mut lines),
        }
    }
    (!lines.is_empty()).then(|| lines.join("; "))
}

fn mit_report(name: &str, d: &MitDrive, s: &DriveStatus, reply_id: u32, lines: &mut Vec<String>) {
    let id = d.codec.motor_id();
    rejection_report(&format!("{name} drive (MIT, CAN id {id:#04x})"), s, lines);
    if s.lost {
        lines.push(format!(
            "{name} drive (MIT, CAN id {id:#04x}) stopped answering: no valid reply on id {reply_id:#05x} for {} cycles (expected one per cycle)",
            s.missing_in_row
        ));
    }
    if let Some(f) = s.fault.filter(|f| f.is_fault()) {
        lines.push(format!(
            "{name} drive (MIT, CAN id {id:#04x}) reports fault {}: {}",
            f.code(),
            f.meaning()
        ));
    }
    if let Some(t) = s.temperature
        && f64::from(t) >= d.max_temperature_c
    {
        lines.push(format!(
            "{name} drive (MIT, CAN id {id:#04x}) at {t} °C, limit {} °C",
            d.max_temperature_c
        ));
    }
}
