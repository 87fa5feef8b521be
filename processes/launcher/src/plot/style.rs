//! The look shared by every figure: the font, the colours, the panel layout, the stance
//! shading, and the index of what each figure holds (`figures.json`).
//!
//! Text is drawn with DejaVu Sans compiled into the binary (plotters' `ab_glyph` back end), so
//! no system font or fontconfig is needed.

use std::ops::Range;
use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use serde::Serialize;

/// The drawing area of a figure.
pub type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
/// A chart with f64 axes.
pub type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Actual joint angle; the force estimate; V̇; knee torque; the first controller.
pub const BLUE: RGBColor = RGBColor(31, 119, 180);
/// Desired joint angle; the CLF bound; ankle torque; the second controller.
pub const ORANGE: RGBColor = RGBColor(255, 127, 14);
/// True force; the third controller.
pub const GREEN: RGBColor = RGBColor(44, 160, 44);
/// The fourth controller.
pub const RED: RGBColor = RGBColor(214, 39, 40);
/// The fifth controller.
pub const PURPLE: RGBColor = RGBColor(148, 103, 189);
/// The sixth controller.
pub const BROWN: RGBColor = RGBColor(140, 86, 75);
/// Series colours in order (controllers of a comparison, histograms).
pub const PALETTE: [RGBColor; 6] = [BLUE, ORANGE, GREEN, RED, PURPLE, BROWN];
/// References (desired angles, the CLF bound in a comparison).
pub const GREY: RGBColor = RGBColor(90, 90, 90);
/// Stance shading, drawn under the curves (light grey).
pub const STANCE: RGBColor = RGBColor(225, 225, 225);

/// Font family of every text.
const FONT: &str = "sans-serif";

/// Registers the compiled-in font (once per process).
pub fn init_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // DejaVu Sans is a valid TrueType file; failing here is a broken build.
        if plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular()).is_err()
        {
            eprintln!("stance plot: the compiled-in font does not load; text will be missing");
        }
    });
}

/// Figure size in pixels.
#[derive(Debug, Clone, Copy)]
pub struct Size {
    /// Width (px).
    pub width: u32,
    /// Height (px).
    pub height: u32,
}

/// What one panel of a figure holds: where its plotting area is and which series it draws
/// in which colour (for scripts and for the tests that read the pixels).
#[derive(Debug, Clone, Serialize)]
pub struct PanelInfo {
    /// Panel title.
    pub title: String,
    /// Plotting area in pixels: x from, x to, y from, y to (to exclusive).
    pub area: [i32; 4],
    /// Series drawn, with their colours.
    pub series: Vec<SeriesInfo>,
}

/// One series of a panel.
#[derive(Debug, Clone, Serialize)]
pub struct SeriesInfo {
    /// Its legend label.
    pub name: String,
    /// Its colour (RGB).
    pub rgb: [u8; 3],
}

/// What one figure file holds.
#[derive(Debug, Clone, Serialize)]
pub struct FigureInfo {
    /// File name (in the output directory).
    pub file: String,
    /// Title.
    pub title: String,
    /// Panels, row by row.
    pub panels: Vec<PanelInfo>,
}

/// Turns a drawing error into an error that says which figure.
pub fn err<E: std::fmt::Display>(file: &str) -> impl Fn(E) -> anyhow::Error + '_ {
    move |e| anyhow::anyhow!("drawing {file}: {e}")
}

/// A figure being drawn: the panels of a `rows × cols` grid below a title.
pub struct Figure<'a> {
    /// The file name.
    pub file: String,
    /// What it holds so far.
    pub info: FigureInfo,
    /// The panels' areas, row by row.
    pub panels: Vec<Area<'a>>,
    root: Area<'a>,
}

impl<'a> Figure<'a> {
    /// A white figure to be written to `path`, with `title` over a grid of panels.
    pub fn new(
        path: &'a Path,
        title: &str,
        size: Size,
        grid: (usize, usize),
    ) -> anyhow::Result<Self> {
        init_font();
        let file = path
            .file_name()
            .map_or_else(String::new, |f| f.to_string_lossy().into_owned());
        let file = file.as_str();
        let root = BitMapBackend::new(path, (size.width, size.height)).into_drawing_area();
        root.fill(&WHITE).map_err(err(file))?;
        let (top, body) = root.split_vertically(44);
        top.titled(title, (FONT, 26)).map_err(err(file))?;
        let panels = body.split_evenly(grid);
        Ok(Self {
            file: file.to_string(),
            info: FigureInfo {
                file: file.to_string(),
                title: title.to_string(),
                panels: Vec::new(),
            },
            panels,
            root,
        })
    }

