//! The frame log: every frame sent and received reaches the file in order, in the candump
//! format; a full queue drops and counts instead of blocking the cycle; and the committed
//! fixture `tests/fixtures/candump/stance_written.candump` is exactly what can-io's cycle
//! and writer record for a scripted session (so python-can's reading of that fixture,
//! checked in `candump_fixture.rs`, is a reading of what can-io writes today).
//!
//! Regenerate the fixture with `STANCE_REGEN_FIXTURES=1 cargo test -p stance-can-io --test
//! frame_log`, then run `scripts/candump_fixture.py` for python-can's JSON.

use crate::common;

use std::io::Write;
use std::sync::{Arc, Condvar, Mutex};

use common::{FakeBus, FakeDrive, REPLY_ID};
use stance_can::CanFrame;
use stance_can::joint::JointMap;
use stance_can::mit::{AkModel, MitCodec, MitRanges};
use stance_can_io::cycle::{CanCycle, CycleSettings};
use stance_can_io::drive::MitDrive;
use stance_can_io::drive::enter_motor_mode;
use stance_can_io::safety::{JointLimits, SafeMode, SafetyAuthority, SafetyConfig};
use stance_canbus::bus::Bus;
use stance_canbus::candump::parse_line;
use stance_canbus::frame_log::{FrameLog, LoggingBus};
use stance_msgs::{Command, CommandMode, Header, Role};

/// A `Write` into shared memory, for reading back what the writer thread wrote.
#[derive(Clone, Default)]
struct Shared(Arc<Mutex<Vec<u8>>>);

impl Write for Shared {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.0.lock().unwrap().extend_from_slice(b);
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Shared {
    fn text(&self) -> String {
        String::from_utf8(self.0.lock().unwrap().clone()).unwrap()
    }
}

fn kinds() -> Vec<CanFrame> {
    vec![
        CanFrame::new_standard(0x001, &[0x7F, 0xFF, 0x7F, 0xF0, 0, 0, 0x07, 0xFF]).unwrap(),
        CanFrame::new_extended(0x18FF_0001, &[1, 2, 3]).unwrap(),
        CanFrame::new_remote(0x123, false, 4).unwrap(),
        CanFrame::new_fd(0x130, false, &[0x5A; 12]).unwrap(),
        CanFrame::from_parts(0x40, false, false, true, false, &[0; 8]).unwrap(),
        CanFrame::new_standard(0x7FF, &[]).unwrap(),
    ]
}

#[test]
fn every_recorded_frame_is_written_in_order_with_its_time() {
    let out = Shared::default();
    let (log, rec) = FrameLog::spawn(out.clone(), "can0", 1024, 5_000_000_000).unwrap();
    let frames = kinds();
    for i in 0..300u64 {
        rec.record(i * 250_000, &frames[(i % 6) as usize]);
    }
    let s = log.finish();
    assert_eq!((s.written, s.dropped, s.lost_to_io), (300, 0, 0));
    let text = out.text();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 300);
    for (i, l) in lines.iter().enumerate() {
        let p = parse_line(l).unwrap();
        assert_eq!(p.frame, frames[i % 6], "line {i}: {l}");
        // 5 s offset + i · 250 µs, written in microseconds.
        assert_eq!(p.t_ns, 5_000_000_000 + i as u64 * 250_000, "line {i}: {l}");
        assert_eq!(p.interface, "can0");
    }
    assert!(lines[0].starts_with("(5.000000) can0 001#7FFF7FF0000007FF"));
}

/// A writer that blocks until released, to fill the queue.
#[derive(Clone)]
struct Gate {
    open: Arc<(Mutex<bool>, Condvar)>,
    inner: Shared,
}

