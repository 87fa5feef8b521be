//! From a validated configuration to the cycle's parts, and the names config accepts are
//! the names the cycle understands.

use std::path::Path;

use stance_can::mit::AkModel;
use stance_can_io::safety::SafeMode;
use stance_can_io::sensors::SensorField;
use stance_config::{BinarySearch, load_str};

const FILE: &str = r#"
[loop]
period_us = 1000
hold_cycles = 5
rearm_cycles = 7

[[process]]
name = "io"
role = "can-io"
binary = "/bin/sh"

[can]
backend = "virtual"
bus = "leg0"
safe_mode = "damping"
safe_damping = [2.0, 1.0]

[can.knee]
protocol = "mit"
node_id = 1
model = "AK10-9"
direction = -1
torque_limit = 40.0
range = [-0.1, 2.0]

[can.ankle]
protocol = "mit"
node_id = 2
model = "AK80-9"
gear_ratio = 2.0
torque_limit = 30.0
range = [-0.5, 0.4]

[can.sensors]
dbc = "sensors.dbc"
[[can.sensors.signal]]
message = "LoadCell_Force"
signal = "Fz"
field = "load_cell.fz"
"#;

#[test]
fn config_to_parts() {
    let cfg = load_str(
        Path::new("/x/run.toml"),
        FILE,
        &BinarySearch { dirs: vec![] },
    )
    .unwrap();
    let can = cfg.can.unwrap();
    let dbc = include_str!("../../../../config/can/sensors.dbc");
    let p = stance_can_io::setup::build(&can, &cfg.loop_, Some(dbc)).unwrap();
    let mit = p.drives.map(|d| *d.as_mit().unwrap());
    assert_eq!(mit[0].codec.motor_id(), 1);
    assert_eq!(mit[0].codec.ranges().torque.max(), 65.0);
    assert_eq!(mit[1].codec.ranges().torque.max(), 18.0);
    assert_eq!((mit[0].map.direction, mit[1].map.gear_ratio), (-1.0, 2.0));
    assert_eq!((p.safety.hold_cycles, p.safety.rearm_cycles), (5, 7));
    assert_eq!(p.safety.safe_mode, SafeMode::Damping([2.0, 1.0]));
    assert_eq!(
        (
            p.safety.joints[1].torque_limit,
            p.safety.joints[1].position_max
        ),
        (30.0, 0.4)
    );
    assert!(p.sensors.is_some());
    // A signal the DBC does not have is a set-up error naming it.
    let bad = FILE.replace("signal = \"Fz\"", "signal = \"Fw\"");
    let cfg = load_str(
        Path::new("/x/run.toml"),
        &bad,
        &BinarySearch { dirs: vec![] },
    )
    .unwrap();
    let e =
        stance_can_io::setup::build(cfg.can.as_ref().unwrap(), &cfg.loop_, Some(dbc)).unwrap_err();
    assert!(e.to_string().contains("Fw"), "{e}");
    // A CiA 402 ankle becomes a CiA 402 drive with its node id, mapping and encoder
    // resolution; the rated torque is read from the drive at start-up.
    let cia = FILE.replace(
        "protocol = \"mit\"\nnode_id = 2\nmodel = \"AK80-9\"",
        "protocol = \"cia402\"\nnode_id = 2\ncounts_per_rev = 4096",
    );
    let cfg = load_str(
        Path::new("/x/run.toml"),
        &cia,
        &BinarySearch { dirs: vec![] },
    )
    .unwrap();
    let parts =
        stance_can_io::setup::build(cfg.can.as_ref().unwrap(), &cfg.loop_, Some(dbc)).unwrap();
    let a = parts.drives[1].as_cia402().expect("a CiA 402 ankle");
    assert_eq!((a.node.get(), a.counts_per_rev, a.torque), (2, 4096, None));
    assert_eq!(
        parts.drives[1].map(),
        &cfg.can
            .as_ref()
            .map(|c| {
                let j = &c.joints[1];
                stance_can::joint::JointMap {
                    gear_ratio: j.gear_ratio,
                    direction: j.direction,
                    zero_offset: j.zero_offset,
                }
            })
            .unwrap()
    );
    assert!(parts.drives[0].as_mit().is_some());
}

#[test]
fn config_names_are_the_cycle_names() {
    for f in stance_config::can::SENSOR_FIELDS {
        assert!(SensorField::from_name(f).is_some(), "{f}");
    }
    assert_eq!(SensorField::from_name("insole.cell8"), None);
    assert_eq!(SensorField::from_name("imu.gw"), None);
    // Every model config accepts is one shared/can knows.
    for m in AkModel::ALL {
        let text = FILE
            .replace("model = \"AK10-9\"", &format!("model = \"{}\"", m.name()))
            .replace("torque_limit = 40.0", "torque_limit = 5.0");
        let cfg = load_str(
            Path::new("/x/run.toml"),
            &text,
            &BinarySearch { dirs: vec![] },
        )
        .unwrap();
        assert_eq!(cfg.can.unwrap().joints[0].model.as_deref(), Some(m.name()));
    }
}

#[test]
fn the_cia402_hardware_example_builds_two_cia402_drives() {
    let text = stance_testkit::with_stand_in_binaries(
        include_str!("../../../../config/hardware-cia402.toml"),
        "/bin/true",
    );
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/hardware-cia402.toml");
    let cfg =
        load_str(&path, &text, &BinarySearch { dirs: vec![] }).unwrap_or_else(|e| panic!("{e}"));
    let dbc = include_str!("../../../../config/can/sensors.dbc");
    let p = stance_can_io::setup::build(cfg.can.as_ref().unwrap(), &cfg.loop_, Some(dbc)).unwrap();
    let [k, a] = p.drives.map(|d| *d.as_cia402().expect("CiA 402"));
    assert_eq!((k.node.get(), a.node.get()), (1, 2));
    assert_eq!(
        (k.counts_per_rev, k.map.direction, a.map.direction),
        (16384, -1.0, 1.0)
    );
    assert_eq!(p.safety.joints[1].torque_limit, 120.0);
}
