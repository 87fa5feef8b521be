//! The emulated CAN devices against the published layouts and against can-io's own
//! decoders: hand-packed MIT frames (PROTOCOLS.md scaling, worked out here, not by the
//! codec), and an in-process loop where can-io's start-up, cycle and DBC decoder talk to the
//! emulator in front of the real plant. The device set is the shipped `config/sim-can.toml`.

use std::collections::VecDeque;
use std::path::Path;

use stance_can::CanFrame;
use stance_can_io::cycle::CanCycle;
use stance_can_io::drive::enter_motor_mode;
use stance_can_io::safety::SafetyAuthority;
use stance_can_io::sensors::{SensorField, SensorMapping, SensorSet};
use stance_canbus::bus::{Bus, BusError};
use stance_config::{BinarySearch, RunConfig};
use stance_msgs::{Command, CommandMode, Header, Role, SensorsRaw, sensor_valid};
use stance_plant::Plant;
use stance_plant::emulation::Emulator;
use stance_plant::emulation::sensor_frames::SensorFrames;

const DBC: &str = include_str!("../../../../config/can/sensors.dbc");

/// The shipped sim-can configuration (its binaries pointed at /bin/true so it validates
/// without a build).
fn config() -> RunConfig {
    let text = stance_testkit::with_stand_in_binaries(
        include_str!("../../../../config/sim-can.toml"),
        "/bin/true",
    );
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/sim-can.toml");
    stance_config::load_str(&path, &text, &BinarySearch { dirs: vec![] }).unwrap()
}

fn emulator(cfg: &RunConfig) -> Emulator {
    let sim = cfg.sim.as_ref().unwrap();
    Emulator::new(
        cfg.can.as_ref().unwrap(),
        &sim.emulation,
        Some(DBC),
        sim.seed,
    )
    .unwrap()
}

fn reading(knee: (f64, f64), ankle: (f64, f64)) -> SensorsRaw {
    let mut r = SensorsRaw::default();
    r.joints[0].position = knee.0;
    r.joints[0].velocity = knee.1;
    r.joints[1].position = ankle.0;
    r.joints[1].velocity = ankle.1;
    r
}

/// PROTOCOLS.md: x = min + u · (max − min) / (2^bits − 1).
fn dec(u: u32, min: f64, max: f64, bits: u32) -> f64 {
    min + f64::from(u) * (max - min) / f64::from((1u32 << bits) - 1)
}

/// A command frame packed by hand from PROTOCOLS.md's byte table.
fn packed(id: u32, p: u32, v: u32, kp: u32, kd: u32, t: u32) -> CanFrame {
    let b = [
        (p >> 8) as u8,
        p as u8,
        (v >> 4) as u8,
        (((v & 0xF) << 4) | (kp >> 8)) as u8,
        kp as u8,
        (kd >> 4) as u8,
        (((kd & 0xF) << 4) | (t >> 8)) as u8,
        t as u8,
    ];
    CanFrame::new_standard(id, &b).unwrap()
}

fn special(id: u32, code: u8) -> CanFrame {
    CanFrame::new_standard(id, &[0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, code]).unwrap()
}

