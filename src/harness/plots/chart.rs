//! The chart engine: SVG charts drawn off-screen with plotters' SVG backend (text is emitted as
//! SVG `<text>`; no font files are read). Every series is one `<polyline>` (plus a two-point
//! legend sample), so a test can count the plotted points; [`PlotSink`] records what each file
//! holds. [`render`] draws one chart (linear or log axes, optional equal aspect for paths).
//!
//! Long time series are reduced to at most [`MAX_POINTS`] points by keeping the minimum and the
//! maximum of each bucket ([`decimate`]), which keeps the envelope of fast oscillations.

use super::svg::{dash_of, si, sp, tagged_width, unscale, SCALE};
use crate::error::{Error, Result};
use crate::harness::analysis;
use crate::harness::files::write_atomic;
use crate::model::{LockedMomentum, Variant};
use plotters::coord::combinators::IntoLogRange;
use plotters::coord::ranged1d::{AsRangedCoord, Ranged, ValueFormatter};
use plotters::coord::{CoordTranslate, Shift};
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

/// Font sizes as given to plotters (logical px; the SVG backend writes text at 1/1.24 of them,
/// so 14 → 11.3 px: every text is at least 11 px when the chart is shown at its size).
const LABEL_FONT: f64 = 15.0;
const DESC_FONT: f64 = 16.0;
const LEGEND_FONT: f64 = 14.0;
const TITLE_FONT: f64 = 19.0;

fn font(px: f64) -> (&'static str, f64) {
    ("sans-serif", px * SCALE as f64)
}

/// Margin, label areas and caption height of a chart (logical px).
const MARGIN: u32 = 15;
const X_AREA: u32 = 55;
const Y_AREA: u32 = 90;
const CAPTION: u32 = 34;

/// Dash patterns (SVG `stroke-dasharray`, logical px) of the series of a chart, in order.
pub use super::svg::DASHES;

/// Marker shapes of the series of a chart.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Marker {
    /// Filled circle.
    Circle,
    /// Filled triangle, point up.
    Triangle,
    /// Filled square.
    Square,
    /// Filled diamond.
    Diamond,
    /// Open circle.
    CircleOpen,
    /// Filled triangle, point down.
    TriangleDown,
    /// Open square.
    SquareOpen,
    /// Plus sign.
    Plus,
}

const MARKERS: [Marker; 8] = [
    Marker::Circle,
    Marker::Triangle,
    Marker::Square,
    Marker::Diamond,
    Marker::CircleOpen,
    Marker::TriangleDown,
    Marker::SquareOpen,
    Marker::Plus,
];

/// The style of the k-th series of a chart: its dash pattern and marker (distinct for k < 64).
pub fn style_of(k: usize) -> (&'static str, Marker) {
    (dash_of(k), MARKERS[(k + k / DASHES.len()) % MARKERS.len()])
}

/// `dash 9 4, marker triangle` (what `plots.json` records).
pub fn style_name(k: usize) -> String {
    let (d, m) = style_of(k);
    let d = if d.is_empty() { "solid" } else { d };
    format!("dash {d}, marker {m:?}")
}

/// Markers along a line series (at most; `markers` series have one per point).
const MARKERS_PER_SERIES: usize = 8;
/// Marker radius (logical px).
const MARKER_R: i32 = 4;
/// A path whose extent is below this share of the axis span is drawn as "stays in place".
const IN_PLACE: f64 = 5e-3;

/// Width (logical px) of the legend column for these labels (0 when there is none).
fn legend_width(labels: &[String]) -> u32 {
    let longest = labels.iter().map(|s| s.chars().count()).max().unwrap_or(0);
    if longest == 0 {
        0
    } else {
        (longest as u32 * 7 + 60).clamp(190, 360)
    }
}

