//! A flag raised by SIGINT or SIGTERM, checked by loops between cycles.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Raised once SIGINT or SIGTERM arrived.
#[derive(Debug, Clone)]
pub struct TerminationFlag(Arc<AtomicBool>);

impl TerminationFlag {
    /// Whether termination was requested.
    pub fn is_raised(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }

    /// Raises the flag by hand (tests, or a loop deciding to stop).
    pub fn raise(&self) {
        self.0.store(true, Ordering::Relaxed);
    }

    /// A flag not connected to any signal.
    pub fn detached() -> Self {
        Self(Arc::new(AtomicBool::new(false)))
    }
}

/// Installs handlers for SIGINT and SIGTERM that raise the returned flag (async-signal-safe:
/// the handler only stores to an atomic).
pub fn install_termination_flag() -> std::io::Result<TerminationFlag> {
    let flag = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&flag))?;
    }
    Ok(TerminationFlag(flag))
}

/// Whether a process with this id exists (signal 0: nothing is sent, only the existence and
/// permission checks are made; a process we may not signal still exists).
pub fn process_alive(pid: u32) -> bool {
    let Ok(pid) = i32::try_from(pid) else {
        return false;
    };
    // SAFETY: kill with signal 0 sends nothing; it has no memory-safety preconditions.
    let r = unsafe { libc::kill(pid, 0) };
    r == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
}
