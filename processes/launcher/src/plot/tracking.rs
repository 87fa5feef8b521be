//! Knee and ankle, actual and desired: against time with stance shaded, and against the
//! phase variable τ of each domain with every step overlaid.

use std::path::Path;

use stance_msgs::{ANKLE, Domain, KNEE};

use super::Run;
use super::data::{Cycle, runs};
use super::style::{self, BLUE, Figure, FigureInfo, ORANGE, Size};

/// Joint names and indices, in panel order.
pub const JOINTS: [(&str, usize); 2] = [("knee", KNEE), ("ankle", ANKLE)];

/// `<stem>-joints-vs-time.png`: one panel per joint, angles (deg) against time (s).
pub fn vs_time(dir: &Path, r: &Run, size: Size) -> anyhow::Result<FigureInfo> {
    let file = format!("{}-joints-vs-time.png", r.stem);
    let title = format!(
        "{} — {}: knee and ankle, actual and desired (stance shaded)",
        r.stem, r.label
    );
    let path = dir.join(&file);
    let mut fig = Figure::new(&path, &title, size, (2, 1))?;
    let (t0, t1) = (r.cycles[0].t, r.cycles[r.cycles.len() - 1].t);
    for (area, (joint, j)) in fig.panels.iter().zip(JOINTS) {
        let deg = |c: &Cycle| [c.actual[j].to_degrees(), c.desired[j].to_degrees()];
        let y = style::span(r.cycles.iter().flat_map(deg));
        let caption = format!("{joint} angle");
        let mut c = style::chart(
            area,
            &file,
            &caption,
            (t0..t1.max(t0 + 1e-3), y),
            ("time (s)", "angle (deg)"),
        )?;
        let mut p = style::panel(&c, &caption);
        style::shade_stance(&mut c, &file, &r.stance)?;
        let pts = |k: usize| vec![r.cycles.iter().map(|c| (c.t, deg(c)[k])).collect()];
        style::line(&mut c, &mut p, &file, ("desired", ORANGE, 3), pts(1))?;
        style::line(&mut c, &mut p, &file, ("actual", BLUE, 1), pts(0))?;
        style::legend(&mut c, &file)?;
        fig.info.panels.push(p);
    }
    fig.finish()
}

