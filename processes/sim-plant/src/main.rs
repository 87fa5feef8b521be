//! `stance-sim-plant`: the simulated plant as a process. With `sim.devices = "direct"` it
//! owns the cycle in simulation: publishes `sensors/raw` and `sim/truth` every cycle, takes
//! the `command` of the cycle (through the hold-then-safe gate) when the set has a
//! controller, applies zero torque and says so in `health` when it has none. Clocks:
//! `realtime` (absolute-deadline periodic loop) or `lockstep` (the next cycle starts as soon
//! as this one's command is in).
//!
//! With `sim.devices = "can"` it emulates the `[can]` drives and DBC sensors on the virtual
//! bus and can-io owns the cycle: the plant steps when the cycle's commands arrive (see
//! `stance_plant::emulation` for the clock and reply timing), and still publishes
//! `sim/truth` every step with the torques the emulated drives applied.

use std::process::ExitCode;

use anyhow::Context;
use clap::Parser;
use stance_config::{SimClock, SimConfig, SimDevices};
use stance_msgs::Role;
use stance_plant::Plant;
use stance_process::{ProcessArgs, ProcessContext};

mod direct;
mod emulated;

#[derive(Debug, Parser)]
struct Args {
    #[command(flatten)]
    common: ProcessArgs,
}

/// Lockstep without a deadline still gives up on a command after this long (ns), so a dead
/// controller cannot hang the plant.
pub(crate) const LOCKSTEP_TIMEOUT_NS: u64 = SimClock::LOCKSTEP_TIMEOUT_NS;

fn main() -> ExitCode {
    stance_process::exit_code("stance-sim-plant", run(&Args::parse()))
}

/// The plant of `[sim]`, its human walking the reference the set tracks (`[gait]`, or
/// `sim.gait` fitted with the defaults).
fn build_plant(
    run: &stance_config::RunConfig,
    sim: &SimConfig,
    period_ns: u64,
) -> anyhow::Result<Plant> {
    let urdf = std::fs::read_to_string(&sim.model_path)
        .with_context(|| format!("sim.model: cannot read {}", sim.model_path.display()))?;
    let gait = std::fs::read_to_string(&sim.gait_path)
        .with_context(|| format!("sim.gait: cannot read {}", sim.gait_path.display()))?;
    let model =
        stance_model::Model::<{ stance_plant::N }>::from_urdf_str(&urdf).with_context(|| {
            format!(
                "sim.model: {} is not a usable model",
                sim.model_path.display()
            )
        })?;
    let data = stance_gait::data::parse_gait_csv(&gait).with_context(|| {
        format!(
            "sim.gait: {} is not a stride table",
            sim.gait_path.display()
        )
    })?;
    let reference = stance_process::load_gait(run)?;
    Plant::new(model, &data, &reference, sim, period_ns).context("building the plant")
}

fn run(args: &Args) -> anyhow::Result<()> {
    let mut ctx = ProcessContext::start(&args.common, Role::SimPlant)?;
    let sim = ctx
        .run
        .require_sim("the simulated plant needs one")?
        .clone();
    let plant = build_plant(&ctx.run, &sim, ctx.run.loop_.period_ns)?;
    match sim.devices {
        SimDevices::Can => emulated::run(&mut ctx, &sim, plant),
        SimDevices::Direct => direct::run(&mut ctx, &sim, plant),
    }
}