    /// Writes the file.
    pub fn finish(self) -> anyhow::Result<FigureInfo> {
        self.root.present().map_err(err(&self.file))?;
        Ok(self.info)
    }
}

/// A chart on `area` with a caption and axis descriptions over `x × y`.
pub fn chart<'a, 'b>(
    area: &'a Area<'b>,
    file: &str,
    caption: &str,
    (x, y): (Range<f64>, Range<f64>),
    (x_desc, y_desc): (&str, &str),
) -> anyhow::Result<Chart<'a, 'b>> {
    let mut c = ChartBuilder::on(area)
        .caption(caption, (FONT, 18))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(x, y)
        .map_err(err(file))?;
    c.configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 16))
        .light_line_style(RGBColor(240, 240, 240))
        .bold_line_style(RGBColor(215, 215, 215).stroke_width(1))
        .draw()
        .map_err(err(file))?;
    Ok(c)
}

/// The panel record of a chart, before its series are added.
pub fn panel(c: &Chart<'_, '_>, title: &str) -> PanelInfo {
    let (x, y) = c.plotting_area().get_pixel_range();
    PanelInfo {
        title: title.to_string(),
        area: [x.start, x.end, y.start, y.end],
        series: Vec::new(),
    }
}

/// Shades the stance intervals over the chart's full height (draw first: under the curves).
pub fn shade_stance(
    c: &mut Chart<'_, '_>,
    file: &str,
    intervals: &[(f64, f64)],
) -> anyhow::Result<()> {
    let y = c.y_range();
    c.draw_series(
        intervals
            .iter()
            .map(|&(a, b)| Rectangle::new([(a, y.start), (b, y.end)], STANCE.filled())),
    )
    .map_err(err(file))?
    .label("stance")
    .legend(|(x, y)| Rectangle::new([(x, y - 6), (x + 20, y + 6)], STANCE.filled()));
    Ok(())
}

/// Draws `segments` (each one polyline) in `color`, `width` px wide, with one legend entry,
/// and records the series. Each polyline is cut where a value is not finite (an invalid
/// sample is a gap, not a point at zero) and clipped to the chart's ranges (plotters does
/// not clip: a spike beyond a robust range would run through the panel's title), and points
/// on the pixel of the point before are dropped (plotters draws a wide line's zero-length
/// piece as a stroke across the whole figure: τ held at 1 at the end of stance did). A reference drawn 3 px wide under a 1 px measurement stays
/// visible on both sides of it where the two coincide.
pub fn line(
    c: &mut Chart<'_, '_>,
    p: &mut PanelInfo,
    file: &str,
    (name, color, width): (&str, RGBColor, u32),
    segments: Vec<Vec<(f64, f64)>>,
) -> anyhow::Result<()> {
    let (xr, yr) = (c.x_range(), c.y_range());
    let segments: Vec<Vec<(f64, f64)>> = segments
        .iter()
        .flat_map(|seg| clip(seg, &xr, &yr))
        .flat_map(|seg| without_sharp_turns(c, seg))
        .collect();
    let mut first = true;
    for seg in segments {
        let s = c
            .draw_series(LineSeries::new(seg, color.stroke_width(width)))
            .map_err(err(file))?;
        if std::mem::take(&mut first) {
            s.label(name.to_string()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        }
    }
    p.series.push(SeriesInfo {
        name: name.to_string(),
        rgb: [color.0, color.1, color.2],
    });
    Ok(())
}

/// `seg` in pieces a wide line draws as it should: points on the pixel of the point before
/// are dropped, and the line is cut where it turns back by more than a right angle (in
/// pixels). Plotters joins the pieces of a wide line with a miter, which at a reversal
/// (noise on a vertical run, τ held at 1 at the end of stance) reaches across the figure.
fn without_sharp_turns(c: &Chart<'_, '_>, seg: Vec<(f64, f64)>) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    let mut px: Vec<(i32, i32)> = Vec::new();
    for p in seg {
        let q = c.backend_coord(&p);
        if px.last() == Some(&q) {
            continue;
        }
        if let [.., a, b] = px.as_slice() {
            let (d1, d2) = ((b.0 - a.0, b.1 - a.1), (q.0 - b.0, q.1 - b.1));
            if i64::from(d1.0) * i64::from(d2.0) + i64::from(d1.1) * i64::from(d2.1) < 0 {
                // Start afresh at the turning point.
                let last = cur[cur.len() - 1];
                out.push(std::mem::replace(&mut cur, vec![last]));
                px = vec![*b];
            }
        }
        cur.push(p);
        px.push(q);
    }
    out.push(cur);
    out.retain(|s| s.len() >= 2);
    out
}

