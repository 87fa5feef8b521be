//! Helpers for the integration tests: where the workspace binaries are, scratch
//! directories, and reading what the test processes recorded.

pub mod machine;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The directory cargo puts the workspace binaries in (the parent of the test executable's
/// `deps/` directory).
pub fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let deps = exe.parent().expect("deps dir");
    deps.parent().expect("target profile dir").to_path_buf()
}

/// A workspace binary, which must have been built (`cargo test --workspace` builds them all).
/// The calling thread must hold the machine ([`machine`]).
pub fn bin(name: &str) -> PathBuf {
    assert!(
        machine::is_held(),
        "a test that starts {name} first takes `stance_tests::machine::shared()` or `alone()`"
    );
    let p = bin_dir().join(name);
    assert!(
        p.exists(),
        "{} is not built: run the tests with `cargo test --workspace`",
        p.display()
    );
    p
}

/// A fresh scratch directory for one test.
pub fn scratch_dir(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "stance-it-{test}-{}-{}",
        std::process::id(),
        stance_rt::MonotonicClock::now()
    ));
    std::fs::create_dir_all(&d).expect("scratch dir");
    d
}

/// One line of a test process's event file: `<event> <name> <pid> <monotonic ns>`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Event {
    /// `start`, `running`, `stop`, `crash`, `exit`.
    pub what: String,
    /// Process name.
    pub name: String,
    /// Its pid.
    pub pid: u32,
    /// CLOCK_MONOTONIC time (ns).
    pub t_ns: u64,
}

/// Reads the events recorded so far.
pub fn events(path: &Path) -> Vec<Event> {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    text.lines()
        .filter_map(|l| {
            let mut it = l.split_whitespace();
            Some(Event {
                what: it.next()?.into(),
                name: it.next()?.into(),
                pid: it.next()?.parse().ok()?,
                t_ns: it.next()?.parse().ok()?,
            })
        })
        .collect()
}

/// Waits until `cond` holds on the events, or panics after `timeout`.
pub fn wait_for_events(
    path: &Path,
    timeout: Duration,
    what: &str,
    cond: impl Fn(&[Event]) -> bool,
) -> Vec<Event> {
    let end = Instant::now() + timeout;
    loop {
        let ev = events(path);
        if cond(&ev) {
            return ev;
        }
        assert!(
            Instant::now() < end,
            "timed out waiting for {what}; events so far: {ev:?}"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Whether `pid` is gone (no such process, or a zombie nobody has reaped yet).
pub fn is_gone(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Err(_) => true,
        Ok(stat) => stat
            .rsplit(')')
            .next()
            .is_some_and(|rest| rest.trim_start().starts_with('Z')),
    }
}

/// Waits until every pid is gone, or panics naming the survivors.
pub fn assert_all_gone(pids: &[u32], timeout: Duration) {
    let end = Instant::now() + timeout;
    loop {
        let alive: Vec<u32> = pids.iter().copied().filter(|p| !is_gone(*p)).collect();
        if alive.is_empty() {
            return;
        }
        assert!(
            Instant::now() < end,
            "orphaned processes still alive: {alive:?}"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// The pid of the running `binary` (file name) started for run `run_id`, found in /proc.
pub fn pid_of(binary: &str, run_id: &str) -> Option<i32> {
    for entry in std::fs::read_dir("/proc").ok()? {
        let entry = entry.ok()?;
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<i32>() else {
            continue;
        };
        let Ok(cmd) = std::fs::read(entry.path().join("cmdline")) else {
            continue;
        };
        let args: Vec<String> = cmd
            .split(|&b| b == 0)
            .map(|a| String::from_utf8_lossy(a).into_owned())
            .collect();
        let is_it = args
            .first()
            .is_some_and(|a| Path::new(a).file_name().is_some_and(|f| f == binary));
        if is_it && args.iter().any(|a| a == run_id) {
            return Some(pid);
        }
    }
    None
}

/// A process of a test's run stopped with SIGSTOP, let go on (SIGCONT) when this is dropped,
/// whatever fails in between.
pub struct Paused(i32);

impl Paused {
    /// Stops `pid`.
    pub fn pause(pid: i32) -> Self {
        // SAFETY: kill(2) on a process the test's launcher started.
        assert_eq!(
            unsafe { libc::kill(pid, libc::SIGSTOP) },
            0,
            "SIGSTOP {pid}"
        );
        Self(pid)
    }

    /// Lets it go on now (SIGCONT), asserting that it could.
    pub fn resume(self) {
        let pid = self.0;
        std::mem::forget(self);
        // SAFETY: as in `pause`.
        assert_eq!(
            unsafe { libc::kill(pid, libc::SIGCONT) },
            0,
            "SIGCONT {pid}"
        );
    }
}

impl Drop for Paused {
    fn drop(&mut self) {
        // SAFETY: as in `pause`.
        unsafe { libc::kill(self.0, libc::SIGCONT) };
    }
}

/// Pauses the logger of lockstep run `run_id` and waits until its cycle owner (`owner`, the
/// role in its health samples) has stopped cycling: a lockstep owner runs at most `ACK_LAG`
/// cycles past a reader that stopped acknowledging, then waits for it. Panics if the owner
/// still cycles 1.5 s after the pause.
pub fn pause_the_logger_until_the_owner_waits(run_id: &str, owner: stance_msgs::Role) -> Paused {
    use stance_ipc::{Ipc, RunId, WaitStrategy};
    let ipc = Ipc::open(&RunId::new(run_id).unwrap(), "logger-pause-watch").unwrap();
    let mut health = ipc
        .subscriber::<stance_msgs::Health>(512, WaitStrategy::Spin)
        .unwrap();
    let mut newest_cycles = || {
        let mut newest = None;
        while let Ok(Some(h)) = health.try_next() {
            if h.header.role() == Some(owner) {
                newest = Some(h.cycles);
            }
        }
        newest
    };
    std::thread::sleep(Duration::from_millis(500));
    let logger = pid_of("stance-logger", run_id).expect("the logger runs");
    let paused = Paused::pause(logger);
    std::thread::sleep(Duration::from_millis(1500));
    let before = newest_cycles();
    std::thread::sleep(Duration::from_millis(500));
    let after = newest_cycles();
    assert!(
        after.is_none() || after == before,
        "{owner:?} still cycles ({before:?} → {after:?}) with its logger stopped"
    );
    paused
}

/// The shipped `config/sim.toml` with its model and gait paths made absolute, so that an
/// edited copy can be written to a scratch directory and still load.
pub fn shipped_sim_toml() -> String {
    shipped_config("sim.toml")
}

/// The shipped `config/<name>` with the files it names relative to itself (model, gait data,
/// DBC) made absolute, so that an edited copy can be written to a scratch directory.
pub fn shipped_config(name: &str) -> String {
    let config_dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../config");
    let mut text = std::fs::read_to_string(format!("{config_dir}/{name}"))
        .unwrap_or_else(|e| panic!("config/{name}: {e}"));
    for file in [
        "model/prosthesis.urdf",
        "gait/winter_gait_angles.csv",
        "can/sensors.dbc",
    ] {
        text = text.replace(&format!("\"{file}\""), &format!("\"{config_dir}/{file}\""));
    }
    text
}
