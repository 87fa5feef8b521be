//! This crate's reader against an independent one: `scripts/mcap_fixture.py` read
//! `tests/fixtures/small.mcap` (written by `examples/write_fixture.rs`) with the `mcap` PyPI
//! package, validated every message with Python's `jsonschema`, and wrote
//! `tests/fixtures/small.summary.json`. The Rust reader must see the same file.

use std::path::Path;

use serde_json::{Value, json};
use stance_msgs::{CanFrame, Health, SensorsRaw};
use stance_record::{AnySample, Recording};

fn fixture(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

#[test]
fn the_rust_reader_sees_what_the_python_mcap_package_saw() {
    let file = std::fs::File::open(fixture("small.mcap")).unwrap();
    let rec = Recording::read(std::io::BufReader::new(file)).unwrap();
    let py: Value =
        serde_json::from_str(&std::fs::read_to_string(fixture("small.summary.json")).unwrap())
            .unwrap();
    assert!(rec.complete);

    let channels = py["channels"].as_object().unwrap();
    let topics: Vec<&str> = rec.topics().collect();
    let py_topics: Vec<&str> = channels.keys().map(String::as_str).collect();
    assert_eq!(topics, py_topics);
    let mut total = 0;
    for (topic, c) in channels {
        let ch = &rec.channels[topic];
        assert_eq!(json!(ch.schema_name), c["schema_name"], "{topic}");
        assert_eq!(json!(ch.schema_encoding), c["schema_encoding"], "{topic}");
        assert_eq!(json!(ch.message_encoding), c["message_encoding"], "{topic}");
        let msgs = rec.raw(topic);
        total += msgs.len();
        assert_eq!(json!(msgs.len()), c["count"], "{topic}");
        assert_eq!(json!(msgs.first().unwrap().log_time), c["first_log_time"]);
        assert_eq!(json!(msgs.last().unwrap().log_time), c["last_log_time"]);
        assert_eq!(
            json!(msgs.first().unwrap().publish_time),
            c["first_publish_time"]
        );
        let seqs: Vec<u64> = msgs
            .iter()
            .map(|m| m.decode_any().unwrap())
            .map(|s: AnySample| s.header().seq)
            .collect();
        assert_eq!(json!(seqs), c["seqs"], "{topic}");
    }
    assert_eq!(json!(total), py["message_count"]);

    let v = &py["values"];
    let raw = rec.samples::<SensorsRaw>().unwrap();
    assert_eq!(
        json!(raw[3].sample.joints[0].position),
        v["sensors_raw_3_knee_position"]
    );
    assert_eq!(
        json!(raw[5].sample.joints[1].velocity),
        v["sensors_raw_5_ankle_velocity"]
    );
    assert_eq!(v["sensors_raw_7_load_cell_fz"], Value::Null);
    assert!(raw[7].sample.load_cell[2].is_nan());
    assert_eq!(json!(raw[0].sample.valid), v["sensors_raw_0_valid"]);
    let can = rec.can_frames("can0").unwrap();
    assert_eq!(json!(can[2].sample.data[..4]), v["can0_2_data_first4"]);
    assert_eq!(json!(can[2].sample.data[63]), v["can0_2_data_last"]);
    assert_eq!(json!(can[0].sample.id), v["can0_0_id"]);
    let _: &CanFrame = &can[0].sample;
    let health = rec.samples::<Health>().unwrap();
    assert_eq!(json!(health[0].sample.pid), v["health_pid"]);

    let py_meta = py["metadata"].as_object().unwrap();
    assert_eq!(rec.metadata.len(), py_meta.len());
    for (name, entries) in &rec.metadata {
        assert_eq!(json!(entries), py_meta[name], "{name}");
    }
    let py_att = py["attachments"].as_array().unwrap();
    assert_eq!(rec.attachments.len(), py_att.len());
    for (a, p) in rec.attachments.iter().zip(py_att) {
        assert_eq!(json!(a.name), p["name"]);
        assert_eq!(json!(a.media_type), p["media_type"]);
        assert_eq!(json!(a.data.len()), p["size"]);
    }
}