/// Markers of one kind and radius `r` (drawing units) at `points` of `area`: the chart's plotting
/// area (data coordinates) or the legend column (pixels).
fn draw_markers<DB: DrawingBackend, CT: CoordTranslate>(
    area: &DrawingArea<DB, CT>,
    points: impl IntoIterator<Item = CT::From>,
    kind: Marker,
    r: i32,
    color: RGBColor,
) -> Result<()> {
    let line = ShapeStyle::from(&color).stroke_width(sp(2));
    let fill = ShapeStyle::from(&color).filled();
    let w = (r / 3).max(1);
    for p in points {
        let at = EmptyElement::at(p);
        match kind {
            Marker::Circle => area.draw(&(at + Circle::new((0, 0), r, fill))),
            Marker::CircleOpen => area.draw(&(at + Circle::new((0, 0), r, line))),
            Marker::Square => area.draw(&(at + Rectangle::new([(-r, -r), (r, r)], fill))),
            Marker::SquareOpen => area.draw(&(at + Rectangle::new([(-r, -r), (r, r)], line))),
            Marker::Triangle => {
                area.draw(&(at + Polygon::new(vec![(0, -r), (r, r), (-r, r)], fill)))
            }
            Marker::TriangleDown => {
                area.draw(&(at + Polygon::new(vec![(0, r), (r, -r), (-r, -r)], fill)))
            }
            Marker::Diamond => {
                let corners = vec![(0, -r), (r, 0), (0, r), (-r, 0)];
                area.draw(&(at + Polygon::new(corners, fill)))
            }
            Marker::Plus => area.draw(
                &(at + Rectangle::new([(-r, -w), (r, w)], fill)
                    + Rectangle::new([(-w, -r), (w, r)], fill)),
            ),
        }
        .map_err(plot_err)?;
    }
    Ok(())
}

