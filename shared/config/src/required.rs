//! Sections a process cannot run without: `[can]` for can-io and `stance can`, `[sim]` for
//! the simulated plant. One error, naming the file, the section and who needs it.

use std::path::PathBuf;

use crate::{CanConfig, RunConfig, SimConfig};

/// The run file has no section that is needed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}: no [{section}] section: {needed_by}", path.display())]
pub struct MissingSection {
    /// The run file.
    pub path: PathBuf,
    /// The section's name.
    pub section: &'static str,
    /// Who needs it, as a clause ("can-io needs one").
    pub needed_by: &'static str,
}

impl RunConfig {
    fn missing(&self, section: &'static str, needed_by: &'static str) -> MissingSection {
        MissingSection {
            path: self.path.clone(),
            section,
            needed_by,
        }
    }

    /// `[can]`, or the error saying who needed it.
    pub fn require_can(&self, needed_by: &'static str) -> Result<&CanConfig, MissingSection> {
        self.can
            .as_ref()
            .ok_or_else(|| self.missing("can", needed_by))
    }

    /// `[sim]`, or the error saying who needed it.
    pub fn require_sim(&self, needed_by: &'static str) -> Result<&SimConfig, MissingSection> {
        self.sim
            .as_ref()
            .ok_or_else(|| self.missing("sim", needed_by))
    }
}
