//! `stance-can-io`: the hardware cycle owner. Brings the drives up (MIT: motor mode; CiA 402:
//! PDO map, CST, operation enabled), then each period
//! reads replies and sensor frames, publishes `sensors/raw`, waits for the controller's
//! command of the cycle until the deadline, and sends the torques the safety authority
//! allows. Every safety transition is logged (naming the drive at fault) and published in
//! `health`. On shutdown the drives are sent zero torque and "exit motor mode" (MIT) or
//! "disable voltage" and NMT stop (CiA 402) — also when the cycle panics: the panic is
//! caught, those frames go out, and can-io exits with an error naming it (a SIGKILL or a
//! power loss leaves it to the drives' own time-out, `[can.watchdog]`).

use std::process::ExitCode;

use anyhow::Context;
use clap::Parser;
use stance_canbus::frame_log::{FrameLog, LoggingBus};
use stance_canbus::socketcan_bus::SocketCanBus;
use stance_canbus::virtual_bus::VirtualBus;
use stance_config::CanBackend;
use stance_msgs::Role;
use stance_process::{ProcessArgs, ProcessContext};

mod cycle_loop;
mod exit_report;

#[derive(Debug, Parser)]
struct Args {
    #[command(flatten)]
    common: ProcessArgs,
    /// Fault injection for the safety tests: panic in cycle N, to check that the drives
    /// still get their shutdown frames.
    #[arg(long, hide = true, value_name = "N")]
    inject_panic_at_cycle: Option<u64>,
}

fn main() -> ExitCode {
    stance_process::exit_code("stance-can-io", run(&Args::parse()))
}

fn run(args: &Args) -> anyhow::Result<()> {
    let mut ctx = ProcessContext::start(&args.common, Role::CanIo)?;
    let can = ctx.run.require_can("can-io needs one")?.clone();
    let dbc = stance_process::load_dbc(&can)?;
    let parts = stance_can_io::setup::build(&can, &ctx.run.loop_, dbc.as_deref())?;
    let (log, rec) = FrameLog::open_configured(&can, ctx.ipc.run().as_str())?.unzip();
    let done = match can.backend {
        CanBackend::Virtual => {
            let bus = VirtualBus::open(&ctx.ipc, &can.bus, Role::CanIo, 0, ctx.wait_strategy())?;
            cycle_loop::run(
                &mut ctx,
                LoggingBus::new(bus, rec),
                parts,
                &can,
                args.inject_panic_at_cycle,
            )
        }
        CanBackend::SocketCan => {
            let bus = SocketCanBus::open(&can.bus).with_context(|| {
                format!("can.bus: cannot open SocketCAN interface {:?}", can.bus)
            })?;
            cycle_loop::run(
                &mut ctx,
                LoggingBus::new(bus, rec),
                parts,
                &can,
                args.inject_panic_at_cycle,
            )
        }
    };
    if let Some(log) = log {
        let path = log.path().map(|p| p.display().to_string());
        let s = log.finish();
        tracing::info!(
            "can-io: frame log {}: {} frames written, {} dropped (queue full), {} lost to I/O{}",
            path.unwrap_or_default(),
            s.written,
            s.dropped,
            s.lost_to_io,
            s.error.map(|e| format!(" ({e})")).unwrap_or_default()
        );
    }
    done
}
