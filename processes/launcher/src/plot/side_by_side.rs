//! Several recordings (the runs of `stance compare --record`), the controllers side by side:
//! overlays of the per-τ means where one axis suits all, one panel per controller where the
//! curves would hide each other.

use std::path::Path;

use stance_msgs::Domain;

use super::Run;
use super::data::{Cycle, phase_mean, runs};
use super::latency;
use super::style::{self, Figure, FigureInfo, GREY, PALETTE, Size};
use super::tracking::JOINTS;

/// τ bins of the per-phase means.
const BINS: usize = 50;

fn color(k: usize) -> plotters::style::RGBColor {
    PALETTE[k % PALETTE.len()]
}

/// Every comparison figure.
pub fn all(dir: &Path, rs: &[Run], size: Size) -> anyhow::Result<Vec<FigureInfo>> {
    let mut out = vec![
        joints(dir, rs, size)?,
        clf(dir, rs, size)?,
        torque(dir, rs, size)?,
    ];
    if rs.iter().any(|r| {
        r.latency
            .iter()
            .any(|s| s.name == super::data::END_TO_END_STAGE)
    }) {
        out.push(end_to_end(dir, rs, size)?);
    }
    Ok(out)
}

/// `compare-joints-vs-phase.png`: rows knee and ankle, columns stance and swing; each
/// controller's mean angle per τ bin, and the desired angle.
fn joints(dir: &Path, rs: &[Run], size: Size) -> anyhow::Result<FigureInfo> {
    let file = "compare-joints-vs-phase.png".to_string();
    let title = "controllers side by side: knee and ankle against τ (mean per τ bin)";
    let path = dir.join(&file);
    let mut fig = Figure::new(&path, title, size, (2, 2))?;
    let cells = JOINTS
        .iter()
        .flat_map(|&j| [(j, Domain::Stance), (j, Domain::Swing)]);
    for (area, ((joint, j), domain)) in fig.panels.iter().zip(cells) {
        let means: Vec<Vec<(f64, f64)>> = rs
            .iter()
            .map(|r| phase_mean(&r.cycles, domain, BINS, |c| c.actual[j].to_degrees()))
            .collect();
        let desired = phase_mean(&rs[0].cycles, domain, BINS, |c| c.desired[j].to_degrees());
        let y = style::span(means.iter().flatten().chain(&desired).map(|p| p.1));
        let caption = format!("{joint} in {}", domain.name());
        let mut c = style::chart(area, &file, &caption, (0.0..1.0, y), ("τ", "angle (deg)"))?;
        let mut p = style::panel(&c, &caption);
        if !desired.is_empty() {
            style::line(&mut c, &mut p, &file, ("desired", GREY, 3), vec![desired])?;
        }
        for (k, (r, m)) in rs.iter().zip(means).enumerate() {
            if !m.is_empty() {
                style::line(&mut c, &mut p, &file, (&r.label, color(k), 1), vec![m])?;
            }
        }
        style::legend(&mut c, &file)?;
        fig.info.panels.push(p);
    }
    fig.finish()
}

