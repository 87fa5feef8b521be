//! `stance can …`: tools for candump logs (the format can-io records with `can.log`).
//!
//! - `stance can replay <log>` plays a log onto a bus (virtual or SocketCAN), keeping the
//!   log's inter-frame timing unless told otherwise.
//! - `stance can decode <log> --config <run.toml>` prints every frame decoded with the run's
//!   devices: MIT commands and replies per drive in physical units, DBC sensor signals,
//!   error frames, unknown ids; malformed lines are reported with their line number.
//!
//! Both read lines with stance-can-io's candump parser (the one can-io's log is checked
//! against) and send with its back ends.

mod decode;
mod devices;
mod replay;

use std::process::ExitCode;

use clap::Subcommand;

/// `stance can` subcommands.
#[derive(Debug, Subcommand)]
pub enum CanCommand {
    /// Play a candump log onto a bus, keeping the log's timing (or faster / slower).
    ///
    /// Exit codes: 0 played; 1 bad usage, unreadable or malformed log (nothing is sent
    /// then), or the bus cannot be opened.
    Replay(replay::ReplayArgs),
    /// Print a candump log decoded with the devices of a run configuration. Malformed lines
    /// are reported with their line number and skipped.
    Decode(decode::DecodeArgs),
}

/// Runs a `stance can` subcommand.
pub fn main(cmd: &CanCommand) -> ExitCode {
    let r = match cmd {
        CanCommand::Replay(a) => replay::main(a),
        CanCommand::Decode(a) => decode::main(a),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("stance can: {e:#}");
            ExitCode::FAILURE
        }
    }
}
