//! `stance echo <topic>`: prints a running set's samples of one topic live, one JSON line per
//! sample — the same JSON as the recording's messages (`stance-record`), so `jq` and the
//! MCAP tools read both alike. Read-only: it joins the run's shared memory as one more
//! subscriber and never publishes; a reader that cannot keep up loses samples, which are
//! counted (sequence gaps) and reported when it stops.
//!
//! With `--zenoh` it reads the same samples from another machine: it connects to a bridge's
//! Zenoh endpoint (`[bridge] zenoh`) and subscribes to `stance/<run-id>/<topic>` (any run
//! without `--run-id`); gaps are counted from the samples' own header numbers.

use std::io::Write;
use std::process::ExitCode;
use std::time::Instant;

use stance_ipc::{Ipc, MAX_BUFFER, RunId, WaitStrategy};
use stance_record::AnySample;
use stance_tap::Taps;

use crate::run_lock::RunLock;

/// Arguments of `stance echo`.
#[derive(Debug, clap::Args)]
pub struct EchoArgs {
    /// The topic: sensors/raw, state, force, command, diag/controller, sim/truth, health, or
    /// can/<bus>.
    pub(crate) topic: String,
    /// The run (as `stance run` prints it); default: the one run that is running.
    #[arg(long)]
    pub(crate) run_id: Option<String>,
    /// Stop after this many samples.
    #[arg(long)]
    pub(crate) count: Option<u64>,
    /// Print one sample in this many (1 kHz is more than a terminal shows).
    #[arg(long, default_value_t = 1)]
    pub(crate) every: u64,
    /// Read from a bridge's Zenoh session instead of this machine's shared memory.
    #[arg(long)]
    pub(crate) zenoh: bool,
    /// With --zenoh: the bridge's endpoint (its `[bridge] zenoh` listen).
    #[arg(long, default_value = stance_config::bridge::DEFAULT_ZENOH_LISTEN)]
    pub(crate) connect: String,
}

/// How long to wait for the first sample before saying the topic is silent (s).
pub(crate) const FIND_S: f64 = 3.0;

/// Longest single wait for the next sample (ns): the termination check's period.
const WAIT_NS: u64 = 50_000_000;

/// Entry point.
pub fn main(args: &EchoArgs) -> ExitCode {
    stance_process::init_logging("stance");
    match echo(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("stance echo: {e:#}");
            ExitCode::from(1)
        }
    }
}

/// The run to read: the one asked for, or the only one running.
fn pick_run(asked: Option<&str>, running: &[String]) -> anyhow::Result<String> {
    match (asked, running) {
        (Some(id), _) => Ok(id.to_owned()),
        (None, [one]) => Ok(one.clone()),
        (None, []) => anyhow::bail!(
            "no stance run is running on this machine (start one with stance run, or name it with --run-id)"
        ),
        (None, many) => anyhow::bail!(
            "{} runs are running ({}): name one with --run-id",
            many.len(),
            many.join(", ")
        ),
    }
}

fn echo(args: &EchoArgs) -> anyhow::Result<()> {
    if args.every == 0 {
        anyhow::bail!("--every 0: must be 1 or more");
    }
    if args.zenoh {
        return crate::echo_zenoh::echo(args);
    }
    let run = pick_run(args.run_id.as_deref(), &RunLock::running())?;
    let run_id = RunId::new(&run)?;
    let term = stance_rt::install_termination_flag()?;
    let ipc = Ipc::open(&run_id, "echo")?;
    let mut taps = Taps::subscribe_to(
        &ipc,
        MAX_BUFFER,
        WaitStrategy::Event,
        std::slice::from_ref(&args.topic),
    )?;
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    let mut line = Vec::with_capacity(4096);
    let (mut seen, mut printed) = (0u64, 0u64);
    let mut write_error = None;
    let started = Instant::now();
    while !term.is_raised() && args.count.is_none_or(|n| printed < n) {
        let mut sink = |_: u16, s: AnySample| {
            seen += 1;
            let wanted = args.count.is_none_or(|n| printed < n);
            if wanted && (seen - 1) % args.every == 0 && write_error.is_none() {
                line.clear();
                if s.encode_json(&mut line).is_ok() {
                    line.push(b'\n');
                    match out.write_all(&line) {
                        Ok(()) => printed += 1,
                        Err(e) => write_error = Some(e),
                    }
                }
            }
            true
        };
        taps.wait_and_drain(&mut sink, WAIT_NS)?;
        if let Some(e) = write_error.take() {
            // A closed pipe (`| head`) ends the echo; anything else is an error.
            if e.kind() == std::io::ErrorKind::BrokenPipe {
                return Ok(());
            }
            return Err(e.into());
        }
        let _ = out.flush();
        if seen == 0 && started.elapsed().as_secs_f64() > FIND_S {
            let running = RunLock::running().contains(&run);
            anyhow::bail!(
                "no sample on {:?} of run {run:?} in {FIND_S} s{}",
                args.topic,
                if running {
                    ": the run is up, but nothing publishes this topic"
                } else {
                    ": the run is not running (stance run prints its run id)"
                }
            );
        }
    }
    let _ = out.flush();
    let (_, dropped) = taps.totals();
    eprintln!(
        "stance echo: {printed} samples printed of {seen} received on {}, {dropped} lost",
        args.topic
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_run_is_the_one_asked_for_or_the_only_one_running() {
        let two = ["a".to_string(), "b".to_string()];
        assert_eq!(pick_run(Some("x"), &two).unwrap(), "x");
        assert_eq!(pick_run(None, &two[..1]).unwrap(), "a");
        let none = pick_run(None, &[]).unwrap_err().to_string();
        assert!(none.contains("no stance run is running"), "{none}");
        let many = pick_run(None, &two).unwrap_err().to_string();
        assert!(many.contains("a, b") && many.contains("--run-id"), "{many}");
    }
}
