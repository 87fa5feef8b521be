//! The run summary: printed as a table and optionally written as JSON.

use serde::Serialize;

/// Latency percentiles (µs).
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct LatencyUs {
    /// Median.
    pub p50: f64,
    /// 99th percentile.
    pub p99: f64,
    /// 99.9th percentile.
    pub p999: f64,
    /// Maximum.
    pub max: f64,
}

/// One process in the summary.
#[derive(Debug, Clone, Serialize)]
pub struct ProcessSummary {
    /// Name.
    pub name: String,
    /// Role.
    pub role: String,
    /// Restarts.
    pub restarts: u32,
    /// How incarnations ended, in order.
    pub exits: Vec<String>,
    /// CPU time (s).
    pub cpu_s: f64,
    /// CPU use: CPU time / wall time alive (% of one CPU).
    pub cpu_percent: f64,
    /// Cycles handled.
    pub cycles: u64,
    /// Rejected inputs.
    pub rejected_inputs: u64,
    /// Samples lost (sequence gaps, samples before the first, samples its queue refused).
    pub dropped_samples: u64,
    /// Last reported state.
    pub last_state: String,
    /// Own latency (publish − origin) of the last incarnation (µs).
    pub latency_us: LatencyUs,
}

/// The whole run.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Configuration file.
    pub config: String,
    /// Run id.
    pub run_id: String,
    /// Why the run ended.
    pub reason: String,
    /// Exit code of `stance run`.
    pub exit_code: u8,
    /// Wall time from the first start to the end of shutdown (s).
    pub wall_s: f64,
    /// Name of the cycle owner.
    pub cycle_owner: Option<String>,
    /// The cycle owner reported that the set has no controller (it applied zero torque and
    /// expected no command, so there is no end-to-end latency).
    pub cycle_owner_no_controller: bool,
    /// Cycles run by the cycle owner.
    pub cycles: u64,
    /// Deadline misses counted by the cycle owner.
    pub deadline_misses: u64,
    /// Safe-mode entries counted by the cycle owner.
    pub safe_entries: u64,
    /// End-to-end latency (command taken − t_k) of the cycle owner's last incarnation (µs).
    pub end_to_end_latency_us: LatencyUs,
    /// Restarts over all processes.
    pub restarts: u32,
    /// Per process, in start order.
    pub processes: Vec<ProcessSummary>,
    /// Walking metrics from `diag/controller` and `force` (absent without a controller).
    pub walk: Option<stance_metrics::WalkSummary>,
    /// Controller diagnostics the launcher's observer received.
    pub observed_diag_samples: u64,
    /// Samples the observer missed (its metrics are over what it saw).
    pub observer_missed: u64,
    /// The recording, when the set has a logger.
    pub recording: Option<RecordingSummary>,
}

/// Where the run was recorded.
#[derive(Debug, Clone, Serialize)]
pub struct RecordingSummary {
    /// The MCAP file (absolute).
    pub path: String,
    /// Its size after the run (bytes); absent if the logger wrote nothing.
    pub bytes: Option<u64>,
    /// Sequence gaps the logger saw over all topics (its last heartbeat): samples it could
    /// not take, and cycles a publisher skipped (a late controller answers only the newest
    /// state); `stance report` has them per topic.
    pub dropped_samples: u64,
    /// Set when the logger died before finishing the file (it was then repaired).
    pub ended_early: Option<crate::recovery::EndedEarly>,
}

