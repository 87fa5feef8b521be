//! stance's candump parser against an independent reader: python-can's
//! `CanutilsLogReader` (scripts/candump_fixture.py, output committed under
//! tests/fixtures/candump/). For the log can-io wrote (`stance_written.candump`) and for a
//! log python-can's `CanutilsLogWriter` wrote (`python_written.candump`), every line parses
//! to the frame python-can reads from it: time stamp (µs), id, format, remote / FD / error,
//! length, data bytes, interface and direction.

use serde_json::Value;
use stance_canbus::candump::{Direction, LogLine, parse_line};

fn fixture(name: &str) -> String {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/fixtures/candump")
        .join(name);
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn json(name: &str) -> Vec<Value> {
    serde_json::from_str::<Value>(&fixture(name))
        .unwrap()
        .as_array()
        .unwrap()
        .clone()
}

fn hex(d: &[u8]) -> String {
    d.iter().map(|b| format!("{b:02X}")).collect()
}

/// `CAN_ERR_BUSERROR`: the one error class python-can recognises as an error frame.
const CAN_ERR_BUSERROR: u32 = 0x80;

fn agree(n: usize, l: &LogLine<'_>, j: &Value) {
    let at = format!("line {n}: {j}");
    let b = |k: &str| j[k].as_bool().unwrap();
    assert_eq!(j["timestamp_us"].as_u64().unwrap(), l.t_ns / 1000, "{at}");
    assert_eq!(l.t_ns % 1000, 0, "{at}");
    // python-can keeps no channel for the error frames it recognises.
    if !(j["is_error_frame"] == true && j["channel"].is_null()) {
        assert_eq!(j["channel"].as_str().unwrap(), l.interface, "{at}");
    }
    let rx = !matches!(l.direction, Some(Direction::Tx));
    assert_eq!(b("is_rx"), rx, "{at}");
    let f = &l.frame;
    if f.is_error() {
        if f.id() & CAN_ERR_BUSERROR != 0 {
            assert!(b("is_error_frame"), "{at}");
        } else {
            // python-can reads other error classes as an extended data frame whose id is the
            // class (CAN_ERR_FLAG masked off): same id, same bytes.
            assert!(!b("is_error_frame") && b("is_extended_id"), "{at}");
            assert_eq!(
                j["arbitration_id"].as_u64().unwrap(),
                u64::from(f.id()),
                "{at}"
            );
            assert_eq!(j["data"].as_str().unwrap(), hex(f.data()), "{at}");
        }
        return;
    }
    assert!(!b("is_error_frame"), "{at}");
    assert_eq!(
        j["arbitration_id"].as_u64().unwrap(),
        u64::from(f.id()),
        "{at}"
    );
    assert_eq!(b("is_extended_id"), f.is_extended(), "{at}");
    assert_eq!(b("is_remote_frame"), f.is_remote(), "{at}");
    assert_eq!(b("is_fd"), f.is_fd(), "{at}");
    assert_eq!(j["dlc"].as_u64().unwrap(), f.len() as u64, "{at}");
    if !f.is_remote() {
        assert_eq!(j["data"].as_str().unwrap(), hex(f.data()), "{at}");
    }
}

fn check(log: &str, reading: &str) -> usize {
    let text = fixture(log);
    let lines: Vec<(usize, &str)> = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .collect();
    let js = json(reading);
    assert_eq!(lines.len(), js.len(), "{log}: lines vs python-can messages");
    for ((i, l), j) in lines.iter().zip(&js) {
        let p = parse_line(l).unwrap_or_else(|e| panic!("{log}:{}: {e}: {l}", i + 1));
        agree(i + 1, &p, j);
    }
    lines.len()
}

#[test]
fn the_log_can_io_wrote_reads_the_same_in_python_can() {
    let n = check("stance_written.candump", "stance_written.python-can.json");
    assert!(n > 50, "{n} lines");
    // The kinds python-can saw: FD, remote, extended, both error-frame readings.
    let js = json("stance_written.python-can.json");
    let any = |k: &str| js.iter().any(|j| j[k].as_bool() == Some(true));
    assert!(any("is_fd") && any("is_remote_frame") && any("is_error_frame"));
    assert!(
        js.iter()
            .any(|j| j["is_extended_id"] == true && j["arbitration_id"] == 0x40),
        "the bus-off error frame"
    );
}

#[test]
fn a_log_python_can_wrote_parses_to_python_cans_own_reading() {
    check("python_written.candump", "python_written.python-can.json");
    // And that reading is the frame list the script wrote, but for the one thing the
    // format drops: a remote frame's requested length (python-can writes `R` alone), and an
    // error frame's details (python-can writes `20000080#`).
    let written = json("python_written.frames.json");
    let read = json("python_written.python-can.json");
    assert_eq!(written.len(), read.len());
    for (w, r) in written.iter().zip(&read) {
        assert_eq!(w["is_error_frame"], r["is_error_frame"]);
        if w["is_error_frame"] == true {
            // An error frame keeps no id format or channel through python-can.
            continue;
        }
        for k in [
            "arbitration_id",
            "is_extended_id",
            "is_fd",
            "is_error_frame",
            "data",
        ] {
            assert_eq!(w[k], r[k], "{k}: {w} vs {r}");
        }
        if w["is_remote_frame"] == false {
            assert_eq!(w["dlc"], r["dlc"]);
        }
        assert_eq!(w["timestamp_us"], r["timestamp_us"]);
    }
}