/// `<stem>-joints-vs-phase.png`: rows knee and ankle, columns stance and swing; angles (deg)
/// against τ, one line per step.
pub fn vs_phase(dir: &Path, r: &Run, size: Size) -> anyhow::Result<FigureInfo> {
    let file = format!("{}-joints-vs-phase.png", r.stem);
    let title = format!(
        "{} — {}: knee and ankle against the phase variable τ, every step",
        r.stem, r.label
    );
    let path = dir.join(&file);
    let mut fig = Figure::new(&path, &title, size, (2, 2))?;
    let cells = JOINTS
        .iter()
        .flat_map(|&j| [(j, Domain::Stance), (j, Domain::Swing)]);
    for (area, ((joint, j), domain)) in fig.panels.iter().zip(cells) {
        let steps = runs(&r.cycles, domain);
        let y = style::span(
            steps
                .iter()
                .flat_map(|s| r.cycles[s.clone()].iter())
                .flat_map(|c| [c.actual[j].to_degrees(), c.desired[j].to_degrees()]),
        );
        let caption = format!("{joint} in {} ({} steps)", domain.name(), steps.len());
        let mut c = style::chart(area, &file, &caption, (0.0..1.0, y), ("τ", "angle (deg)"))?;
        let mut p = style::panel(&c, &caption);
        let seg = |k: usize| -> Vec<Vec<(f64, f64)>> {
            steps
                .iter()
                .map(|s| {
                    r.cycles[s.clone()]
                        .iter()
                        .map(|c| (c.tau, [c.actual[j], c.desired[j]][k].to_degrees()))
                        .collect()
                })
                .collect()
        };
        if !steps.is_empty() {
            style::line(&mut c, &mut p, &file, ("desired", ORANGE, 3), seg(1))?;
            style::line(&mut c, &mut p, &file, ("actual", BLUE, 1), seg(0))?;
            style::legend(&mut c, &file)?;
        }
        fig.info.panels.push(p);
    }
    fig.finish()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::style::{STANCE, span};
    use plotters::style::RGBColor;

    /// A synthetic run: 2 s at 1 kHz, stance in the first second; knee desired
    /// 30° sin(2π t), actual 6° above it; ankle −10° flat.
    fn run() -> Run {
        let cycles: Vec<Cycle> = (0..=2000)
            .map(|k| {
                let t = k as f64 * 1e-3;
                let d = 30f64.to_radians() * (std::f64::consts::TAU * t).sin();
                Cycle {
                    t,
                    tau: t % 1.0,
                    domain: Some(if t < 1.0 {
                        Domain::Stance
                    } else {
                        Domain::Swing
                    }),
                    actual: [d + 6f64.to_radians(), -10f64.to_radians()],
                    desired: [d, -10f64.to_radians()],
                    torque: [0.0; 2],
                    v_dot: 0.0,
                    bound: 0.0,
                }
            })
            .collect();
        Run {
            stem: "synthetic".into(),
            label: "pd".into(),
            stance: crate::plot::data::stance_intervals(&cycles),
            cycles,
            force: vec![],
            latency: vec![],
            torque_limit: None,
            summed_force: vec![],
            recovery: None,
        }
    }

    fn decode(path: &Path) -> (usize, Vec<[u8; 3]>) {
        let mut r = png::Decoder::new(std::fs::File::open(path).unwrap())
            .read_info()
            .unwrap();
        let mut buf = vec![0; r.output_buffer_size()];
        let info = r.next_frame(&mut buf).unwrap();
        assert_eq!(info.color_type, png::ColorType::Rgb);
        let px = buf[..info.buffer_size()]
            .chunks_exact(3)
            .map(|p| [p[0], p[1], p[2]])
            .collect();
        (info.width as usize, px)
    }

    #[test]
    fn the_knee_curves_sit_where_the_axes_put_their_values() {
        let dir = std::env::temp_dir().join(format!("stance-plot-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let size = Size {
            width: 1200,
            height: 800,
        };
        let info = vs_time(&dir, &run(), size).unwrap();
        let (w, px) = decode(&dir.join(&info.file));
        let [x0, x1, y0, y1] = info.panels[0].area;
        // The axes span the values with 5 % to spare: knee −30°..36°.
        let y = span([-30.0, 36.0]);
        let row = |deg: f64| y0 as f64 + (y.end - deg) / (y.end - y.start) * f64::from(y1 - y0 - 1);
        let col = |t: f64| (x0 as f64 + t / 2.0 * f64::from(x1 - x0 - 1)).round() as usize;
        let rows_of = |x: usize, c: RGBColor| -> Vec<usize> {
            (y0 as usize..y1 as usize)
                .filter(|&r| px[r * w + x] == [c.0, c.1, c.2])
                .collect()
        };
        // At t = 0.25 s (desired +30°, actual +36°) and t = 1.75 s (−30°, −24°).
        for (t, desired, actual) in [(0.25, 30.0, 36.0), (1.75, -30.0, -24.0)] {
            let x = col(t);
            for (c, deg) in [(ORANGE, desired), (BLUE, actual)] {
                let rows = rows_of(x, c);
                assert!(!rows.is_empty(), "no pixel of {c:?} in column {x}");
                let mid = (rows[0] + rows[rows.len() - 1]) as f64 / 2.0;
                assert!(
                    (mid - row(deg)).abs() <= 3.0,
                    "t {t}: {deg}° drawn at row {mid}, axis says {}",
                    row(deg)
                );
            }
        }
        // Stance (t < 1 s) is shaded and swing is not: along a row just above the bottom of
        // the panel, where no curve passes (grid lines may cross it).
        let r = y1 as usize - 3;
        let share = |from: f64, to: f64, c: [u8; 3]| {
            let (a, b) = (col(from), col(to));
            (a..b).filter(|&x| px[r * w + x] == c).count() as f64 / (b - a) as f64
        };
        let grey = [STANCE.0, STANCE.1, STANCE.2];
        assert!(share(0.3, 0.7, grey) > 0.8, "stance is not shaded");
        assert_eq!(share(1.3, 1.7, grey), 0.0, "swing is shaded");
        assert!(share(1.3, 1.7, [255, 255, 255]) > 0.8);
        std::fs::remove_dir_all(&dir).ok();
    }
}