impl Summary {
    /// The human-readable table.
    pub fn print(&self) {
        let l = &self.end_to_end_latency_us;
        println!();
        println!(
            "stance run summary — {} (run id {})",
            self.config, self.run_id
        );
        println!(
            "  ended:            {} (exit code {})",
            self.reason, self.exit_code
        );
        println!("  wall time:        {:.2} s", self.wall_s);
        if let Some(owner) = &self.cycle_owner {
            println!("  cycle owner:      {owner}");
            println!("  cycles:           {}", self.cycles);
            let share = if self.cycles > 0 {
                100.0 * self.deadline_misses as f64 / self.cycles as f64
            } else {
                0.0
            };
            println!(
                "  deadline misses:  {} ({share:.3} %)",
                self.deadline_misses
            );
            println!("  safe-mode entries:{:>2}", self.safe_entries);
            if self.cycle_owner_no_controller {
                println!(
                    "  commands:         none — no controller in the set, zero torque applied (no end-to-end latency)"
                );
            } else {
                println!(
                    "  end-to-end latency (command taken − t_k): p50 {:.1} µs, p99 {:.1} µs, p99.9 {:.1} µs, max {:.1} µs",
                    l.p50, l.p99, l.p999, l.max
                );
            }
        }
        println!("  restarts:         {}", self.restarts);
        if let Some(r) = &self.recording {
            match r.bytes {
                Some(b) => println!(
                    "  recording:        {} ({:.1} MB, {} samples lost) — stance report / stance plot it",
                    r.path,
                    b as f64 / 1e6,
                    r.dropped_samples
                ),
                None => println!("  recording:        {} (not written)", r.path),
            }
            if let Some(e) = &r.ended_early {
                let at = e
                    .at_s
                    .map(|t| format!("at {t:.2} s of the run"))
                    .unwrap_or_else(|| "before its first sample".into());
                match &e.error {
                    None => println!(
                        "                    ENDED EARLY {at}: {}; repaired ({} messages up to its last complete chunk)",
                        e.cause, e.messages_kept
                    ),
                    Some(why) => println!(
                        "                    ENDED EARLY: {}; NOT repaired ({why}): only stance report reads it",
                        e.cause
                    ),
                }
            }
        }
        if let Some(w) = &self.walk {
            print_walk(w, self.observer_missed);
        }
        println!();
        println!(
            "  {:<14} {:<12} {:>9} {:>8} {:>9} {:>8} {:>9} {:>10}  state / exits",
            "process", "role", "cycles", "cpu %", "p50 µs", "p99 µs", "restarts", "dropped"
        );
        for p in &self.processes {
            let exits = if p.exits.is_empty() {
                String::new()
            } else {
                format!(" / {}", p.exits.join("; "))
            };
            println!(
                "  {:<14} {:<12} {:>9} {:>8.1} {:>9.1} {:>8.1} {:>9} {:>10}  {}{}",
                p.name,
                p.role,
                p.cycles,
                p.cpu_percent,
                p.latency_us.p50,
                p.latency_us.p99,
                p.restarts,
                p.dropped_samples,
                p.last_state,
                exits
            );
        }
        println!();
    }
}

fn deg(rad: f64) -> f64 {
    rad.to_degrees()
}

/// The walk against the simulator's truth.
fn print_truth(t: &stance_metrics::TruthWalk) {
    let expected = t
        .expected_heel_strikes
        .map(|e| format!(" (the cadence implies {e:.1} in {:.1} s)", t.duration_s))
        .unwrap_or_default();
    println!(
        "  true walk:        {} heel strikes{expected}, stance {:.1} % of cycles",
        t.heel_strikes,
        100.0 * t.stance_share
    );
    println!(
        "  true tracking:    stance knee {:.2}°, ankle {:.2}° ({} cycles); swing knee {:.2}°, ankle {:.2}° ({} cycles)",
        deg(t.stance.knee_rms),
        deg(t.stance.ankle_rms),
        t.stance.cycles,
        deg(t.swing.knee_rms),
        deg(t.swing.ankle_rms),
        t.swing.cycles
    );
    println!(
        "  chatter:          {:.1} % (knee), {:.1} % (ankle) of the true joint velocity's power above {:.0} Hz",
        100.0 * t.chatter[0],
        100.0 * t.chatter[1],
        stance_metrics::truth::CHATTER_HZ
    );
    println!(
        "  torque at limit:  {} cycles ({:.2} %)",
        t.torque_at_limit,
        100.0 * t.torque_at_limit_share
    );
    let stop = &t.knee_past_extension;
    if stop.cycles > 0 {
        println!(
            "  knee stop:        past full extension {} times ({} cycles), entering at up to {:.2} rad/s, {:.2}° deep at most",
            stop.entries,
            stop.cycles,
            stop.peak_entry_speed,
            deg(stop.deepest)
        );
    } else {
        println!("  knee stop:        never past full extension");
    }
    if t.fused_cycles > 0 {
        println!(
            "  fused vs truth:   joint velocity RMS knee {:.3}, ankle {:.3} rad/s; pitch max {:.4} rad, RMS {:.4} rad",
            t.fused_velocity_rms[0], t.fused_velocity_rms[1], t.fused_pitch_max, t.fused_pitch_rms
        );
    }
    if let Some(r) = &t.recovery {
        println!("  recovery:         {}", recovery_text(r));
    }
}

