//! Process-level real-time settings: SCHED_FIFO priority, `mlockall`, CPU affinity and
//! `/dev/cpu_dma_latency`.
//!
//! Each setting that cannot be applied gives one clear warning and the run goes on, unless
//! the settings say they are required; then it is an error naming the setting.

use std::fs::{File, OpenOptions};
use std::io::Write;

/// What to apply to the calling process.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RtSettings {
    /// SCHED_FIFO priority 1..=99; `None` keeps the normal scheduler.
    pub priority: Option<u8>,
    /// Pin the process to this CPU.
    pub cpu: Option<usize>,
    /// Lock current and future memory (`mlockall`) and pre-fault the stack.
    pub lock_memory: bool,
    /// Hold `/dev/cpu_dma_latency` at 0 while the guard lives (keeps CPUs out of deep idle
    /// states, which shortens blocking wake-ups).
    pub dma_latency: bool,
    /// The process busy-polls (spin / hybrid waiting): warn about RT throttling.
    pub spinning: bool,
    /// Fail instead of warning when a setting cannot be applied.
    pub required: bool,
}

/// A setting that could not be applied while it was required.
#[derive(Debug, thiserror::Error)]
pub enum RtError {
    /// `sched_setscheduler` failed.
    #[error(
        "cannot set SCHED_FIFO priority {priority}: {source} (needs root or CAP_SYS_NICE; rtprio limit in /etc/security/limits.conf)"
    )]
    Priority {
        /// Requested priority.
        priority: u8,
        /// OS error.
        source: std::io::Error,
    },
    /// Invalid priority.
    #[error("SCHED_FIFO priority {0} is out of range: allowed 1..=99")]
    PriorityRange(u8),
    /// `sched_setaffinity` failed.
    #[error(
        "cannot pin to CPU {cpu}: {source} (this machine has {online} online CPUs, numbered from 0: set cpu to one of them, or remove it)"
    )]
    Affinity {
        /// Requested CPU.
        cpu: usize,
        /// Online CPUs.
        online: usize,
        /// OS error.
        source: std::io::Error,
    },
    /// `mlockall` failed.
    #[error("cannot lock memory (mlockall): {source} (needs root or CAP_IPC_LOCK; memlock limit)")]
    LockMemory {
        /// OS error.
        source: std::io::Error,
    },
    /// The memlock limit is finite and the process cannot exceed it: `mlockall` with
    /// `MCL_FUTURE` would succeed now and make a later allocation fail (the process aborts).
    #[error(
        "not locking memory: RLIMIT_MEMLOCK is {limit_kib} KiB without CAP_IPC_LOCK, so every later allocation past it would fail (run as root, or raise it: `ulimit -l unlimited`, memlock in /etc/security/limits.conf)"
    )]
    MemlockLimit {
        /// The soft limit (KiB).
        limit_kib: u64,
    },
    /// `/dev/cpu_dma_latency` could not be held.
    #[error("cannot hold /dev/cpu_dma_latency at 0: {source}")]
    DmaLatency {
        /// OS error.
        source: std::io::Error,
    },
}

/// Keeps the settings that need holding (the `/dev/cpu_dma_latency` file) alive, and says
/// what was applied.
#[derive(Debug, Default)]
pub struct RtGuard {
    _dma_latency: Option<File>,
    /// Warnings for settings that could not be applied (already logged once).
    pub warnings: Vec<String>,
    /// Settings that were applied, for the start-up log.
    pub applied: Vec<String>,
}