#[test]
fn a_hand_packed_command_gives_the_mit_law_through_the_knee_mapping() {
    let cfg = config();
    let mut e = emulator(&cfg);
    // Knee: AK10-9 (p ±12.5, v ±50, kp 0–500, kd 0–5, τ ±65), reversed, 2:1, offset 0.
    let (q, qd) = (0.3, 0.5);
    e.set_reading(&reading((q, qd), (0.0, 0.0)));
    // Before "enter motor mode" a command is ignored: no torque, the plant does not start.
    e.on_frame(&packed(1, 0x8000, 0x800, 819, 410, 2048), 0);
    assert!(!e.started());
    e.on_frame(&special(1, 0xFC), 0);
    e.on_frame(&special(2, 0xFC), 0);
    e.on_frame(&packed(1, 0x8000, 0x800, 819, 410, 2048), 1_000);
    assert!(e.started());
    // Only the knee's command is in: the ankle's is still owed.
    assert!(!e.step_due(1_000));
    e.on_frame(&packed(2, 0x8000, 0x800, 0, 0, 2048), 2_000);
    assert!(e.step_due(2_000));
    let (p_des, v_des) = (dec(0x8000, -12.5, 12.5, 16), dec(0x800, -50.0, 50.0, 12));
    let (kp, kd, t_ff) = (
        dec(819, 0.0, 500.0, 12),
        dec(410, 0.0, 5.0, 12),
        dec(2048, -65.0, 65.0, 12),
    );
    // The drive measures p = −1 · 2 · q, v = −1 · 2 · q̇; joint torque = −1 · 2 · τ_m.
    let (p, v) = (-2.0 * q, -2.0 * qd);
    let tau_m = kp * (p_des - p) + kd * (v_des - v) + t_ff;
    assert!(tau_m.abs() < 65.0, "{tau_m}");
    let ankle_t = 2.0 * dec(2048, -65.0, 65.0, 12); // AK10-9, 2:1, not reversed
    let t = e.take_step(2_000);
    assert!(
        (t[0] - (-2.0 * tau_m)).abs() < 1e-9,
        "{t:?} vs {}",
        -2.0 * tau_m
    );
    assert!((t[1] - ankle_t).abs() < 1e-9, "{t:?}");
    assert!(!e.step_due(2_500), "the commands were used by the step");

    // kp at full scale: 500 · 0.6 = 300 N·m at the drive, clamped to its 65 N·m.
    e.on_frame(&packed(1, 0x8000, 0x800, 4095, 0, 2048), 3_000);
    let t = e.take_step(3_000);
    assert!((t[0] - (-2.0 * 65.0)).abs() < 1e-9, "{t:?}");

    // Without new commands the drives keep the last one until the watchdog (20 ms) ...
    let wd = cfg.sim.as_ref().unwrap().emulation.drive_watchdog_ns;
    assert!(
        e.step_due(3_000 + 2_000_000),
        "the step time-out (2 ms) passed"
    );
    let t = e.take_step(2_000 + wd);
    assert!(
        (t[0] + 130.0).abs() < 1e-9 && (t[1] - ankle_t).abs() < 1e-9,
        "{t:?}"
    );
    // ... then apply zero torque: the ankle's command (at 2 µs) expires first.
    let t = e.take_step(3_000 + wd);
    assert!((t[0] + 130.0).abs() < 1e-9 && t[1] == 0.0, "{t:?}");
    let t = e.take_step(3_000 + wd + 1);
    assert_eq!(t, [0.0, 0.0]);
    assert_eq!(e.counters().commanded_steps, 2);

    // "Exit motor mode" makes the drive limp at once.
    e.on_frame(&packed(1, 0x8000, 0x800, 0, 0, 4095), 30_000_000);
    e.on_frame(&special(1, 0xFD), 30_000_001);
    assert_eq!(e.take_step(30_000_002)[0], 0.0);
}

#[test]
fn every_frame_earns_one_reply_after_the_configured_delay() {
    let cfg = config();
    let (lo, hi) = cfg.sim.as_ref().unwrap().emulation.reply_delay_ns;
    let mut e = emulator(&cfg);
    e.set_reading(&reading((0.25, -1.0), (0.1, 0.2)));
    e.on_frame(&special(1, 0xFC), 0);
    assert_eq!(e.due_reply(lo - 1), None, "not before the shortest delay");
    let f = e.due_reply(hi).expect("a reply by the longest delay");
    assert_eq!(e.due_reply(hi), None, "one reply per frame");
    // Reply layout (PROTOCOLS.md): on the host id 0, byte 0 = motor id, p 16 bits, v 12, τ 12.
    assert_eq!((f.id(), f.len(), f.data()[0]), (0, 8, 1));
    let d = f.data();
    let p = dec(u32::from(d[1]) << 8 | u32::from(d[2]), -12.5, 12.5, 16);
    let v = dec(u32::from(d[3]) << 4 | u32::from(d[4] >> 4), -50.0, 50.0, 12);
    assert!((p - (-0.5)).abs() <= 25.0 / 65535.0, "p = {p}");
    assert!((v - 2.0).abs() <= 100.0 / 4095.0, "v = {v}");
    // A frame for an id no drive has earns nothing.
    e.on_frame(&special(7, 0xFC), 0);
    assert_eq!(e.due_reply(u64::MAX), None);
    assert_eq!(e.counters().not_mine, 1);
    // A silenced drive takes nothing and answers nothing.
    e.set_silent([true, false]);
    e.on_frame(&special(1, 0xFC), 10);
    assert_eq!(e.due_reply(u64::MAX), None);
}

