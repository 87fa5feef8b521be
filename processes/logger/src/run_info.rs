//! What the recording says about its run: versions, the run's identity and the figures
//! `stance report` needs (torque limits, cadence, the recovery window), the configuration
//! text and the time base.

use std::collections::BTreeMap;

use stance_logger::writer::RunInfo;
use stance_process::ProcessContext;
use stance_rt::MonotonicClock;

/// The run's information, from the validated configuration.
pub fn run_info(ctx: &ProcessContext) -> RunInfo {
    let mut versions = BTreeMap::from([
        ("stance".to_owned(), env!("CARGO_PKG_VERSION").to_owned()),
        (
            "stance-record".to_owned(),
            env!("CARGO_PKG_VERSION").to_owned(),
        ),
    ]);
    if let Some(rev) = option_env!("STANCE_GIT_REV") {
        versions.insert("git".to_owned(), rev.to_owned());
    }
    let limit = ctx.run.controller.law.idclf.torque_limit;
    let mut run = BTreeMap::from([
        ("run_id".to_owned(), ctx.ipc.run().to_string()),
        ("name".to_owned(), ctx.run.name.clone()),
        ("config".to_owned(), ctx.run.path.display().to_string()),
        ("logger".to_owned(), ctx.me.name.clone()),
        ("period_ns".to_owned(), ctx.run.loop_.period_ns.to_string()),
        // What `stance report` needs for the walk's figures against the truth.
        ("torque_limit_knee".to_owned(), limit[0].to_string()),
        ("torque_limit_ankle".to_owned(), limit[1].to_string()),
    ]);
    if let Some(sim) = &ctx.run.sim {
        run.insert("cadence_spm".to_owned(), sim.human.cadence_spm.to_string());
        if let Some((from, to)) = sim.recovery_window_s() {
            run.insert("recovery_from_s".to_owned(), from.to_string());
            run.insert("recovery_to_s".to_owned(), to.to_string());
        }
    }
    let config_name = ctx
        .run
        .path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "config.toml".to_owned());
    RunInfo {
        versions,
        run,
        config: Some((config_name, ctx.run.text.clone())),
        start_ns: MonotonicClock::now(),
        time_base: Some({
            let (offset, source) = stance_rt::time_base::run_offset_ns();
            (offset, source.name())
        }),
    }
}
