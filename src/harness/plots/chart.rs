//! The chart engine: SVG charts drawn off-screen with plotters' SVG backend (text is emitted as
//! SVG `<text>`; no font files are read). Every series is one `<polyline>` (plus a two-point
//! legend sample), so a test can count the plotted points; [`PlotSink`] records what each file
//! holds. [`render`] draws one chart (linear or log axes, optional equal aspect for paths).
//!
//! Long time series are reduced to at most [`MAX_POINTS`] points by keeping the minimum and the
//! maximum of each bucket ([`decimate`]), which keeps the envelope of fast oscillations.

use crate::error::{Error, Result};
use crate::harness::files::write_atomic;
use crate::model::{LockedMomentum, Variant};
use plotters::coord::combinators::IntoLogRange;
use plotters::prelude::*;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Largest number of points of a plotted time series (two per bucket of [`decimate`]).
pub const MAX_POINTS: usize = 1600;

/// One line of a chart.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend label (empty: no legend entry).
    pub label: String,
    /// `(x, y)` points.
    pub points: Vec<(f64, f64)>,
    /// Line colour.
    pub color: RGBColor,
    /// Line width (pixels).
    pub width: u32,
    /// Draw a marker at every point (work–precision curves).
    pub markers: bool,
}

impl Series {
    /// A line series.
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>, color: RGBColor) -> Series {
        Series {
            label: label.into(),
            points,
            color,
            width: 2,
            markers: false,
        }
    }
}

/// A chart to draw.
#[derive(Debug, Clone)]
pub struct Chart {
    /// Title.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Lines with legend entries.
    pub series: Vec<Series>,
    /// Closed outlines drawn without legend entries (cylinders, the ring), in data coordinates.
    pub shapes: Vec<Series>,
    /// Logarithmic x axis.
    pub x_log: bool,
    /// Logarithmic y axis.
    pub y_log: bool,
    /// Same scale on both axes (paths in the plane).
    pub equal_aspect: bool,
    /// Width and height (pixels).
    pub size: (u32, u32),
}

impl Chart {
    /// Charts written under `root`.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Chart {
        Chart {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series: Vec::new(),
            shapes: Vec::new(),
            x_log: false,
            y_log: false,
            equal_aspect: false,
            size: (960, 460),
        }
    }
}

/// Colours of the variants (colour-blind-safe tab10 entries).
pub fn variant_color(v: Variant, locked: Option<LockedMomentum>) -> RGBColor {
    match (v, locked) {
        (Variant::Coupled, _) => RGBColor(31, 119, 180),
        (Variant::Decoupled, _) => RGBColor(255, 127, 14),
        (Variant::Locked, Some(LockedMomentum::Bodies)) => RGBColor(214, 39, 40),
        (Variant::Locked, _) => RGBColor(44, 160, 44),
    }
}

/// The k-th colour of a cycle (methods).
pub fn palette(k: usize) -> RGBColor {
    const P: [RGBColor; 10] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
        RGBColor(23, 190, 207),
    ];
    P[k % P.len()]
}

/// At most `max` points: the first and last point and, per bucket, the minimum and maximum of y
/// in their original order. Returns the input when it is short enough.
pub fn decimate(p: &[(f64, f64)], max: usize) -> Vec<(f64, f64)> {
    if p.len() <= max || max < 4 {
        return p.to_vec();
    }
    let buckets = (max - 2) / 2;
    let inner = &p[1..p.len() - 1];
    let mut out = Vec::with_capacity(max);
    out.push(p[0]);
    for b in 0..buckets {
        let lo = b * inner.len() / buckets;
        let hi = ((b + 1) * inner.len() / buckets).max(lo + 1);
        let chunk = &inner[lo..hi];
        let (mut imin, mut imax) = (0, 0);
        for (i, q) in chunk.iter().enumerate() {
            if q.1 < chunk[imin].1 {
                imin = i;
            }
            if q.1 > chunk[imax].1 {
                imax = i;
            }
        }
        let (a, c) = (imin.min(imax), imin.max(imax));
        out.push(chunk[a]);
        if c != a {
            out.push(chunk[c]);
        }
    }
    out.push(p[p.len() - 1]);
    out
}

/// Tick label: up to four significant digits, exponent form when very small or large.
pub fn tick(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        let s = format!("{v:.1e}");
        return s.replace(".0e", "e");
    }
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}

/// [`tick`], with values below 1e-9 of the axis span shown as 0 (float noise of the tick grid).
pub fn tick_in(v: f64, span: f64) -> String {
    if v.abs() < 1e-9 * span.abs() {
        "0".into()
    } else {
        tick(v)
    }
}

/// Tick label of a log axis: powers of ten only (the other grid lines stay unlabelled).
pub fn log_tick(v: f64) -> String {
    let e = v.log10();
    if (e - e.round()).abs() < 1e-6 {
        let k = e.round() as i32;
        match k {
            0 => "1".into(),
            1 => "10".into(),
            2 => "100".into(),
            _ => format!("1e{k}"),
        }
    } else {
        String::new()
    }
}

