//! One time base for a run's recordings: a simulated CAN walk (config/sim-can.toml) with the
//! candump frame log on and the logger recording the bus. The MCAP's first message is a date
//! within a minute of now, and every line of the candump log has a twin in the MCAP's
//! `can/<bus>` channel — the same frame at the same microsecond.

use std::collections::HashMap;
use std::process::Command;

use stance_msgs::CanFrame;
use stance_record::Recording;
use stance_tests::{bin, scratch_dir};

/// The shipped sim-can.toml with absolute paths, no `[record]` logger, and a logger of its
/// own that records the bus.
fn config(dir: &std::path::Path, mcap: &std::path::Path) -> std::path::PathBuf {
    let text = stance_tests::shipped_config("sim-can.toml");
    // The logger first, as `[record]` puts it, so that it hears the bus from the start.
    let logger = format!(
        "[[process]]\nname = \"bus-logger\"\nrole = \"logger\"\nbinary = \"stance-logger\"\nargs = [\"--out\", {:?}, \"--can-bus\", \"leg0\"]\n\n[[process]]",
        mcap.display().to_string()
    );
    let text = text.replacen("[[process]]", &logger, 1);
    let path = dir.join("sim-can.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// (µs since 1970, id, payload) of a candump line `(s.us) if ID#DATA` (or `ID##FDATA`).
fn candump_line(line: &str) -> (u64, u32, Vec<u8>) {
    let mut parts = line.split_whitespace();
    let t = parts.next().unwrap().trim_matches(|c| c == '(' || c == ')');
    let (s, us) = t.split_once('.').unwrap();
    let t_us = s.parse::<u64>().unwrap() * 1_000_000 + us.parse::<u64>().unwrap();
    let _interface = parts.next().unwrap();
    let (id, data) = parts.next().unwrap().split_once('#').unwrap();
    // CAN FD: `ID##<flags nibble><data>`.
    let data = data.strip_prefix('#').map_or(data, |d| &d[1..]);
    let data = (0..data.len() / 2)
        .map(|i| u8::from_str_radix(&data[2 * i..2 * i + 2], 16).unwrap())
        .collect();
    (t_us, u32::from_str_radix(id, 16).unwrap(), data)
}

#[test]
fn the_mcap_is_on_the_wall_clock_and_its_candump_twin_lines_up_to_the_microsecond() {
    let _machine = stance_tests::machine::shared();
    let dir = scratch_dir("time-base");
    let mcap = dir.join("walk.mcap");
    let candump = dir.join("walk.candump");
    let cfg = config(&dir, &mcap);
    let out = Command::new(bin("stance"))
        .args(["run", cfg.to_str().unwrap()])
        .args(["--set", "record.enabled=false"])
        .args(["--set", "sim.clock=lockstep"])
        .args(["--set", "sim.stop_after_s=2"])
        .args([
            "--set",
            &format!("can.log={:?}", candump.display().to_string()),
        ])
        .output()
        .expect("run stance");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{}\n{stderr}", out.status);
    let rec =
        Recording::read(std::io::BufReader::new(std::fs::File::open(&mcap).unwrap())).unwrap();
    assert!(rec.complete, "{:?}", rec.stopped_by);
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64;
    let first = rec
        .messages
        .values()
        .flatten()
        .map(|m| m.log_time)
        .min()
        .expect("messages");
    assert!(
        now.abs_diff(first) < 60_000_000_000,
        "first message at {first} ns, now {now}"
    );
    // Every frame of the MCAP by (µs, id, payload).
    let frames = rec.samples_on::<CanFrame>("can/leg0").unwrap();
    assert!(frames.len() > 1000, "{} frames recorded", frames.len());
    let mut mcap_frames: HashMap<(u64, u32, Vec<u8>), usize> = HashMap::new();
    for f in &frames {
        let len = f.sample.len as usize;
        *mcap_frames
            .entry((
                f.log_time / 1000,
                f.sample.id,
                f.sample.data[..len].to_vec(),
            ))
            .or_default() += 1;
    }
    let text = std::fs::read_to_string(&candump).unwrap();
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    assert!(lines.len() > 1000, "{} candump lines", lines.len());
    let missing: Vec<&&str> = lines
        .iter()
        .filter(|l| !mcap_frames.contains_key(&candump_line(l)))
        .collect();
    assert!(
        missing.is_empty(),
        "{} of {} candump lines have no twin in the MCAP at the same microsecond, e.g. {:?}",
        missing.len(),
        lines.len(),
        missing.iter().take(3).collect::<Vec<_>>()
    );
}