impl RtSettings {
    /// Applies the settings to the calling process (all its threads created later inherit
    /// them). Warnings are logged once through `tracing` and returned in the guard.
    pub fn apply(&self) -> Result<RtGuard, RtError> {
        let mut guard = RtGuard::default();
        let soft = |guard: &mut RtGuard, err: RtError| -> Result<(), RtError> {
            if self.required {
                return Err(err);
            }
            tracing::warn!("real-time setting not applied, continuing: {err}");
            guard.warnings.push(err.to_string());
            Ok(())
        };

        if let Some(cpu) = self.cpu {
            match set_affinity(cpu) {
                Ok(()) => guard.applied.push(format!("cpu {cpu}")),
                Err(e) => soft(&mut guard, e)?,
            }
        }
        if self.lock_memory {
            match lock_memory() {
                Ok(()) => guard.applied.push("mlockall".into()),
                Err(e) => soft(&mut guard, e)?,
            }
        }
        if self.dma_latency {
            match hold_dma_latency() {
                Ok(f) => {
                    guard._dma_latency = Some(f);
                    guard.applied.push("cpu_dma_latency 0".into());
                }
                Err(e) => soft(&mut guard, e)?,
            }
        }
        if let Some(priority) = self.priority {
            match set_fifo(priority, 0) {
                Ok(()) => guard.applied.push(format!("SCHED_FIFO {priority}")),
                Err(e) => soft(&mut guard, e)?,
            }
            if let Some(runtime) = rt_throttling_runtime_us().filter(|_| self.spinning) {
                let msg = format!(
                    "RT throttling is on (/proc/sys/kernel/sched_rt_runtime_us = {runtime}, not -1): \
                     a spinning SCHED_FIFO process is stalled for the rest of every period \
                     once it used its budget (measured: ~50 ms every second). Use event \
                     waiting, or `echo -1 > /proc/sys/kernel/sched_rt_runtime_us` (scripts/rt-tune.sh)."
                );
                tracing::warn!("{msg}");
                guard.warnings.push(msg);
            }
        }
        Ok(guard)
    }
}

/// The RT throttling budget if throttling is on (`sched_rt_runtime_us` ≠ −1), else `None`.
pub fn rt_throttling_runtime_us() -> Option<i64> {
    let text = std::fs::read_to_string("/proc/sys/kernel/sched_rt_runtime_us").ok()?;
    let value: i64 = text.trim().parse().ok()?;
    (value != -1).then_some(value)
}

/// SCHED_FIFO `priority` (1..=99) for the calling thread, with the policy `flags`
/// (`SCHED_RESET_ON_FORK` or 0). Threads created later inherit it unless the flag is set.
pub(crate) fn set_fifo(priority: u8, flags: i32) -> Result<(), RtError> {
    if !(1..=99).contains(&priority) {
        return Err(RtError::PriorityRange(priority));
    }
    set_scheduler(libc::SCHED_FIFO | flags, i32::from(priority))
        .map_err(|source| RtError::Priority { priority, source })
}

/// The calling thread's policy (with its flags) and priority.
pub(crate) fn set_scheduler(policy: i32, priority: i32) -> std::io::Result<()> {
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: pid 0 is the calling thread (Linux schedules threads); `param` is a valid
    // sched_param.
    if unsafe { libc::sched_setscheduler(0, policy, &param) } != 0 {
        return Err(std::io::Error::last_os_error());
    }
    Ok(())
}

fn online_cpus() -> usize {
    // SAFETY: sysconf has no memory-safety preconditions.
    let n = unsafe { libc::sysconf(libc::_SC_NPROCESSORS_ONLN) };
    usize::try_from(n).unwrap_or(1)
}

fn set_affinity(cpu: usize) -> Result<(), RtError> {
    let online = online_cpus();
    if cpu >= libc::CPU_SETSIZE as usize {
        return Err(RtError::Affinity {
            cpu,
            online,
            source: std::io::Error::from_raw_os_error(libc::EINVAL),
        });
    }
    // SAFETY: a zeroed cpu_set_t is a valid empty set; CPU_SET is bounds-checked above.
    let rc = unsafe {
        let mut set: libc::cpu_set_t = core::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        libc::sched_setaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), &set)
    };
    if rc != 0 {
        return Err(RtError::Affinity {
            cpu,
            online,
            source: std::io::Error::last_os_error(),
        });
    }
    Ok(())
}

