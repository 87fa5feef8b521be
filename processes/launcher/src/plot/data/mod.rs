//! What the figures draw, taken from the decoded samples of one recording: pure functions of
//! the samples (no file, no clock), so each is tested against hand-built sequences.
//!
//! Time on every axis is the samples' own clock (`header.stamp_ns`: simulated time in
//! sim-plant, the cycle stamp on hardware) in seconds from the first sample of the recording;
//! samples stamped less than the warm-up after that are left out, as `stance report` does.

use std::collections::HashMap;

use stance_msgs::{
    ControllerDiag, ControllerKind, Domain, Force, N_DOF, N_JOINTS, SafeReason, SimTruth,
};

mod latency;

pub use latency::{END_TO_END_STAGE, Pipeline, Stage, histogram, latency, quantile};

/// Names of the model DoFs, in `Force::joint_force` order.
pub const DOF_NAMES: [&str; N_DOF] = ["base x", "base z", "base pitch", "knee", "ankle"];
/// Units of the model DoFs' forces.
pub const DOF_UNITS: [&str; N_DOF] = ["N", "N", "N·m", "N·m", "N·m"];

/// The window of samples kept: stamps from `t0_ns + warmup_ns` to `t0_ns + end_ns`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Window {
    /// First stamp of the recording (ns): time zero of every axis.
    pub t0_ns: u64,
    /// Warm-up left out (ns): the window's start (`stance plot --from`).
    pub warmup_ns: u64,
    /// The window's end after time zero (ns; `u64::MAX`: to the end of the recording).
    pub end_ns: u64,
}

impl Window {
    /// Seconds from time zero of a sample stamped `stamp_ns`, or `None` outside the window.
    pub fn time(&self, stamp_ns: u64) -> Option<f64> {
        let dt = stamp_ns.checked_sub(self.t0_ns)?;
        (dt >= self.warmup_ns && dt <= self.end_ns).then_some(dt as f64 * 1e-9)
    }
}

/// One controller cycle, from `diag/controller`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cycle {
    /// Time (s).
    pub t: f64,
    /// Phase variable τ of the domain (0..1).
    pub tau: f64,
    /// Domain the controller used.
    pub domain: Option<Domain>,
    /// Actual joint angles = desired + y, knee and ankle (rad).
    pub actual: [f64; N_JOINTS],
    /// Desired joint angles (rad).
    pub desired: [f64; N_JOINTS],
    /// Commanded torque, knee and ankle (N·m).
    pub torque: [f64; N_JOINTS],
    /// V̇ at the solution (1/s).
    pub v_dot: f64,
    /// The CLF bound −c V (1/s).
    pub bound: f64,
}

/// The cycles of `diags` inside `w`, in the given order.
pub fn cycles(diags: &[ControllerDiag], w: Window) -> Vec<Cycle> {
    diags
        .iter()
        .filter_map(|d| {
            let t = w.time(d.header.stamp_ns)?;
            // A safe command's diagnostics carry no law values (zeros): drawn as gaps, not
            // as points at zero. The torque is what was commanded either way.
            let law = if d.safe_reason == stance_msgs::SafeReason::None.to_raw() {
                1.0
            } else {
                f64::NAN
            };
            Some(Cycle {
                t,
                tau: d.tau * law,
                domain: Domain::from_raw(d.domain),
                actual: [(d.desired[0] + d.y[0]) * law, (d.desired[1] + d.y[1]) * law],
                desired: [d.desired[0] * law, d.desired[1] * law],
                torque: d.torque,
                v_dot: d.v_dot * law,
                bound: d.bound * law,
            })
        })
        .collect()
}

/// Index ranges of the maximal runs of consecutive cycles in `domain` (one per step of
/// that domain).
pub fn runs(cycles: &[Cycle], domain: Domain) -> Vec<std::ops::Range<usize>> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, c) in cycles.iter().enumerate() {
        match (c.domain == Some(domain), start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                out.push(s..i);
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        out.push(s..cycles.len());
    }
    out
}

