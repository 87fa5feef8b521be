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
    /// Field overrides on top of the file, `KEY=VALUE` (the launcher passes its own on).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

impl ProcessArgs {
    /// The parsed overrides.
    pub fn overrides(&self) -> anyhow::Result<Vec<stance_config::Override>> {
        self.set
            .iter()
            .map(|s| stance_config::Override::parse(s).map_err(anyhow::Error::msg))
            .collect()
    }
}

/// A process's exit: success, or the error's whole chain on stderr after the binary's
/// `name`, and failure (the launcher reports the exit status and the last stderr lines).
pub fn exit_code(name: &str, result: anyhow::Result<()>) -> std::process::ExitCode {
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{name}: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
