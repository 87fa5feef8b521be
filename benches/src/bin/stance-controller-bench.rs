//! Per-cycle compute of the estimation and control chain, replayed on the states of a
//! simulated walk: fusion step, residual force-estimate step, and the controller step
//! (model terms + QP update + solve): the shipped one (condensed QP, dense active-set
//! solver), the condensed QP by Clarabel (tuned settings), the full formulation (q̈ kept, the
//! dynamics as equality rows) by Clarabel, and the condensed QP by Clarabel with its
//! defaults, interleaved cycle by cycle (the order rotating) so that all see the same machine.
//!
//! `cargo run --release -p stance-benches --bin stance-controller-bench -- --seconds 8`

use clap::Parser;
use stance_benches::report::{CHAIN_ROW, Row, print_table};
use stance_chain::{Chain, ChainOptions, reference};
use stance_control::idclf::{QpFormulation, QpMethod};
use stance_control::law::{ControlLaw, LawConfig};
use stance_estimate::{
    Applied, Fusion, FusionConfig, ResidualConfig, ResidualEstimator, ResidualSample,
};
use stance_model::Coords;
use stance_msgs::{ControllerKind, Domain, QpStatus as WireQpStatus};
use stance_qp::QpSettings;
use stance_rt::{LatencyStats, MonotonicClock};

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

fn law_with(
    settings: QpSettings,
    formulation: QpFormulation,
    method: QpMethod,
    model: &stance_model::Model<5>,
) -> ControlLaw {
    let mut cfg = LawConfig {
        kind: ControllerKind::IdClfQpEstimated,
        ..LawConfig::default()
    };
    cfg.idclf.settings = settings;
    cfg.idclf.formulation = formulation;
    cfg.idclf.method = method;
    ControlLaw::new(model, reference(), cfg).expect("law")
}

/// One variant of the controller step and what it measured.
struct Variant {
    label: &'static str,
    law: ControlLaw,
    stats: LatencyStats,
    failures: u64,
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

    let tuned = QpSettings::tuned();
    let mut variants = [
        (
            "controller step, QP active set",
            tuned,
            QpFormulation::Condensed,
            QpMethod::ActiveSet,
        ),
        (
            "controller step, QP tuned",
            tuned,
            QpFormulation::Condensed,
            QpMethod::Clarabel,
        ),
        (
            "controller step, QP tuned, full formulation",
            tuned,
            QpFormulation::Full,
            QpMethod::Clarabel,
        ),
        (
            "controller step, QP defaults",
            QpSettings::ClarabelDefaults,
            QpFormulation::Condensed,
            QpMethod::Clarabel,
        ),
    ]
    .map(|(label, settings, formulation, method)| Variant {
        label,
        law: law_with(settings, formulation, method, &model),
        stats: LatencyStats::new(),
        failures: 0,
    });
    let reference = reference();
    let mut fusion = Fusion::new(
        &model,
        FusionConfig::new(*reference.stance.phase(), *reference.swing.phase()),
    )?;
    let mut residual = ResidualEstimator::new(ResidualConfig::default())?;

    let mut s_fusion = LatencyStats::new();
    let mut s_residual = LatencyStats::new();
    let mut s_pd = LatencyStats::new();
    // The whole chain of one cycle, as the loop runs it: fusion + residual + controller
    // (tuned). Its percentiles, not the sum of the steps' percentiles, are the compute part
    // of the loop's physical limit (`stance-bench-limit`).
    let mut s_chain = LatencyStats::new();
    let mut qp_cycles = 0u64;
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
                && r.state.domain_cycles >= variants[0].law.config().qp_after_cycles;
            qp_cycles += u64::from(stance_qp);
            // Rotate which variant goes first so none always has the warmer cache.
            let n_var = variants.len();
            for slot in 0..n_var {
                let v_i = (slot + i) % n_var;
                let v = &mut variants[v_i];
                let t0 = MonotonicClock::now();
                let (_, d) = v.law.step(&model, &r.state, Some(&r.force));
                let dt = MonotonicClock::now() - t0;
                // The shipped variant is the loop's controller.
                if v_i == 0 {
                    chain_ns += dt;
                }
                if !stance_qp {
                    if v_i == 0 {
                        s_pd.record(dt);
                    }
                    continue;
                }
                // Solver failures only (not the fallbacks for invalid input).
                let failed = d.fallback == 1
                    && d.qp_status != WireQpStatus::InvalidInput.to_raw()
                    && d.qp_status != WireQpStatus::NotRun.to_raw();
                v.stats.record(dt);
                v.failures += u64::from(failed);
            }
            s_chain.record(chain_ns);
        }
    }
    let mut rows = vec![
        Row::from_stats("fusion step", &s_fusion),
        Row::from_stats("residual force-estimate step", &s_residual),
        Row::from_stats("controller step, swing PD", &s_pd),
    ];
    rows.extend(variants.iter().map(|v| Row::from_stats(v.label, &v.stats)));
    rows.push(Row::from_stats(CHAIN_ROW, &s_chain));
    print_table(
        &format!(
            "stance-controller-bench: {} s of walking replayed {}×, {} stance QP cycles per variant",
            args.seconds, args.repeat, qp_cycles
        ),
        &rows,
    );
    let [a, c, f, d] = [0, 1, 2, 3].map(|k| variants[k].stats.summary());
    let ratio = |x: u64, y: u64| x as f64 / y.max(1) as f64;
    println!(
        "  QP step condensed Clarabel / active set: p50 {:.2}, p99 {:.2}; full / condensed (Clarabel): p50 {:.2}, p99 {:.2}; defaults / tuned (condensed): p50 {:.2}, p99 {:.2}",
        ratio(c.p50_ns, a.p50_ns),
        ratio(c.p99_ns, a.p99_ns),
        ratio(f.p50_ns, c.p50_ns),
        ratio(f.p99_ns, c.p99_ns),
        ratio(d.p50_ns, c.p50_ns),
        ratio(d.p99_ns, c.p99_ns),
    );
    let fallbacks = variants[0].law.qp().map_or(0, |q| q.active_set_fallbacks());
    println!("  active-set cycles Clarabel had to solve (no KKT point found): {fallbacks}");
    println!(
        "  solver failures (not solved, or over the 0.5 ms time limit), of {qp_cycles}: {}",
        variants
            .iter()
            .map(|v| format!(
                "{} {}",
                v.label.trim_start_matches("controller step, "),
                v.failures
            ))
            .collect::<Vec<_>>()
            .join(", ")
    );
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&rows)? + "\n")?;
    }
    Ok(())
}
