//! The configuration text and where its parts are: line numbers for messages.

use std::path::{Path, PathBuf};

use crate::ConfigError;

/// The file being loaded, for building errors that point into it.
#[derive(Debug, Clone)]
pub(crate) struct Source<'a> {
    pub path: &'a Path,
    pub text: &'a str,
}

impl Source<'_> {
    /// 1-based line of a byte offset.
    pub fn line_of(&self, offset: usize) -> usize {
        let end = offset.min(self.text.len());
        self.text.as_bytes()[..end]
            .iter()
            .filter(|b| **b == b'\n')
            .count()
            + 1
    }

    /// An error at the byte span of a value.
    pub fn error_at(
        &self,
        span: core::ops::Range<usize>,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> ConfigError {
        ConfigError {
            file: self.path.to_path_buf(),
            line: Some(self.line_of(span.start)),
            field: field.into(),
            message: message.into(),
        }
    }

    /// `key` as one of the named `options`, or an error at `span` that lists them.
    pub fn choice<T: Copy>(
        &self,
        key: &str,
        span: core::ops::Range<usize>,
        field: &str,
        options: &[(&str, T)],
    ) -> Result<T, ConfigError> {
        options
            .iter()
            .find(|(n, _)| *n == key)
            .map(|(_, t)| *t)
            .ok_or_else(|| {
                let names: Vec<String> = options.iter().map(|(n, _)| format!("{n:?}")).collect();
                self.error_at(
                    span,
                    field,
                    format!(
                        "{key:?} is not allowed: expected one of {}",
                        names.join(", ")
                    ),
                )
            })
    }

    /// An error without a position (a missing section or field).
    pub fn error(&self, field: impl Into<String>, message: impl Into<String>) -> ConfigError {
        ConfigError {
            file: self.path.to_path_buf(),
            line: None,
            field: field.into(),
            message: message.into(),
        }
    }

    /// Converts a TOML parse or type error: its span gives the line, and the key written at
    /// the start of that line names the field when the message does not.
    pub fn toml_error(&self, err: &toml::de::Error) -> ConfigError {
        let line = err.span().map(|s| self.line_of(s.start));
        let message = err.message().trim().to_string();
        let field = backticked(&message)
            .filter(|_| {
                message.starts_with("unknown field") || message.starts_with("missing field")
            })
            .or_else(|| line.and_then(|l| self.key_on_line(l)))
            .unwrap_or_else(|| "(syntax)".into());
        ConfigError {
            file: self.path.to_path_buf(),
            line,
            field,
            message,
        }
    }

    /// The key of a `key = value` line, if the line has that form.
    fn key_on_line(&self, line: usize) -> Option<String> {
        let text = self.text.lines().nth(line.checked_sub(1)?)?;
        let (key, _) = text.split_once('=')?;
        let key = key.trim();
        (!key.is_empty() && !key.starts_with('[')).then(|| key.to_string())
    }
}

/// The first `word` between backticks in a serde message.
fn backticked(message: &str) -> Option<String> {
    let start = message.find('`')? + 1;
    let len = message[start..].find('`')?;
    Some(message[start..start + len].to_string())
}

/// Where bare binary names are looked up: a list of directories (the `stance` executable's
/// own directory first, then `PATH`). Names containing `/` are paths relative to the
/// configuration file's directory.
#[derive(Debug, Clone, Default)]
pub struct BinarySearch {
    /// Directories, in order.
    pub dirs: Vec<PathBuf>,
}

impl BinarySearch {
    /// The directory of the running executable, then every `PATH` entry.
    pub fn from_environment() -> Self {
        let mut dirs = Vec::new();
        if let Some(dir) = std::env::current_exe()
            .ok()
            .and_then(|p| p.parent().map(Path::to_path_buf))
        {
            dirs.push(dir);
        }
        if let Some(path) = std::env::var_os("PATH") {
            dirs.extend(std::env::split_paths(&path));
        }
        Self { dirs }
    }

    /// Resolves `binary` for a configuration file at `config_path`.
    pub fn resolve(&self, binary: &str, config_path: &Path) -> Result<PathBuf, String> {
        if binary.contains('/') {
            let base = config_path.parent().unwrap_or(Path::new("."));
            let p = base.join(binary);
            return if is_executable(&p) {
                Ok(p)
            } else {
                Err(format!("no executable file at {}", p.display()))
            };
        }
        for dir in &self.dirs {
            let p = dir.join(binary);
            if is_executable(&p) {
                return Ok(p);
            }
        }
        let looked: Vec<String> = self
            .dirs
            .iter()
            .take(4)
            .map(|d| d.display().to_string())
            .collect();
        Err(format!(
            "binary {binary:?} not found (looked in {}{}); build it with `cargo build --release --workspace` or give a path",
            looked.join(", "),
            if self.dirs.len() > 4 {
                ", and the rest of PATH"
            } else {
                ""
            }
        ))
    }
}

fn is_executable(path: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt;
    std::fs::metadata(path)
        .map(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
        .unwrap_or(false)
}