/// Whether `mlockall(MCL_FUTURE)` leaves later allocations free to grow: the memlock limit is
/// unlimited, or the process has CAP_IPC_LOCK (root has it), which ignores the limit.
fn memlock_unbounded(limit_bytes: u64, cap_ipc_lock: bool) -> bool {
    cap_ipc_lock || limit_bytes == libc::RLIM_INFINITY
}

/// CAP_IPC_LOCK (bit 14) in the effective set, from `/proc/self/status` (start-up only).
fn has_cap_ipc_lock() -> bool {
    const CAP_IPC_LOCK: u32 = 14;
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|t| {
            t.lines()
                .find_map(|l| l.strip_prefix("CapEff:"))
                .and_then(|v| u64::from_str_radix(v.trim(), 16).ok())
        })
        .is_some_and(|caps| caps & (1 << CAP_IPC_LOCK) != 0)
}

fn memlock_limit() -> u64 {
    let mut r = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: `r` is a valid, writable rlimit.
    if unsafe { libc::getrlimit(libc::RLIMIT_MEMLOCK, &mut r) } != 0 {
        return 0;
    }
    r.rlim_cur
}

fn lock_memory() -> Result<(), RtError> {
    // A finite limit without the capability: mlockall(MCL_FUTURE) would succeed while the
    // process is small and turn a later allocation past the limit into an abort (seen with
    // stance-host-bench run as an unprivileged user, 2026-12-24: "memory allocation of
    // 204800 bytes failed"). Refuse instead; the caller warns or fails as `required` says.
    let limit = memlock_limit();
    if !memlock_unbounded(limit, has_cap_ipc_lock()) {
        return Err(RtError::MemlockLimit {
            limit_kib: limit / 1024,
        });
    }
    // SAFETY: mlockall has no memory-safety preconditions.
    let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
    if rc != 0 {
        return Err(RtError::LockMemory {
            source: std::io::Error::last_os_error(),
        });
    }
    prefault_stack();
    Ok(())
}

/// Touches 256 KiB of stack so that the loop never page-faults on it.
#[inline(never)]
fn prefault_stack() {
    let mut buf = [0u8; 256 * 1024];
    // black_box keeps the writes from being optimised away.
    for chunk in buf.chunks_mut(4096) {
        chunk[0] = 1;
    }
    core::hint::black_box(&buf);
}

fn hold_dma_latency() -> Result<File, RtError> {
    let mut f = OpenOptions::new()
        .write(true)
        .open("/dev/cpu_dma_latency")
        .map_err(|source| RtError::DmaLatency { source })?;
    // The kernel reads a 32-bit binary value; 0 = no exit latency allowed.
    f.write_all(&0i32.to_ne_bytes())
        .map_err(|source| RtError::DmaLatency { source })?;
    Ok(f)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn memory_is_locked_only_where_later_allocations_stay_free() {
        // An unprivileged process under the usual 8 MiB limit: refused.
        assert!(!memlock_unbounded(8 << 20, false));
        // Unlimited, or the capability (root): locked.
        assert!(memlock_unbounded(libc::RLIM_INFINITY, false));
        assert!(memlock_unbounded(8 << 20, true));
        let e = RtError::MemlockLimit { limit_kib: 8192 }.to_string();
        assert!(
            e.contains("8192 KiB") && e.contains("ulimit -l unlimited"),
            "{e}"
        );
    }

    #[test]
    fn the_capability_is_read_from_this_process() {
        // Root has every capability in its effective set; anyone else here has none of them
        // unless granted, so the answer must match the euid on a plain machine.
        // SAFETY: geteuid has no preconditions.
        let root = unsafe { libc::geteuid() } == 0;
        if root {
            assert!(has_cap_ipc_lock());
        }
    }
}
