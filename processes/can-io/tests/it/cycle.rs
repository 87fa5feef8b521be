//! The MIT cycle against scripted fake drives on an in-process bus. Expected values are
//! worked out by hand from the joint mapping and PROTOCOLS.md scaling (one count of
//! tolerance), not captured from the code.

use crate::common;

use common::{FakeBus, FakeDrive, REPLY_ID};
use stance_can::CanFrame;
use stance_can::joint::JointMap;
use stance_can::mit::{AkModel, MitCodec, MitFault, MitRanges};
use stance_can_io::cycle::{CanCycle, CycleSettings};
use stance_can_io::drive::MitDrive;
use stance_can_io::drive::{StartupError, enter_motor_mode};
use stance_can_io::safety::{
    Applied, JointLimits, SafeMode, SafetyAuthority, SafetyConfig, SafetyOutput,
};
use stance_can_io::sensors::{SensorField, SensorMapping, SensorSet};
use stance_msgs::{
    ActuationSource, Command, CommandMode, Header, HealthDetail, ProcessState, Role, sensor_valid,
};

const R: u32 = 3;
const LOST_AFTER: u32 = 2;
/// One 12-bit count of torque: AK10-9 ±65 N·m, AK80-9 ±18 N·m.
const KNEE_T_COUNT: f64 = 130.0 / 4095.0;
const ANKLE_T_COUNT: f64 = 36.0 / 4095.0;
/// One 16-bit count of position (±12.5 rad).
const P_COUNT: f64 = 25.0 / 65535.0;

fn drives() -> [MitDrive; 2] {
    [
        MitDrive {
            codec: MitCodec::new(1, MitRanges::for_model(AkModel::Ak10_9)),
            map: JointMap {
                gear_ratio: 1.0,
                direction: -1.0,
                zero_offset: 0.1,
            },
            max_temperature_c: 80.0,
        },
        MitDrive {
            codec: MitCodec::new(2, MitRanges::for_model(AkModel::Ak80_9)),
            map: JointMap {
                gear_ratio: 2.0,
                direction: 1.0,
                zero_offset: 0.0,
            },
            max_temperature_c: 80.0,
        },
    ]
}

fn fake() -> FakeBus {
    let mut knee = FakeDrive::new(1, AkModel::Ak10_9);
    knee.position = 0.5;
    knee.velocity = 2.0;
    let mut ankle = FakeDrive::new(2, AkModel::Ak80_9);
    ankle.position = -0.4;
    ankle.velocity = 1.0;
    FakeBus::new(vec![knee, ankle])
}

fn authority() -> SafetyAuthority {
    SafetyAuthority::new(SafetyConfig {
        joints: [
            JointLimits {
                torque_limit: 50.0,
                position_min: -1.0,
                position_max: 2.0,
            },
            JointLimits {
                torque_limit: 30.0,
                position_min: -0.6,
                position_max: 0.5,
            },
        ],
        safe_mode: SafeMode::Damping([1.0, 1.0]),
        safe_torque_max: [1000.0; 2],
        hold_cycles: 2,
        rearm_cycles: R,
    })
}

fn cycle_with(bus: FakeBus, sensors: Option<SensorSet>) -> CanCycle<FakeBus> {
    let mut bus = bus;
    enter_motor_mode(&mut bus, &drives(), REPLY_ID, 10_000_000).unwrap();
    CanCycle::new(
        bus,
        drives(),
        CycleSettings {
            host_watch: None,
            reply_id: REPLY_ID,
            lost_after: LOST_AFTER,
            plausibility: common::checks_for_scripted_drives(LOST_AFTER),
        },
        sensors,
        authority(),
    )
}

fn cmd(k: u64, torque: [f64; 2]) -> Command {
    Command {
        header: Header::new(k, 0, Role::Controller),
        torque,
        mode: CommandMode::Torque.to_raw(),
        ..Command::default()
    }
}

/// One cycle `k`: sense, then act on the controller's torque command.
fn run_cycle(c: &mut CanCycle<FakeBus>, k: u64, torque: [f64; 2]) -> SafetyOutput {
    c.sense(k, 0, 0);
    c.act(k, Some(&cmd(k, torque)))
}

