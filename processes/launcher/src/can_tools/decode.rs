//! `stance can decode <log> [--config <run.toml>]`: one output line per log line — the time
//! since the first frame, the frame as candump spells it, and what it means with the run's
//! devices. Values are the drive's own (motor side: `p v kp kd τ`) and, for MIT frames, the
//! joint's (`q qd τj`, through gear ratio, direction and zero offset).

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Context;
use stance_can::CanFrame;
use stance_can::mit::{MitRequest, SpecialCommand};
use stance_canbus::candump::parse_log;

use super::devices::{Devices, MitDevice};

/// Arguments of `stance can decode`.
#[derive(Debug, clap::Args)]
pub struct DecodeArgs {
    /// The candump log.
    log: PathBuf,
    /// The run configuration whose `[can]` devices decode the frames (without it every
    /// frame is shown raw, as an unknown id).
    #[arg(long)]
    config: Option<PathBuf>,
}

/// Counts per kind, printed at the end.
#[derive(Debug, Default)]
struct Counts {
    frames: u64,
    mit_commands: u64,
    mit_specials: u64,
    mit_replies: u64,
    sensor_frames: u64,
    cia402: u64,
    error_frames: u64,
    unknown: u64,
    undecodable: u64,
    malformed_lines: u64,
}

pub(super) fn main(args: &DecodeArgs) -> anyhow::Result<()> {
    let devices = match &args.config {
        Some(c) => Devices::load(c)?,
        None => Devices::default(),
    };
    let text = std::fs::read_to_string(&args.log)
        .with_context(|| format!("cannot read {}", args.log.display()))?;
    let file = args.log.display().to_string();
    let mut out = String::new();
    for d in devices.describe() {
        let _ = writeln!(out, "# {d}");
    }
    let mut counts = Counts::default();
    let mut t0 = None;
    for (n, r) in parse_log(&file, &text) {
        match r {
            Err(e) => {
                counts.malformed_lines += 1;
                let _ = writeln!(out, "line {n}: malformed: {e}");
            }
            Ok(l) => {
                counts.frames += 1;
                let t0 = *t0.get_or_insert(l.t_ns);
                let dt = l.t_ns.saturating_sub(t0) as f64 * 1e-9;
                let mut spelled = String::new();
                let _ = stance_canbus::candump::write_line(&mut spelled, l.t_ns, "", &l.frame);
                let spelled = spelled.split_whitespace().last().unwrap_or("");
                let meaning = describe(&devices, &l.frame, &mut counts);
                let _ = writeln!(
                    out,
                    "line {n}: +{dt:.6} s {} {spelled}  {meaning}",
                    l.interface
                );
            }
        }
    }
    let c = &counts;
    let _ = writeln!(
        out,
        "# {} frames: {} MIT commands, {} MIT special frames, {} MIT replies, {} sensor frames, {} CiA 402 frames, {} error frames, {} unknown ids, {} undecodable; {} malformed lines",
        c.frames,
        c.mit_commands,
        c.mit_specials,
        c.mit_replies,
        c.sensor_frames,
        c.cia402,
        c.error_frames,
        c.unknown,
        c.undecodable,
        c.malformed_lines
    );
    print!("{out}");
    Ok(())
}

/// SocketCAN error classes (linux/can/error.h), as candump names them.
const ERROR_CLASSES: [(u32, &str); 9] = [
    (0x001, "TX timeout"),
    (0x002, "lost arbitration"),
    (0x004, "controller problem"),
    (0x008, "protocol violation"),
    (0x010, "transceiver status"),
    (0x020, "no ACK on transmission"),
    (0x040, "bus-off"),
    (0x080, "bus error"),
    (0x100, "controller restarted"),
];

fn describe(d: &Devices, f: &CanFrame, c: &mut Counts) -> String {
    if f.is_error() {
        c.error_frames += 1;
        let classes: Vec<&str> = ERROR_CLASSES
            .iter()
            .filter(|(bit, _)| f.id() & bit != 0)
            .map(|(_, n)| *n)
            .collect();
        return format!(
            "error frame (class {:#x}): {}",
            f.id(),
            if classes.is_empty() {
                "no class bit set".to_string()
            } else {
                classes.join(", ")
            }
        );
    }
    let classic = !f.is_extended() && !f.is_remote();
    if classic
        && let Some(m) = d
            .mit
            .iter()
            .find(|m| u32::from(m.codec.motor_id()) == f.id())
    {
        return mit_request(m, f, c);
    }
    // Sensors before replies, in the order can-io's cycle tries them.
    if let Some(dbc) = &d.dbc
        && dbc.knows(f)
    {
        return sensor(dbc, f, c);
    }
    if classic && f.id() == d.reply_id && !d.mit.is_empty() {
        return mit_reply(d, f, c);
    }
    if let Some(s) = cia402(d, f) {
        c.cia402 += 1;
        return s;
    }
    c.unknown += 1;
    format!(
        "unknown id {:#x}{}{}",
        f.id(),
        if f.is_extended() { " (extended)" } else { "" },
        if f.is_remote() {
            format!(", remote request for {} bytes", f.len())
        } else {
            String::new()
        }
    )
}

