//! A process with scripted behaviour for the launcher tests: it records what happens to it
//! (`start`, `running`, `stop`, `crash`, `exit` lines with its pid and the monotonic time) in
//! an events file and behaves as `--mode` says.

use std::io::Write;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use clap::Parser;
use stance_msgs::{HealthDetail, Role};
use stance_process::{ProcessArgs, ProcessContext};
use stance_rt::MonotonicClock;

#[derive(Debug, Parser)]
struct Args {
    #[command(flatten)]
    common: ProcessArgs,
    /// Where to append events.
    #[arg(long)]
    events: std::path::PathBuf,
    /// `normal`, `crash-after-ms:N`, `crash-once-after-ms:N`, `exit-after-ms:N:CODE`,
    /// `never-ready`, `ignore-term`, `stop-beating-after-ms:N`.
    #[arg(long, default_value = "normal")]
    mode: String,
}

fn record(path: &std::path::Path, what: &str, name: &str) {
    let line = format!(
        "{what} {name} {} {}\n",
        std::process::id(),
        MonotonicClock::now()
    );
    if let Ok(mut f) = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
    {
        let _ = f.write_all(line.as_bytes());
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    let name = args.common.name.clone();
    record(&args.events, "start", &name);
    let mut parts = args.mode.split(':');
    let mode = parts.next().unwrap_or("normal").to_string();
    let n: u64 = parts.next().and_then(|v| v.parse().ok()).unwrap_or(0);
    let code: u8 = parts.next().and_then(|v| v.parse().ok()).unwrap_or(1);
    let already_crashed = std::fs::read_to_string(&args.events)
        .unwrap_or_default()
        .lines()
        .any(|l| l.starts_with(&format!("crash {name} ")));

    let mut ctx = match ProcessContext::start(&args.common, Role::BenchRelay) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("stance-test-proc: {e:#}");
            return ExitCode::FAILURE;
        }
    };
    if mode != "never-ready" {
        ctx.running(HealthDetail::None);
        record(&args.events, "running", &name);
    }
    let t0 = Instant::now();
    let after = Duration::from_millis(n);
    loop {
        if ctx.term.is_raised() && mode != "ignore-term" {
            break;
        }
        let elapsed = t0.elapsed();
        match mode.as_str() {
            "crash-after-ms" if elapsed >= after => {
                record(&args.events, "crash", &name);
                std::process::abort();
            }
            "crash-once-after-ms" if elapsed >= after && !already_crashed => {
                record(&args.events, "crash", &name);
                std::process::abort();
            }
            "exit-after-ms" if elapsed >= after => {
                record(&args.events, "exit", &name);
                return ExitCode::from(code);
            }
            _ => {}
        }
        let beating = !(mode == "stop-beating-after-ms" && elapsed >= after);
        if beating {
            ctx.health.beat_if_due(MonotonicClock::now());
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    ctx.stopping();
    record(&args.events, "stop", &name);
    ExitCode::SUCCESS
}