/// The legend, drawn in its own column right of the chart so it never hides data: entries in
/// drawing order (the last is on top), each with its dash pattern and marker.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    chart: &Chart,
    labels: &[String],
) -> Result<()> {
    let text = |s: &str, y: i32, area: &DrawingArea<DB, plotters::coord::Shift>| {
        area.draw(&Text::new(
            s.to_string(),
            (si(8), y - si(8)),
            font(LEGEND_FONT),
        ))
        .map_err(plot_err)
    };
    let mut y = si(48);
    text("drawn in this order", y, area)?;
    y += si(18);
    text("(last on top):", y, area)?;
    y += si(26);
    for (k, s) in chart.series.iter().enumerate() {
        if s.label.is_empty() {
            continue;
        }
        let style = ShapeStyle::from(&s.color).stroke_width(tagged_width(s.width.max(2), k));
        area.draw(&PathElement::new(vec![(si(8), y), (si(40), y)], style))
            .map_err(plot_err)?;
        draw_markers(area, [(si(24), y)], style_of(k).1, si(MARKER_R), s.color)?;
        area.draw(&Text::new(
            labels[k].clone(),
            (si(46), y - si(8)),
            font(LEGEND_FONT),
        ))
        .map_err(plot_err)?;
        y += si(22);
    }
    if chart.equal_aspect {
        y += si(8);
        let grey = RGBColor(90, 90, 90);
        draw_markers(area, [(si(16), y)], Marker::CircleOpen, si(6), grey)?;
        area.draw(&Text::new(
            "start of each path;".to_string(),
            (si(30), y - si(8)),
            font(LEGEND_FONT),
        ))
        .map_err(plot_err)?;
        y += si(18);
        text("large marker: its end", y, area)?;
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

/// Indices of the markers along a series of `len` points: [`MARKERS_PER_SERIES`] evenly spaced,
/// shifted by the series' rank so that the markers of coincident curves do not cover each other.
fn marker_indices(len: usize, k: usize, count: usize) -> Vec<usize> {
    if len < 2 {
        return (0..len).collect();
    }
    let phase = (k as f64 + 1.0) / (count as f64 + 1.0);
    (0..MARKERS_PER_SERIES)
        .map(|j| {
            let f = (j as f64 + phase) / MARKERS_PER_SERIES as f64;
            ((f * (len - 1) as f64).round() as usize).min(len - 1)
        })
        .collect()
}

/// Whether a path stays within [`IN_PLACE`] of the larger axis span.
fn stays_in_place(s: &Series, span: f64) -> bool {
    let (x, y): (Vec<f64>, Vec<f64>) = s.points.iter().copied().unzip();
    s.points.len() > 1 && analysis::range(&x).max(analysis::range(&y)) < IN_PLACE * span
}

/// Draw `chart` into `root` on the axes `x`, `y` (each a linear `Range<f64>` or its
/// `log_scale()`): the mesh, then the shapes, then the series with their markers.
fn draw_chart<DB, X, Y>(
    root: &DrawingArea<DB, Shift>,
    chart: &Chart,
    (x, y): (X, Y),
    spans: (f64, f64),
    in_place: &[bool],
) -> Result<()>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let mut cc = ChartBuilder::on(root)
        .caption(&chart.title, font(TITLE_FONT))
        .margin(sp(MARGIN))
        .x_label_area_size(sp(X_AREA))
        .y_label_area_size(sp(Y_AREA))
        .build_cartesian_2d(x, y)
        .map_err(plot_err)?;
    draw_mesh(&mut cc, chart, spans)?;
    draw_lines(&mut cc, chart, in_place)
}

/// The axes, their labels and the grid (tick labels: [`log_tick`] on a log axis, else
/// [`tick_in`] of the axis span).
fn draw_mesh<DB, X, Y>(
    cc: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    chart: &Chart,
    (xspan, yspan): (f64, f64),
) -> Result<()>
where
    DB: DrawingBackend,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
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
        .label_style(font(LABEL_FONT))
        .axis_desc_style(font(DESC_FONT))
        .set_all_tick_mark_size(sp(5))
        .axis_style(ShapeStyle::from(&BLACK).stroke_width(sp(1)))
        .light_line_style(ShapeStyle::from(&RGBColor(238, 238, 238)).stroke_width(sp(1)))
        .max_light_lines(4)
        .bold_line_style(ShapeStyle::from(&RGBColor(210, 210, 210)).stroke_width(sp(1)))
        .draw()
        .map_err(plot_err)
}

/// The shapes (outlines), then every series: its line (stroke width tagged with its rank,
/// [`tagged_width`]), its markers ([`marker_indices`], or one per point) and, on a path, the
/// start and end markers and the ring of a path that stays in place.
fn draw_lines<DB, X, Y>(
    cc: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    chart: &Chart,
    in_place: &[bool],
) -> Result<()>
where
    DB: DrawingBackend,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let clamp = |p: &(f64, f64)| -> (f64, f64) {
        (
            if chart.x_log { p.0.max(LOG_FLOOR) } else { p.0 },
            if chart.y_log { p.1.max(LOG_FLOOR) } else { p.1 },
        )
    };
    for s in &chart.shapes {
        let style = ShapeStyle::from(&s.color).stroke_width(sp(s.width));
        cc.draw_series(std::iter::once(PathElement::new(
            s.points.iter().map(clamp).collect::<Vec<_>>(),
            style,
        )))
        .map_err(plot_err)?;
    }
    let count = chart.series.len();
    for (k, s) in chart.series.iter().enumerate() {
        let style = ShapeStyle::from(&s.color).stroke_width(tagged_width(s.width, k));
        let pts: Vec<(f64, f64)> = s.points.iter().map(clamp).collect();
        cc.draw_series(std::iter::once(PathElement::new(pts.clone(), style)))
            .map_err(plot_err)?;
        let marker = style_of(k).1;
        let at: Vec<(f64, f64)> = if s.markers {
            pts.clone()
        } else {
            marker_indices(pts.len(), k, count)
                .into_iter()
                .map(|i| pts[i])
                .collect()
        };
        let area = cc.plotting_area();
        draw_markers(area, at, marker, si(MARKER_R), s.color)?;
        if chart.equal_aspect && !pts.is_empty() {
            let (first, last) = (pts[0], pts[pts.len() - 1]);
            draw_markers(area, [first], Marker::CircleOpen, si(6), s.color)?;
            draw_markers(area, [last], marker, si(6), s.color)?;
            if in_place[k] {
                draw_markers(area, [first], Marker::CircleOpen, si(11), s.color)?;
            }
        }
    }
    Ok(())
}