fn mit_request(m: &MitDevice, f: &CanFrame, c: &mut Counts) -> String {
    let who = format!(
        "{} MIT command (id {:#x}, {})",
        m.joint,
        m.codec.motor_id(),
        m.model
    );
    match m.codec.decode_request(f) {
        Ok(MitRequest::Special(s)) => {
            c.mit_specials += 1;
            let what = match s {
                SpecialCommand::EnterMotorMode => "enter motor mode",
                SpecialCommand::ExitMotorMode => "exit motor mode",
                SpecialCommand::SetZero => "set zero",
            };
            format!("{} special frame: {what}", m.joint)
        }
        Ok(MitRequest::Command(k)) => {
            c.mit_commands += 1;
            format!(
                "{who}: p={:+.5} rad v={:+.4} rad/s kp={:.3} N·m/rad kd={:.5} N·m·s/rad τ={:+.4} N·m | joint q={:+.5} rad qd={:+.4} rad/s τj={:+.4} N·m",
                k.position,
                k.velocity,
                k.kp,
                k.kd,
                k.torque,
                m.map.position(k.position),
                m.map.velocity(k.velocity),
                m.map.torque(k.torque)
            )
        }
        Err(e) => {
            c.undecodable += 1;
            format!("{who}: undecodable: {e}")
        }
    }
}

fn mit_reply(d: &Devices, f: &CanFrame, c: &mut Counts) -> String {
    let Some(&motor) = f.data().first() else {
        c.undecodable += 1;
        return format!("MIT reply on {:#x}: empty frame", f.id());
    };
    let Some(m) = d.mit.iter().find(|m| m.codec.motor_id() == motor) else {
        c.unknown += 1;
        return format!(
            "MIT reply on {:#x} from motor id {motor:#x}, which no joint uses",
            f.id()
        );
    };
    match m.codec.decode_reply(f) {
        Ok(r) => {
            c.mit_replies += 1;
            let mut s = format!(
                "{} MIT reply (id {:#x}, {}): p={:+.5} rad v={:+.4} rad/s τ={:+.4} N·m",
                m.joint, motor, m.model, r.position, r.velocity, r.torque
            );
            if let Some(t) = r.temperature {
                let _ = write!(s, " temp={t} °C");
            }
            if let Some(e) = r.fault {
                let _ = write!(s, " fault={} ({})", e.code(), e.meaning());
            }
            let _ = write!(
                s,
                " | joint q={:+.5} rad qd={:+.4} rad/s τj={:+.4} N·m",
                m.map.position(r.position),
                m.map.velocity(r.velocity),
                m.map.torque(r.torque)
            );
            s
        }
        Err(e) => {
            c.undecodable += 1;
            format!("{} MIT reply: undecodable: {e}", m.joint)
        }
    }
}

fn sensor(dbc: &super::devices::DbcDevices, f: &CanFrame, c: &mut Counts) -> String {
    let name = dbc
        .codec
        .message_by_id(f.id(), f.is_extended())
        .and_then(|h| dbc.codec.message_name(h))
        .unwrap_or("?");
    match dbc.codec.decode(f) {
        Ok(v) => {
            c.sensor_frames += 1;
            let mut s = format!("{name} ({:#x}):", f.id());
            for x in v.values() {
                let Some(info) = dbc.signals.get(usize::from(x.field)) else {
                    continue;
                };
                if x.valid {
                    let _ = write!(s, " {}={:.*}", info.name, info.decimals, x.value);
                    if !info.unit.is_empty() {
                        let _ = write!(s, " {}", info.unit);
                    }
                } else {
                    let _ = write!(s, " {}=invalid", info.name);
                }
                if let Some((field, scale)) = &info.field {
                    if *scale == 1.0 {
                        let _ = write!(s, " [{field}]");
                    } else {
                        let _ = write!(s, " [{field} ×{scale}]");
                    }
                }
            }
            s
        }
        Err(e) => {
            c.undecodable += 1;
            format!("{name} ({:#x}): undecodable: {e}", f.id())
        }
    }
}

/// Names a CANopen frame of a configured CiA 402 node by its COB-ID (CiA 301).
fn cia402(d: &Devices, f: &CanFrame) -> Option<String> {
    if f.is_extended() || d.cia402.is_empty() {
        return None;
    }
    let id = f.id();
    match id {
        0x000 => return Some("CANopen NMT".into()),
        0x080 => return Some("CANopen SYNC".into()),
        _ => {}
    }
    let (base, node) = (id & 0x780, (id & 0x7F) as u8);
    if base == 0x700 && node == d.host_node {
        return Some(format!(
            "can-io heartbeat (node {node}), watched by the drives"
        ));
    }
    let (joint, _) = d.cia402.iter().find(|(_, n)| *n == node)?;
    let what = match base {
        0x080 => "EMCY",
        0x180 => "TPDO1",
        0x280 => "TPDO2",
        0x380 => "TPDO3",
        0x480 => "TPDO4",
        0x200 => "RPDO1",
        0x300 => "RPDO2",
        0x400 => "RPDO3",
        0x500 => "RPDO4",
        0x580 => "SDO response",
        0x600 => "SDO request",
        0x700 => "heartbeat",
        _ => return None,
    };
    Some(format!("{joint} CiA 402 node {node}: {what}"))
}
