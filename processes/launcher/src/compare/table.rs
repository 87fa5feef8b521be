//! The tables `stance compare` prints: one row per controller (and swept value), the mean
//! and half range over the seeds, and with `--recovery` the recovery table.

use stance_metrics::WalkSummary;

use super::{CompareArgs, CompareRow};

/// One table row: the first cell left-aligned in its width, the others right-aligned.
fn print_row(widths: &[usize], cells: &[String]) {
    let mut out = String::from("  ");
    for (i, c) in cells.iter().enumerate() {
        if i == 0 {
            out += &format!("{c:<width$}", width = widths[i]);
        } else {
            out += &format!("{c:>width$}", width = widths[i]);
        }
    }
    println!("{out}");
}

/// Mean and half range of one metric over a controller's seeds ("—" when absent).
fn agg(rows: &[&CompareRow], f: impl Fn(&WalkSummary) -> f64, scale: f64, digits: usize) -> String {
    let v: Vec<f64> = rows
        .iter()
        .filter_map(|r| r.walk.as_ref().map(&f))
        .filter(|x| x.is_finite())
        .map(|x| x * scale)
        .collect();
    if v.is_empty() {
        return "—".into();
    }
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    if v.len() == 1 {
        return format!("{mean:.digits$}");
    }
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    format!("{mean:.digits$}±{:.digits$}", (hi - lo) / 2.0)
}

/// A force-fit figure, or NaN (printed as "—") when the run had no estimate / truth pairs.
fn fit_or_nan(fit: &stance_metrics::ForceFit, value: f64) -> f64 {
    if fit.samples > 0 { value } else { f64::NAN }
}

/// The recovery scenario's table: per row, the knee's error after the offset, its peak, and
/// the time until it stays inside 1° (over the seeds that settled within that stance).
fn print_recovery(rows: &[CompareRow]) {
    let mut order: Vec<String> = Vec::new();
    for r in rows {
        if !order.contains(&r.label()) {
            order.push(r.label());
        }
    }
    let first = order
        .iter()
        .map(|n| n.chars().count() + 2)
        .max()
        .unwrap_or(0);
    let w = [first.max(22), 8, 10, 10, 15, 11, 15, 15];
    let line = |cells: &[String]| print_row(&w, cells);
    println!();
    println!(
        "  recovery: one swing pushed (swing-knee-push); the stance after it started with the knee off"
    );
    line(&[
        "controller".into(),
        "seeds".into(),
        "off °".into(),
        "peak °".into(),
        "first <1° s".into(),
        "stays <1°".into(),
        "from s".into(),
        "stance s".into(),
    ]);
    let deg = 180.0 / std::f64::consts::PI;
    for name in order {
        let rs: Vec<&CompareRow> = rows.iter().filter(|r| r.label() == name).collect();
        let rec = |f: fn(&stance_metrics::truth::Recovery) -> f64| {
            move |w: &WalkSummary| w.truth.and_then(|t| t.recovery).map_or(f64::NAN, |r| f(&r))
        };
        let watched = rs
            .iter()
            .filter(|r| r.walk.as_ref().and_then(|w| w.truth?.recovery).is_some())
            .count();
        let settled = rs
            .iter()
            .filter(|r| {
                r.walk
                    .as_ref()
                    .and_then(|w| w.truth?.recovery?.settle_s)
                    .is_some()
            })
            .count();
        line(&[
            name.clone(),
            format!("{watched}/{}", rs.len()),
            agg(&rs, rec(|r| r.initial_error), deg, 1),
            agg(&rs, rec(|r| r.peak_error), deg, 1),
            agg(&rs, rec(|r| r.first_inside_s.unwrap_or(f64::NAN)), 1.0, 3),
            format!("{settled}/{watched}"),
            agg(&rs, rec(|r| r.settle_s.unwrap_or(f64::NAN)), 1.0, 3),
            agg(&rs, rec(|r| r.stance_s), 1.0, 3),
        ]);
    }
    println!(
        "  off: |true knee − desired| at the heel strike after the pushed swing; first <1°: time from that heel strike until"
    );
    println!(
        "  the error first came within 1°; stays <1°: seeds whose knee then stayed within 1° to the end of that stance (the"
    );
    println!(
        "  true toe-off, or the controller's switch to swing if that came first: from it the desired is the swing reference's),"
    );
    println!(
        "  from: the time from the heel strike on which it did (over those seeds; — when none did)."
    );
}