impl Write for Gate {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        let (m, cv) = &*self.open;
        let mut open = m.lock().unwrap();
        while !*open {
            open = cv.wait(open).unwrap();
        }
        self.inner.write(b)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

#[test]
fn a_full_queue_drops_and_counts_without_blocking() {
    let gate = Gate {
        open: Arc::new((Mutex::new(false), Condvar::new())),
        inner: Shared::default(),
    };
    let (log, rec) = FrameLog::spawn(gate.clone(), "can0", 16, 0).unwrap();
    let f = CanFrame::new_standard(0x010, &[1, 2, 3, 4, 5, 6, 7, 8]).unwrap();
    // The writer stalls on its first write; the pushes below must all return.
    for i in 0..5000u64 {
        rec.record(i * 1000, &f);
    }
    assert!(rec.dropped() > 0, "nothing dropped with a stalled writer");
    {
        let (m, cv) = &*gate.open;
        *m.lock().unwrap() = true;
        cv.notify_all();
    }
    let s = log.finish();
    assert_eq!(s.written + s.dropped, 5000, "{s:?}");
    // What was written is in order (time stamps strictly increase).
    let text = gate.inner.text();
    let ts: Vec<u64> = text.lines().map(|l| parse_line(l).unwrap().t_ns).collect();
    assert_eq!(ts.len() as u64, s.written);
    assert!(ts.windows(2).all(|w| w[0] < w[1]));
}

#[test]
fn a_log_file_is_created_with_its_directory() {
    let dir = std::env::temp_dir().join(format!("stance-framelog-{}", std::process::id()));
    let path = dir.join("runs").join("x.candump");
    let (log, rec) = FrameLog::create(&path, "leg0", 64).unwrap();
    rec.record(stance_rt::MonotonicClock::now(), &kinds()[0]);
    assert_eq!(log.path(), Some(path.as_path()));
    let s = log.finish();
    assert_eq!(s.written, 1);
    let text = std::fs::read_to_string(&path).unwrap();
    let l = parse_line(text.trim_end()).unwrap();
    assert_eq!(l.interface, "leg0");
    // Wall-clock seconds: after 2020-01-01.
    assert!(l.t_ns > 1_577_836_800_000_000_000, "{text}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// 2023-11-14T22:13:20Z, so the fixture reads like a wall-clock log.
const EPOCH_NS: i64 = 1_700_000_000_000_000_000;

/// A scripted session of can-io on a leg (knee AK10-9 id 1, direction −1, zero offset
/// 0.1 rad; ankle AK80-9 id 2, gear 2; the DBC sensors of config/can/sensors.dbc): start-up,
/// 8 cycles at 1 kHz with load cell, IMU and insole frames, an unknown id, an extended id, a
/// remote frame, a bus error and a bus-off error frame; shutdown. Recorded by the cycle's
/// LoggingBus and the writer, as can-io does.
fn record_session() -> (String, u64) {
    let drive = |id, model, map| MitDrive {
        codec: MitCodec::new(id, MitRanges::for_model(model)),
        map,
        max_temperature_c: 80.0,
    };
    let drives = [
        drive(
            1,
            AkModel::Ak10_9,
            JointMap {
                gear_ratio: 1.0,
                direction: -1.0,
                zero_offset: 0.1,
            },
        ),
        drive(
            2,
            AkModel::Ak80_9,
            JointMap {
                gear_ratio: 2.0,
                direction: 1.0,
                zero_offset: 0.0,
            },
        ),
    ];
    let out = Shared::default();
    let (log, rec) = FrameLog::spawn(out.clone(), "can0", 4096, EPOCH_NS).unwrap();
    let mut bus = LoggingBus::new(
        FakeBus::new(vec![
            FakeDrive::new(1, AkModel::Ak10_9),
            FakeDrive::new(2, AkModel::Ak80_9),
        ]),
        Some(rec),
    );
    enter_motor_mode(&mut bus, &drives, REPLY_ID, 10_000_000).unwrap();
    let mut c = CanCycle::new(
        bus,
        drives,
        CycleSettings {
            host_watch: None,
            reply_id: REPLY_ID,
            lost_after: 3,
            // The scripted drives move in steps no leg makes: this test is about the log,
            // so the reply checks let every reading through.
            plausibility: stance_can_io::setup::plausibility(
                &stance_config::ReplyChecks {
                    max_velocity: [1e3; 2],
                    max_acceleration: [1e6; 2],
                    position_tolerance: 1.0,
                    velocity_tolerance: 100.0,
                    ..stance_config::ReplyChecks::default()
                },
                [(-2.0, 2.0); 2],
                1_000_000,
                3,
            ),
        },
        None,
        SafetyAuthority::new(SafetyConfig {
            joints: [JointLimits {
                torque_limit: 20.0,
                position_min: -1.5,
                position_max: 1.5,
            }; 2],
            safe_mode: SafeMode::Damping([2.0, 1.0]),
            safe_torque_max: [1000.0; 2],
            hold_cycles: 2,
            rearm_cycles: 2,
        }),
    );
    for k in 0..8u64 {
        let t_k = 1_000_000 + k * 1_000_000;
        let kf = k as f64;
        let b = c.bus_mut().inner_mut();
        b.now = t_k;
        b.drives[0].position = -0.05 * kf;
        b.drives[0].velocity = 0.5 - 0.1 * kf;
        b.drives[0].temperature = 30 + k as u8;
        b.drives[1].position = 0.02 * kf;
        b.drives[1].velocity = -0.25 * kf;
        // LoadCell_Force 0x110: Fx, Fy, Fz int16 LE (0.1 N), Counter, Status.
        let (fx, fy, fz) = (123 + 10 * k as i16, -45 - k as i16, -6000 + 100 * k as i16);
        let mut lc = [0u8; 8];
        lc[0..2].copy_from_slice(&fx.to_le_bytes());
        lc[2..4].copy_from_slice(&fy.to_le_bytes());
        lc[4..6].copy_from_slice(&fz.to_le_bytes());
        lc[6] = k as u8;
        b.inject(CanFrame::new_standard(0x110, &lc).unwrap());
        // ThighImu_Gyro 0x120: GyroX, GyroY, GyroZ int16 big endian (0.001 rad/s).
        let (gx, gy, gz): (i16, i16, i16) = (1500 - 400 * k as i16, -250, 30 * k as i16);
        let mut g = [0u8; 6];
        g[0..2].copy_from_slice(&gx.to_be_bytes());
        g[2..4].copy_from_slice(&gy.to_be_bytes());
        g[4..6].copy_from_slice(&gz.to_be_bytes());
        b.inject(CanFrame::new_standard(0x120, &g).unwrap());
        match k {
            2 => {
                // Insole_Pressure 0x130 (CAN FD, 12 bytes): 8 cells of 12 bits, LE packed.
                let cells: [u64; 8] = [10, 200, 4095, 0, 1, 2048, 77, 3000];
                let mut bits: u128 = 0;
                for (i, v) in cells.iter().enumerate() {
                    bits |= u128::from(*v) << (12 * i);
                }
                let bytes = bits.to_le_bytes();
                b.inject(CanFrame::new_fd(0x130, false, &bytes[..12]).unwrap());
            }
            3 => b.inject(CanFrame::new_standard(0x555, &[0xAB]).unwrap()),
            4 => b.inject(CanFrame::new_extended(0x18FF_0001, &[1, 2, 3, 4, 5, 6, 7, 8]).unwrap()),
            5 => b.inject(CanFrame::new_remote(0x123, false, 4).unwrap()),
            6 => b.inject(
                CanFrame::from_parts(
                    0x80,
                    false,
                    false,
                    true,
                    false,
                    &[0, 0, 0x08, 0, 0, 0, 0, 0],
                )
                .unwrap(),
            ),
            7 => b.inject(CanFrame::from_parts(0x40, false, false, true, false, &[0; 8]).unwrap()),
            _ => {}
        }
        c.sense(k, t_k, t_k + 300_000);
        let cmd = Command {
            header: Header::new(k, 0, Role::Controller),
            torque: [2.0 + kf, -1.5 * kf],
            mode: CommandMode::Torque.to_raw(),
            ..Command::default()
        };
        c.act(k, Some(&cmd));
    }
    // Shutdown as can-io's main: zero torque, exit motor mode.
    for d in *c.drives() {
        d.shutdown_frames(|f| c.bus_mut().send(f).unwrap());
    }
    let commands: u64 = c
        .bus_mut()
        .inner_mut()
        .drives
        .iter()
        .map(|d| d.commands)
        .sum();
    let s = log.finish();
    assert_eq!((s.dropped, s.lost_to_io), (0, 0));
    (out.text(), commands)
}

fn fixture_path(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/fixtures/candump")
        .join(name)
}

#[test]
fn a_recorded_session_has_every_frame_and_is_the_committed_fixture() {
    let (text, commands) = record_session();
    let path = fixture_path("stance_written.candump");
    if std::env::var_os("STANCE_REGEN_FIXTURES").is_some() {
        std::fs::write(&path, &text).unwrap();
    }
    let frames: Vec<CanFrame> = text.lines().map(|l| parse_line(l).unwrap().frame).collect();
    // Sent: 2 enter-motor-mode, 2 start-up zero torques, 2 per cycle, 2 + 2 at shutdown.
    let sent_mit = frames.iter().filter(|f| matches!(f.id(), 1 | 2)).count();
    assert_eq!(sent_mit, 2 + 2 + 16 + 4);
    assert_eq!(commands, 2 + 16 + 2, "zero torques, cycles, shutdown");
    // Received: a reply per frame sent to a drive (the fake answers each), but for the last
    // cycle's 2 commands and the 4 shutdown frames, whose replies nobody reads.
    let replies = frames
        .iter()
        .filter(|f| f.id() == REPLY_ID && !f.is_error())
        .count();
    assert_eq!(replies, sent_mit - 6);
    for id in [0x110, 0x120] {
        assert_eq!(frames.iter().filter(|f| f.id() == id).count(), 8);
    }
    assert_eq!(frames.iter().filter(|f| f.is_fd()).count(), 1);
    assert_eq!(frames.iter().filter(|f| f.is_error()).count(), 2);
    assert_eq!(frames.iter().filter(|f| f.is_remote()).count(), 1);
    assert_eq!(frames.iter().filter(|f| f.is_extended()).count(), 1);
    assert!(frames.iter().any(|f| f.id() == 0x555));
    let committed = std::fs::read_to_string(&path).unwrap();
    assert_eq!(
        committed, text,
        "the writer no longer writes the committed fixture: regenerate it and python-can's JSON (see the file header)"
    );
}
