//! `stance can replay` / `stance can decode` and the hardware example configuration.
//!
//! - A log written by python-can (tests/fixtures/candump/python_written.candump) replays onto
//!   the virtual bus: a subscriber receives exactly python-can's frames, in order, with the
//!   log's gaps kept (never shorter), or all of them at once with `--as-fast-as-possible`.
//! - `stance can decode` of the log can-io recorded prints the physical values the bytes
//!   encode, computed here from the published layouts (PROTOCOLS.md for MIT mode,
//!   config/can/sensors.dbc for the sensors) from python-can's reading of the same file.
//! - A malformed line: replay refuses the file naming file and line; decode reports it and
//!   goes on.
//! - config/hardware.toml loads and validates.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use serde_json::Value;
use stance_ipc::{Ipc, RunId, WaitStrategy};
use stance_msgs::{CanFrame, can_flags};
use stance_rt::MonotonicClock;
use stance_tests::{bin, scratch_dir};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures/candump")
        .join(name)
}

fn json(name: &str) -> Vec<Value> {
    let text = std::fs::read_to_string(fixture(name)).unwrap();
    serde_json::from_str::<Value>(&text)
        .unwrap()
        .as_array()
        .unwrap()
        .clone()
}

fn hex(d: &[u8]) -> String {
    d.iter().map(|b| format!("{b:02X}")).collect()
}

/// Replays the python-can log onto bus `bus` of a fresh run and returns what a subscriber
/// received (within 20 s).
fn replay(bus: &str, extra: &[&str]) -> Vec<CanFrame> {
    let want = json("python_written.python-can.json").len();
    let run = RunId::generate("canreplay");
    let ipc = Ipc::open(&run, "replay-listener").unwrap();
    let mut sub = ipc
        .subscriber_on::<CanFrame>(&format!("can/{bus}"), 512, WaitStrategy::Spin)
        .unwrap();
    let child = Command::new(bin("stance"))
        .args(["can", "replay"])
        .arg(fixture("python_written.candump"))
        .args([
            "--backend",
            "virtual",
            "--run-id",
            run.as_str(),
            "--bus",
            bus,
        ])
        .args(extra)
        .stderr(Stdio::piped())
        .spawn()
        .expect("start stance can replay");
    let mut got = Vec::new();
    let end = MonotonicClock::now() + 20_000_000_000;
    while got.len() < want && MonotonicClock::now() < end {
        if let Some(f) = sub.wait_next(MonotonicClock::now() + 10_000_000).unwrap() {
            got.push(f);
        }
    }
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "stance can replay: {}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    // Nothing beyond the log's frames.
    assert!(
        sub.wait_next(MonotonicClock::now() + 50_000_000)
            .unwrap()
            .is_none()
    );
    got
}

/// Each received frame is python-can's frame of the same index.
fn assert_same_frames(got: &[CanFrame]) {
    let want = json("python_written.python-can.json");
    assert_eq!(got.len(), want.len(), "frames received");
    for (i, (g, w)) in got.iter().zip(&want).enumerate() {
        let at = format!("frame {i}: {w} vs {g:?}");
        let flag = |f: u32| g.flags & f != 0;
        if w["is_error_frame"] == true {
            // python-can writes an error frame as CAN_ERR_FLAG | CAN_ERR_BUSERROR, no data.
            assert!(flag(can_flags::ERROR), "{at}");
            assert_eq!(g.id, 0x80, "{at}");
            assert_eq!(g.len, 0, "{at}");
            continue;
        }
        assert!(!flag(can_flags::ERROR), "{at}");
        assert_eq!(
            u64::from(g.id),
            w["arbitration_id"].as_u64().unwrap(),
            "{at}"
        );
        assert_eq!(
            flag(can_flags::EXTENDED),
            w["is_extended_id"] == true,
            "{at}"
        );
        assert_eq!(flag(can_flags::RTR), w["is_remote_frame"] == true, "{at}");
        assert_eq!(flag(can_flags::FD), w["is_fd"] == true, "{at}");
        assert_eq!(u64::from(g.len), w["dlc"].as_u64().unwrap(), "{at}");
        if w["is_remote_frame"] == false {
            assert_eq!(
                hex(&g.data[..g.len as usize]),
                w["data"].as_str().unwrap(),
                "{at}"
            );
        }
    }
}