/// can-io's sensor mapping of the shipped config (its own parser of the field names).
fn can_io_sensors(cfg: &RunConfig) -> SensorSet {
    let s = cfg.can.as_ref().unwrap().sensors.as_ref().unwrap();
    let mapping: Vec<SensorMapping> = s
        .signals
        .iter()
        .map(|m| SensorMapping {
            message: m.message.clone(),
            signal: m.signal.clone(),
            field: SensorField::from_name(&m.field).unwrap(),
            scale: m.scale,
            range: m.range,
        })
        .collect();
    SensorSet::new(DBC, &mapping).unwrap()
}

#[test]
fn can_io_decodes_the_emulated_sensor_frames_to_the_reading() {
    let cfg = config();
    let s = cfg.can.as_ref().unwrap().sensors.as_ref().unwrap();
    let frames = SensorFrames::new(DBC, &s.signals).unwrap();
    let mut r = SensorsRaw {
        load_cell: [12.34, -0.5, -612.0, 1.5, -33.21, 0.2],
        ..SensorsRaw::default()
    };
    r.imu.orientation = [0.9, 0.0, 0.4359, 0.0];
    r.imu.angular_rate = [0.01, -2.5, 0.0];
    r.imu.linear_acceleration = [3.2, 0.05, 9.81];
    r.insole.cells = [10.0, 20.5, 0.0, 300.0, 150.25, 60.0, 5.0, 1.0];
    r.insole.total = 546.75;
    r.valid = sensor_valid::LOAD_CELL
        | sensor_valid::IMU_ORIENTATION
        | sensor_valid::IMU_GYRO
        | sensor_valid::IMU_ACCEL
        | sensor_valid::INSOLE;
    let mut decoder = can_io_sensors(&cfg);
    let mut out = SensorsRaw::default();
    decoder.begin();
    let mut n = 0;
    let withheld = frames.encode(&r, |f| {
        n += 1;
        assert!(decoder.knows(f));
        assert!(decoder.on_frame(f, &mut out));
    });
    assert_eq!((n, withheld), (7, 0), "all seven DBC messages are bound");
    assert_eq!(decoder.valid_bits(), r.valid);
    // One DBC count (config/can/README.md): 0.1 N, 0.01 N·m, 2^-14, 0.001 rad/s,
    // 0.002 m/s², 500 Pa · 5e-4 m² = 0.25 N per cell, 0.1 N total; half of it after rounding.
    let close = |a: &[f64], b: &[f64], count: f64| {
        a.iter()
            .zip(b)
            .all(|(x, y)| (x - y).abs() <= count / 2.0 + 1e-9)
    };
    assert!(
        close(&out.load_cell[..3], &r.load_cell[..3], 0.1),
        "{:?}",
        out.load_cell
    );
    assert!(
        close(&out.load_cell[3..], &r.load_cell[3..], 0.01),
        "{:?}",
        out.load_cell
    );
    assert!(close(
        &out.imu.orientation,
        &r.imu.orientation,
        1.0 / 16384.0
    ));
    assert!(close(&out.imu.angular_rate, &r.imu.angular_rate, 0.001));
    assert!(close(
        &out.imu.linear_acceleration,
        &r.imu.linear_acceleration,
        0.002
    ));
    assert!(
        close(&out.insole.cells, &r.insole.cells, 0.25),
        "{:?}",
        out.insole.cells
    );
    assert!((out.insole.total - r.insole.total).abs() <= 0.05 + 1e-9);

    // A group that is invalid (dropout) or NaN is withheld, so can-io flags it missing.
    r.valid &= !sensor_valid::IMU_GYRO;
    r.load_cell[4] = f64::NAN;
    decoder.begin();
    let withheld = frames.encode(&r, |f| {
        decoder.on_frame(f, &mut out);
    });
    assert_eq!(withheld, 2, "ThighImu_Gyro and LoadCell_Moment");
    let v = decoder.valid_bits();
    assert_eq!(v & (sensor_valid::IMU_GYRO | sensor_valid::LOAD_CELL), 0);
    assert_ne!(v & sensor_valid::IMU_ACCEL, 0);
}

