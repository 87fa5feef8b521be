//! Latency histograms: each stage of the pipeline (from the header times of the same cycle
//! on consecutive topics) and origin → command published (not the summary's end-to-end
//! latency, which is when the cycle owner took the command).

use std::path::Path;

use plotters::prelude::*;

use super::Run;
use super::data::{Stage, histogram, quantile};
use super::style::{self, Area, Figure, FigureInfo, PALETTE, PanelInfo, SeriesInfo, Size};

/// Bins of every histogram.
const BINS: usize = 60;

/// The x range of a histogram of `us`: 0 to 1.5 × the 99th percentile (the tail beyond is
/// counted in the caption), at least 1 µs.
pub fn x_max(us: &[f64]) -> f64 {
    quantile(us, 0.99).map_or(1.0, |q| (q * 1.5).max(1.0))
}

/// Draws the histogram of `stage` over [0, `hi`) µs in `color` on `area`.
pub fn draw(
    area: &Area<'_>,
    file: &str,
    caption_prefix: &str,
    stage: &Stage,
    hi: f64,
    color: RGBColor,
) -> anyhow::Result<PanelInfo> {
    let (counts, outside) = histogram(&stage.us, 0.0, hi, BINS);
    let top = counts.iter().copied().max().unwrap_or(0).max(1) as f64;
    let q = |p| quantile(&stage.us, p).unwrap_or(f64::NAN);
    let caption = format!(
        "{caption_prefix}{}: p50 {:.0}, p99 {:.0}, max {:.0} µs{}",
        stage.name,
        q(0.5),
        q(0.99),
        q(1.0),
        if outside > 0 {
            format!(", {outside} beyond")
        } else {
            String::new()
        }
    );
    let mut c = style::chart(
        area,
        file,
        &caption,
        (0.0..hi, 0.0..top * 1.08),
        ("latency (µs)", "cycles"),
    )?;
    let mut p = style::panel(&c, &caption);
    let w = hi / BINS as f64;
    c.draw_series(
        counts
            .iter()
            .enumerate()
            .filter(|(_, n)| **n > 0)
            .map(|(b, &n)| {
                let x0 = b as f64 * w;
                Rectangle::new([(x0, 0.0), (x0 + w * 0.92, n as f64)], color.filled())
            }),
    )
    .map_err(style::err(file))?;
    p.series.push(SeriesInfo {
        name: stage.name.to_string(),
        rgb: [color.0, color.1, color.2],
    });
    Ok(p)
}

/// `<stem>-latency.png`: one histogram per stage, two columns.
pub fn latency(dir: &Path, r: &Run, size: Size) -> anyhow::Result<FigureInfo> {
    let file = format!("{}-latency.png", r.stem);
    let title = format!(
        "{} — {}: latency per pipeline stage and origin → command published (header times of the same cycle)",
        r.stem, r.label
    );
    let rows = r.latency.len().div_ceil(2);
    let path = dir.join(&file);
    let mut fig = Figure::new(&path, &title, size, (rows, 2))?;
    for (k, (area, stage)) in fig.panels.iter().zip(&r.latency).enumerate() {
        let p = draw(
            area,
            &file,
            "",
            stage,
            x_max(&stage.us),
            PALETTE[k % PALETTE.len()],
        )?;
        fig.info.panels.push(p);
    }
    fig.finish()
}
