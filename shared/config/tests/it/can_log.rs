//! `can.log` / `can.log_queue`: off unless asked for; a path template with `{run_id}`;
//! anything else with braces, an empty path or a directory is refused naming the field,
//! the line and what is allowed.

use std::path::{Path, PathBuf};

use stance_config::{BinarySearch, ConfigError, load_str};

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
LOG
[can.knee]
protocol = "mit"
node_id = 1
model = "AK10-9"
torque_limit = 40.0
range = [-0.1, 2.0]

[can.ankle]
protocol = "mit"
node_id = 2
model = "AK80-9"
torque_limit = 15.0
range = [-0.5, 0.4]
"#;

fn with(log: &str) -> Result<stance_config::RunConfig, ConfigError> {
    load_str(
        Path::new("cfg/run.toml"),
        &BASE.replace("LOG\n", log),
        &BinarySearch { dirs: vec![] },
    )
}

#[test]
fn the_frame_log_is_off_by_default() {
    assert_eq!(with("").unwrap().can.unwrap().log, None);
}

#[test]
fn a_log_path_takes_the_run_id_and_a_queue_size() {
    let c = with("log = \"runs/{run_id}.candump\"\n")
        .unwrap()
        .can
        .unwrap();
    let l = c.log.unwrap();
    assert_eq!(l.queue, stance_config::can::DEFAULT_LOG_QUEUE);
    assert_eq!(l.path_for("hw-3"), PathBuf::from("runs/hw-3.candump"));
    let c = with("log = \"/var/log/leg/{run_id}-{run_id}.log\"\nlog_queue = 64\n")
        .unwrap()
        .can
        .unwrap();
    let l = c.log.unwrap();
    assert_eq!(l.queue, 64);
    assert_eq!(l.path_for("a"), PathBuf::from("/var/log/leg/a-a.log"));
    // Without the placeholder every run writes the same file.
    let c = with("log = \"last.candump\"\n").unwrap().can.unwrap();
    assert_eq!(c.log.unwrap().path_for("x"), PathBuf::from("last.candump"));
}

#[test]
fn bad_log_settings_name_the_field_and_what_is_allowed() {
    for bad in [
        "log = \"\"\n",
        "log = \"runs/{runid}.candump\"\n",
        "log = \"runs/\"\n",
        "log = \"runs/{run_id\"\n",
    ] {
        let e = with(bad).unwrap_err();
        assert_eq!(e.field, "can.log", "{bad}: {e}");
        assert_eq!(e.line, Some(14), "{bad}: {e}");
        assert!(e.message.contains("{run_id}"), "{e}");
    }
    let e = with("log = \"x.candump\"\nlog_queue = 8\n").unwrap_err();
    assert_eq!(e.field, "can.log_queue", "{e}");
    assert!(e.message.contains("16..=1048576"), "{e}");
    let e = with("log_queue = 64\n").unwrap_err();
    assert_eq!(e.field, "can.log_queue", "{e}");
    assert!(e.message.contains("only used with a frame log"), "{e}");
}
