//! The interaction force term the controller was given (estimated, sensed or exact) against
//! the simulator's true force, per model DoF, against time with stance shaded.

use std::path::Path;

use super::Run;
use super::data::{DOF_NAMES, DOF_UNITS, force_dofs};
use super::style::{self, BLUE, Figure, FigureInfo, GREEN, Size};

/// `<stem>-force.png`: one panel per DoF (knee and ankle; the base ones when present).
pub fn force(dir: &Path, r: &Run, size: Size) -> anyhow::Result<FigureInfo> {
    let file = format!("{}-force.png", r.stem);
    let title = format!(
        "{} — {}: interaction force, the controller's term against the truth (stance shaded)",
        r.stem, r.label
    );
    let dofs = force_dofs(&r.force);
    let path = dir.join(&file);
    let (rows, cols) = if dofs.len() > 2 {
        (dofs.len().div_ceil(2), 2)
    } else {
        (dofs.len(), 1)
    };
    let mut fig = Figure::new(&path, &title, size, (rows, cols))?;
    let (t0, t1) = (r.force[0].t, r.force[r.force.len() - 1].t);
    for (area, &i) in fig.panels.iter().zip(&dofs) {
        let y = style::span_robust(r.force.iter().flat_map(|p| [p.estimate[i], p.truth[i]]));
        let caption = format!("{} ({})", DOF_NAMES[i], DOF_UNITS[i]);
        let mut c = style::chart(
            area,
            &file,
            &caption,
            (t0..t1.max(t0 + 1e-3), y),
            ("time (s)", DOF_UNITS[i]),
        )?;
        let mut p = style::panel(&c, &caption);
        style::shade_stance(&mut c, &file, &r.stance)?;
        let truth = vec![r.force.iter().map(|p| (p.t, p.truth[i])).collect()];
        let est = vec![r.force.iter().map(|p| (p.t, p.estimate[i])).collect()];
        style::line(&mut c, &mut p, &file, ("true", GREEN, 3), truth)?;
        style::line(&mut c, &mut p, &file, ("controller's term", BLUE, 1), est)?;
        style::legend(&mut c, &file)?;
        fig.info.panels.push(p);
    }
    fig.finish()
}