/// Time intervals of stance (s): each run of stance cycles, from its first cycle to the
/// first cycle after it (to its own last cycle at the end of the recording).
pub fn stance_intervals(cycles: &[Cycle]) -> Vec<(f64, f64)> {
    runs(cycles, Domain::Stance)
        .into_iter()
        .map(|r| {
            let end = cycles.get(r.end).unwrap_or(&cycles[r.end - 1]).t;
            (cycles[r.start].t, end)
        })
        .collect()
}

/// Mean over τ bins of `value` in the cycles of `domain`: (bin centre, mean) for each of
/// `bins` equal bins of [0, 1] that holds a sample (τ outside [0, 1] is left out).
pub fn phase_mean(
    cycles: &[Cycle],
    domain: Domain,
    bins: usize,
    value: impl Fn(&Cycle) -> f64,
) -> Vec<(f64, f64)> {
    let mut sum = vec![(0.0, 0usize); bins];
    for c in cycles.iter().filter(|c| c.domain == Some(domain)) {
        let v = value(c);
        if !(c.tau.is_finite() && (0.0..=1.0).contains(&c.tau) && v.is_finite()) {
            continue;
        }
        let b = ((c.tau * bins as f64) as usize).min(bins - 1);
        sum[b].0 += v;
        sum[b].1 += 1;
    }
    sum.iter()
        .enumerate()
        .filter(|(_, (_, n))| *n > 0)
        .map(|(i, (s, n))| ((i as f64 + 0.5) / bins as f64, s / *n as f64))
        .collect()
}

/// The controller a recording shows: the kind most diagnostics of stance name, not counting
/// fallback cycles (all diagnostics if there is no such stance cycle); `None` without any.
pub fn controller_kind(diags: &[ControllerDiag]) -> Option<ControllerKind> {
    let count = |stance_only: bool| {
        let mut n: HashMap<u32, usize> = HashMap::new();
        for d in diags {
            if !stance_only || (d.domain == Domain::Stance.to_raw() && d.fallback == 0) {
                *n.entry(d.controller).or_default() += 1;
            }
        }
        // Ties go to the lower raw value, so the answer does not depend on hash order.
        n.into_iter()
            .max_by_key(|&(k, c)| (c, std::cmp::Reverse(k)))
            .map(|(k, _)| k)
    };
    count(true)
        .or_else(|| count(false))
        .and_then(ControllerKind::from_raw)
}

/// One `force` sample with the simulator's truth beside it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForcePoint {
    /// Time (s).
    pub t: f64,
    /// The force term the controller was given (estimated, sensed or exact), per model DoF.
    pub estimate: [f64; N_DOF],
    /// The true force, per model DoF.
    pub truth: [f64; N_DOF],
}

/// The `force` samples inside `w` that are valid and carry the truth.
pub fn force_points(forces: &[Force], w: Window) -> Vec<ForcePoint> {
    forces
        .iter()
        .filter(|f| f.valid == 1 && f.truth_valid == 1)
        .filter_map(|f| {
            Some(ForcePoint {
                t: w.time(f.header.stamp_ns)?,
                estimate: f.joint_force,
                truth: f.truth,
            })
        })
        .collect()
}

/// One cycle in true stance where the controller used a QP solution: the study's Fig. 7.3b
/// quantity, the QP's J_cᵀλ + F against the truth's J_cᵀλ_true + J_fᵀF_f, per model DoF.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SummedForcePoint {
    /// Time (s).
    pub t: f64,
    /// The QP's (N, N, N·m, N·m, N·m).
    pub qp: [f64; N_DOF],
    /// The truth's.
    pub truth: [f64; N_DOF],
}

/// The truth samples by seq: the first of a seq recorded more than once (over the emulated
/// bus, the plant's steps between two of can-io's cycles repeat the cycle's number; the first
/// is the cycle's own).
fn by_seq(truths: &[SimTruth]) -> HashMap<u64, &SimTruth> {
    let mut m = HashMap::with_capacity(truths.len());
    for t in truths {
        m.entry(t.header.seq).or_insert(t);
    }
    m
}