#[test]
fn a_python_can_log_replays_onto_the_virtual_bus_with_its_timing() {
    let _machine = stance_tests::machine::shared();
    let got = replay("can0", &[]);
    assert_same_frames(&got);
    // The log's timing is kept: the replayer never sends frame i before start + (t_i − t_0),
    // so measured from the first frame's send time no frame comes more than a little
    // (the first send's own delay, 2 ms allowed) ahead of its place in the log — the 20 ms
    // gap before the error frame included. No upper bound: that would be a latency
    // assertion on a shared machine.
    let want = json("python_written.python-can.json");
    let t0 = want[0]["timestamp_us"].as_u64().unwrap();
    for i in 1..got.len() {
        let log_ns = (want[i]["timestamp_us"].as_u64().unwrap() - t0) * 1000;
        let sent_ns = got[i].header.publish_ns - got[0].header.publish_ns;
        assert!(
            sent_ns + 2_000_000 >= log_ns,
            "frame {i}: sent {sent_ns} ns after the first, the log says {log_ns} ns"
        );
    }
}

/// A run nobody is on (a wrong run id or bus name): refused, not replayed into the void.
#[test]
fn replay_onto_a_bus_nobody_is_on_is_refused_naming_run_and_bus() {
    let _machine = stance_tests::machine::shared();
    let run = RunId::generate("canreplaynobody");
    let out = Command::new(bin("stance"))
        .args(["can", "replay"])
        .arg(fixture("python_written.candump"))
        .args([
            "--run-id",
            run.as_str(),
            "--bus",
            "leg9",
            "--as-fast-as-possible",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains(&format!(
            "nobody is on bus \"leg9\" of run \"{}\"",
            run.as_str()
        )),
        "{err}"
    );
}

#[test]
fn as_fast_as_possible_replays_the_same_frames_in_order_onto_another_bus() {
    let _machine = stance_tests::machine::shared();
    let got = replay("leg7", &["--as-fast-as-possible"]);
    assert_same_frames(&got);
}

#[test]
fn a_malformed_line_stops_replay_naming_file_and_line_and_decode_goes_on() {
    let _machine = stance_tests::machine::shared();
    let dir = scratch_dir("can-bad-log");
    let log = dir.join("bad.candump");
    std::fs::write(
        &log,
        "(1.000000) can0 555#01\n\n(1.001000) can0 55#01\n(1.002000) can0 556#0102\n",
    )
    .unwrap();
    let out = Command::new(bin("stance"))
        .args(["can", "replay"])
        .arg(&log)
        .args(["--run-id", "never-used-xyz"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("bad.candump:3:"), "{err}");
    assert!(err.contains("bad identifier"), "{err}");
    assert!(err.contains("nothing was sent"), "{err}");
    let out = Command::new(bin("stance"))
        .args(["can", "decode"])
        .arg(&log)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert!(text.contains("line 3: malformed: "), "{text}");
    assert!(text.contains("bad.candump:3:"), "{text}");
    assert!(text.contains("line 4: +0.002000 s can0 556#0102"), "{text}");
    assert!(text.contains("1 malformed lines"), "{text}");
}

/// `key=value` of a decode line, as a number.
fn value(line: &str, key: &str) -> f64 {
    let tok = line
        .split_whitespace()
        .find_map(|t| t.strip_prefix(&format!("{key}=")))
        .unwrap_or_else(|| panic!("no {key}= in: {line}"));
    tok.parse()
        .unwrap_or_else(|_| panic!("{key}={tok} is no number in: {line}"))
}

fn near(line: &str, key: &str, want: f64, tol: f64) {
    let got = value(line, key);
    assert!(
        (got - want).abs() <= tol,
        "{key}: printed {got}, the bytes encode {want} (±{tol}) in: {line}"
    );
}

/// MIT-mode decoding per PROTOCOLS.md: x = min + u · (max − min) / (2^bits − 1).
fn unscale(u: u32, min: f64, max: f64, bits: u32) -> f64 {
    min + f64::from(u) * (max - min) / f64::from((1u32 << bits) - 1)
}

fn bytes(j: &Value) -> Vec<u8> {
    let h = j["data"].as_str().unwrap();
    (0..h.len() / 2)
        .map(|i| u8::from_str_radix(&h[2 * i..2 * i + 2], 16).unwrap())
        .collect()
}

#[test]
fn decode_prints_the_values_the_recorded_frames_encode() {
    let _machine = stance_tests::machine::shared();
    let out = Command::new(bin("stance"))
        .args(["can", "decode"])
        .arg(fixture("stance_written.candump"))
        .arg("--config")
        .arg(fixture("leg.toml"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let frames = json("stance_written.python-can.json");
    let lines: Vec<&str> = text.lines().filter(|l| l.starts_with("line ")).collect();
    assert_eq!(lines.len(), frames.len());
    // (v max, τ max) per motor id: AK10-9 and AK80-9 (PROTOCOLS.md).
    let range = |id: u8| if id == 1 { (50.0, 65.0) } else { (50.0, 18.0) };
    // Joint maps of leg.toml: knee q = −p + 0.1, τ_j = −τ; ankle q = p / 2, τ_j = 2 τ.
    let joint = |id: u8, p: f64, t: f64| {
        if id == 1 {
            (-p + 0.1, -t)
        } else {
            (p / 2.0, 2.0 * t)
        }
    };
    let mut seen = [0usize; 8];
    for (i, (l, j)) in lines.iter().zip(&frames).enumerate() {
        assert!(l.starts_with(&format!("line {}: ", i + 1)), "{l}");
        let d = bytes(j);
        let id = j["arbitration_id"].as_u64().unwrap() as u32;
        let ext = j["is_extended_id"] == true;
        if j["is_error_frame"] == true || (ext && id == 0x40) {
            // Bus error (python-can's error frame) or bus-off (read as extended id 0x40).
            assert!(l.contains("error frame"), "{l}");
            assert!(
                l.contains(if id == 0x40 { "bus-off" } else { "bus error" }),
                "{l}"
            );
            seen[0] += 1;
        } else if !ext && (id == 1 || id == 2) && d.len() == 8 && d[..7] == [0xFF; 7] {
            let what = match d[7] {
                0xFC => "enter motor mode",
                0xFD => "exit motor mode",
                _ => "set zero",
            };
            assert!(l.contains(what), "{l}");
            seen[1] += 1;
        } else if !ext && (id == 1 || id == 2) {
            let (vmax, tmax) = range(id as u8);
            let p = unscale(u32::from(d[0]) << 8 | u32::from(d[1]), -12.5, 12.5, 16);
            let v = unscale(u32::from(d[2]) << 4 | u32::from(d[3] >> 4), -vmax, vmax, 12);
            let kp = unscale(u32::from(d[3] & 0xF) << 8 | u32::from(d[4]), 0.0, 500.0, 12);
            let kd = unscale(u32::from(d[5]) << 4 | u32::from(d[6] >> 4), 0.0, 5.0, 12);
            let t = unscale(
                u32::from(d[6] & 0xF) << 8 | u32::from(d[7]),
                -tmax,
                tmax,
                12,
            );
            assert!(l.contains("MIT command"), "{l}");
            near(l, "p", p, 1e-5);
            near(l, "v", v, 1e-4);
            near(l, "kp", kp, 1e-3);
            near(l, "kd", kd, 1e-5);
            near(l, "τ", t, 1e-4);
            let (q, tj) = joint(id as u8, p, t);
            near(l, "q", q, 1e-5);
            near(l, "τj", tj, 1e-4);
            seen[2] += 1;
        } else if !ext && id == 0 {
            let m = d[0];
            let (vmax, tmax) = range(m);
            let p = unscale(u32::from(d[1]) << 8 | u32::from(d[2]), -12.5, 12.5, 16);
            let v = unscale(u32::from(d[3]) << 4 | u32::from(d[4] >> 4), -vmax, vmax, 12);
            let t = unscale(
                u32::from(d[4] & 0xF) << 8 | u32::from(d[5]),
                -tmax,
                tmax,
                12,
            );
            assert!(l.contains("MIT reply"), "{l}");
            assert!(l.contains(if m == 1 { "knee" } else { "ankle" }), "{l}");
            near(l, "p", p, 1e-5);
            near(l, "v", v, 1e-4);
            near(l, "τ", t, 1e-4);
            near(l, "temp", f64::from(d[6]), 0.0);
            near(l, "fault", f64::from(d[7]), 0.0);
            let (q, tj) = joint(m, p, t);
            near(l, "q", q, 1e-5);
            near(l, "qd", if m == 1 { -v } else { v / 2.0 }, 1e-4);
            near(l, "τj", tj, 1e-4);
            seen[3] += 1;
        } else if id == 0x110 {
            // LoadCell_Force: Fx, Fy, Fz int16 little endian, 0.1 N; Counter, Status.
            let s = |k: usize| f64::from(i16::from_le_bytes([d[k], d[k + 1]])) * 0.1;
            near(l, "Fx", s(0), 0.05);
            near(l, "Fy", s(2), 0.05);
            near(l, "Fz", s(4), 0.05);
            near(l, "Counter", f64::from(d[6]), 0.0);
            assert!(l.contains("[load_cell.fz]"), "{l}");
            seen[4] += 1;
        } else if id == 0x120 {
            // ThighImu_Gyro: int16 big endian (Motorola), 0.001 rad/s.
            let s = |k: usize| f64::from(i16::from_be_bytes([d[k], d[k + 1]])) * 0.001;
            near(l, "GyroX", s(0), 5e-4);
            near(l, "GyroY", s(2), 5e-4);
            near(l, "GyroZ", s(4), 5e-4);
            assert!(l.contains("rad/s"), "{l}");
            seen[5] += 1;
        } else if id == 0x130 {
            // Insole_Pressure (FD, 12 bytes): 8 × uint12 little endian packed, 500 Pa.
            let mut b = [0u8; 16];
            b[..12].copy_from_slice(&d);
            let bits = u128::from_le_bytes(b);
            for c in 0..8 {
                let raw = (bits >> (12 * c)) & 0xFFF;
                near(l, &format!("Cell{}", c + 1), raw as f64 * 500.0, 0.5);
            }
            seen[6] += 1;
        } else {
            assert!(l.contains("unknown id"), "{l}");
            seen[7] += 1;
        }
    }
    // Every kind occurred: errors, specials, commands, replies, load cell, gyro, insole,
    // unknown (0x555, the extended id, the remote frame).
    assert_eq!(seen[0], 2, "{seen:?}");
    assert!(seen[1] >= 4 && seen[2] >= 16 && seen[3] >= 16, "{seen:?}");
    assert_eq!(&seen[4..], &[8, 8, 1, 3], "{seen:?}");
}

#[test]
fn the_hardware_example_loads_and_validates() {
    let _machine = stance_tests::machine::shared();
    // Stand-in executables: the test checks the file, not which binaries are built.
    let dir = scratch_dir("hardware-toml");
    for b in [
        "stance-logger",
        "stance-fusion",
        "stance-force-est",
        "stance-controller",
        "stance-can-io",
    ] {
        let p = dir.join(b);
        std::fs::write(&p, "#!/bin/sh\n").unwrap();
        let mut perm = std::fs::metadata(&p).unwrap().permissions();
        std::os::unix::fs::PermissionsExt::set_mode(&mut perm, 0o755);
        std::fs::set_permissions(&p, perm).unwrap();
    }
    // The CiA 402 variant loads too: two CANopen drives with their encoder resolution.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/hardware-cia402.toml");
    let cia = stance_config::load(
        &path,
        &stance_config::BinarySearch {
            dirs: vec![dir.clone()],
        },
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let j = &cia.can.as_ref().expect("[can]").joints;
    for (joint, id) in j.iter().zip([1, 2]) {
        assert_eq!(joint.protocol, stance_config::DriveProtocol::Cia402);
        assert_eq!((joint.node_id, joint.model.as_deref()), (id, None));
        assert_eq!(joint.counts_per_rev, Some(16384));
    }
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/hardware.toml");
    let cfg = stance_config::load(&path, &stance_config::BinarySearch { dirs: vec![dir] })
        .unwrap_or_else(|e| panic!("{e}"));
    let can = cfg.can.clone().expect("[can]");
    assert_eq!(can.backend, stance_config::CanBackend::SocketCan);
    assert_eq!(can.bus, "can0");
    let j = &can.joints;
    assert_eq!((j[0].node_id, j[1].node_id), (1, 2));
    assert_eq!(j[0].model.as_deref(), Some("AK10-9"));
    assert_eq!(j[1].model.as_deref(), Some("AK80-64"));
    assert!(can.sensors.as_ref().unwrap().dbc_path.exists());
    let log = can.log.expect("can.log");
    assert_eq!(
        log.path_for("hw-1"),
        PathBuf::from("runs/hw-1.candump"),
        "{log:?}"
    );
    assert_eq!(cfg.force.residual.window, 10);
    // can-io is the cycle owner and starts last.
    let order = cfg.start_order();
    assert_eq!(cfg.processes[*order.last().unwrap()].name, "can-io");
}
