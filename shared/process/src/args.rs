//! The arguments the launcher gives every process.

use std::path::PathBuf;

/// Common command-line arguments of a stance process.
#[derive(Debug, Clone, clap::Args)]
pub struct ProcessArgs {
    /// The run configuration file.
    #[arg(long)]
    pub config: PathBuf,
    /// The run id (service prefix `stance/<run-id>/`).
    #[arg(long)]
    pub run_id: String,
    /// This process's name in the configuration's `[[process]]` list.
    #[arg(long)]
    pub name: String,
}
