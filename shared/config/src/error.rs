//! The one error type of configuration loading.

use std::path::PathBuf;

/// A configuration problem: which file, which line, which field, and what is allowed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}{}: {field}: {message}", file.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
pub struct ConfigError {
    /// The file.
    pub file: PathBuf,
    /// 1-based line, when known.
    pub line: Option<usize>,
    /// Dotted field path, e.g. `loop.deadline_us` or `process[fusion].binary`.
    pub field: String,
    /// What is wrong and what is allowed.
    pub message: String,
}