/// One line on the stance that started off the trajectory.
pub fn recovery_text(r: &stance_metrics::truth::Recovery) -> String {
    let first = match r.first_inside_s {
        Some(s) => format!("first inside 1° after {s:.3} s, "),
        None => String::new(),
    };
    let settle = match r.settle_s {
        Some(s) => format!("{first}inside for good from {s:.3} s on"),
        None => format!("{first}not inside 1° for good by the end of that stance"),
    };
    format!(
        "the knee {:.1}° off at the heel strike at {:.3} s after the pushed swing (peak {:.1}°); {settle} (stance {:.3} s)",
        deg(r.initial_error),
        r.heel_strike_s,
        deg(r.peak_error),
        r.stance_s
    )
}

/// The walking section of the summary (also `stance report`).
pub fn print_walk(w: &stance_metrics::WalkSummary, missed: u64) {
    println!(
        "  walking:          {} strides (fused heel strikes), {} controller cycles",
        w.strides, w.cycles
    );
    if let Some(t) = &w.truth {
        print_truth(t);
    }
    println!(
        "  tracking RMS:     (vs the fused state) stance knee {:.2}°, ankle {:.2}° ({} cycles); swing knee {:.2}°, ankle {:.2}° ({} cycles)",
        deg(w.stance.knee_rms),
        deg(w.stance.ankle_rms),
        w.stance.cycles,
        deg(w.swing.knee_rms),
        deg(w.swing.ankle_rms),
        w.swing.cycles
    );
    println!(
        "  peak torque:      knee {:.1} N·m, ankle {:.1} N·m",
        w.peak_torque[0], w.peak_torque[1]
    );
    if w.clf.qp_cycles > 0 {
        println!(
            "  CLF bound:        met by {:.1} % of stance QP solutions (ζ = 0), measured V̇ within it on {:.1} % of stance cycles",
            100.0 * w.clf.planned,
            100.0 * w.clf.measured
        );
        if w.qp_solve_max_us > 0.0 {
            println!(
                "  QP:               {} failures (fallback), solve mean {:.1} µs, max {:.1} µs",
                w.qp_failures, w.qp_solve_mean_us, w.qp_solve_max_us
            );
        } else {
            // The active-set solver has no clock (only Clarabel times its solves).
            println!(
                "  QP:               {} failures (fallback), solve time not timed in the loop (the active-set solver; stance-controller-bench measures the step)",
                w.qp_failures
            );
        }
    }
    print_force_fit("force vs truth:  ", &w.force);
    print_force_fit("… in swing:      ", &w.force_swing);
    if w.safe_commands > 0 {
        let reasons: Vec<String> = w
            .safe_by_reason
            .nonzero()
            .iter()
            .map(|(r, n)| format!("{r} {n}"))
            .collect();
        println!(
            "  safe commands:    {} ({})",
            w.safe_commands,
            reasons.join(", ")
        );
    } else {
        println!("  safe commands:    0");
    }
    if missed > 0 {
        println!("  observer missed:  {missed} samples (metrics are over what it saw)");
    }
}

/// One line of the force estimate against the truth (nothing when there were no pairs).
fn print_force_fit(label: &str, f: &stance_metrics::ForceFit) {
    if f.samples == 0 {
        return;
    }
    println!(
        "  {label} RMSE x {:.1} N, z {:.1} N, pitch {:.1} N·m; R² x {:.3}, z {:.3}, pitch {:.3} ({} samples)",
        f.rmse[0], f.rmse[1], f.rmse[2], f.r2[0], f.r2[1], f.r2[2], f.samples
    );
}