/// The drawn height: `chart.size.1`, or taller when the legend needs it.
fn height(chart: &Chart) -> u32 {
    let entries = chart.series.iter().filter(|s| !s.label.is_empty()).count() as u32;
    let extra = if chart.equal_aspect { 50 } else { 0 };
    chart.size.1.max(110 + 22 * entries + extra)
}

/// Whether each series of a path chart stays in place ([`stays_in_place`] of the larger span of
/// `all`, the series and shapes), and the legend labels, marked when it does.
fn in_place_labels(chart: &Chart, all: &[&Series]) -> (Vec<bool>, Vec<String>) {
    let all_x: Vec<f64> = all
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.0))
        .collect();
    let all_y: Vec<f64> = all
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .collect();
    let span = analysis::range(&all_x).max(analysis::range(&all_y));
    let in_place: Vec<bool> = chart
        .series
        .iter()
        .map(|s| chart.equal_aspect && stays_in_place(s, span))
        .collect();
    let labels: Vec<String> = chart
        .series
        .iter()
        .zip(&in_place)
        .map(|(s, &still)| {
            if still {
                format!("{} (stays in place)", s.label)
            } else {
                s.label.clone()
            }
        })
        .collect();
    (in_place, labels)
}

/// The ranges `(x0, x1)`, `(y0, y1)`, the shorter widened about its centre so that both axes
/// have the same scale in the plot area: the chart's size minus the legend column `lw`, the
/// margins, the label areas and the caption.
fn equal_scales(
    chart: &Chart,
    lw: u32,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> ((f64, f64), (f64, f64)) {
    let w = chart.size.0 as f64 - lw as f64 - 2.0 * MARGIN as f64 - Y_AREA as f64;
    let h = height(chart) as f64 - 2.0 * MARGIN as f64 - X_AREA as f64 - CAPTION as f64;
    let (dx, dy) = (x1 - x0, y1 - y0);
    if dx / w < dy / h {
        let nx = dy * w / h;
        let c = 0.5 * (x0 + x1);
        ((c - nx / 2.0, c + nx / 2.0), (y0, y1))
    } else {
        let ny = dx * h / w;
        let c = 0.5 * (y0 + y1);
        ((x0, x1), (c - ny / 2.0, c + ny / 2.0))
    }
}

/// Draw `chart` as SVG text (logical size `chart.size`, taller when the legend needs it;
/// coordinates to 0.01 px).
pub fn render(chart: &Chart) -> Result<String> {
    let all: Vec<&Series> = chart.series.iter().chain(&chart.shapes).collect();
    let mut xr = bounds(&all, |p| p.0, chart.x_log);
    let mut yr = bounds(&all, |p| p.1, chart.y_log);
    let (in_place, labels) = in_place_labels(chart, &all);
    let lw = legend_width(&labels);
    if chart.equal_aspect && !chart.x_log && !chart.y_log {
        (xr, yr) = equal_scales(chart, lw, xr, yr);
    }
    let ((x0, x1), (y0, y1)) = (xr, yr);
    let mut svg = String::new();
    {
        let size = (sp(chart.size.0), sp(height(chart)));
        let full = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        full.fill(&WHITE).map_err(plot_err)?;
        let (root, legend) = full.split_horizontally(sp(chart.size.0 - lw));
        if lw > 0 {
            draw_legend(&legend, chart, &labels)?;
        }
        let spans = (x1 - x0, y1 - y0);
        let (xl, yl) = ((x0..x1).log_scale(), (y0..y1).log_scale());
        match (chart.x_log, chart.y_log) {
            (false, false) => draw_chart(&root, chart, (x0..x1, y0..y1), spans, &in_place),
            (false, true) => draw_chart(&root, chart, (x0..x1, yl), spans, &in_place),
            (true, false) => draw_chart(&root, chart, (xl, y0..y1), spans, &in_place),
            (true, true) => draw_chart(&root, chart, (xl, yl), spans, &in_place),
        }?;
        full.present().map_err(plot_err)?;
    }
    Ok(unscale(&svg))
}

/// What one written SVG holds (the report's `plots.json`).
#[derive(Debug, Clone, Serialize)]
pub struct Written {
    /// Path relative to the report directory.
    pub file: String,
    /// The plotted series as CSV (`series,x,y`), beside the SVG.
    pub data: String,
    /// Title.
    pub title: String,
    /// `(label, number of points, style)` of every shape and series, in drawing order; the
    /// style is `outline` for shapes, else [`style_name`] (distinct within a chart).
    pub series: Vec<(String, usize, String)>,
}

/// The series of a chart as CSV: `series,x,y`, one row per plotted point, in drawing order
/// (numbers in Rust's shortest round-trip form; labels quoted).
pub fn series_csv(chart: &Chart) -> String {
    let mut out = String::from("series,x,y\n");
    for s in &chart.series {
        let label = format!("\"{}\"", s.label.replace('"', "\"\""));
        for (x, y) in &s.points {
            out.push_str(&format!("{label},{x},{y}\n"));
        }
    }
    out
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
    /// The SVG text of every file written, by relative path (for the self-contained HTML).
    pub svgs: std::collections::BTreeMap<String, String>,
}

impl PlotSink {
    /// Charts written under `root`.
    pub fn new(root: &Path) -> PlotSink {
        PlotSink {
            root: root.to_path_buf(),
            atomic: true,
            written: Vec::new(),
            svgs: Default::default(),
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

    /// Render `chart` to `root/rel` and its series to `root/rel` with `.csv` (directories
    /// created); returns `rel`.
    pub fn write(&mut self, rel: &str, chart: &Chart) -> Result<String> {
        let svg = render(chart)?;
        let path = self.root.join(rel);
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| Error::Io {
                path: dir.display().to_string(),
                reason: e.to_string(),
            })?;
        }
        let data = data_file(rel);
        self.put(&path, svg.as_bytes())?;
        self.put(&self.root.join(&data), series_csv(chart).as_bytes())?;
        let shapes = chart
            .shapes
            .iter()
            .map(|s| (s.label.clone(), s.points.len(), "outline".to_string()));
        let lines = chart
            .series
            .iter()
            .enumerate()
            .map(|(k, s)| (s.label.clone(), s.points.len(), style_name(k)));
        self.written.push(Written {
            file: rel.to_string(),
            data,
            title: chart.title.clone(),
            series: shapes.chain(lines).collect(),
        });
        self.svgs.insert(rel.to_string(), svg);
        Ok(rel.to_string())
    }

    /// Write one file: atomically, or plainly inside a staging directory.
    fn put(&self, path: &Path, bytes: &[u8]) -> Result<()> {
        if self.atomic {
            return write_atomic(path, bytes);
        }
        std::fs::write(path, bytes).map_err(|e| Error::Io {
            path: path.display().to_string(),
            reason: e.to_string(),
        })
    }
}

/// The CSV beside an SVG: `a/b.svg` → `a/b.csv`.
pub fn data_file(svg: &str) -> String {
    match svg.strip_suffix(".svg") {
        Some(stem) => format!("{stem}.csv"),
        None => format!("{svg}.csv"),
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
