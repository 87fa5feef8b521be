//! The study's own figures: the summed force of Fig. 7.3b (the QP's J_cᵀλ + F against the
//! truth's J_cᵀλ_true + J_fᵀF_f in stance) and the recovery of §7.4 (the knee's true error
//! through the stance that started off the trajectory, one run or several overlaid).

use std::path::Path;

use super::Run;
use super::data::{DOF_NAMES, DOF_UNITS, RECOVERY_MARGIN_S, SummedForcePoint};
use super::style::{self, BLUE, Figure, FigureInfo, GREEN, PALETTE, Size};

/// Points further apart than this (s) belong to different stances: the line breaks there.
const STANCE_GAP_S: f64 = 0.0015;

/// The error band of the recovery figures (deg).
const BAND_DEG: f64 = 1.0;

/// Polylines of `value` over `points`, broken between stances.
fn stance_lines(
    points: &[SummedForcePoint],
    value: impl Fn(&SummedForcePoint) -> f64,
) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut last_t = f64::NEG_INFINITY;
    for p in points {
        if p.t - last_t > STANCE_GAP_S || out.is_empty() {
            out.push(Vec::new());
        }
        if let Some(seg) = out.last_mut() {
            seg.push((p.t, value(p)));
        }
        last_t = p.t;
    }
    out
}

/// `<stem>-summed-force.png`: per model DoF, the QP's external force against the truth's in
/// true stance where the QP ran (the study's Fig. 7.3b), against time.
pub fn summed_force(dir: &Path, r: &Run, size: Size) -> anyhow::Result<FigureInfo> {
    let file = format!("{}-summed-force.png", r.stem);
    let title = format!(
        "{} — {}: J_cᵀλ + F of the QP against the truth's J_cᵀλ + J_fᵀF_f, in stance (Fig. 7.3b)",
        r.stem, r.label
    );
    let pts = &r.summed_force;
    let dofs: Vec<usize> = (0..DOF_NAMES.len())
        .filter(|&i| pts.iter().any(|p| p.qp[i] != 0.0 || p.truth[i] != 0.0))
        .collect();
    let path = dir.join(&file);
    let rows = dofs.len().div_ceil(2).max(1);
    let mut fig = Figure::new(&path, &title, size, (rows, 2))?;
    let (t0, t1) = (pts[0].t, pts[pts.len() - 1].t);
    for (area, &i) in fig.panels.iter().zip(&dofs) {
        let y = style::span_robust(pts.iter().flat_map(|p| [p.qp[i], p.truth[i]]));
        let caption = format!("{} ({})", DOF_NAMES[i], DOF_UNITS[i]);
        let mut c = style::chart(
            area,
            &file,
            &caption,
            (t0..t1.max(t0 + 1e-3), y),
            ("time (s)", DOF_UNITS[i]),
        )?;
        let mut p = style::panel(&c, &caption);
        let truth = stance_lines(pts, |p| p.truth[i]);
        let qp = stance_lines(pts, |p| p.qp[i]);
        style::line(&mut c, &mut p, &file, ("truth", GREEN, 3), truth)?;
        style::line(&mut c, &mut p, &file, ("QP", BLUE, 1), qp)?;
        style::legend(&mut c, &file)?;
        fig.info.panels.push(p);
    }
    fig.finish()
}

/// The time axis of a recovery figure: from the margin before the heel strike to the margin
/// after the longest stance drawn.
fn recovery_axis(runs: &[&Run]) -> std::ops::Range<f64> {
    let longest = runs
        .iter()
        .filter_map(|r| r.recovery.as_ref().map(|t| t.stance_s))
        .fold(0.0, f64::max);
    -RECOVERY_MARGIN_S..longest + RECOVERY_MARGIN_S
}

/// One chart of the knee's error (deg) after the pushed swing, one line per run, with the
/// ±1° band.
fn recovery_chart(
    fig: &mut Figure<'_>,
    file: &str,
    caption: &str,
    runs: &[&Run],
) -> anyhow::Result<()> {
    let x = recovery_axis(runs);
    let deg = |e: f64| e.to_degrees();
    let y = style::span(
        runs.iter()
            .filter_map(|r| r.recovery.as_ref())
            .flat_map(|t| t.points.iter().map(|p| deg(p.1)))
            .chain([BAND_DEG, -BAND_DEG]),
    );
    let Some(area) = fig.panels.first() else {
        return Ok(());
    };
    let mut c = style::chart(
        area,
        file,
        caption,
        (x, y),
        (
            "time since the heel strike (s)",
            "knee: true − desired (deg)",
        ),
    )?;
    let mut p = style::panel(&c, caption);
    style::band_lines(&mut c, &mut p, file, BAND_DEG, "±1°", "1° band")?;
    for (k, r) in runs.iter().enumerate() {
        if let Some(t) = &r.recovery {
            let pts = t.points.iter().map(|&(s, e)| (s, deg(e))).collect();
            let colour = PALETTE[k % PALETTE.len()];
            style::line(&mut c, &mut p, file, (&r.label, colour, 1), vec![pts])?;
        }
    }
    style::legend(&mut c, file)?;
    fig.info.panels.push(p);
    Ok(())
}

/// `<stem>-recovery.png`: the knee's true error through the stance after the pushed swing.
pub fn recovery(dir: &Path, r: &Run, size: Size) -> anyhow::Result<FigureInfo> {
    let file = format!("{}-recovery.png", r.stem);
    let at = r.recovery.as_ref().map_or(f64::NAN, |t| t.heel_strike_s);
    let title = format!(
        "{} — {}: recovery, the stance after the pushed swing (heel strike at {at:.3} s)",
        r.stem, r.label
    );
    let path = dir.join(&file);
    let mut fig = Figure::new(&path, &title, size, (1, 1))?;
    recovery_chart(&mut fig, &file, "knee error through that stance", &[r])?;
    fig.finish()
}

/// `compare-recovery.png`: the recovery runs' knee errors overlaid, aligned at the heel
/// strike after the pushed swing.
pub fn compare_recovery(dir: &Path, rs: &[Run], size: Size) -> anyhow::Result<FigureInfo> {
    let file = "compare-recovery.png".to_string();
    let title = "controllers side by side: recovery, the knee's error through the stance after the pushed swing";
    let path = dir.join(&file);
    let mut fig = Figure::new(&path, title, size, (1, 1))?;
    let with: Vec<&Run> = rs.iter().filter(|r| r.recovery.is_some()).collect();
    recovery_chart(
        &mut fig,
        &file,
        "knee error, aligned at the heel strike",
        &with,
    )?;
    fig.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summed_force_lines_break_between_stances() {
        let p = |t: f64| SummedForcePoint {
            t,
            qp: [t; 5],
            truth: [0.0; 5],
        };
        let pts = [p(1.000), p(1.001), p(1.002), p(1.500), p(1.501)];
        let lines = stance_lines(&pts, |p| p.qp[0]);
        assert_eq!(lines.len(), 2);
        assert_eq!(lines[0].len(), 3);
        assert_eq!(lines[1], vec![(1.5, 1.5), (1.501, 1.501)]);
    }
}
