//! The CiA 402 side of can-io against a scripted CANopen node set whose frames are packed by
//! hand from the CiA 301 / CiA 402 layouts (PROTOCOLS.md): start-up frames and an SDO
//! abort named by its meaning; TPDO decoding into joint coordinates, RPDO encoding through
//! the mapping, one SYNC per cycle; statusword fault / quick stop → safe mode, named;
//! heartbeats accepted, EMCY counted and reported.

use crate::common;

use common::canopen::{CanOpenBus, Node};
use stance_can::CanFrame;
use stance_can::canopen::NodeId;
use stance_can::cia402::TorqueScale;
use stance_can::joint::JointMap;
use stance_can_io::cycle::{CanCycle, CycleSettings};
use stance_can_io::drive::{Cia402Drive, Drive, bring_up};
use stance_can_io::safety::{JointLimits, Mode, SafeMode, SafetyAuthority, SafetyConfig};
use stance_msgs::{Command, CommandMode, Header, Role};

const R: u32 = 3;

/// Knee: node 1, identity; ankle: node 2, reversed, 2:1, offset 0.1 rad. 4096 increments
/// per revolution, rated torque `rated` (None: not read yet).
fn drives(rated: Option<u32>) -> [Drive; 2] {
    let d = |n: u8, map: JointMap| {
        Drive::Cia402(Cia402Drive {
            node: NodeId::new(n).unwrap(),
            map,
            counts_per_rev: 4096,
            torque: rated.map(|r| TorqueScale::new(r).unwrap()),
        })
    };
    [
        d(1, JointMap::IDENTITY),
        d(
            2,
            JointMap {
                gear_ratio: 2.0,
                direction: -1.0,
                zero_offset: 0.1,
            },
        ),
    ]
}

fn cycle(bus: CanOpenBus) -> CanCycle<CanOpenBus> {
    CanCycle::new(
        bus,
        drives(Some(2500)),
        CycleSettings {
            host_watch: None,
            reply_id: 0,
            lost_after: 2,
            plausibility: common::checks_for_scripted_drives(2),
        },
        None,
        SafetyAuthority::new(SafetyConfig {
            joints: [JointLimits {
                torque_limit: 5.0,
                position_min: -2.0,
                position_max: 2.0,
            }; 2],
            safe_mode: SafeMode::ZeroTorque,
            safe_torque_max: [1000.0; 2],
            hold_cycles: 1,
            rearm_cycles: R,
        }),
    )
}

fn step(c: &mut CanCycle<CanOpenBus>, k: u64, torque: [f64; 2]) -> stance_msgs::SensorsRaw {
    let raw = *c.sense(k, k * 1_000_000, k * 1_000_000 + 300_000);
    let cmd = Command {
        header: Header::new(k, 0, Role::Controller),
        torque,
        mode: CommandMode::Torque.to_raw(),
        ..Command::default()
    };
    c.act(k, Some(&cmd));
    raw
}