/// Dashed grey lines at ±`limit` N·m across the chart (a torque's limits), one legend entry.
pub fn limit_lines(
    c: &mut Chart<'_, '_>,
    p: &mut PanelInfo,
    file: &str,
    limit: f64,
) -> anyhow::Result<()> {
    band_lines(
        c,
        p,
        file,
        limit,
        &format!("limit ±{limit} N·m"),
        "torque limit",
    )
}

/// Dashed grey lines at ±`limit` across the chart, with `label` in the legend and `series`
/// in the figure index.
pub fn band_lines(
    c: &mut Chart<'_, '_>,
    p: &mut PanelInfo,
    file: &str,
    limit: f64,
    label: &str,
    series: &str,
) -> anyhow::Result<()> {
    let x = c.x_range();
    let style = GREY.stroke_width(1);
    for (k, y) in [limit, -limit].into_iter().enumerate() {
        let s = c
            .draw_series(DashedLineSeries::new(
                [(x.start, y), (x.end, y)],
                8,
                6,
                style,
            ))
            .map_err(err(file))?;
        if k == 0 {
            s.label(label.to_string()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], GREY.stroke_width(1))
            });
        }
    }
    p.series.push(SeriesInfo {
        name: series.into(),
        rgb: [GREY.0, GREY.1, GREY.2],
    });
    Ok(())
}

/// The parts of `points` inside `x × y`: polylines cut at non-finite points and where the
/// line leaves the rectangle (Liang–Barsky per segment). A lone finite point between gaps
/// draws nothing.
pub fn clip(points: &[(f64, f64)], x: &Range<f64>, y: &Range<f64>) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    let flush = |cur: &mut Vec<(f64, f64)>, out: &mut Vec<Vec<(f64, f64)>>| {
        if cur.len() >= 2 {
            out.push(std::mem::take(cur));
        } else {
            cur.clear();
        }
    };
    for w in points.windows(2) {
        let (p, q) = (w[0], w[1]);
        let finite = [p.0, p.1, q.0, q.1].iter().all(|v| v.is_finite());
        match finite.then(|| clip_segment(p, q, x, y)).flatten() {
            Some((a, b, entered, left)) => {
                if entered || cur.is_empty() {
                    flush(&mut cur, &mut out);
                    cur.push(a);
                }
                cur.push(b);
                if left {
                    flush(&mut cur, &mut out);
                }
            }
            None => flush(&mut cur, &mut out),
        }
    }
    flush(&mut cur, &mut out);
    out
}

/// The part of segment p→q inside `x × y`, and whether it was cut at its start / end.
#[allow(clippy::type_complexity)]
fn clip_segment(
    p: (f64, f64),
    q: (f64, f64),
    x: &Range<f64>,
    y: &Range<f64>,
) -> Option<((f64, f64), (f64, f64), bool, bool)> {
    let (dx, dy) = (q.0 - p.0, q.1 - p.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (pi, qi) in [
        (-dx, p.0 - x.start),
        (dx, x.end - p.0),
        (-dy, p.1 - y.start),
        (dy, y.end - p.1),
    ] {
        if pi == 0.0 {
            if qi < 0.0 {
                return None;
            }
        } else {
            let r = qi / pi;
            if pi < 0.0 {
                if r > t1 {
                    return None;
                }
                t0 = t0.max(r);
            } else {
                if r < t0 {
                    return None;
                }
                t1 = t1.min(r);
            }
        }
    }
    let at = |t: f64| (p.0 + t * dx, p.1 + t * dy);
    Some((
        if t0 > 0.0 { at(t0) } else { p },
        if t1 < 1.0 { at(t1) } else { q },
        t0 > 0.0,
        t1 < 1.0,
    ))
}

/// Draws the legend in the upper right corner.
pub fn legend<'a, 'b: 'a>(c: &mut Chart<'a, 'b>, file: &str) -> anyhow::Result<()> {
    c.configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(160, 160, 160))
        .label_font((FONT, 14))
        .draw()
        .map_err(err(file))
}