/// `compare-clf.png`: one panel per controller, V̇ and the bound against τ through stance
/// (same axes in every panel).
fn clf(dir: &Path, rs: &[Run], size: Size) -> anyhow::Result<FigureInfo> {
    let file = "compare-clf.png".to_string();
    let title = "controllers side by side: V̇ against its bound −cV through stance";
    let cols = if rs.len() > 3 { 2 } else { 1 };
    let path = dir.join(&file);
    let mut fig = Figure::new(&path, title, size, (rs.len().div_ceil(cols), cols))?;
    let stance = |r: &Run| -> Vec<Vec<Cycle>> {
        runs(&r.cycles, Domain::Stance)
            .into_iter()
            .map(|s| r.cycles[s].to_vec())
            .collect()
    };
    let y = style::span_robust(
        rs.iter()
            .flat_map(stance)
            .flatten()
            .flat_map(|c| [c.v_dot, c.bound]),
    );
    for (k, (area, r)) in fig.panels.iter().zip(rs).enumerate() {
        let steps = stance(r);
        let caption = format!("{} ({} stance steps)", r.label, steps.len());
        let mut c = style::chart(area, &file, &caption, (0.0..1.0, y.clone()), ("τ", "1/s"))?;
        let mut p = style::panel(&c, &caption);
        if !steps.is_empty() {
            let seg = |f: fn(&Cycle) -> f64| -> Vec<Vec<(f64, f64)>> {
                steps
                    .iter()
                    .map(|s| s.iter().map(|c| (c.tau, f(c))).collect())
                    .collect()
            };
            style::line(
                &mut c,
                &mut p,
                &file,
                ("bound −cV", GREY, 3),
                seg(|c| c.bound),
            )?;
            style::line(&mut c, &mut p, &file, ("V̇", color(k), 1), seg(|c| c.v_dot))?;
            style::legend(&mut c, &file)?;
        }
        fig.info.panels.push(p);
    }
    fig.finish()
}

/// `compare-torque.png`: knee and ankle, each controller's mean torque per τ bin through
/// stance.
fn torque(dir: &Path, rs: &[Run], size: Size) -> anyhow::Result<FigureInfo> {
    let file = "compare-torque.png".to_string();
    let title = "controllers side by side: commanded torque through stance (mean per τ bin)";
    let path = dir.join(&file);
    let mut fig = Figure::new(&path, title, size, (2, 1))?;
    for (area, (joint, j)) in fig.panels.iter().zip(JOINTS) {
        let means: Vec<Vec<(f64, f64)>> = rs
            .iter()
            .map(|r| phase_mean(&r.cycles, Domain::Stance, BINS, |c| c.torque[j]))
            .collect();
        // The tightest limit of the runs drawn (they share one config but for the kind).
        let limit = rs
            .iter()
            .filter_map(|r| r.torque_limit.map(|l| l[j]))
            .reduce(f64::min);
        let y = style::span(
            means
                .iter()
                .flatten()
                .map(|p| p.1)
                .chain(limit.into_iter().flat_map(|l| [l, -l])),
        );
        let caption = format!("{joint} torque in stance");
        let mut c = style::chart(area, &file, &caption, (0.0..1.0, y), ("τ", "N·m"))?;
        let mut p = style::panel(&c, &caption);
        if let Some(l) = limit {
            style::limit_lines(&mut c, &mut p, &file, l)?;
        }
        for (k, (r, m)) in rs.iter().zip(means).enumerate() {
            if !m.is_empty() {
                style::line(&mut c, &mut p, &file, (&r.label, color(k), 1), vec![m])?;
            }
        }
        style::legend(&mut c, &file)?;
        fig.info.panels.push(p);
    }
    fig.finish()
}

/// `compare-latency.png`: one end-to-end histogram per controller on the same axis.
fn end_to_end(dir: &Path, rs: &[Run], size: Size) -> anyhow::Result<FigureInfo> {
    let file = "compare-latency.png".to_string();
    let title = "controllers side by side: end-to-end latency (command published − cycle origin)";
    let e2e: Vec<_> = rs
        .iter()
        .filter_map(|r| {
            Some((
                r,
                r.latency
                    .iter()
                    .find(|s| s.name == super::data::END_TO_END_STAGE)?,
            ))
        })
        .collect();
    let hi = e2e
        .iter()
        .map(|(_, s)| latency::x_max(&s.us))
        .fold(1.0, f64::max);
    let cols = if e2e.len() > 3 { 2 } else { 1 };
    let path = dir.join(&file);
    let mut fig = Figure::new(&path, title, size, (e2e.len().div_ceil(cols), cols))?;
    for (k, (area, (r, s))) in fig.panels.iter().zip(&e2e).enumerate() {
        let p = latency::draw(area, &file, &format!("{} — ", r.label), s, hi, color(k))?;
        fig.info.panels.push(p);
    }
    fig.finish()
}