fn near(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn startup_enters_motor_mode_and_readings_are_in_joint_coordinates() {
    let mut c = cycle_with(fake(), None);
    assert!(c.bus_mut().drives.iter().all(|d| d.in_motor_mode));
    let raw = *c.sense(0, 1_000, 2_000);
    assert_eq!(raw.header.seq, 0);
    assert_eq!(raw.header.role(), Some(Role::CanIo));
    // knee: q = −1 · 0.5 / 1 + 0.1 = −0.4; q̇ = −2. ankle: q = −0.4 / 2 = −0.2; q̇ = 0.5.
    assert!(near(raw.joints[0].position, -0.4, P_COUNT));
    assert!(near(raw.joints[0].velocity, -2.0, 100.0 / 4095.0));
    assert!(near(raw.joints[1].position, -0.2, P_COUNT / 2.0));
    assert!(near(raw.joints[1].velocity, 0.5, 50.0 / 4095.0));
    assert_eq!(raw.joints[0].temperature, 30.0);
    let all = sensor_valid::joint_all(0) | sensor_valid::joint_all(1);
    assert_eq!(raw.valid, all);
}

#[test]
fn commands_reach_the_drives_in_drive_coordinates_after_rearm() {
    let mut c = cycle_with(fake(), None);
    for k in 0..u64::from(R) {
        let o = run_cycle(&mut c, k, [10.0, 6.0]);
        if k + 1 < u64::from(R) {
            assert_eq!(o.applied, Applied::Safe);
        } else {
            assert_eq!(o.applied, Applied::Fresh);
        }
    }
    // knee: τ_motor = −1 · 10 / 1 = −10; ankle: 1 · 6 / 2 = 3 (N·m).
    let b = c.bus_mut();
    assert!(near(b.drives[0].last_torque.unwrap(), -10.0, KNEE_T_COUNT));
    assert!(near(b.drives[1].last_torque.unwrap(), 3.0, ANKLE_T_COUNT));
    // Replies report the drive's torque back in joint coordinates.
    let raw = *c.sense(u64::from(R), 0, 0);
    assert!(near(raw.joints[0].torque, 10.0, KNEE_T_COUNT));
    assert!(near(raw.joints[1].torque, 6.0, 2.0 * ANKLE_T_COUNT));
}

#[test]
fn a_drive_that_stops_answering_enters_safe_mode_and_is_named() {
    let mut c = cycle_with(fake(), None);
    let mut k = 0;
    while c.authority().mode() != stance_can_io::safety::Mode::Armed {
        run_cycle(&mut c, k, [10.0, 6.0]);
        k += 1;
    }
    c.bus_mut().drives[1].answering = false;
    // The reply to the last command sent before the silence is still read.
    run_cycle(&mut c, k, [10.0, 6.0]);
    k += 1;
    // Cycle 1 without a reply: ankle reading invalid, its torque cut (range unknown).
    let raw = *c.sense(k, 0, 0);
    assert_eq!(raw.valid & sensor_valid::joint_all(1), 0);
    assert_eq!(raw.joints[1].position, 0.0);
    let o = c.act(k, Some(&cmd(k, [10.0, 6.0])));
    assert_eq!(o.torque, [10.0, 0.0]);
    k += 1;
    // Cycle LOST_AFTER: the drive is lost → safe mode, and the report names it.
    let o = run_cycle(&mut c, k, [10.0, 6.0]);
    assert_eq!(o.applied, Applied::Safe);
    assert_eq!(
        c.authority().health_state(&o),
        (ProcessState::Safe, HealthDetail::SafeDriveFault)
    );
    let report = c.drive_report().unwrap();
    assert!(report.contains("ankle"), "{report}");
    assert!(report.contains("0x02"), "{report}");
    assert!(report.contains("stopped answering"), "{report}");
    assert!(c.status(1).unwrap().lost);
    assert_eq!(c.counters().missing_replies, 2);
}

#[test]
fn a_drive_fault_code_enters_safe_mode() {
    let mut c = cycle_with(fake(), None);
    for k in 0..10 {
        run_cycle(&mut c, k, [10.0, 6.0]);
    }
    c.bus_mut().drives[0].fault = MitFault::OverCurrent;
    run_cycle(&mut c, 10, [10.0, 6.0]); // reply to cycle 9's command still clean
    let raw = *c.sense(11, 0, 0);
    assert_eq!(raw.joints[0].fault_bits, 2);
    let o = c.act(11, Some(&cmd(11, [10.0, 6.0])));
    assert_eq!(
        c.authority().health_state(&o).1,
        HealthDetail::SafeDriveFault
    );
    assert!(c.drive_report().unwrap().contains("over-current"));
}

#[test]
fn startup_names_a_silent_drive() {
    let mut bus = fake();
    bus.drives[1].answering = false;
    let err = enter_motor_mode(&mut bus, &drives(), REPLY_ID, 5_000_000).unwrap_err();
    assert_eq!(
        err,
        StartupError::NoAnswer {
            joint: "ankle",
            node_id: 2,
            reply_id: REPLY_ID,
            timeout_ms: 5
        }
    );
    let msg = err.to_string();
    assert!(msg.contains("ankle drive (MIT, CAN id 0x02)"), "{msg}");
    assert!(msg.contains("enter motor mode"), "{msg}");
}

#[test]
fn error_unknown_and_malformed_frames_are_counted_not_fatal() {
    let mut c = cycle_with(fake(), None);
    let b = c.bus_mut();
    b.inject(CanFrame::from_parts(0x004, false, false, true, false, &[0; 8]).unwrap());
    b.inject(CanFrame::new_standard(0x321, &[1, 2, 3]).unwrap());
    b.inject(CanFrame::new_standard(REPLY_ID, &[1, 2, 3]).unwrap());
    b.inject(CanFrame::new_standard(REPLY_ID, &[9, 0, 0, 0, 0, 0, 0, 0]).unwrap());
    let raw = *c.sense(0, 0, 0);
    let n = c.counters();
    assert_eq!((n.error_frames, n.unknown_ids, n.malformed), (1, 2, 1));
    assert_eq!(
        raw.valid,
        sensor_valid::joint_all(0) | sensor_valid::joint_all(1)
    );
}

/// A receive that fails ends the cycle's sensing: it is counted, the replies it kept from
/// being read count as missing, and a bus that keeps failing loses the drives (safe mode).
#[test]
fn failed_receives_are_counted_and_a_bus_that_keeps_failing_loses_the_drives() {
    let mut c = cycle_with(fake(), None);
    for k in 0..5 {
        run_cycle(&mut c, k, [1.0, 1.0]);
    }
    let before = c.counters();
    c.bus_mut().failing_receives = 1;
    let raw = *c.sense(5, 0, 0);
    c.act(5, Some(&cmd(5, [1.0, 1.0])));
    let n = c.counters();
    assert_eq!(n.receive_errors - before.receive_errors, 1);
    assert_eq!(n.missing_replies - before.missing_replies, 2);
    assert_eq!(raw.valid & sensor_valid::joint_all(0), 0);
    c.bus_mut().failing_receives = u32::MAX;
    let mut last = None;
    for k in 6..12 {
        last = Some(run_cycle(&mut c, k, [1.0, 1.0]));
    }
    assert_eq!(c.counters().receive_errors - before.receive_errors, 7);
    assert_eq!(
        c.authority().health_state(&last.unwrap()),
        (ProcessState::Safe, HealthDetail::SafeDriveFault)
    );
}

#[test]
fn bus_off_enters_safe_mode() {
    let mut c = cycle_with(fake(), None);
    for k in 0..5 {
        run_cycle(&mut c, k, [1.0, 1.0]);
    }
    c.bus_mut()
        .inject(CanFrame::from_parts(0x040, false, false, true, false, &[0; 8]).unwrap());
    let o = run_cycle(&mut c, 5, [1.0, 1.0]);
    assert_eq!(
        c.authority().health_state(&o),
        (ProcessState::Safe, HealthDetail::SafeBusOff)
    );
}

/// LoadCell_Force / LoadCell_Moment of config/can/sensors.dbc, packed by hand:
/// little-endian int16, 0.1 N and 0.01 N·m per count.
#[test]
fn dbc_load_cell_is_decoded_and_valid_only_when_complete() {
    let dbc = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../config/can/sensors.dbc"
    ))
    .unwrap();
    let names = [
        ("LoadCell_Force", "Fx", "load_cell.fx"),
        ("LoadCell_Force", "Fz", "load_cell.fz"),
        ("LoadCell_Moment", "My", "load_cell.my"),
    ];
    let mapping: Vec<SensorMapping> = names
        .iter()
        .map(|(m, s, f)| SensorMapping {
            message: m.to_string(),
            signal: s.to_string(),
            field: SensorField::from_name(f).unwrap(),
            scale: 1.0,
            range: stance_config::can::default_sensor_range(f),
        })
        .collect();
    let set = SensorSet::new(&dbc, &mapping).unwrap();
    let mut c = cycle_with(fake(), Some(set));
    // Fx = 100.0 N → 1000 = 0x03E8; Fz = −250.5 N → −2505 = 0xF637.
    let force = [0xE8, 0x03, 0, 0, 0x37, 0xF6, 7, 0];
    // My = 12.34 N·m → 1234 = 0x04D2.
    let moment = [0, 0, 0xD2, 0x04, 0, 0, 7, 0];
    c.bus_mut()
        .inject(CanFrame::new_standard(272, &force).unwrap());
    let raw = *c.sense(0, 0, 0);
    assert_eq!(
        raw.valid & sensor_valid::LOAD_CELL,
        0,
        "moment frame missing"
    );
    c.bus_mut()
        .inject(CanFrame::new_standard(272, &force).unwrap());
    c.bus_mut()
        .inject(CanFrame::new_standard(273, &moment).unwrap());
    let raw = *c.sense(1, 0, 0);
    assert_ne!(raw.valid & sensor_valid::LOAD_CELL, 0);
    assert!(near(raw.load_cell[0], 100.0, 1e-9));
    assert!(near(raw.load_cell[2], -250.5, 1e-9));
    assert!(near(raw.load_cell[4], 12.34, 1e-9));
    assert_eq!(c.counters().unknown_ids, 0);
    assert_eq!(c.counters().sensor_out_of_range, 0);
    // Fz = −3 000.0 N → −30000 = 0x8AD0: inside the DBC's encoding, outside the load cell's
    // physical range (±2 500 N): not stored, counted, and the load cell invalid.
    let crushing = [0xE8, 0x03, 0, 0, 0xD0, 0x8A, 8, 0];
    c.bus_mut()
        .inject(CanFrame::new_standard(272, &crushing).unwrap());
    c.bus_mut()
        .inject(CanFrame::new_standard(273, &moment).unwrap());
    let raw = *c.sense(2, 0, 0);
    assert_eq!(raw.valid & sensor_valid::LOAD_CELL, 0);
    assert_eq!(raw.load_cell[2], 0.0);
    assert_eq!(c.counters().sensor_out_of_range, 1);
}