/// A range that holds every finite value of `values` with 5 % to spare on each side
/// (a unit range around a constant, [0, 1] when there is nothing).
pub fn span(values: impl IntoIterator<Item = f64>) -> Range<f64> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.into_iter().filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return 0.0..1.0;
    }
    if hi - lo < 1e-12 {
        return lo - 0.5..hi + 0.5;
    }
    let pad = 0.05 * (hi - lo);
    lo - pad..hi + pad
}

/// Like [`span`], but over the 0.5 % to 99.5 % quantiles of the values: a few spikes (the
/// CLF derivative at a domain switch) are clipped instead of flattening the rest.
pub fn span_robust(values: impl IntoIterator<Item = f64>) -> Range<f64> {
    let v: Vec<f64> = values.into_iter().filter(|v| v.is_finite()).collect();
    match (
        super::data::quantile(&v, 0.005),
        super::data::quantile(&v, 0.995),
    ) {
        (Some(lo), Some(hi)) if hi > lo => span([lo, hi]),
        _ => span(v),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn span_pads_by_five_percent_and_survives_constants_and_nothing() {
        let r = span([1.0, 3.0, f64::NAN]);
        assert!((r.start - 0.9).abs() < 1e-12 && (r.end - 3.1).abs() < 1e-12);
        assert_eq!(span([2.0, 2.0]), 1.5..2.5);
        assert_eq!(span([]), 0.0..1.0);
    }

    #[test]
    fn lines_are_cut_at_gaps_and_clipped_to_the_panel() {
        let (x, y) = (0.0..10.0, -1.0..1.0);
        // Inside throughout: one polyline, unchanged.
        let inside = [(0.0, 0.0), (1.0, 0.5), (2.0, -0.5)];
        assert_eq!(clip(&inside, &x, &y), vec![inside.to_vec()]);
        // A NaN splits it; the lone point after it draws nothing.
        let gap = [(0.0, 0.0), (1.0, 0.5), (2.0, f64::NAN), (3.0, 0.2)];
        assert_eq!(clip(&gap, &x, &y), vec![vec![(0.0, 0.0), (1.0, 0.5)]]);
        // A spike to 3 leaves at y = 1 and comes back at y = 1: two pieces ending / starting
        // on the edge, where the straight line crosses it.
        let spike = [(0.0, 0.0), (1.0, 3.0), (2.0, 0.0)];
        let parts = clip(&spike, &x, &y);
        assert_eq!(parts.len(), 2, "{parts:?}");
        let close =
            |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).abs() < 1e-12 && (a.1 - b.1).abs() < 1e-12;
        assert!(close(parts[0][1], (1.0 / 3.0, 1.0)), "{parts:?}");
        assert!(close(parts[1][0], (5.0 / 3.0, 1.0)), "{parts:?}");
        assert!(close(parts[1][1], (2.0, 0.0)));
        // Wholly outside: nothing; crossing the panel from outside to outside: the chord.
        assert!(clip(&[(0.0, 5.0), (1.0, 6.0)], &x, &y).is_empty());
        let across = clip(&[(0.0, -3.0), (4.0, 3.0)], &x, &y);
        assert_eq!(across.len(), 1);
        assert!(close(across[0][0], (4.0 / 3.0, -1.0)) && close(across[0][1], (8.0 / 3.0, 1.0)));
        // Every point drawn lies in the panel.
        for part in clip(&[(0.0, 0.0), (3.0, 9.0), (6.0, -9.0), (9.0, 0.5)], &x, &y) {
            for (px, py) in part {
                assert!(x.contains(&px) && (-1.0 - 1e-12..=1.0 + 1e-12).contains(&py));
            }
        }
    }

    #[test]
    fn the_robust_span_clips_rare_spikes() {
        let mut v: Vec<f64> = (0..1000).map(|k| f64::from(k % 10)).collect();
        v[3] = -1e6;
        let r = span_robust(v);
        assert!(
            (r.start - (-0.45)).abs() < 1e-12 && (r.end - 9.45).abs() < 1e-12,
            "{r:?}"
        );
    }
}