pub(super) fn print_table(config: &str, args: &CompareArgs, rows: &[CompareRow]) {
    let mut order: Vec<String> = Vec::new();
    for r in rows {
        if !order.contains(&r.label()) {
            order.push(r.label());
        }
    }
    let seeds: Vec<String> = {
        let mut s: Vec<u64> = rows.iter().map(|r| r.seed).collect();
        s.sort_unstable();
        s.dedup();
        s.iter().map(u64::to_string).collect()
    };
    println!();
    println!(
        "stance compare — {config}: {} s simulated per run (first {} s left out), lockstep, seed{} {}{}",
        args.duration,
        args.warmup,
        if seeds.len() > 1 { "s" } else { "" },
        seeds.join(", "),
        if args.set.is_empty() {
            String::new()
        } else {
            format!(", --set {}", args.set.join(" --set "))
        }
    );
    let sources: Vec<String> = {
        let mut v: Vec<String> = Vec::new();
        for r in rows.iter().filter(|r| r.force_source != "none") {
            let t = format!("{} on {}", r.controller, r.force_source);
            if !v.contains(&t) {
                v.push(t);
            }
        }
        v
    };
    if !sources.is_empty() {
        println!("  (force sources: {})", sources.join(", "));
    }
    if seeds.len() > 1 {
        println!("  (values: mean ± half the range over the seeds)");
    }
    println!();
    let expected: Vec<f64> = rows
        .iter()
        .filter_map(|r| r.walk.as_ref()?.truth?.expected_heel_strikes)
        .collect();
    if let Some(e) = expected.first() {
        println!("  (the human's cadence implies {e:.1} heel strikes per run)");
    }
    println!();
    let first = order
        .iter()
        .map(|n| n.chars().count() + 2)
        .max()
        .unwrap_or(0);
    let w = [
        first.max(22),
        9,
        10,
        11,
        11,
        11,
        11,
        11,
        11,
        11,
        11,
        11,
        11,
        11,
        12,
        12,
        12,
        12,
        7,
        7,
    ];
    let head = [
        ("controller", ""),
        ("heel", "strikes"),
        ("stance", "%"),
        ("stance °", "knee"),
        ("stance °", "ankle"),
        ("swing °", "knee"),
        ("swing °", "ankle"),
        ("at lim", "%"),
        ("knee stop", "hits"),
        ("knee stop", "rad/s"),
        ("chatter", "ankle %"),
        ("Δu st", "knee"),
        ("Δu st", "ankle"),
        ("ζ>0 %", "stance QP"),
        ("F RMSE N", "z"),
        ("F R²", "z"),
        ("ΣF R² st", "z"),
        ("ΣF R² st", "knee"),
        ("QP", "fails"),
        ("safe", "cmds"),
    ];
    let line = |cells: &[String]| print_row(&w, cells);
    line(&head.iter().map(|h| h.0.to_string()).collect::<Vec<_>>());
    line(&head.iter().map(|h| h.1.to_string()).collect::<Vec<_>>());
    let deg = 180.0 / std::f64::consts::PI;
    // Figures from the simulator's truth (NaN, printed "—", without one).
    let truth = |f: fn(&stance_metrics::TruthWalk) -> f64| {
        move |w: &WalkSummary| w.truth.as_ref().map_or(f64::NAN, f)
    };
    for name in order {
        let rs: Vec<&CompareRow> = rows.iter().filter(|r| r.label() == name).collect();
        if rs.iter().all(|r| r.walk.is_none()) {
            println!(
                "  {name:<width$} (no controller diagnostics: {})",
                rs[0].reason,
                width = w[0]
            );
            continue;
        }
        line(&[
            name.to_string(),
            agg(&rs, truth(|t| t.heel_strikes as f64), 1.0, 0),
            agg(&rs, truth(|t| t.stance_share), 100.0, 1),
            agg(&rs, truth(|t| t.stance.knee_rms), deg, 2),
            agg(&rs, truth(|t| t.stance.ankle_rms), deg, 2),
            agg(&rs, truth(|t| t.swing.knee_rms), deg, 2),
            agg(&rs, truth(|t| t.swing.ankle_rms), deg, 2),
            agg(&rs, truth(|t| t.torque_at_limit_share), 100.0, 2),
            agg(&rs, truth(|t| t.knee_past_extension.entries as f64), 1.0, 0),
            // A run whose knee never entered its stop has no entry speed: left out.
            agg(
                &rs,
                truth(|t| {
                    let h = &t.knee_past_extension;
                    if h.entries > 0 {
                        h.peak_entry_speed
                    } else {
                        f64::NAN
                    }
                }),
                1.0,
                2,
            ),
            agg(&rs, truth(|t| t.chatter[1]), 100.0, 1),
            agg(&rs, truth(|t| t.stance_torque_step_rms[0]), 1.0, 2),
            agg(&rs, truth(|t| t.stance_torque_step_rms[1]), 1.0, 2),
            agg(&rs, |w| 1.0 - w.clf.planned, 100.0, 1),
            agg(&rs, |w| fit_or_nan(&w.force, w.force.rmse[1]), 1.0, 1),
            agg(&rs, |w| fit_or_nan(&w.force, w.force.r2[1]), 1.0, 2),
            agg(&rs, truth(|t| t.stance_external_force.r2[1]), 1.0, 2),
            agg(&rs, truth(|t| t.stance_external_force.r2[3]), 1.0, 2),
            agg(&rs, |w| w.qp_failures as f64, 1.0, 0),
            agg(&rs, |w| w.safe_commands as f64, 1.0, 0),
        ]);
    }
    if rows
        .iter()
        .any(|r| r.walk.as_ref().and_then(|w| w.truth?.recovery).is_some())
    {
        print_recovery(rows);
    }
    let misses: u64 = rows.iter().map(|r| r.deadline_misses).sum();
    let failed: Vec<String> = rows
        .iter()
        .filter(|r| r.exit_code != 0)
        .map(|r| format!("{} seed {} ({})", r.controller, r.seed, r.reason))
        .collect();
    println!();
    println!(
        "  heel strikes, stance %, tracking (true joint angle − desired, by the true domain), at lim (cycles with an applied"
    );
    println!(
        "  torque at its limit), knee stop (times the true knee went past full extension, into its stop, and the fastest"
    );
    println!(
        "  extension speed it entered at), chatter (share of the true ankle velocity's power above 40 Hz) and Δu (RMS change of the"
    );
    println!(
        "  applied torque from one stance cycle to the next, N·m: how harsh the input is): from sim/truth;"
    );
    println!(
        "  ζ>0: stance QP solutions that relaxed the CLF row (V̇ ≤ −c V + ζ with ζ > 0; 0 = the bound met throughout);"
    );
    println!(
        "  F: the controller's force term alone against the simulator's truth, vertical (z) row, over all cycles (not the study's measure);"
    );
    println!(
        "  ΣF (the study's Fig. 7.3b): the QP's J_cᵀλ + F against the truth's J_cᵀλ + J_fᵀF_f, in true stance where the QP ran, z and knee rows;"
    );
    println!(
        "  sensed is compared with the truth one cycle older (force-est's truth_seq); deadline misses over all runs: {misses}."
    );
    if !failed.is_empty() {
        println!("  failed runs: {}", failed.join("; "));
    }
}
