//! `[can.watchdog]`: the drives' own time-out on can-io. Defaults when absent; every bad
//! value refused naming the field and what is allowed; can-io's heartbeat node id may not be
//! a CiA 402 drive's.

use std::path::Path;

use stance_config::{BinarySearch, ConfigError, DriveTimeoutReaction, DriveWatchdog, load_str};

const BASE: &str = r#"
[loop]
period_us = 1000

[[process]]
name = "io"
role = "can-io"
binary = "/bin/sh"

[can]
backend = "virtual"
bus = "leg0"
safe_mode = "zero-torque"

[can.knee]
protocol = "cia402"
node_id = 1
counts_per_rev = 16384
torque_limit = 40.0
range = [-0.1, 2.0]

[can.ankle]
PROTO
torque_limit = 15.0
range = [-0.5, 0.4]
WATCHDOG"#;

fn with(ankle: &str, watchdog: &str) -> Result<DriveWatchdog, ConfigError> {
    let drive = match ankle {
        "mit" => "protocol = \"mit\"\nnode_id = 2\nmodel = \"AK80-9\"",
        _ => "protocol = \"cia402\"\nnode_id = 2\ncounts_per_rev = 16384",
    };
    let text = BASE.replace("PROTO", drive).replace("WATCHDOG", watchdog);
    load_str(
        Path::new("cfg/run.toml"),
        &text,
        &BinarySearch { dirs: vec![] },
    )
    .map(|c| c.can.unwrap().watchdog)
}

fn refused(ankle: &str, watchdog: &str, field: &str, says: &str) {
    let e = with(ankle, watchdog).unwrap_err().to_string();
    assert!(
        e.contains("cfg/run.toml") && e.contains(field) && e.contains(says),
        "{e}"
    );
}

#[test]
fn absent_it_is_20_ms_of_commands_50_ms_of_heartbeats_then_fault() {
    let w = with("cia402", "").unwrap();
    assert_eq!(w, DriveWatchdog::default());
    assert_eq!(
        (
            w.rpdo_timeout_ms,
            w.heartbeat_ms,
            w.heartbeat_timeout_ms,
            w.host_node_id
        ),
        (20, 10, 50, 127)
    );
    assert_eq!(w.on_timeout, DriveTimeoutReaction::Fault);
}

#[test]
fn every_field_is_read() {
    let w = with(
        "cia402",
        "\n[can.watchdog]\nrpdo_timeout_ms = 5\nheartbeat_ms = 2\nheartbeat_timeout_ms = 8\nhost_node_id = 100\non_timeout = \"quick-stop\"\n",
    )
    .unwrap();
    assert_eq!(
        (
            w.rpdo_timeout_ms,
            w.heartbeat_ms,
            w.heartbeat_timeout_ms,
            w.host_node_id
        ),
        (5, 2, 8, 100)
    );
    assert_eq!(w.on_timeout, DriveTimeoutReaction::QuickStop);
}

#[test]
fn bad_values_are_refused_naming_the_field() {
    let t = |body: &str| format!("\n[can.watchdog]\n{body}\n");
    refused(
        "cia402",
        &t("rpdo_timeout_ms = 0"),
        "can.watchdog.rpdo_timeout_ms",
        "allowed 1..=1000",
    );
    refused(
        "cia402",
        &t("heartbeat_ms = 10\nheartbeat_timeout_ms = 15"),
        "can.watchdog.heartbeat_timeout_ms",
        "at least two of can-io's heartbeats",
    );
    refused(
        "cia402",
        &t("host_node_id = 2"),
        "can.watchdog.host_node_id",
        "is a CiA 402 drive's node id",
    );
    refused(
        "cia402",
        &t("on_timeout = \"hold\""),
        "can.watchdog.on_timeout",
        "fault | disable-voltage | quick-stop",
    );
    refused(
        "cia402",
        &t("rpdo_timeout = 20"),
        "rpdo_timeout",
        "unknown field",
    );
}

#[test]
fn only_a_cia402_drive_can_clash_with_the_heartbeat_node_id() {
    // The MIT ankle's id 2 is a motor id, not a CANopen node: no clash.
    assert!(with("mit", "\n[can.watchdog]\nhost_node_id = 2\n").is_ok());
    refused(
        "mit",
        "\n[can.watchdog]\nhost_node_id = 1\n",
        "can.watchdog.host_node_id",
        "is a CiA 402 drive's node id",
    );
}