proptest::proptest! {
    /// Any frame soup on the bus: the cycle never panics, every frame is accounted for
    /// (a reply, a sensor frame, or counted as error / unknown / malformed), and what is
    /// sent stays within the limits.
    #[test]
    fn any_frames_are_counted_never_fatal(
        frames in proptest::collection::vec(
            (0u32..=0x7FF, proptest::collection::vec(proptest::prelude::any::<u8>(), 0..=8), proptest::prelude::any::<bool>()),
            0..30,
        ),
    ) {
        let mut c = cycle_with(fake(), None);
        c.sense(0, 0, 0);
        c.act(0, None);
        let before = c.counters();
        let n = frames.len() as u64;
        for (id, data, error) in &frames {
            let f = CanFrame::from_parts(*id, false, false, *error, false, data).unwrap();
            c.bus_mut().inject(f);
        }
        let o = run_cycle(&mut c, 1, [1e9, -1e9]);
        let a = c.counters();
        let counted = (a.error_frames - before.error_frames)
            + (a.unknown_ids - before.unknown_ids)
            + (a.malformed - before.malformed);
        // Injected frames that are valid MIT replies by PROTOCOLS.md: data frame on the
        // reply id, 6 or 8 bytes, byte 0 a configured motor id. Every other one is counted.
        let replies = frames
            .iter()
            .filter(|(id, d, e)| {
                !*e && *id == REPLY_ID && (d.len() == 6 || d.len() == 8) && (d[0] == 1 || d[0] == 2)
            })
            .count() as u64;
        proptest::prop_assert_eq!(a.received - before.received, n + 2);
        proptest::prop_assert_eq!(counted + replies, n);
        proptest::prop_assert!(o.torque[0].abs() <= 50.0 && o.torque[1].abs() <= 30.0);
    }
}

