//! can-io's CiA 402 start-up and cycle against the emulated drives, in one process (the
//! emulator lives here because sim-plant dev-depends on can-io, not the reverse): the
//! shipped `config/sim-can.toml` with its drives turned into CiA 402 ones (both, or the
//! ankle only beside the MIT knee). The emulator stands for the bus's other end with a
//! fixed joint reading, on a fake clock; expected values are worked out from the mapping.

use std::collections::VecDeque;
use std::path::Path;

use stance_can::CanFrame;
use stance_can_io::cycle::CanCycle;
use stance_can_io::drive::{BringUpError, bring_up};
use stance_can_io::safety::{Mode, SafetyAuthority};
use stance_can_io::setup::Parts;
use stance_canbus::bus::{Bus, BusError};
use stance_config::{BinarySearch, RunConfig};
use stance_msgs::{Command, CommandMode, Header, Role, SensorsRaw, sensor_valid};
use stance_plant::emulation::Emulator;

const DBC: &str = include_str!("../../../../config/can/sensors.dbc");
const CPR: f64 = 16384.0;
const KNEE_MIT: &str = "[can.knee]\nprotocol = \"mit\"\nnode_id = 1\nmodel = \"AK10-9\"";
const ANKLE_MIT: &str = "[can.ankle]\nprotocol = \"mit\"\nnode_id = 2\nmodel = \"AK10-9\"";

/// sim-can.toml with the chosen joints as CiA 402 drives (16384 increments per rev).
fn config(knee_cia: bool, ankle_cia: bool) -> RunConfig {
    let mut text = stance_testkit::with_stand_in_binaries(
        include_str!("../../../../config/sim-can.toml"),
        "/bin/true",
    );
    assert!(text.contains(KNEE_MIT) && text.contains(ANKLE_MIT));
    let cia = |head: &str, n: u8| {
        format!("{head}\nprotocol = \"cia402\"\nnode_id = {n}\ncounts_per_rev = 16384\n#")
    };
    if knee_cia {
        text = text.replace(KNEE_MIT, &cia("[can.knee]", 1));
    }
    if ankle_cia {
        text = text.replace(ANKLE_MIT, &cia("[can.ankle]", 2));
    }
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/sim-can.toml");
    stance_config::load_str(&path, &text, &BinarySearch { dirs: vec![] }).unwrap()
}

/// The emulator on a fake clock: sending delivers to it, receiving advances time to the
/// next reply or step.
struct Bridge {
    emu: Emulator,
    rx: VecDeque<CanFrame>,
    now: u64,
    /// Joint torques of each plant step.
    applied: Vec<[f64; 2]>,
    /// When each step was taken (fake clock, ns).
    applied_ns: Vec<u64>,
    /// Every frame the drives sent, with its time.
    heard: Vec<(u64, CanFrame)>,
    /// Heartbeats 0x77F [05] can-io sent.
    heartbeats: u64,
    /// t_0: the first cycle starts a period after the start-up's last frame.
    t0: u64,
}

impl Bridge {
    fn pump(&mut self) {
        if self.emu.step_due(self.now) {
            let t = self.emu.take_step(self.now);
            self.applied.push(t);
            self.applied_ns.push(self.now);
        }
        while let Some(f) = self.emu.due_reply(self.now) {
            self.heard.push((self.now, f));
            self.rx.push_back(f);
        }
    }
}