/// The cycles inside `w` in true stance whose diagnostics carry the QP's external force.
pub fn summed_force_points(
    diags: &[ControllerDiag],
    truths: &[SimTruth],
    w: Window,
) -> Vec<SummedForcePoint> {
    let truth = by_seq(truths);
    diags
        .iter()
        .filter(|d| {
            d.safe_reason == SafeReason::None.to_raw()
                && d.external_force.iter().all(|v| v.is_finite())
        })
        .filter_map(|d| {
            let t = truth.get(&d.header.seq)?;
            if t.domain != Domain::Stance.to_raw() {
                return None;
            }
            Some(SummedForcePoint {
                t: w.time(d.header.stamp_ns)?,
                qp: d.external_force,
                truth: core::array::from_fn(|i| t.contact_joint[i] + t.interaction_joint[i]),
            })
        })
        .collect()
}

/// The stance after the pushed swing of a recovery run: the true knee's error against the
/// controller's desired, from a little before its heel strike to a little after its end.
#[derive(Debug, Clone, PartialEq)]
pub struct RecoveryTrace {
    /// The heel strike (s of simulated time).
    pub heel_strike_s: f64,
    /// The stance's length (s).
    pub stance_s: f64,
    /// (time since the heel strike in s, true knee − desired in rad), in cycle order.
    pub points: Vec<(f64, f64)>,
}

/// Drawn before the pushed stance's heel strike and after its end (s).
pub const RECOVERY_MARGIN_S: f64 = 0.1;

/// The pushed stance of a recovery run whose `swing-knee-push` window is `window_s` (s of
/// simulated time): the stance after the first true toe-off inside it, as the walking
/// metrics take it. `None` when the recording does not hold one whole.
pub fn recovery_trace(
    diags: &[ControllerDiag],
    truths: &[SimTruth],
    (from_s, to_s): (f64, f64),
) -> Option<RecoveryTrace> {
    let mut ts: Vec<&SimTruth> = truths.iter().collect();
    ts.sort_by_key(|t| t.header.seq);
    let stance = |t: &SimTruth| t.domain == Domain::Stance.to_raw();
    let swing = |t: &SimTruth| t.domain == Domain::Swing.to_raw();
    let secs = |t: &SimTruth| t.header.stamp_ns as f64 * 1e-9;
    let toe_off = ts
        .windows(2)
        .position(|p| stance(p[0]) && swing(p[1]) && (from_s..to_s).contains(&secs(p[1])))?
        + 1;
    let heel_strike = toe_off
        + ts[toe_off..]
            .windows(2)
            .position(|p| swing(p[0]) && stance(p[1]))?
        + 1;
    let end = heel_strike + ts[heel_strike..].iter().position(|t| !stance(t))?;
    let (t_hs, t_end) = (secs(ts[heel_strike]), secs(ts[end]));
    let desired: HashMap<u64, f64> = diags
        .iter()
        .filter(|d| d.safe_reason == SafeReason::None.to_raw())
        .map(|d| (d.header.seq, d.desired[0]))
        .collect();
    let points = ts
        .iter()
        .filter(|t| (t_hs - RECOVERY_MARGIN_S..=t_end + RECOVERY_MARGIN_S).contains(&secs(t)))
        .map(|t| {
            let e = desired
                .get(&t.header.seq)
                .map_or(f64::NAN, |want| t.q[3] - want);
            (secs(t) - t_hs, e)
        })
        .collect();
    Some(RecoveryTrace {
        heel_strike_s: t_hs,
        stance_s: t_end - t_hs,
        points,
    })
}

