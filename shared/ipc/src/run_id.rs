//! The run id: the name that separates one run's services from every other run's.

/// A validated run id: 1–48 characters from `[A-Za-z0-9_-]`.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct RunId(String);

/// Why a run id was rejected.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RunIdError {
    /// Empty or too long.
    #[error("run id {0:?} must be 1 to 48 characters long")]
    Length(String),
    /// A character outside `[A-Za-z0-9_-]`.
    #[error("run id {0:?} may only contain letters, digits, '-' and '_'")]
    Character(String),
}

impl RunId {
    /// Validates `text` as a run id.
    pub fn new(text: &str) -> Result<Self, RunIdError> {
        if text.is_empty() || text.len() > 48 {
            return Err(RunIdError::Length(text.into()));
        }
        if !text
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            return Err(RunIdError::Character(text.into()));
        }
        Ok(Self(text.into()))
    }

    /// A fresh run id from a label, the process id and the clock: unique on this machine.
    pub fn generate(label: &str) -> Self {
        let label: String = label
            .chars()
            .filter(|c| c.is_ascii_alphanumeric() || *c == '-' || *c == '_')
            .take(16)
            .collect();
        let label = if label.is_empty() {
            "run".to_string()
        } else {
            label
        };
        let nanos = stance_rt::MonotonicClock::now() % 1_000_000_000_000;
        Self(format!("{label}-{}-{nanos}", std::process::id()))
    }

    /// The id text.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// The full service name of `topic` in this run: `stance/<run-id>/<topic>`.
    pub fn service_name(&self, topic: &str) -> String {
        format!("stance/{}/{}", self.0, topic)
    }
}

impl core::fmt::Display for RunId {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(&self.0)
    }
}
