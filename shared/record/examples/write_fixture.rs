//! Writes the small recording `tests/fixtures/small.mcap` that `scripts/mcap_fixture.py`
//! reads with the `mcap` PyPI package: `cargo run -p stance-record --example write_fixture`.
//! Every value is a simple function of the cycle number, so the file is the same every time.
//!
//! It also writes `tests/fixtures/killed.mcap`, the same samples as a writer killed while its
//! next chunk was open leaves them (ten more samples half-written, no summary, no footer), and
//! `tests/fixtures/killed-recovered.mcap`, that file repaired by [`stance_record::recover`],
//! which the Python package must open with its standard (seeking) reader:
//! `python3 scripts/mcap_fixture.py …/killed-recovered.mcap …/killed-recovered.summary.json`.

use std::collections::BTreeMap;
use std::io::{Cursor, Seek, SeekFrom, Write};
use std::path::Path;
use std::sync::{Arc, Mutex};

use stance_msgs::{CanFrame, Header, Health, Role, SensorsRaw, SimTruth, can_flags};
use stance_record::{Codec, RecordWriter, WriterOptions, can_topic, recover};

/// How the fixtures are chunked.
const OPTIONS: WriterOptions = WriterOptions {
    chunk_bytes: 4096,
    compression: Codec::Zstd,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures");
    let mut w = RecordWriter::new(Cursor::new(Vec::new()), OPTIONS)?;
    write_samples(&mut w)?;
    std::fs::write(dir.join("small.mcap"), w.finish()?.into_inner())?;

    let out = Shared::default();
    let mut w = RecordWriter::new(out.clone(), OPTIONS)?;
    write_samples(&mut w)?;
    w.close_chunk()?;
    for k in 20..30u64 {
        w.write(stance_msgs::topic::SENSORS_RAW, &raw_sample(k))?;
    }
    let killed = out.bytes();
    // Never finished: the mcap writer would write the summary and footer when dropped.
    std::mem::forget(w);
    std::fs::write(dir.join("killed.mcap"), &killed)?;

    let mut repaired = Cursor::new(Vec::new());
    let kept = recover(
        Cursor::new(&killed),
        &mut repaired,
        OPTIONS,
        &fixture_note(),
    )?;
    std::fs::write(dir.join("killed-recovered.mcap"), repaired.into_inner())?;
    println!(
        "wrote small.mcap, killed.mcap, killed-recovered.mcap ({} messages kept) in {}",
        kept.messages,
        dir.display()
    );
    Ok(())
}

/// The note the fixture's repair adds to its `recovery` record (`tests/it/recover.rs` uses the
/// same).
fn fixture_note() -> BTreeMap<String, String> {
    BTreeMap::from([(
        "cause".to_owned(),
        "fixture: writer stopped mid-chunk".to_owned(),
    )])
}

/// An output whose bytes can be copied while the writer still holds it.
#[derive(Clone, Default)]
struct Shared(Arc<Mutex<Cursor<Vec<u8>>>>);

impl Shared {
    fn bytes(&self) -> Vec<u8> {
        self.0
            .lock()
            .map(|c| c.get_ref().clone())
            .unwrap_or_default()
    }
}

impl Write for Shared {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0
            .lock()
            .map_err(|_| std::io::ErrorKind::Other)?
            .write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Seek for Shared {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.0
            .lock()
            .map_err(|_| std::io::ErrorKind::Other)?
            .seek(pos)
    }
}

/// The raw sensor sample of cycle `k`.
fn raw_sample(k: u64) -> SensorsRaw {
    let t = 1_000_000_000u64 + k * 1_000_000;
    let mut raw = SensorsRaw {
        header: Header::new(k, t, Role::SimPlant),
        ..SensorsRaw::default()
    };
    raw.header.publish_ns = t + 10_000;
    raw.joints[0].position = 0.01 * k as f64;
    raw.joints[1].velocity = -0.5 * k as f64;
    raw.imu.orientation = [1.0, 0.0, 0.0, 0.0];
    raw.valid = 0x1fff;
    if k == 7 {
        raw.load_cell[2] = f64::NAN;
    }
    raw
}

/// The fixture's samples, in the order written.
fn write_samples<W: Write + Seek>(
    w: &mut RecordWriter<W>,
) -> Result<(), Box<dyn std::error::Error>> {
    let t0 = 1_000_000_000u64;
    for k in 0..20u64 {
        let t = t0 + k * 1_000_000;
        let raw = raw_sample(k);
        w.write(stance_msgs::topic::SENSORS_RAW, &raw)?;
        let mut truth = SimTruth {
            header: raw.header,
            ..SimTruth::default()
        };
        truth.header.publish_ns = t + 20_000;
        truth.q[3] = 0.01 * k as f64;
        w.write(stance_msgs::topic::SIM_TRUTH, &truth)?;
    }
    for k in 0..3u64 {
        let mut frame = CanFrame {
            header: Header::new(k, t0 + k * 500_000, Role::CanIo),
            id: 0x141,
            flags: can_flags::FD,
            len: 64,
            ..CanFrame::default()
        };
        for (i, b) in frame.data.iter_mut().enumerate() {
            *b = (i as u8).wrapping_mul(3).wrapping_add(k as u8);
        }
        w.write(&can_topic("can0"), &frame)?;
    }
    let mut health = Health {
        header: Header::new(19, t0 + 19_000_000, Role::SimPlant),
        cycles: 20,
        pid: 4242,
        ..Health::default()
    };
    health.header.publish_ns = t0 + 19_030_000;
    w.write(stance_msgs::topic::HEALTH, &health)?;
    w.metadata(
        "versions",
        BTreeMap::from([("stance".to_owned(), "fixture".to_owned())]),
    )?;
    w.metadata(
        "drops",
        BTreeMap::from([("sensors/raw".to_owned(), "0".to_owned())]),
    )?;
    w.attach(
        "config.toml",
        "application/toml",
        t0,
        b"[run]\nname = \"fixture\"\n",
    )?;
    Ok(())
}