/// The model DoFs worth a panel: the knee and ankle always, a base DoF when its estimate or
/// its truth is non-zero somewhere (the sensed and exact sources may leave the base out).
pub fn force_dofs(points: &[ForcePoint]) -> Vec<usize> {
    (0..N_DOF)
        .filter(|&i| {
            i >= 3
                || points
                    .iter()
                    .any(|p| p.estimate[i] != 0.0 || p.truth[i] != 0.0)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn diag(k: u64, domain: Domain, tau: f64) -> ControllerDiag {
        let mut d = ControllerDiag::default();
        d.header.seq = k;
        d.header.stamp_ns = k * MS;
        d.domain = domain.to_raw();
        d.tau = tau;
        d.desired = [0.5, -0.1];
        d.y = [0.01 * k as f64, -0.02];
        d
    }

    const ALL: Window = Window {
        t0_ns: 0,
        warmup_ns: 0,
        end_ns: u64::MAX,
    };

    #[test]
    fn actual_is_desired_plus_output_and_time_counts_from_t0_after_the_warmup() {
        let ds: Vec<_> = (0..5).map(|k| diag(k, Domain::Stance, 0.1)).collect();
        let w = Window {
            t0_ns: 0,
            warmup_ns: 2 * MS,
            end_ns: u64::MAX,
        };
        let c = cycles(&ds, w);
        assert_eq!(c.len(), 3, "cycles 0 and 1 are inside the 2 ms warm-up");
        assert_eq!(c[0].t, 0.002);
        assert!((c[1].actual[0] - (0.5 + 0.03)).abs() < 1e-15);
        assert!((c[1].actual[1] - (-0.12)).abs() < 1e-15);
        assert_eq!(c[1].desired, [0.5, -0.1]);
        // --to: the window ends at 3 ms (inclusive).
        let c = cycles(
            &ds,
            Window {
                end_ns: 3 * MS,
                ..w
            },
        );
        assert_eq!(c.iter().map(|c| c.t).collect::<Vec<_>>(), [0.002, 0.003]);
    }

    fn truth(k: u64, domain: Domain, knee: f64) -> SimTruth {
        let mut t = SimTruth::default();
        t.header.seq = k;
        t.header.stamp_ns = k * MS;
        t.domain = domain.to_raw();
        t.q[3] = knee;
        t.contact_joint = [1.0, 2.0, 3.0, 4.0, 5.0];
        t.interaction_joint = [0.5; 5];
        t
    }

    /// Fig. 7.3b pairs: true stance only, the QP's solution only (finite), the truth's
    /// contact plus interaction force beside it.
    #[test]
    fn summed_force_pairs_the_qps_solution_with_the_truth_in_true_stance() {
        let mut ds: Vec<_> = (0..4).map(|k| diag(k, Domain::Stance, 0.5)).collect();
        for d in &mut ds {
            d.external_force = [9.0; 5];
        }
        ds[1].external_force[2] = f64::NAN; // no QP solution used
        let ts = [
            truth(0, Domain::Stance, 0.0),
            truth(1, Domain::Stance, 0.0),
            truth(2, Domain::Swing, 0.0),
            truth(3, Domain::Stance, 0.0),
        ];
        let p = summed_force_points(&ds, &ts, ALL);
        assert_eq!(p.iter().map(|p| p.t).collect::<Vec<_>>(), [0.0, 0.003]);
        assert_eq!(p[1].qp, [9.0; 5]);
        assert_eq!(p[1].truth, [1.5, 2.5, 3.5, 4.5, 5.5]);
    }

    /// The pushed stance: after the first toe-off in the window, from its heel strike; the
    /// true knee against the desired, from the margin before to the margin after.
    #[test]
    fn the_recovery_trace_is_the_stance_after_the_first_toe_off_in_the_window() {
        use Domain::{Stance, Swing};
        // stance 0–199, swing 200–399 (toe-off at 0.2 s), stance 400–899, swing from 900.
        let dom = |k: u64| {
            if (200..400).contains(&k) || k >= 900 {
                Swing
            } else {
                Stance
            }
        };
        let ts: Vec<_> = (0..1200)
            .map(|k| truth(k, dom(k), 0.01 * k as f64))
            .collect();
        let ds: Vec<_> = (0..1200).map(|k| diag(k, dom(k), 0.0)).collect();
        let r = recovery_trace(&ds, &ts, (0.1, 0.3)).expect("a pushed stance");
        assert!((r.heel_strike_s - 0.4).abs() < 1e-12);
        assert!((r.stance_s - 0.5).abs() < 1e-12);
        // From 0.1 s before the heel strike to 0.1 s after the stance: seq 300..=1000.
        assert_eq!(r.points.len(), 701);
        let (t, e) = r.points[100];
        assert!(t.abs() < 1e-12);
        assert!(
            (e - (0.01 * 400.0 - 0.5)).abs() < 1e-12,
            "true knee − desired"
        );
        // No toe-off in the window: none.
        assert!(recovery_trace(&ds, &ts, (0.3, 0.8)).is_none());
    }

    #[test]
    fn a_safe_commands_cycle_is_a_gap_not_a_point_at_zero() {
        let mut d = diag(3, Domain::Stance, 0.4);
        d.safe_reason = stance_msgs::SafeReason::StateInvalid.to_raw();
        d.desired = [0.0; 2];
        d.y = [0.0; 2];
        d.torque = [1.5, -0.5];
        let c = cycles(&[d], ALL)[0];
        assert!(c.actual.iter().chain(&c.desired).all(|v| v.is_nan()));
        assert!(c.tau.is_nan() && c.v_dot.is_nan() && c.bound.is_nan());
        assert_eq!(c.torque, [1.5, -0.5]);
    }

    #[test]
    fn stance_intervals_follow_the_domain_changes() {
        use Domain::{Stance, Swing};
        // swing 0–1, stance 2–4, swing 5–6, stance 7–8 (to the end)
        let doms = [
            Swing, Swing, Stance, Stance, Stance, Swing, Swing, Stance, Stance,
        ];
        let ds: Vec<_> = doms
            .iter()
            .enumerate()
            .map(|(k, &d)| diag(k as u64, d, 0.0))
            .collect();
        let c = cycles(&ds, ALL);
        assert_eq!(runs(&c, Stance), vec![2..5, 7..9]);
        assert_eq!(runs(&c, Swing), vec![0..2, 5..7]);
        assert_eq!(stance_intervals(&c), vec![(0.002, 0.005), (0.007, 0.008)]);
        assert!(stance_intervals(&c[..2]).is_empty());
    }

    #[test]
    fn phase_mean_averages_each_bin_of_its_domain() {
        let mut ds = vec![
            diag(0, Domain::Stance, 0.05),
            diag(1, Domain::Stance, 0.10),
            diag(2, Domain::Stance, 0.95),
            diag(3, Domain::Swing, 0.05),
            diag(4, Domain::Stance, 1.5), // τ outside [0, 1]
        ];
        ds[0].torque = [2.0, 0.0];
        ds[1].torque = [4.0, 0.0];
        ds[2].torque = [10.0, 0.0];
        ds[3].torque = [100.0, 0.0];
        let m = phase_mean(&cycles(&ds, ALL), Domain::Stance, 5, |c| c.torque[0]);
        assert_eq!(m, vec![(0.1, 3.0), (0.9, 10.0)]);
    }

    #[test]
    fn the_controller_is_the_one_stance_names_without_fallbacks() {
        let mut ds: Vec<_> = (0..10).map(|k| diag(k, Domain::Swing, 0.0)).collect();
        for d in &mut ds {
            d.controller = ControllerKind::Pd.to_raw();
        }
        for d in &mut ds[6..] {
            d.domain = Domain::Stance.to_raw();
            d.controller = ControllerKind::IdClfQpExact.to_raw();
        }
        ds[9].controller = ControllerKind::Pd.to_raw();
        ds[9].fallback = 1;
        assert_eq!(controller_kind(&ds), Some(ControllerKind::IdClfQpExact));
        assert_eq!(controller_kind(&ds[..6]), Some(ControllerKind::Pd));
        assert_eq!(controller_kind(&[]), None);
    }

    #[test]
    fn force_points_need_valid_truth_and_base_dofs_show_only_when_nonzero() {
        let mut f = Force::default();
        f.header.stamp_ns = 3 * MS;
        f.joint_force = [0.0, 0.0, 0.0, 1.5, -2.0];
        f.truth = [0.0, 0.0, 0.0, 1.0, -2.5];
        f.valid = 1;
        let mut no_truth = f;
        no_truth.truth_valid = 0;
        f.truth_valid = 1;
        let p = force_points(&[no_truth, f], ALL);
        assert_eq!(p.len(), 1);
        assert_eq!(
            (p[0].t, p[0].estimate[3], p[0].truth[4]),
            (0.003, 1.5, -2.5)
        );
        assert_eq!(force_dofs(&p), vec![3, 4]);
        let mut g = f;
        g.truth[1] = 300.0;
        assert_eq!(force_dofs(&force_points(&[g], ALL)), vec![1, 3, 4]);
    }
}