#[test]
fn start_up_sends_the_cia_301_frames_and_names_an_sdo_abort() {
    let mut bus = CanOpenBus::new(vec![Node::new(1), Node::new(2)]);
    // The drives refuse modes of operation 0x6060 with "value range exceeded"; the knee
    // is configured first.
    bus.abort = Some((0x6060, 0x0609_0030));
    let mut d = drives(None);
    let e = bring_up(&mut bus, &mut d, 0, None, 10_000_000).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains(
            "knee drive (CiA 402, node 0x01) refused SDO write of modes of operation 0x6060 = 10"
        ) && msg
            .contains("SDO abort 0x06090030 (invalid value for parameter (value range exceeded))"),
        "{msg}"
    );
    // The first frames: NMT pre-operational [0x80, 1] on id 0, the device type upload
    // [0x40, 0x00, 0x10, 0x00 …] on 0x601, then RPDO1 invalidated: 0x1400:01 = 0x80000201.
    let s: Vec<(u32, Vec<u8>)> = bus
        .sent
        .iter()
        .map(|f| (f.id(), f.data().to_vec()))
        .collect();
    assert_eq!(s[0], (0x000, vec![0x80, 0x01]));
    assert_eq!(s[1], (0x601, vec![0x40, 0x00, 0x10, 0x00, 0, 0, 0, 0]));
    assert_eq!(
        s[2],
        (0x601, vec![0x23, 0x00, 0x14, 0x01, 0x01, 0x02, 0x00, 0x80])
    );
    // Mapping entry 1 of RPDO1 = 0x60400010 (controlword, 16 bits).
    assert!(s.contains(&(0x601, vec![0x23, 0x00, 0x16, 0x01, 0x10, 0x00, 0x40, 0x60])));
    // TPDO2 entry 2 = 0x60770010 (torque actual), TPDO1 transmission type 1 (every SYNC).
    assert!(s.contains(&(0x601, vec![0x23, 0x01, 0x1A, 0x02, 0x10, 0x00, 0x77, 0x60])));
    assert!(s.contains(&(0x601, vec![0x2F, 0x00, 0x18, 0x02, 0x01, 0, 0, 0])));
    // The last: the refused 0x6060 = 10.
    assert_eq!(
        s.last().unwrap(),
        &(0x601, vec![0x2F, 0x60, 0x60, 0x00, 0x0A, 0, 0, 0])
    );

    // Without the abort the set comes up: rated torque 2500 mN·m read, NMT start
    // [0x01, n], and the cycle's first RPDO1 (enable operation 0x000F, 0 ‰) and a SYNC.
    let mut bus = CanOpenBus::new(vec![Node::new(1), Node::new(2)]);
    let mut d = drives(None);
    bring_up(&mut bus, &mut d, 0, None, 10_000_000).unwrap();
    assert_eq!(d[1].as_cia402().unwrap().torque.unwrap().rated_nm(), 2.5);
    let s: Vec<(u32, Vec<u8>)> = bus
        .sent
        .iter()
        .map(|f| (f.id(), f.data().to_vec()))
        .collect();
    assert!(s.contains(&(0x000, vec![0x01, 0x02])));
    let n = s.len();
    assert_eq!(
        &s[n - 3..],
        &[
            (0x201, vec![0x0F, 0x00, 0x00, 0x00]),
            (0x202, vec![0x0F, 0x00, 0x00, 0x00]),
            (0x080, vec![]),
        ]
    );
}

#[test]
fn tpdos_decode_through_the_mapping_and_rpdos_carry_per_mille() {
    let mut bus = CanOpenBus::new(vec![Node::new(1), Node::new(2)]);
    // Ankle: 1024 increments = π/2 rad at the drive → q = −(π/2)/2 + 0.1; 4096
    // increments/s = 2π rad/s → q̇ = −π; −200 ‰ of 2.5 N·m = −0.5 N·m → τ = 1 N·m.
    bus.nodes[1].position = 1024;
    bus.nodes[1].velocity = 4096;
    bus.nodes[1].torque = -200;
    let mut c = cycle(bus);
    // Cycle 0 has nothing yet (no SYNC sent): every cycle from 1 on has the TPDOs of the
    // SYNC before it.
    step(&mut c, 0, [0.0, 1.0]);
    let mut raw = Default::default();
    for k in 1..=R as u64 + 1 {
        raw = step(&mut c, k, [0.0, 1.0]);
    }
    let a = raw.joints[1];
    assert!(
        (a.position - (0.1 - std::f64::consts::FRAC_PI_4)).abs() < 1e-12,
        "{a:?}"
    );
    assert!((a.velocity + std::f64::consts::PI).abs() < 1e-12, "{a:?}");
    assert!((a.torque - 1.0).abs() < 1e-12, "{a:?}");
    assert_eq!(a.fault_bits, 0);
    assert_eq!(c.authority().mode(), Mode::Armed);
    // Armed: the ankle's 1 N·m → −0.5 N·m at the drive = −200 ‰ = 0xFF38, controlword
    // 0x000F; the knee's 0 N·m; then one SYNC, last.
    let s: Vec<(u32, Vec<u8>)> = c
        .bus_mut()
        .sent
        .iter()
        .map(|f| (f.id(), f.data().to_vec()))
        .collect();
    let n = s.len();
    assert_eq!(
        &s[n - 3..],
        &[
            (0x201, vec![0x0F, 0x00, 0x00, 0x00]),
            (0x202, vec![0x0F, 0x00, 0x38, 0xFF]),
            (0x080, vec![]),
        ]
    );
    assert_eq!(c.counters().missing_replies, 2, "only cycle 0 missed");

    // Heartbeats (operational, 0x05) are accepted, not unknown; an EMCY is counted and
    // named with its class.
    c.bus_mut()
        .inject(CanFrame::new_standard(0x701, &[0x05]).unwrap());
    c.bus_mut()
        .inject(CanFrame::new_standard(0x082, &[0x10, 0x43, 0x08, 0, 0, 0, 0, 0]).unwrap());
    step(&mut c, R as u64 + 2, [0.0, 1.0]);
    let n = c.counters();
    assert_eq!((n.heartbeats, n.emcy, n.unknown_ids), (1, 1, 0), "{n:?}");
    assert_eq!(
        c.authority().mode(),
        Mode::Armed,
        "an EMCY alone is no fault"
    );
    let report = c.drive_report().unwrap();
    assert!(
        report.contains("ankle drive (CiA 402, node 0x02) sent EMCY 0x4310 (temperature, error register 0x08), 1 since start"),
        "{report}"
    );
}