/// can-io's cycle on a bus whose other end is the emulator in front of the real plant, with
/// a fake clock: sending delivers to the emulator, receiving advances time to the next
/// reply or plant step.
struct Bridge {
    emu: Emulator,
    plant: Plant,
    rx: VecDeque<CanFrame>,
    now: u64,
    last_reading: SensorsRaw,
    /// Applied joint torques and the true joint rates of each step.
    applied: Vec<[f64; 2]>,
    rates: Vec<[f64; 2]>,
}

impl Bridge {
    fn pump(&mut self) {
        if self.emu.step_due(self.now) {
            let t = self.emu.take_step(self.now);
            let truth = self.plant.step(t).unwrap();
            self.applied.push(truth.applied_torque);
            self.rates.push([truth.qd[3], truth.qd[4]]);
            let r = self.plant.sense().unwrap();
            self.emu.set_reading(&r);
            self.last_reading = r;
            let rx = &mut self.rx;
            self.emu.sensor_frames(&r, |f| rx.push_back(*f));
        }
        while let Some(f) = self.emu.due_reply(self.now) {
            self.rx.push_back(f);
        }
    }
}

impl Bus for Bridge {
    fn send(&mut self, frame: &CanFrame) -> Result<(), BusError> {
        self.emu.on_frame(frame, self.now);
        self.now += 5_000; // 5 µs per frame on the wire
        self.pump();
        Ok(())
    }

    fn recv_until(&mut self, deadline_ns: u64) -> Result<Option<CanFrame>, BusError> {
        loop {
            self.pump();
            if let Some(f) = self.rx.pop_front() {
                return Ok(Some(f));
            }
            let next = self.emu.next_due().unwrap_or(u64::MAX);
            if next > deadline_ns {
                self.now = self.now.max(deadline_ns);
                return Ok(None);
            }
            self.now = self.now.max(next);
        }
    }

    fn now_ns(&self) -> u64 {
        self.now
    }
}