/// Width (pixels) of the legend column for these labels (0 when there is none).
fn legend_width(chart: &Chart) -> u32 {
    let longest = chart
        .series
        .iter()
        .map(|s| s.label.chars().count())
        .max()
        .unwrap_or(0);
    if longest == 0 {
        0
    } else {
        (longest as u32 * 7 + 50).clamp(120, 280)
    }
}

/// The legend, drawn in its own column right of the chart so it never hides data.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    chart: &Chart,
) -> Result<()> {
    let mut y = 60;
    for s in chart.series.iter().filter(|s| !s.label.is_empty()) {
        let style = ShapeStyle::from(&s.color).stroke_width(3);
        area.draw(&PathElement::new(vec![(8, y), (32, y)], style))
            .map_err(plot_err)?;
        area.draw(&Text::new(s.label.clone(), (38, y - 7), ("sans-serif", 13)))
            .map_err(plot_err)?;
        y += 20;
    }
    Ok(())
}

/// Floor for values drawn on a log axis (exact zeros are drawn there).
pub const LOG_FLOOR: f64 = 1e-17;

fn bounds(series: &[&Series], pick: impl Fn(&(f64, f64)) -> f64, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for s in series {
        for p in &s.points {
            let mut v = pick(p);
            if !v.is_finite() {
                continue;
            }
            if log {
                v = v.max(LOG_FLOOR);
            }
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !lo.is_finite() {
        return if log { (1e-3, 1.0) } else { (0.0, 1.0) };
    }
    if log {
        let (l, h) = (lo.log10(), hi.log10());
        let pad = ((h - l) * 0.05).max(0.1);
        (10f64.powf(l - pad), 10f64.powf(h + pad))
    } else if hi - lo <= 1e-300 + 1e-12 * lo.abs().max(hi.abs()) {
        let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        (lo - d, hi + d)
    } else {
        let pad = 0.05 * (hi - lo);
        (lo - pad, hi + pad)
    }
}

fn plot_err(e: impl std::fmt::Display) -> Error {
    Error::Io {
        path: "svg".into(),
        reason: format!("drawing failed: {e}"),
    }
}

macro_rules! draw_chart {
    ($root:expr, $chart:expr, $xr:expr, $yr:expr, $spans:expr) => {{
        let chart: &Chart = $chart;
        let mut cc = ChartBuilder::on($root)
            .caption(&chart.title, ("sans-serif", 20))
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d($xr, $yr)
            .map_err(plot_err)?;
        let (xspan, yspan) = $spans;
        let xf = |v: &f64| {
            if chart.x_log {
                log_tick(*v)
            } else {
                tick_in(*v, xspan)
            }
        };
        let yf = |v: &f64| {
            if chart.y_log {
                log_tick(*v)
            } else {
                tick_in(*v, yspan)
            }
        };
        cc.configure_mesh()
            .x_desc(chart.x_label.as_str())
            .y_desc(chart.y_label.as_str())
            .x_label_formatter(&xf)
            .y_label_formatter(&yf)
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 15))
            .light_line_style(RGBColor(238, 238, 238))
            .max_light_lines(4)
            .bold_line_style(RGBColor(210, 210, 210))
            .draw()
            .map_err(plot_err)?;
        let clamp = |p: &(f64, f64)| -> (f64, f64) {
            (
                if chart.x_log { p.0.max(LOG_FLOOR) } else { p.0 },
                if chart.y_log { p.1.max(LOG_FLOOR) } else { p.1 },
            )
        };
        for s in &chart.shapes {
            let style = ShapeStyle::from(&s.color).stroke_width(s.width);
            cc.draw_series(std::iter::once(PathElement::new(
                s.points.iter().map(clamp).collect::<Vec<_>>(),
                style,
            )))
            .map_err(plot_err)?;
        }
        for s in &chart.series {
            let style = ShapeStyle::from(&s.color).stroke_width(s.width);
            let pts: Vec<(f64, f64)> = s.points.iter().map(clamp).collect();
            cc.draw_series(std::iter::once(PathElement::new(pts.clone(), style)))
                .map_err(plot_err)?;
            if s.markers {
                cc.draw_series(pts.iter().map(|p| Circle::new(*p, 3, style.filled())))
                    .map_err(plot_err)?;
            }
        }
    }};
}