#[test]
fn a_statusword_out_of_operation_enabled_is_a_drive_fault() {
    // Real drives' fault words 0x0218 / 0x0238 (mask 0x4F → 0x08), quick stop active
    // 0x0217 (mask 0x6F → 0x07), switched on 0x0233, and a heartbeat saying
    // pre-operational (0x7F).
    for (sw, heartbeat, name) in [
        (0x0218, None, "(Fault)"),
        (0x0238, None, "(Fault)"),
        (0x0217, None, "(QuickStopActive)"),
        (0x0233, None, "(SwitchedOn)"),
        (0x0237, Some(0x7F), "heartbeat reports NMT PreOperational"),
    ] {
        let mut c = cycle(CanOpenBus::new(vec![Node::new(1), Node::new(2)]));
        for k in 0..=R as u64 + 1 {
            step(&mut c, k, [0.5, 0.5]);
        }
        assert_eq!(c.authority().mode(), Mode::Armed);
        c.bus_mut().nodes[1].statusword = sw;
        if let Some(h) = heartbeat {
            c.bus_mut()
                .inject(CanFrame::new_standard(0x702, &[h]).unwrap());
        }
        let k = R as u64 + 2;
        step(&mut c, k, [0.5, 0.5]);
        let raw = step(&mut c, k + 1, [0.5, 0.5]);
        assert_eq!(c.authority().mode(), Mode::Safe, "{sw:#06x}");
        let report = c.drive_report().unwrap();
        assert!(
            report.contains("ankle drive (CiA 402, node 0x02)") && report.contains(name),
            "{sw:#06x}: {report}"
        );
        assert!(!report.contains("knee"), "{report}");
        if heartbeat.is_none() {
            assert_eq!(raw.joints[1].fault_bits, u32::from(sw));
        }
        // Held disabled: controlword "disable voltage" 0x0000 with zero torque, even when
        // the statusword is back.
        c.bus_mut().nodes[1].statusword = 0x0237;
        for k in k + 2..k + 2 + R as u64 + 2 {
            step(&mut c, k, [0.5, 0.5]);
        }
        assert_eq!(c.authority().mode(), Mode::Safe);
        let last_rpdo = c
            .bus_mut()
            .sent
            .iter()
            .rev()
            .find(|f| f.id() == 0x202)
            .copied()
            .unwrap();
        assert_eq!(last_rpdo.data(), &[0, 0, 0, 0]);
    }
}
