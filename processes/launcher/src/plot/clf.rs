//! Through stance: the CLF derivative V̇ against its bound −c V (the RES-CLF condition holds
//! where V̇ lies below the bound), and the control input (knee and ankle torques).

use std::path::Path;

use stance_msgs::Domain;

use super::Run;
use super::data::{Cycle, runs};
use super::style::{self, BLUE, Figure, FigureInfo, ORANGE, Size};
use super::tracking::JOINTS;

/// The stance steps of `r`, each as the (x, value) points of `f`.
fn stance_segments(
    r: &Run,
    x: impl Fn(&Cycle) -> f64,
    f: impl Fn(&Cycle) -> f64,
) -> Vec<Vec<(f64, f64)>> {
    runs(&r.cycles, Domain::Stance)
        .into_iter()
        .map(|s| r.cycles[s].iter().map(|c| (x(c), f(c))).collect())
        .collect()
}

/// `<stem>-clf.png`: V̇ and the bound against time (stance shaded) and against τ through
/// every stance step.
pub fn clf(dir: &Path, r: &Run, size: Size) -> anyhow::Result<FigureInfo> {
    let file = format!("{}-clf.png", r.stem);
    let title = format!(
        "{} — {}: CLF derivative V̇ against its bound −cV in stance (met below the bound)",
        r.stem, r.label
    );
    let path = dir.join(&file);
    let mut fig = Figure::new(&path, &title, size, (2, 1))?;
    let stance: Vec<&Cycle> = r
        .cycles
        .iter()
        .filter(|c| c.domain == Some(Domain::Stance))
        .collect();
    let y = style::span_robust(stance.iter().flat_map(|c| [c.v_dot, c.bound]));
    let (t0, t1) = (r.cycles[0].t, r.cycles[r.cycles.len() - 1].t);
    let panels: [(&str, &str, bool); 2] = [
        ("V̇ and bound against time", "time (s)", true),
        ("V̇ and bound against τ, every stance step", "τ", false),
    ];
    for (area, (caption, x_desc, by_time)) in fig.panels.iter().zip(panels) {
        let x = if by_time {
            t0..t1.max(t0 + 1e-3)
        } else {
            0.0..1.0
        };
        let mut c = style::chart(area, &file, caption, (x, y.clone()), (x_desc, "1/s"))?;
        let mut p = style::panel(&c, caption);
        if by_time {
            style::shade_stance(&mut c, &file, &r.stance)?;
        }
        let xf = |c: &Cycle| if by_time { c.t } else { c.tau };
        if !stance.is_empty() {
            style::line(
                &mut c,
                &mut p,
                &file,
                ("bound −cV", ORANGE, 3),
                stance_segments(r, xf, |c| c.bound),
            )?;
            style::line(
                &mut c,
                &mut p,
                &file,
                ("V̇", BLUE, 1),
                stance_segments(r, xf, |c| c.v_dot),
            )?;
            style::legend(&mut c, &file)?;
        }
        fig.info.panels.push(p);
    }
    fig.finish()
}

/// `<stem>-torque.png`: rows knee and ankle; the commanded torque against time (stance
/// shaded) and against τ through every stance step.
pub fn torque(dir: &Path, r: &Run, size: Size) -> anyhow::Result<FigureInfo> {
    let file = format!("{}-torque.png", r.stem);
    let title = format!(
        "{} — {}: control input, the commanded joint torques",
        r.stem, r.label
    );
    let path = dir.join(&file);
    let mut fig = Figure::new(&path, &title, size, (2, 2))?;
    let (t0, t1) = (r.cycles[0].t, r.cycles[r.cycles.len() - 1].t);
    let cells = JOINTS.iter().flat_map(|&j| [(j, true), (j, false)]);
    for (area, ((joint, j), by_time)) in fig.panels.iter().zip(cells) {
        let color = [BLUE, ORANGE][j];
        let (caption, x, x_desc) = if by_time {
            (format!("{joint} torque"), t0..t1.max(t0 + 1e-3), "time (s)")
        } else {
            (
                format!("{joint} torque through stance, every step"),
                0.0..1.0,
                "τ",
            )
        };
        let points: Vec<Vec<(f64, f64)>> = if by_time {
            vec![r.cycles.iter().map(|c| (c.t, c.torque[j])).collect()]
        } else {
            stance_segments(r, |c| c.tau, |c| c.torque[j])
        };
        let limit = r.torque_limit.map(|l| l[j]);
        let y = style::span(
            points
                .iter()
                .flatten()
                .map(|p| p.1)
                .chain(limit.into_iter().flat_map(|l| [l, -l])),
        );
        let mut c = style::chart(area, &file, &caption, (x, y), (x_desc, "N·m"))?;
        let mut p = style::panel(&c, &caption);
        if by_time {
            style::shade_stance(&mut c, &file, &r.stance)?;
        }
        if let Some(l) = limit {
            style::limit_lines(&mut c, &mut p, &file, l)?;
        }
        if !points.is_empty() {
            style::line(
                &mut c,
                &mut p,
                &file,
                (&format!("{joint} torque"), color, 1),
                points,
            )?;
            style::legend(&mut c, &file)?;
        }
        fig.info.panels.push(p);
    }
    fig.finish()
}
