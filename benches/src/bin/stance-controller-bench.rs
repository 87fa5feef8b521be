//! Per-cycle compute of the estimation and control chain, replayed on the states of a
//! simulated walk: fusion step, residual force-estimate step, and the controller step
//! (model terms + QP update + solve) with the tuned solver settings and with Clarabel's
//! defaults, interleaved cycle by cycle so both see the same machine.
//!
//! `cargo run --release -p stance-benches --bin stance-controller-bench -- --seconds 8`

use clap::Parser;
use stance_benches::report::{CHAIN_ROW, Row, print_table};
use stance_control::law::{ControlLaw, LawConfig};
use stance_estimate::{
    Applied, Fusion, FusionConfig, ResidualConfig, ResidualEstimator, ResidualSample,
};
use stance_model::Coords;
use stance_msgs::{ControllerKind, Domain, QpStatus as WireQpStatus};
use stance_qp::QpSettings;
use stance_rt::{LatencyStats, MonotonicClock};
use stance_tests::closed_loop::{Chain, ChainOptions, reference};

#[derive(Debug, Parser)]
struct Args {
    /// Simulated seconds of walking to record and replay.
    #[arg(long, default_value_t = 8.0)]
    seconds: f64,
    /// Replays of the recorded walk.
    #[arg(long, default_value_t = 3)]
    repeat: usize,
    /// Also write the rows as JSON.
    #[arg(long)]
    json: Option<std::path::PathBuf>,
}

fn law_with(settings: QpSettings, model: &stance_model::Model<5>) -> ControlLaw {
    let mut cfg = LawConfig {
        kind: ControllerKind::IdClfQpEstimated,
        ..LawConfig::default()
    };
    cfg.idclf.settings = settings;
    ControlLaw::new(model, reference(), cfg).expect("law")
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let mut law = LawConfig {
        kind: ControllerKind::IdClfQpEstimated,
        ..LawConfig::default()
    };
    law.idclf.settings = QpSettings::Tuned {
        max_iter: 50,
        time_limit_s: f64::INFINITY,
    };
    let opts = ChainOptions::new(
        stance_config::SimConfig {
            clock: stance_config::SimClock::Lockstep,
            ..stance_config::SimConfig::default()
        },
        law,
    );
    let mut chain = Chain::new(&opts);
    let n = (args.seconds * 1000.0) as usize;
    let records: Vec<_> = (0..n).map(|_| chain.step()).collect();
    let model = chain.model().clone();

    let tuned_settings = QpSettings::tuned();
    let mut tuned = law_with(tuned_settings, &model);
    let mut defaults = law_with(QpSettings::ClarabelDefaults, &model);
    let reference = reference();
    let mut fusion = Fusion::new(
        &model,
        FusionConfig::new(*reference.stance.phase(), *reference.swing.phase()),
    )?;
    let mut residual = ResidualEstimator::new(ResidualConfig::default())?;

    let mut s_fusion = LatencyStats::new();
    let mut s_residual = LatencyStats::new();
    let mut s_tuned = LatencyStats::new();
    let mut s_defaults = LatencyStats::new();
    let mut s_pd = LatencyStats::new();
    // The whole chain of one cycle, as the loop runs it: fusion + residual + controller
    // (tuned). Its percentiles, not the sum of the steps' percentiles, are the compute part
    // of the loop's physical limit (`stance-bench-limit`).
    let mut s_chain = LatencyStats::new();
    let (mut fail_tuned, mut fail_defaults, mut qp_cycles) = (0u64, 0u64, 0u64);
    for rep in 0..args.repeat {
        let t_offset = rep as f64 * args.seconds;
        for (i, r) in records.iter().enumerate() {
            let mut raw = r.raw;
            raw.header.stamp_ns += (t_offset * 1e9) as u64;
            let t0 = MonotonicClock::now();
            let _ =
                std::hint::black_box(fusion.step(&model, &raw, raw.header.stamp_ns as f64 * 1e-9));
            let dt_fusion = MonotonicClock::now() - t0;
            s_fusion.record(dt_fusion);
            let mut chain_ns = dt_fusion;
            if let Some(sample) = ResidualSample::from_state(&r.state) {
                let mut sample = sample;
                sample.t += t_offset;
                let applied = i
                    .checked_sub(1)
                    .map(|j| Applied {
                        torque: records[j].command.torque,
                        constraint: Coords::from(records[j].command.constraint_force),
                    })
                    .unwrap_or_else(Applied::zero);
                let t0 = MonotonicClock::now();
                let _ = std::hint::black_box(residual.step(&model, &sample, &applied));
                let dt = MonotonicClock::now() - t0;
                s_residual.record(dt);
                chain_ns += dt;
            }
            let stance_qp = r.state.domain == Domain::Stance.to_raw()
                && r.state.domain_cycles >= tuned.config().qp_after_cycles;
            // Alternate which settings go first so neither always has the warmer cache.
            let order: [&mut ControlLaw; 2] = if i % 2 == 0 {
                [&mut tuned, &mut defaults]
            } else {
                [&mut defaults, &mut tuned]
            };
            for (slot, l) in order.into_iter().enumerate() {
                let is_tuned = (i % 2 == 0) == (slot == 0);
                let t0 = MonotonicClock::now();
                let (_, d) = l.step(&model, &r.state, Some(&r.force));
                let dt = MonotonicClock::now() - t0;
                if is_tuned {
                    chain_ns += dt;
                }
                if !stance_qp {
                    if is_tuned {
                        s_pd.record(dt);
                    }
                    continue;
                }
                // Solver failures only (not the fallbacks for invalid input).
                let failed = d.fallback == 1
                    && d.qp_status != WireQpStatus::InvalidInput.to_raw()
                    && d.qp_status != WireQpStatus::NotRun.to_raw();
                if is_tuned {
                    s_tuned.record(dt);
                    fail_tuned += u64::from(failed);
                    qp_cycles += 1;
                } else {
                    s_defaults.record(dt);
                    fail_defaults += u64::from(failed);
                }
            }
            s_chain.record(chain_ns);
        }
    }
    let rows = vec![
        Row::from_stats("fusion step", &s_fusion),
        Row::from_stats("residual force-estimate step", &s_residual),
        Row::from_stats("controller step, swing PD", &s_pd),
        Row::from_stats("controller step, QP tuned", &s_tuned),
        Row::from_stats("controller step, QP defaults", &s_defaults),
        Row::from_stats(CHAIN_ROW, &s_chain),
    ];
    print_table(
        &format!(
            "stance-controller-bench: {} s of walking replayed {}×, {} stance QP cycles per settings",
            args.seconds, args.repeat, qp_cycles
        ),
        &rows,
    );
    let (t, d) = (s_tuned.summary(), s_defaults.summary());
    println!(
        "  QP step defaults / tuned: p50 {:.2}, p99 {:.2}; solver failures (not solved, or over the 0.5 ms time limit): tuned {fail_tuned}, defaults {fail_defaults} of {qp_cycles}",
        d.p50_ns as f64 / t.p50_ns.max(1) as f64,
        d.p99_ns as f64 / t.p99_ns.max(1) as f64,
    );
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&rows)? + "\n")?;
    }
    Ok(())
}
