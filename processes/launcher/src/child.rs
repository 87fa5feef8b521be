//! Starting, signalling and reaping one child process.
//!
//! Children run in their own process group (a Ctrl-C at the terminal reaches only the
//! launcher, which then stops them in order) and with `PR_SET_PDEATHSIG = SIGKILL`, so they
//! never outlive the launcher, even when it is killed with SIGKILL.

use std::io::{BufRead, BufReader, Write};
use std::os::unix::process::CommandExt;
use std::process::{Command, Stdio};
use std::time::Duration;

use stance_config::ProcessConfig;

/// How a child ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExitKind {
    /// Exited with a status code.
    Code(i32),
    /// Killed by a signal.
    Signal(i32),
}

impl ExitKind {
    /// Whether this counts as a failure for the restart policy.
    pub fn is_failure(self) -> bool {
        self != ExitKind::Code(0)
    }
}

impl core::fmt::Display for ExitKind {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ExitKind::Code(c) => write!(f, "exit status {c}"),
            ExitKind::Signal(s) => write!(f, "killed by signal {s} ({})", signal_name(*s)),
        }
    }
}

fn signal_name(sig: i32) -> &'static str {
    match sig {
        libc::SIGKILL => "SIGKILL",
        libc::SIGTERM => "SIGTERM",
        libc::SIGINT => "SIGINT",
        libc::SIGSEGV => "SIGSEGV",
        libc::SIGABRT => "SIGABRT",
        libc::SIGBUS => "SIGBUS",
        libc::SIGFPE => "SIGFPE",
        _ => "other",
    }
}

/// A reaped child: how it ended and the CPU time it used.
#[derive(Debug, Clone, Copy)]
pub struct Reaped {
    /// How it ended.
    pub exit: ExitKind,
    /// User + system CPU time (ns).
    pub cpu_ns: u64,
}

/// Starts `cfg`'s binary with the common arguments and the run's time base (in
/// `STANCE_TIME_BASE_NS`). Its stderr is forwarded line by line, prefixed with the process
/// name.
pub fn spawn(
    cfg: &ProcessConfig,
    config_path: &std::path::Path,
    run_id: &str,
    overrides: &[String],
    time_base_ns: i64,
) -> std::io::Result<u32> {
    let mut cmd = Command::new(&cfg.binary);
    cmd.env(
        stance_rt::time_base::TIME_BASE_ENV,
        time_base_ns.to_string(),
    );
    cmd.arg("--config")
        .arg(config_path)
        .arg("--run-id")
        .arg(run_id)
        .arg("--name")
        .arg(&cfg.name)
        .args(overrides.iter().flat_map(|o| ["--set", o.as_str()]))
        .args(&cfg.args)
        .stdin(Stdio::null())
        .stdout(Stdio::inherit())
        .stderr(Stdio::piped());
    let parent = std::process::id() as libc::pid_t;
    // SAFETY: only async-signal-safe calls (setpgid, prctl, getppid, _exit) between fork and
    // exec.
    unsafe {
        cmd.pre_exec(move || {
            libc::setpgid(0, 0);
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL as libc::c_ulong);
            // The launcher may have died between fork and prctl: then nobody will signal us.
            if libc::getppid() != parent {
                libc::_exit(1);
            }
            Ok(())
        });
    }
    let mut child = cmd.spawn()?;
    let pid = child.id();
    if let Some(stderr) = child.stderr.take() {
        let name = cfg.name.clone();
        std::thread::Builder::new()
            .name(format!("log-{name}"))
            .spawn(move || {
                let reader = BufReader::new(stderr);
                for line in reader.lines().map_while(Result::ok) {
                    let _ = writeln!(std::io::stderr().lock(), "[{name}] {line}");
                }
            })?;
    }
    // The std handle is dropped without waiting: children are reaped with wait4 (for their
    // CPU time), see `try_reap`.
    drop(child);
    Ok(pid)
}

/// Reaps `pid` if it has exited, without blocking.
pub fn try_reap(pid: u32) -> Option<Reaped> {
    let mut status = 0;
    // SAFETY: a zeroed rusage is valid; wait4 writes status and usage.
    let mut usage: libc::rusage = unsafe { core::mem::zeroed() };
    let rc = unsafe { libc::wait4(pid as libc::pid_t, &mut status, libc::WNOHANG, &mut usage) };
    if rc != pid as libc::pid_t {
        return None;
    }
    let exit = if libc::WIFSIGNALED(status) {
        ExitKind::Signal(libc::WTERMSIG(status))
    } else {
        ExitKind::Code(libc::WEXITSTATUS(status))
    };
    let tv_ns = |tv: libc::timeval| tv.tv_sec as u64 * 1_000_000_000 + tv.tv_usec as u64 * 1000;
    Some(Reaped {
        exit,
        cpu_ns: tv_ns(usage.ru_utime) + tv_ns(usage.ru_stime),
    })
}

/// Sends `sig` to `pid`.
pub fn signal(pid: u32, sig: i32) {
    // SAFETY: kill has no memory-safety preconditions.
    unsafe { libc::kill(pid as libc::pid_t, sig) };
}

/// SIGTERM, wait up to `timeout`, then SIGKILL; returns how it ended.
pub fn stop(pid: u32, timeout: Duration) -> Reaped {
    signal(pid, libc::SIGTERM);
    let start = std::time::Instant::now();
    while start.elapsed() < timeout {
        if let Some(r) = try_reap(pid) {
            return r;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    tracing::warn!(
        "process {pid} did not exit within {} ms of SIGTERM: SIGKILL",
        timeout.as_millis()
    );
    signal(pid, libc::SIGKILL);
    loop {
        if let Some(r) = try_reap(pid) {
            return r;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}