impl Bus for Bridge {
    fn send(&mut self, frame: &CanFrame) -> Result<(), BusError> {
        if frame.id() == 0x77F && frame.data() == [0x05] {
            self.heartbeats += 1;
        }
        self.emu.on_frame(frame, self.now);
        self.now += 5_000;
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

/// The joints as the plant would report them: knee 0.6 rad, −1.5 rad/s, 3 N·m; ankle
/// −0.2 rad, 0.8 rad/s, −4 N·m.
fn reading() -> SensorsRaw {
    let mut r = SensorsRaw::default();
    r.joints[0].position = 0.6;
    r.joints[0].velocity = -1.5;
    r.joints[0].torque = 3.0;
    r.joints[1].position = -0.2;
    r.joints[1].velocity = 0.8;
    r.joints[1].torque = -4.0;
    r
}

fn setup(cfg: &RunConfig) -> (Bridge, Parts) {
    let sim = cfg.sim.as_ref().unwrap();
    let can = cfg.can.as_ref().unwrap();
    let mut emu = Emulator::new(can, &sim.emulation, Some(DBC), sim.seed).unwrap();
    emu.set_reading(&reading());
    let bus = Bridge {
        emu,
        rx: VecDeque::new(),
        now: 1_000_000,
        applied: Vec::new(),
        applied_ns: Vec::new(),
        heard: Vec::new(),
        heartbeats: 0,
        t0: 0,
    };
    let parts = stance_can_io::setup::build(can, &cfg.loop_, Some(DBC)).unwrap();
    (bus, parts)
}

fn up(cfg: &RunConfig) -> CanCycle<Bridge> {
    let (mut bus, mut parts) = setup(cfg);
    let can = cfg.can.as_ref().unwrap();
    bring_up(
        &mut bus,
        &mut parts.drives,
        can.reply_id,
        parts.settings.host_watch.as_ref(),
        100_000_000,
    )
    .unwrap();
    bus.t0 = bus.now + cfg.loop_.period_ns;
    // No sensors here: the cycle waits for drive frames only.
    CanCycle::new(
        bus,
        parts.drives,
        parts.settings,
        None,
        SafetyAuthority::new(parts.safety),
    )
}

fn command(k: u64, t_k: u64, torque: [f64; 2]) -> Command {
    Command {
        header: Header::new(k, t_k, Role::Controller),
        torque,
        mode: CommandMode::Torque.to_raw(),
        ..Command::default()
    }
}

/// Runs cycles `k0..k1` commanding `torque`; returns the last raw reading.
fn run(
    c: &mut CanCycle<Bridge>,
    cfg: &RunConfig,
    k0: u64,
    k1: u64,
    torque: [f64; 2],
) -> SensorsRaw {
    let period = cfg.loop_.period_ns;
    let window = cfg.can.as_ref().unwrap().reply_window_ns;
    let mut raw = SensorsRaw::default();
    for k in k0..k1 {
        let t_k = c.bus_mut().t0 + k * period;
        c.bus_mut().now = c.bus_mut().now.max(t_k);
        raw = *c.sense(k, t_k, t_k + window);
        c.act(k, Some(&command(k, t_k, torque)));
    }
    raw
}

/// Checks cycle readings against `reading()` through the CiA 402 scaling: one increment
/// of position (2π/16384 at the 2:1 drive shaft), one of velocity.
fn check_cia_joint(raw: &SensorsRaw, j: usize, rated_nm: f64) {
    let (want, got) = (reading().joints[j], raw.joints[j]);
    let count = std::f64::consts::TAU / CPR / 2.0;
    assert_eq!(
        raw.valid & sensor_valid::joint_all(j) & !(sensor_valid::JOINT_TEMPERATURE << j),
        (sensor_valid::JOINT_POSITION | sensor_valid::JOINT_VELOCITY | sensor_valid::JOINT_TORQUE)
            << j
    );
    assert!(
        (got.position - want.position).abs() <= count,
        "{j}: {got:?}"
    );
    assert!(
        (got.velocity - want.velocity).abs() <= count,
        "{j}: {got:?}"
    );
    // Torque actual: one per mille of the rated torque at the drive, times the gear.
    assert!(
        (got.torque - want.torque).abs() <= rated_nm * 2.0 / 1000.0,
        "{j}: {got:?}"
    );
    assert_eq!(got.fault_bits, 0);
}

#[test]
fn can_io_brings_up_and_runs_two_cia402_drives_against_the_emulator() {
    let cfg = config(true, true);
    let mut c = up(&cfg);
    // The rated torque was read from the drives (0x6076 = torque limit / gear): knee
    // 80 / 2 = 40 N·m, ankle 120 / 2 = 60 N·m.
    let rated: Vec<f64> = c
        .drives()
        .iter()
        .map(|d| d.as_cia402().unwrap().torque.unwrap().rated_nm())
        .collect();
    assert_eq!(rated, [40.0, 60.0]);
    for d in c.bus_mut().emu.drives() {
        let e = d.as_cia402().unwrap();
        assert_eq!(e.statusword() & 0x6F, 0x27, "operation enabled");
    }
    let torque = [2.0, -1.0];
    let rearm = cfg.loop_.rearm_cycles as u64;
    let raw = run(&mut c, &cfg, 0, rearm + 10, torque);
    check_cia_joint(&raw, 0, 40.0);
    check_cia_joint(&raw, 1, 60.0);
    assert_eq!(c.authority().mode(), Mode::Armed);
    assert_eq!(c.drive_report(), None);
    let n = c.counters();
    assert_eq!(
        (n.unknown_ids, n.malformed, n.missing_replies),
        (0, 0, 0),
        "{n:?}"
    );
    let b = c.bus_mut();
    assert_eq!(b.emu.counters().timeout_steps, 0);
    // One step per cycle plus the start-up's zero command; the commanded torque arrives
    // within half a per mille of the rated torque at the joint (rated · gear / 2000).
    assert_eq!(b.applied.len() as u64, rearm + 11);
    let last = b.applied.last().unwrap();
    assert!(
        (last[0] - torque[0]).abs() <= 40.0 * 2.0 / 2000.0 + 1e-12,
        "{last:?}"
    );
    assert!(
        (last[1] - torque[1]).abs() <= 60.0 * 2.0 / 2000.0 + 1e-12,
        "{last:?}"
    );
}

#[test]
fn a_mixed_set_mit_knee_and_cia402_ankle_works() {
    let cfg = config(false, true);
    let mut c = up(&cfg);
    assert!(c.drives()[0].as_mit().is_some() && c.drives()[1].as_cia402().is_some());
    let torque = [-3.0, 1.5];
    let rearm = cfg.loop_.rearm_cycles as u64;
    let raw = run(&mut c, &cfg, 0, rearm + 5, torque);
    check_cia_joint(&raw, 1, 60.0);
    // The knee (MIT, AK10-9 ±12.5 rad over 16 bits, 2:1): one count.
    assert!((raw.joints[0].position - 0.6).abs() <= 25.0 / 65535.0 / 2.0 + 1e-12);
    assert_eq!(c.authority().mode(), Mode::Armed);
    let b = c.bus_mut();
    assert_eq!(b.emu.counters().timeout_steps, 0);
    let last = b.applied.last().unwrap();
    // MIT: one 12-bit count of ±65 N·m times the gear; CiA 402: half a per mille.
    assert!(
        (last[0] - torque[0]).abs() <= 2.0 * 130.0 / 4095.0,
        "{last:?}"
    );
    assert!(
        (last[1] - torque[1]).abs() <= 60.0 * 2.0 / 2000.0 + 1e-12,
        "{last:?}"
    );
}

#[test]
fn a_drive_that_never_answers_an_sdo_is_named() {
    let cfg = config(false, true);
    let (mut bus, mut parts) = setup(&cfg);
    bus.emu.set_silent([false, true]);
    let e = bring_up(&mut bus, &mut parts.drives, 0, None, 50_000_000).unwrap_err();
    assert!(matches!(e, BringUpError::Cia402(_)), "{e:?}");
    let msg = e.to_string();
    assert!(
        msg.contains("ankle drive (CiA 402, node 0x02) did not answer SDO read of the device type 0x1000 within 50 ms")
            && msg.contains("0x582"),
        "{msg}"
    );
}

#[test]
fn a_drive_fault_in_the_cycle_enters_safe_mode_and_is_named() {
    let cfg = config(true, true);
    let mut c = up(&cfg);
    let rearm = cfg.loop_.rearm_cycles as u64;
    run(&mut c, &cfg, 0, rearm + 3, [1.0, 1.0]);
    assert_eq!(c.authority().mode(), Mode::Armed);
    // Over-current in the ankle drive: fault, EMCY 0x2310.
    let now = c.bus_mut().now;
    c.bus_mut().emu.drives_mut()[1]
        .as_cia402_mut()
        .unwrap()
        .raise_fault(0x2310, now);
    let k = rearm + 3;
    run(&mut c, &cfg, k, k + 2, [1.0, 1.0]);
    assert_eq!(c.authority().mode(), Mode::Safe);
    let report = c.drive_report().expect("a report");
    assert!(
        report.contains("ankle drive (CiA 402, node 0x02) left \"operation enabled\": statusword")
            && report.contains("(Fault)")
            && report.contains("EMCY 0x2310 (current"),
        "{report}"
    );
    assert!(!report.contains("knee"), "{report}");
    assert_eq!(c.counters().emcy, 1);
    let s = c.status(1).unwrap();
    assert!(s.latched_off);
    // Held disabled: even after the cause is gone, can-io does not reset the fault; the
    // ankle applies nothing.
    c.bus_mut().emu.drives_mut()[1]
        .as_cia402_mut()
        .unwrap()
        .clear_fault();
    run(&mut c, &cfg, k + 2, k + 2 + rearm + 3, [1.0, 1.0]);
    assert_eq!(c.authority().mode(), Mode::Safe);
    let last = *c.bus_mut().applied.last().unwrap();
    assert_eq!(last[1], 0.0);
    let st = c.bus_mut().emu.drives()[1]
        .as_cia402()
        .unwrap()
        .statusword();
    assert_eq!(st & 0x4F, 0x08, "still in fault: {st:#06x}");
}

#[test]
fn a_can_io_that_dies_costs_at_most_the_rpdo_deadline_it_configured() {
    let cfg = config(true, true);
    let w = cfg.can.as_ref().unwrap().watchdog;
    assert_eq!((w.rpdo_timeout_ms, w.heartbeat_timeout_ms), (20, 50));
    let mut c = up(&cfg);
    let rearm = cfg.loop_.rearm_cycles as u64;
    let torque = [2.0, -1.0];
    run(&mut c, &cfg, 0, rearm + 10, torque);
    assert_eq!(c.authority().mode(), Mode::Armed);
    // can-io sent its heartbeat 0x77F [05] every 10 cycles (cycles 0, 10, …).
    let b = c.bus_mut();
    assert_eq!(b.heartbeats, (rearm + 10).div_ceil(10));
    let steps_before = b.applied.len();
    // can-io dies after its last cycle: no RPDO, no SYNC, no heartbeat from now on.
    let dead_at = b.now;
    let end = dead_at + 100_000_000;
    while b.now < end {
        if b.recv_until(end).unwrap().is_none() {
            break;
        }
    }
    let after: Vec<(u64, [f64; 2])> = b.applied_ns[steps_before..]
        .iter()
        .copied()
        .zip(b.applied[steps_before..].iter().copied())
        .collect();
    assert!(!after.is_empty(), "the plant steps on its time-out");
    let deadline = dead_at + 20_000_000 + cfg.loop_.period_ns;
    for (t, tau) in &after {
        if *t > deadline {
            assert_eq!(
                *tau,
                [0.0, 0.0],
                "{:.1} ms after can-io died",
                (*t - dead_at) as f64 * 1e-6
            );
        }
    }
    let held = after.iter().filter(|(t, _)| *t <= deadline).count();
    let zero_from = after
        .iter()
        .find(|(_, tau)| *tau == [0.0, 0.0])
        .map(|(t, _)| (t - dead_at) as f64 * 1e-6)
        .unwrap();
    eprintln!(
        "held the last torque for {held} steps; zero torque from {zero_from:.1} ms after can-io's last cycle"
    );
    assert!(zero_from <= 21.0, "{zero_from} ms");
    // Both drives are in fault and said why: EMCY 0x8250 (RPDO time-out) on 0x81 / 0x82.
    for (j, d) in b.emu.drives().iter().enumerate() {
        let sw = d.as_cia402().unwrap().statusword();
        assert_eq!(sw & 0x4F, 0x08, "joint {j}: statusword {sw:#06x}");
    }
    for id in [0x081, 0x082] {
        assert!(
            b.heard
                .iter()
                .any(|(t, f)| *t > dead_at && f.id() == id && f.data()[..2] == [0x50, 0x82]),
            "EMCY 0x8250 from {id:#x}"
        );
    }
}
