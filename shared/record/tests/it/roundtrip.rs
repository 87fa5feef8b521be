//! Writing then reading a recording: every sample comes back on its topic, in publish order,
//! with metadata and attachments; a file whose writer stopped without finishing (as after a
//! SIGKILL) reads up to its last closed chunk, every recovered message intact.

use std::collections::BTreeMap;
use std::io::Cursor;

use stance_msgs::{CanFrame, Command, Header, Health, Role, SensorsRaw, topic};
use stance_record::{AnySample, Codec, RecordWriter, Recording, WriterOptions, can_topic};

use crate::common;
use common::Shared;

fn sensors(k: u64) -> SensorsRaw {
    let mut s = SensorsRaw {
        header: Header::new(k, 1_000 + k * 1_000_000, Role::SimPlant),
        ..SensorsRaw::default()
    };
    s.header.publish_ns = s.header.origin_ns + 5_000;
    s.joints[0].position = k as f64 * 1e-3;
    s
}

fn command(k: u64) -> Command {
    let mut c = Command {
        header: Header::new(k, 1_000 + k * 1_000_000, Role::Controller),
        torque: [k as f64, -(k as f64)],
        ..Command::default()
    };
    c.header.publish_ns = c.header.origin_ns + 300_000;
    c
}

#[test]
fn a_finished_file_gives_back_every_sample_by_topic_in_publish_order() {
    for codec in [Codec::Zstd, Codec::Lz4, Codec::None] {
        let out = Shared::default();
        let mut w = RecordWriter::new(
            out.clone(),
            WriterOptions {
                compression: codec,
                chunk_bytes: 8 * 1024,
            },
        )
        .unwrap();
        w.add_channel::<Health>(topic::HEALTH).unwrap();
        for k in 0..500 {
            // Commands written before the sensors of the same cycle: file order is not
            // publish order across topics, only within one.
            w.write(topic::COMMAND, &command(k)).unwrap();
            w.write_any(topic::SENSORS_RAW, &AnySample::from(sensors(k)))
                .unwrap();
        }
        let mut f = CanFrame {
            id: 0x7ff,
            len: 3,
            ..CanFrame::default()
        };
        f.data[..3].copy_from_slice(&[1, 2, 3]);
        w.write(&can_topic("can1"), &f).unwrap();
        assert!(
            w.write(&can_topic("can1"), &command(0)).is_err(),
            "one type per topic"
        );
        w.metadata("drops", BTreeMap::from([("command".into(), "0".into())]))
            .unwrap();
        w.attach("config.toml", "application/toml", 7, b"[run]\n")
            .unwrap();
        assert_eq!(w.counts()[topic::COMMAND], 500);
        w.finish().unwrap();

        let rec = Recording::read(Cursor::new(out.bytes())).unwrap();
        assert!(rec.complete, "{codec:?}: {:?}", rec.stopped_by);
        assert_eq!(rec.stopped_by, None);
        let topics: Vec<&str> = rec.topics().collect();
        assert_eq!(topics, ["can/can1", "command", "health", "sensors/raw"]);
        assert!(rec.raw(topic::HEALTH).is_empty());
        let raw = rec.samples::<SensorsRaw>().unwrap();
        assert_eq!(raw.len(), 500);
        for (k, s) in raw.iter().enumerate() {
            assert_eq!(s.sample, sensors(k as u64));
            assert_eq!(s.log_time, s.sample.header.publish_ns);
            assert_eq!(s.publish_time, s.sample.header.origin_ns);
        }
        let cmds = rec.samples::<Command>().unwrap();
        assert!(
            cmds.iter()
                .enumerate()
                .all(|(k, c)| c.sample == command(k as u64))
        );
        assert!(rec.samples_on::<Command>(topic::SENSORS_RAW).is_err());
        let frames = rec.can_frames("can1").unwrap();
        assert_eq!(frames.len(), 1);
        assert_eq!(frames[0].sample.payload(), &[1, 2, 3]);
        assert_eq!(rec.metadata("drops").unwrap()["command"], "0");
        let a = rec.attachment("config.toml").unwrap();
        assert_eq!(
            (a.media_type.as_str(), a.data.as_slice(), a.log_time),
            ("application/toml", &b"[run]\n"[..], 7)
        );
        let ch = &rec.channels[topic::SENSORS_RAW];
        assert_eq!(
            (
                ch.message_encoding.as_str(),
                ch.schema_encoding.as_str(),
                ch.schema_name.as_str()
            ),
            ("json", "jsonschema", "stance.SensorsRaw")
        );
    }
}

#[test]
fn an_unfinished_file_reads_up_to_its_last_closed_chunk() {
    let out = Shared::default();
    let mut w = RecordWriter::new(
        out.clone(),
        WriterOptions {
            compression: Codec::Zstd,
            chunk_bytes: 1 << 20,
        },
    )
    .unwrap();
    let mut closed_at = Vec::new();
    for k in 0..300u64 {
        w.write(topic::SENSORS_RAW, &sensors(k)).unwrap();
        if k % 100 == 99 {
            w.close_chunk().unwrap();
            closed_at.push(k + 1);
        }
    }
    // Written but in an open chunk: lost with the process.
    for k in 300..350u64 {
        w.write(topic::SENSORS_RAW, &sensors(k)).unwrap();
    }
    let on_disk = out.bytes();
    std::mem::forget(w); // never finished: no summary, no footer

    let rec = Recording::read(Cursor::new(on_disk.clone())).unwrap();
    assert!(!rec.complete);
    assert!(rec.stopped_by.is_some());
    let raw = rec.samples::<SensorsRaw>().unwrap();
    assert_eq!(
        raw.len(),
        300,
        "the three closed chunks, nothing of the open one"
    );
    assert!(
        raw.iter()
            .enumerate()
            .all(|(k, s)| s.sample == sensors(k as u64))
    );

    // Cut anywhere: the reader never fails and yields a prefix of whole chunks, intact.
    for cut in (0..on_disk.len()).step_by(97) {
        let rec = Recording::read(Cursor::new(on_disk[..cut].to_vec())).unwrap();
        let raw = rec.samples::<SensorsRaw>().unwrap();
        assert!(
            raw.is_empty() || closed_at.contains(&(raw.len() as u64)),
            "cut at {cut}: {} messages",
            raw.len()
        );
        assert!(
            raw.iter()
                .enumerate()
                .all(|(k, s)| s.sample == sensors(k as u64))
        );
    }
}