/// `sensors/raw` k says what the drives got during [t_k−1, t_k): the command of k−1 after
/// the authority's torque limit, an earlier command held (its seq), or the safe torque.
#[test]
fn the_next_reading_reports_what_the_drives_were_sent() {
    let mut c = cycle_with(fake(), None);
    // Before any command and while re-arming: safe (damping on the believed velocities).
    let raw = *c.sense(0, 0, 0);
    assert_eq!(raw.applied.source(), Some(ActuationSource::Safe));
    let mut k = 0;
    while c.authority().mode() != stance_can_io::safety::Mode::Armed {
        c.sense(k, 0, 0);
        c.act(k, Some(&cmd(k, [10.0, 6.0])));
        k += 1;
    }
    // On time, over the knee's 50 N·m limit: the clamped torque of command k−1.
    c.sense(k, 0, 0);
    c.act(k, Some(&cmd(k, [80.0, 6.0])));
    let raw = *c.sense(k + 1, 0, 0);
    assert_eq!(raw.applied.source(), Some(ActuationSource::Command));
    assert_eq!(raw.applied.command_seq, k);
    assert_eq!(raw.applied.torque, [50.0, 6.0]);
    // Late: command k held (hold_cycles = 2), then safe.
    c.act(k + 1, None);
    let raw = *c.sense(k + 2, 0, 0);
    assert_eq!(raw.applied.source(), Some(ActuationSource::Held));
    assert_eq!(raw.applied.command_seq, k);
    assert_eq!(raw.applied.torque, [50.0, 6.0]);
    c.act(k + 2, None);
    c.sense(k + 3, 0, 0);
    let out = c.act(k + 3, None);
    assert_eq!(out.applied, Applied::Safe);
    let raw = *c.sense(k + 4, 0, 0);
    assert_eq!(raw.applied.source(), Some(ActuationSource::Safe));
    assert_eq!(raw.applied.torque, out.torque);
}