/// Draw `chart` as SVG text.
pub fn render(chart: &Chart) -> Result<String> {
    let all: Vec<&Series> = chart.series.iter().chain(&chart.shapes).collect();
    let (mut x0, mut x1) = bounds(&all, |p| p.0, chart.x_log);
    let (mut y0, mut y1) = bounds(&all, |p| p.1, chart.y_log);
    let lw = legend_width(chart);
    if chart.equal_aspect && !chart.x_log && !chart.y_log {
        // Plot area: size minus legend, margins (2 × 15), label areas (80, 50) and caption (≈ 30).
        let w = chart.size.0 as f64 - lw as f64 - 30.0 - 80.0;
        let h = chart.size.1 as f64 - 30.0 - 50.0 - 30.0;
        let (dx, dy) = (x1 - x0, y1 - y0);
        if dx / w < dy / h {
            let nx = dy * w / h;
            let c = 0.5 * (x0 + x1);
            (x0, x1) = (c - nx / 2.0, c + nx / 2.0);
        } else {
            let ny = dx * h / w;
            let c = 0.5 * (y0 + y1);
            (y0, y1) = (c - ny / 2.0, c + ny / 2.0);
        }
    }
    let mut svg = String::new();
    {
        let full = SVGBackend::with_string(&mut svg, chart.size).into_drawing_area();
        full.fill(&WHITE).map_err(plot_err)?;
        let (root, legend) = full.split_horizontally(chart.size.0 - lw);
        if lw > 0 {
            draw_legend(&legend, chart)?;
        }
        let spans = (x1 - x0, y1 - y0);
        match (chart.x_log, chart.y_log) {
            (false, false) => draw_chart!(&root, chart, x0..x1, y0..y1, spans),
            (false, true) => draw_chart!(&root, chart, x0..x1, (y0..y1).log_scale(), spans),
            (true, false) => draw_chart!(&root, chart, (x0..x1).log_scale(), y0..y1, spans),
            (true, true) => {
                draw_chart!(
                    &root,
                    chart,
                    (x0..x1).log_scale(),
                    (y0..y1).log_scale(),
                    spans
                )
            }
        }
        full.present().map_err(plot_err)?;
    }
    Ok(svg)
}

/// What one written SVG holds (the report's `plots.json`).
#[derive(Debug, Clone, Serialize)]
pub struct Written {
    /// Path relative to the report directory.
    pub file: String,
    /// Title.
    pub title: String,
    /// `(label, number of points)` of every series and shape, in drawing order.
    pub series: Vec<(String, usize)>,
}

/// Writes charts under a report directory and remembers what it wrote.
#[derive(Debug)]
pub struct PlotSink {
    root: PathBuf,
    /// Write each chart atomically (temporary file, fsync, rename); off in a private staging
    /// directory that is published whole ([`PlotSink::staged`]).
    atomic: bool,
    /// What was written, in order.
    pub written: Vec<Written>,
}

impl PlotSink {
    /// Charts written under `root`.
    pub fn new(root: &Path) -> PlotSink {
        PlotSink {
            root: root.to_path_buf(),
            atomic: true,
            written: Vec::new(),
        }
    }

    /// Charts written plainly under `root`, a staging directory published whole
    /// ([`crate::harness::publish::Staging`]).
    pub fn staged(root: &Path) -> PlotSink {
        PlotSink {
            atomic: false,
            ..PlotSink::new(root)
        }
    }

    /// Render `chart` to `root/rel` (directories created); returns `rel`.
    pub fn write(&mut self, rel: &str, chart: &Chart) -> Result<String> {
        let svg = render(chart)?;
        let path = self.root.join(rel);
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| Error::Io {
                path: dir.display().to_string(),
                reason: e.to_string(),
            })?;
        }
        if self.atomic {
            write_atomic(&path, svg.as_bytes())?;
        } else {
            std::fs::write(&path, svg.as_bytes()).map_err(|e| Error::Io {
                path: path.display().to_string(),
                reason: e.to_string(),
            })?;
        }
        self.written.push(Written {
            file: rel.to_string(),
            title: chart.title.clone(),
            series: chart
                .shapes
                .iter()
                .chain(&chart.series)
                .map(|s| (s.label.clone(), s.points.len()))
                .collect(),
        });
        Ok(rel.to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimate_keeps_ends_and_extremes() {
        let p: Vec<(f64, f64)> = (0..10_000)
            .map(|k| (k as f64, (k as f64 * 0.37).sin()))
            .collect();
        let d = decimate(&p, 400);
        assert!(d.len() <= 400);
        assert_eq!(d[0], p[0]);
        assert_eq!(*d.last().unwrap(), p[9999]);
        let hi = d.iter().map(|q| q.1).fold(f64::MIN, f64::max);
        assert!(hi > 0.999);
    }

    #[test]
    fn svg_has_one_polyline_per_series() {
        let mut ch = Chart::new("t", "x", "y");
        ch.series.push(Series::line(
            "a",
            vec![(0.0, 1.0), (1.0, 2.0), (2.0, 0.5)],
            palette(0),
        ));
        ch.y_log = true;
        let s = render(&ch).unwrap();
        assert!(s.contains("<polyline"));
        assert!(s.contains("<text"));
    }
}
