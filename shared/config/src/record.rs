//! `[record]`: whether the launcher records the run with `stance-logger`, and where.
//!
//! ```toml
//! [record]
//! enabled = true                 # false: no recording (the one line that turns it off)
//! out = "runs/{run_id}.mcap"     # relative to the directory `stance` is started in
//! cpu = 1                        # optional: pin the logger (default: not pinned)
//! ```
//!
//! With the section present and `enabled` (the default), the launcher starts a logger
//! first, before every other process, unless the set already lists a `logger` process
//! (then only `out` applies to it). The logger runs without a real-time priority so it never
//! competes with the loop. Without the section nothing is added: a file that lists no
//! logger records nothing.

use serde::Deserialize;
use toml::Spanned;

use crate::source::Source;
use crate::{BinarySearch, ConfigError, ProcessConfig, RestartPolicy, RtDefaults, Wait};

/// The placeholder `out` replaces with the run id.
pub const RUN_ID: &str = "{run_id}";

/// Where a run is recorded when `out` is not written.
pub const DEFAULT_OUT: &str = "runs/{run_id}.mcap";

/// Name of the logger process the launcher adds.
pub const LOGGER_NAME: &str = "logger";

/// `[record]` as written.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRecord {
    /// Record the run (default true).
    pub enabled: Option<bool>,
    /// The MCAP path, `{run_id}` replaced by the run id.
    pub out: Option<Spanned<String>>,
    /// CPU to pin the added logger to.
    pub cpu: Option<Spanned<i64>>,
}

/// `[record]`, validated.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordConfig {
    /// The launcher records the run.
    pub enabled: bool,
    /// The MCAP path template (`{run_id}` replaced), relative to the launcher's directory.
    pub out: String,
    /// CPU of the added logger.
    pub cpu: Option<usize>,
}

impl RecordConfig {
    /// The file of run `run_id`.
    pub fn path_for(&self, run_id: &str) -> std::path::PathBuf {
        self.out.replace(RUN_ID, run_id).into()
    }
}

pub(crate) fn validate_record(
    src: &Source<'_>,
    raw: Option<&RawRecord>,
) -> Result<Option<RecordConfig>, ConfigError> {
    let Some(raw) = raw else { return Ok(None) };
    let out = match &raw.out {
        Some(o) => {
            let v = o.get_ref().trim();
            if v.is_empty() || !v.ends_with(".mcap") {
                return Err(src.error_at(
                    o.span(),
                    "record.out",
                    format!(
                        "{v:?} is not allowed: a file path ending in .mcap, e.g. {DEFAULT_OUT:?} ({RUN_ID} is replaced by the run id)"
                    ),
                ));
            }
            v.to_string()
        }
        None => DEFAULT_OUT.to_string(),
    };
    let cpu = cpu_field(src, raw.cpu.as_ref(), "record.cpu")?;
    Ok(Some(RecordConfig {
        enabled: raw.enabled.unwrap_or(true),
        out,
        cpu,
    }))
}

/// The logger process `[record]` adds (no real-time priority, not critical, never restarted:
/// a recording that stops must not stop the leg).
pub(crate) fn logger_process(
    src: &Source<'_>,
    record: &RecordConfig,
    rt: &RtDefaults,
    binaries: &BinarySearch,
) -> Result<ProcessConfig, ConfigError> {
    let binary = binaries.resolve("stance-logger", src.path).map_err(|m| {
        src.error(
            "record",
            format!("the logger: {m}; or set record.enabled = false"),
        )
    })?;
    Ok(off_loop_process(
        LOGGER_NAME,
        stance_msgs::Role::Logger,
        binary,
        record.cpu,
        rt,
    ))
}

/// A process the launcher adds off the real-time path (the logger, the bridge): no
/// real-time priority, not critical, never restarted, event waiting.
pub(crate) fn off_loop_process(
    name: &str,
    role: stance_msgs::Role,
    binary: std::path::PathBuf,
    cpu: Option<usize>,
    rt: &RtDefaults,
) -> ProcessConfig {
    ProcessConfig {
        name: name.into(),
        role,
        owns_cycle: false,
        binary,
        args: Vec::new(),
        priority: None,
        cpu,
        wait: Wait::Event,
        restart: RestartPolicy::Never,
        max_restarts: 0,
        critical: false,
        after: Vec::new(),
        lock_memory: rt.lock_memory,
        dma_latency: false,
        rt_required: false,
    }
}

/// An optional CPU number field (`field` names it in the error): 0..=1023.
pub(crate) fn cpu_field(
    src: &Source<'_>,
    raw: Option<&Spanned<i64>>,
    field: &str,
) -> Result<Option<usize>, ConfigError> {
    match raw {
        Some(c) if (0..=1023).contains(c.get_ref()) => Ok(Some(*c.get_ref() as usize)),
        Some(c) => Err(src.error_at(
            c.span(),
            field,
            format!("{} is not allowed: a CPU number 0..=1023", c.get_ref()),
        )),
        None => Ok(None),
    }
}
