//! `stance`: the command researchers type. `stance run <config>` starts a process set from one
//! configuration file, supervises it and stops it in order, then prints a summary.

mod can_tools;
mod child;
mod compare;
mod echo;
mod echo_zenoh;
mod force_source;
mod model_eval;
mod observe;
mod plot;
mod recovery;
mod report;
mod run;
mod run_lock;
mod summary;
mod supervisor;
mod top;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// stance: a multi-process real-time runtime for model-based prosthesis control.
#[derive(Debug, Parser)]
#[command(name = "stance", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Commands,
}

#[derive(Debug, Subcommand)]
enum Commands {
    /// Start the process set of a run configuration, supervise it, stop it in reverse order
    /// and print a summary.
    ///
    /// Exit codes: 0 the run ended as asked (duration over, Ctrl-C or SIGTERM); 1 bad usage
    /// or configuration; 2 a critical process died (or exhausted its restarts); 3 a process did
    /// not come up.
    Run(run::RunArgs),
    /// Run the same simulated walk (lockstep, same seed and terrain) once per controller and
    /// print a table: tracking per domain, peak torque, CLF bound, force estimate against the
    /// truth, QP failures, deadline misses. Exit code 2 if any run failed, 130 if interrupted (Ctrl-C: the run under way stops, no table).
    Compare(compare::CompareArgs),
    /// Read a recording (MCAP from stance-logger) and print its walking metrics, the cycle
    /// owner's deadline misses and latency, and the samples the logger could not take.
    Report(report::ReportArgs),
    /// Repair a recording whose logger died before finishing it (power loss, a killed
    /// launcher): everything up to its last complete chunk is copied into a finished file
    /// that every MCAP reader opens, with a `recovery` record. `stance run` does this itself
    /// when its logger dies. Exit code 0 also when the file was finished already.
    Repair(recovery::RepairArgs),
    /// Draw a recording's figures as PNG files: knee and ankle against time and τ, V̇ against
    /// its bound, torques, estimated against true force, latency histograms; several
    /// recordings (e.g. `stance compare --record`) also side by side.
    Plot(plot::PlotArgs),
    /// A live table of a running set's processes from their heartbeats (state, cycles and
    /// rate, misses, rejected and dropped samples, safe-mode entries, latency), once a second;
    /// `--once` prints one table. Exit code 1 when no process of the run sends heartbeats.
    Top(top::TopArgs),
    /// Print a running set's samples of one topic live, one JSON line each (the recording's
    /// JSON); `--every K` prints one in K, `--count N` stops after N; `--zenoh` reads them
    /// from a bridge's Zenoh session (another machine). Exit code 1 when the run is not there
    /// or the topic stays silent.
    Echo(echo::EchoArgs),
    /// Model tools.
    #[command(subcommand)]
    Model(ModelCommand),
    /// CAN tools: replay and decode candump logs (such as can-io's `can.log`).
    #[command(subcommand)]
    Can(can_tools::CanCommand),
}

#[derive(Debug, Subcommand)]
enum ModelCommand {
    /// Print D, H, gravity, the heel/toe/socket Jacobians and J̇q̇ of a URDF at one state.
    Eval(model_eval::EvalArgs),
}

/// Exit code of bad usage (a missing argument, a value that does not parse), as for a bad
/// configuration: 2 means a critical process died, so clap's own 2 would mislead.
const EXIT_USAGE: u8 = 1;

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // --help and --version are not errors: clap prints them and says 0.
            let code = if e.use_stderr() { EXIT_USAGE } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match cli.command {
        Commands::Run(args) => run::main(&args),
        Commands::Compare(args) => compare::main(&args),
        Commands::Report(args) => report::main(&args),
        Commands::Repair(args) => recovery::main(&args),
        Commands::Plot(args) => plot::main(&args),
        Commands::Top(args) => top::main(&args),
        Commands::Echo(args) => echo::main(&args),
        Commands::Model(ModelCommand::Eval(args)) => model_eval::main(&args),
        Commands::Can(cmd) => can_tools::main(&cmd),
    }
}

/// Makes a path absolute against the current directory (children may run elsewhere).
fn absolute(path: &std::path::Path) -> PathBuf {
    std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf())
}