#[test]
fn can_io_runs_unchanged_against_the_emulated_devices() {
    let cfg = config();
    let sim = cfg.sim.as_ref().unwrap();
    let can = cfg.can.as_ref().unwrap();
    let mut plant = Plant::from_texts(
        include_str!("../../../../config/model/prosthesis.urdf"),
        include_str!("../../../../config/gait/winter_gait_angles.csv"),
        sim,
        cfg.loop_.period_ns,
    )
    .unwrap();
    let first = plant.sense().unwrap();
    let mut emu = emulator(&cfg);
    emu.set_reading(&first);
    let mut bus = Bridge {
        emu,
        plant,
        rx: VecDeque::new(),
        now: 1_000_000,
        last_reading: first,
        applied: Vec::new(),
        rates: Vec::new(),
    };
    let parts = stance_can_io::setup::build(can, &cfg.loop_, Some(DBC)).unwrap();
    // can-io's start-up: "enter motor mode" answered by both drives, with the joint angles.
    let mit = parts
        .drives
        .map(|d| *d.as_mit().expect("sim-can.toml has MIT drives"));
    let replies = enter_motor_mode(&mut bus, &mit, can.reply_id, 100_000_000).unwrap();
    for (j, r) in replies.iter().enumerate() {
        let q = mit[j].map.position(r.position);
        // One 16-bit count of ±12.5 rad through the 2:1 knee (1:1 ankle), plus the plant's
        // 14-bit encoder already in the reading.
        assert!(
            (q - first.joints[j].position).abs() <= 25.0 / 65535.0,
            "{j}: {q}"
        );
    }
    let rearm = parts.safety.rearm_cycles;
    let mut cycle = CanCycle::new(
        bus,
        parts.drives,
        parts.settings,
        parts.sensors,
        SafetyAuthority::new(parts.safety),
    );
    let period = cfg.loop_.period_ns;
    let mut t_k = 2_000_000;
    let torque = [2.0, -1.0];
    for k in 0..40u64 {
        cycle.bus_mut().now = cycle.bus_mut().now.max(t_k);
        let raw = *cycle.sense(k, t_k, t_k + can.reply_window_ns);
        let truth_reading = cycle.bus_mut().last_reading;
        // Every group arrives each cycle, and decodes to the plant's reading.
        let all = sensor_valid::joint_all(0)
            | sensor_valid::joint_all(1)
            | sensor_valid::LOAD_CELL
            | sensor_valid::IMU_ORIENTATION
            | sensor_valid::IMU_GYRO
            | sensor_valid::IMU_ACCEL
            | sensor_valid::INSOLE;
        // (The plant's load cell and insole readings are delayed 1 and 2 cycles: the
        // first ones are invalid, so their frames are withheld.)
        if k >= 3 {
            assert_eq!(raw.valid & all, all, "cycle {k}: {:#x}", raw.valid);
        }
        for j in 0..2 {
            let (want, got) = (truth_reading.joints[j], raw.joints[j]);
            let g = 2.0;
            let v_span = 100.0; // AK10-9: ±50 rad/s
            assert!((got.position - want.position).abs() <= 25.0 / 65535.0 / g + 1e-12);
            assert!(
                (got.velocity - want.velocity).abs() <= v_span / 4095.0 / g + 1e-12,
                "cycle {k} joint {j}: {} vs {}",
                got.velocity,
                want.velocity
            );
        }
        if k >= 3 {
            assert!((raw.load_cell[2] - truth_reading.load_cell[2]).abs() <= 0.05 + 1e-9);
            assert!((raw.insole.total - truth_reading.insole.total).abs() <= 0.05 + 1e-9);
        }
        let cmd = Command {
            header: Header::new(k, t_k, Role::Controller),
            torque,
            mode: CommandMode::Torque.to_raw(),
            ..Command::default()
        };
        cycle.act(k, Some(&cmd));
        t_k += period;
    }
    // Every cycle's commands stepped the plant (plus the start-up's zero-torque command).
    let b = cycle.bus_mut();
    assert_eq!(b.emu.counters().timeout_steps, 0);
    assert_eq!(b.applied.len(), 41);
    // Safe (damping) until the re-arm condition, then the command, within one count of
    // the drives' torque scaling at the joint (130/4095 · 2).
    let fresh = &b.applied[(rearm as usize + 1)..];
    for a in fresh {
        assert!((a[0] - torque[0]).abs() <= 2.0 * 130.0 / 4095.0, "{a:?}");
        assert!((a[1] - torque[1]).abs() <= 2.0 * 130.0 / 4095.0, "{a:?}");
    }
    // Before: can-io's safe damping −d q̇ (d = [2, 1] N·m·s/rad) from the drives' measured
    // rate (noise 0.01 rad/s, half a count 0.012 rad/s), plus a torque count; none while
    // can-io has no rate of believed positions yet (cycles 0..MIN_RATE_SPAN, applied one
    // step later): never the drives' own velocity field.
    let d = [2.0, 1.0];
    let first_rate = stance_can_io::plausibility::MIN_RATE_SPAN as usize + 1;
    for (i, (a, v)) in b.applied[..rearm as usize]
        .iter()
        .zip(&b.rates)
        .enumerate()
        .skip(1)
    {
        for j in 0..2 {
            let want = if i < first_rate { 0.0 } else { -d[j] * v[j] };
            assert!(
                (a[j] - want).abs() <= 0.2,
                "step {i}: {a:?} vs damping of {v:?}"
            );
        }
    }
    for (i, a) in b.applied[1..first_rate].iter().enumerate() {
        for t in a {
            assert!(t.abs() <= 2.0 * 130.0 / 4095.0, "step {}: {a:?}", i + 1);
        }
    }
}
