//! `stance echo --zenoh`: one topic's samples from a bridge's Zenoh session, as JSON lines.

use std::collections::HashMap;
use std::io::Write;
use std::time::{Duration, Instant};

use zenoh::Wait;

use crate::echo::{EchoArgs, FIND_S};

/// The sender and number of a JSON sample (`header.source`, `.instance`, `.seq`).
fn header_of(payload: &[u8]) -> Option<((u64, u64), u64)> {
    let v: serde_json::Value = serde_json::from_slice(payload).ok()?;
    let h = &v["header"];
    Some((
        (h["source"].as_u64()?, h["instance"].as_u64()?),
        h["seq"].as_u64()?,
    ))
}

/// Prints what arrives until `--count`, Ctrl-C, or silence before the first sample.
pub fn echo(args: &EchoArgs) -> anyhow::Result<()> {
    let run = args.run_id.as_deref().unwrap_or("*");
    let key = stance_config::bridge::zenoh_key(run, &args.topic);
    let mut config = zenoh::Config::default();
    let mut set = |k: &str, v: serde_json::Value| {
        config
            .insert_json5(k, &v.to_string())
            .map_err(|e| anyhow::anyhow!("zenoh configuration {k} = {v}: {e}"))
    };
    set("mode", "client".into())?;
    set("connect/endpoints", vec![args.connect.clone()].into())?;
    set("scouting/multicast/enabled", false.into())?;
    let session = zenoh::open(config)
        .wait()
        .map_err(|e| anyhow::anyhow!("connecting to the bridge at {}: {e}", args.connect))?;
    let sub = session
        .declare_subscriber(key.clone())
        .wait()
        .map_err(|e| anyhow::anyhow!("subscribing to {key}: {e}"))?;
    let term = stance_rt::install_termination_flag()?;
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    let (mut seen, mut printed, mut lost) = (0u64, 0u64, 0u64);
    let mut newest: HashMap<(u64, u64), u64> = HashMap::new();
    let started = Instant::now();
    while !term.is_raised() && args.count.is_none_or(|n| printed < n) {
        let sample = sub
            .recv_timeout(Duration::from_millis(50))
            .map_err(|e| anyhow::anyhow!("receiving {key}: {e}"))?;
        let Some(sample) = sample else {
            let _ = out.flush();
            if seen == 0 && started.elapsed().as_secs_f64() > FIND_S {
                anyhow::bail!(
                    "no sample on {key} from {} in {FIND_S} s: is the run up, and does its [bridge] zenoh publish {:?}?",
                    args.connect,
                    args.topic
                );
            }
            continue;
        };
        let payload = sample.payload().to_bytes();
        seen += 1;
        if let Some((sender, seq)) = header_of(&payload)
            && let Some(last) = newest.insert(sender, seq)
        {
            lost += seq.saturating_sub(last + 1);
        }
        if (seen - 1) % args.every == 0 {
            let ok = out.write_all(&payload).and_then(|()| out.write_all(b"\n"));
            match ok {
                Ok(()) => printed += 1,
                Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => return Ok(()),
                Err(e) => return Err(e.into()),
            }
        }
    }
    let _ = out.flush();
    eprintln!(
        "stance echo: {printed} samples printed of {seen} received on {key}, {lost} lost (gaps in the senders' numbers)"
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_header_is_read_from_the_json() {
        let json = br#"{"header":{"seq":7,"origin_ns":1,"publish_ns":2,"stamp_ns":3,"source":3,"instance":1},"q":[0.0]}"#;
        assert_eq!(header_of(json), Some(((3, 1), 7)));
        assert_eq!(header_of(b"not json"), None);
    }
}
