//! Repairing a file whose writer was killed: every MCAP reader must then open it.
//!
//! The independent reference is the Python `mcap` package's standard reader (`make_reader`,
//! which seeks to the footer first): `scripts/mcap_fixture.py` read
//! `tests/fixtures/killed-recovered.mcap` into `killed-recovered.summary.json`, and failed
//! on `killed.mcap` itself ("record has length 18446744073709551615": the open chunk's
//! placeholder). The repair of `killed.mcap` here must give that file byte for byte, so the
//! Python reader's verdict holds for the current code. Beyond the fixture, the mcap crate's
//! indexed reader (summary, chunk indexes) reads repaired copies of a file cut anywhere.

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::Path;

use serde_json::{Value, json};
use stance_msgs::{Header, Role, SensorsRaw, topic};
use stance_record::{
    Codec, RECOVERY_RECORD, RecordWriter, Recording, WriterOptions, is_finished, recover,
};

use crate::common;
use common::Shared;

fn fixture(name: &str) -> Vec<u8> {
    std::fs::read(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/fixtures")
            .join(name),
    )
    .unwrap()
}

/// As `examples/write_fixture.rs` has them.
const FIXTURE_OPTIONS: WriterOptions = WriterOptions {
    chunk_bytes: 4096,
    compression: Codec::Zstd,
};

fn fixture_note() -> BTreeMap<String, String> {
    BTreeMap::from([(
        "cause".to_owned(),
        "fixture: writer stopped mid-chunk".to_owned(),
    )])
}

#[test]
fn the_repaired_fixture_is_the_file_the_python_standard_reader_opened() {
    let killed = fixture("killed.mcap");
    assert!(!is_finished(Cursor::new(&killed)).unwrap());
    assert!(is_finished(Cursor::new(fixture("small.mcap"))).unwrap());
    let mut out = Cursor::new(Vec::new());
    let kept = recover(
        Cursor::new(&killed),
        &mut out,
        FIXTURE_OPTIONS,
        &fixture_note(),
    )
    .unwrap();
    let repaired = out.into_inner();
    assert!(is_finished(Cursor::new(&repaired)).unwrap());
    assert!(
        repaired == fixture("killed-recovered.mcap"),
        "the repair no longer gives the file the Python reader checked: rerun \
         `cargo run -p stance-record --example write_fixture` and scripts/mcap_fixture.py \
         on killed-recovered.mcap (see examples/write_fixture.rs)"
    );

    // What the Python reader saw: the whole fixture (small.mcap's 44 messages) plus the 8
    // samples of the chunk that closed on its own before the writer stopped; nothing of
    // the 2 left in the open chunk.
    let py: Value = serde_json::from_slice(&fixture("killed-recovered.summary.json")).unwrap();
    let small: Value = serde_json::from_slice(&fixture("small.summary.json")).unwrap();
    assert_eq!(py["message_count"], json!(52));
    assert_eq!(py["message_count"], json!(kept.messages));
    let seqs = &py["channels"]["sensors/raw"]["seqs"];
    assert_eq!(*seqs, json!((0..28).collect::<Vec<u64>>()));
    for topic in ["sim/truth", "can/can0", "health"] {
        assert_eq!(py["channels"][topic], small["channels"][topic], "{topic}");
    }
    assert_eq!(py["attachments"], small["attachments"]);
    assert_eq!(py["values"], small["values"]);
    let recovery = &py["metadata"][RECOVERY_RECORD];
    assert_eq!(recovery["ended_early"], "true");
    assert_eq!(recovery["cause"], "fixture: writer stopped mid-chunk");
    let last = py["channels"]["sensors/raw"]["last_log_time"]
        .as_u64()
        .unwrap();
    assert_eq!(recovery["last_log_time_ns"], json!(last.to_string()));
    assert_eq!(kept.last_log_time, Some(last));
    assert!(kept.stopped_by.is_some());
}

fn sample(k: u64) -> SensorsRaw {
    let mut s = SensorsRaw {
        header: Header::new(k, 1_000 + k * 1_000_000, Role::SimPlant),
        ..SensorsRaw::default()
    };
    s.header.publish_ns = s.header.origin_ns + 5_000;
    s.joints[0].position = k as f64 * 1e-3;
    s
}

/// Messages through the summary's chunk indexes, as a seeking reader takes them.
fn indexed_positions(file: &[u8]) -> Vec<f64> {
    let summary = mcap::Summary::read(file)
        .expect("the summary section reads")
        .expect("the file has a summary");
    let mut positions = Vec::new();
    for index in &summary.chunk_indexes {
        for m in summary.stream_chunk(file, index).unwrap() {
            let m = m.unwrap();
            assert_eq!(m.channel.topic, topic::SENSORS_RAW);
            let s: SensorsRaw = stance_record::decode(&m.data).unwrap();
            positions.push(s.joints[0].position);
        }
    }
    positions
}

#[test]
fn a_file_cut_anywhere_repairs_into_one_the_indexed_reader_opens() {
    let out = Shared::default();
    let mut w = RecordWriter::new(
        out.clone(),
        WriterOptions {
            compression: Codec::Lz4,
            chunk_bytes: 8 * 1024,
        },
    )
    .unwrap();
    w.metadata("run", BTreeMap::from([("id".into(), "cut".into())]))
        .unwrap();
    for k in 0..400u64 {
        w.write(topic::SENSORS_RAW, &sample(k)).unwrap();
    }
    let on_disk = out.bytes();
    std::mem::forget(w); // killed: no summary, no footer

    for cut in (0..=on_disk.len()).step_by(211) {
        let damaged = &on_disk[..cut];
        assert!(!is_finished(Cursor::new(damaged)).unwrap(), "cut at {cut}");
        let linear = Recording::read(Cursor::new(damaged)).unwrap();
        let expected: Vec<f64> = linear
            .samples::<SensorsRaw>()
            .unwrap()
            .iter()
            .map(|s| s.sample.joints[0].position)
            .collect();
        let mut repaired = Cursor::new(Vec::new());
        let kept = recover(
            Cursor::new(damaged),
            &mut repaired,
            WriterOptions::default(),
            &BTreeMap::new(),
        )
        .unwrap_or_else(|e| panic!("cut at {cut}: {e}"));
        let repaired = repaired.into_inner();
        assert!(is_finished(Cursor::new(&repaired)).unwrap(), "cut at {cut}");
        // Every sample up to the last complete chunk, in order, and nothing else.
        let positions = indexed_positions(&repaired);
        assert_eq!(positions, expected, "cut at {cut}");
        let k = positions.len() as u64;
        assert_eq!(kept.messages, k);
        assert!(
            positions
                .iter()
                .zip(0..)
                .all(|(&p, k)| p == sample(k).joints[0].position)
        );
        assert_eq!(
            kept.last_log_time,
            k.checked_sub(1).map(|k| sample(k).header.publish_ns)
        );
        let again = Recording::read(Cursor::new(&repaired)).unwrap();
        assert!(again.complete, "cut at {cut}");
        let record = again.metadata(RECOVERY_RECORD).expect("a recovery record");
        assert_eq!(record["ended_early"], "true");
        assert_eq!(record["messages_kept"], k.to_string());
        if cut > 200 {
            assert_eq!(again.metadata("run").unwrap()["id"], "cut", "cut at {cut}");
        }
    }
}
