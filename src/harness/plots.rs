//! SVG charts of the report, drawn off-screen with plotters' SVG backend (text is emitted as SVG
//! `<text>`; no font files are read). Every series is one `<polyline>` (plus a two-point legend
//! sample), so a test can count the plotted points; [`PlotSink`] records what each file holds.
//!
//! - [`render`]: one chart (linear or log axes, optional equal aspect for paths in the plane);
//! - [`figure_panels`]: the paper's panels of one figure redrawn from the runs (normal-mode
//!   projections Γ, angular-momentum split, trajectories with configuration snapshots, x(t),
//!   body/fluid exchange), one set per coupled added-mass model;
//! - [`conservation_panels`]: |ΔE|/E₀ and |Δh| against time per method on log axes.
//!
//! Long time series are reduced to at most [`MAX_POINTS`] points by keeping the minimum and the
//! maximum of each bucket ([`decimate`]), which keeps the envelope of fast oscillations.

use super::analysis::{self, Point};
use super::run::{write_atomic, RunResult};
use super::scenario::Scenario;
use super::sweep::{variant_label, Results};
use crate::error::{Error, Result};
use crate::model::{Invariants, LockedMomentum, Observation, RingKind, Variant};
use plotters::coord::combinators::IntoLogRange;
use plotters::prelude::*;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Largest number of points of a plotted time series (two per bucket of [`decimate`]).
pub const MAX_POINTS: usize = 1600;

/// One line of a chart.
#[derive(Debug, Clone)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub color: RGBColor,
    pub width: u32,
    /// Draw a marker at every point (work–precision curves).
    pub markers: bool,
}

impl Series {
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
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// Closed outlines drawn without legend entries (cylinders, the ring), in data coordinates.
    pub shapes: Vec<Series>,
    pub x_log: bool,
    pub y_log: bool,
    /// Same scale on both axes (paths in the plane).
    pub equal_aspect: bool,
    pub size: (u32, u32),
}

impl Chart {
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
    pub title: String,
    /// `(label, number of points)` of every series and shape, in drawing order.
    pub series: Vec<(String, usize)>,
}

/// Writes charts under a report directory and remembers what it wrote.
#[derive(Debug)]
pub struct PlotSink {
    root: PathBuf,
    pub written: Vec<Written>,
}

impl PlotSink {
    pub fn new(root: &Path) -> PlotSink {
        PlotSink {
            root: root.to_path_buf(),
            written: Vec::new(),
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
        write_atomic(&path, svg.as_bytes())?;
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

/// A panel of a paper figure.
#[derive(Debug, Clone, PartialEq)]
pub enum Panel {
    /// `Γ_i(t)` for the listed modes (1-based), variants overlaid (figs. 2, 4, 10b).
    Gamma(Vec<usize>),
    /// Fig. 3: `h_Γ`, `h_rot` and its running mean; and the running mean alone.
    AngularMomentum,
    /// One chart per variant: ring-centre and centre-of-mass paths with the configuration
    /// (cylinders and ring) at t = 0 and t_end (figs. 5, 7, 10a).
    Snapshots,
    /// Paths of `Point` in the plane for the listed variants (figs. 9, 11, 12).
    Paths(Point, Vec<Variant>),
    /// `x(t)` of `Point` (fig. 6).
    XvsT(Point),
    /// Fig. 8: E, h, p_x, p_y: total and body-only (coupled), body-only (decoupled).
    Exchange,
}

/// The panels drawn for a scenario (the paper's, by name; otherwise by ring kind).
pub fn panels_for(sc: &Scenario) -> Vec<Panel> {
    use Variant::*;
    match sc.name.as_str() {
        "fig02" => vec![Panel::Gamma(vec![1, 2, 3])],
        "fig03" => vec![Panel::AngularMomentum],
        "fig04a" | "fig04b" => vec![Panel::Gamma(vec![1])],
        "fig05" | "fig07" => vec![
            Panel::Snapshots,
            Panel::Paths(Point::CentreOfMass, vec![Coupled, Decoupled, Locked]),
        ],
        "fig06" => vec![
            Panel::XvsT(Point::CentreOfMass),
            Panel::XvsT(Point::RingCentre),
        ],
        "fig08" => vec![Panel::Exchange],
        "fig09" => vec![
            Panel::Paths(Point::CentreOfMass, vec![Coupled, Locked]),
            Panel::Paths(Point::RingCentre, vec![Coupled, Decoupled]),
        ],
        "fig10" => vec![
            Panel::Snapshots,
            Panel::Paths(Point::CentreOfMass, vec![Coupled, Locked]),
            Panel::Gamma(vec![1]),
        ],
        "fig11" | "fig12" => vec![
            Panel::Paths(Point::CentreOfMass, vec![Coupled, Locked]),
            Panel::Paths(Point::RingCentre, vec![Coupled, Locked]),
        ],
        _ => match sc.ring.kind {
            RingKind::Fixed => vec![Panel::Gamma((1..=sc.ring.n).collect())],
            RingKind::Free => vec![
                Panel::Snapshots,
                Panel::Paths(Point::CentreOfMass, sc.variants.clone()),
            ],
        },
    }
}

/// The runs of one scenario under one method and coupled model, per variant and mapping, in the
/// scenario's order (failed runs are left out; the report lists them).
pub fn variant_runs<'a>(
    results: &Results<'a>,
    sc: &Scenario,
    method: &str,
    model: &str,
    only: Option<&[Variant]>,
) -> Vec<(Variant, Option<LockedMomentum>, &'a RunResult)> {
    let mut out = Vec::new();
    for &v in &sc.variants {
        if only.is_some_and(|o| !o.contains(&v)) {
            continue;
        }
        let maps: Vec<Option<LockedMomentum>> = if v == Variant::Locked {
            sc.locked_momentum.iter().map(|m| Some(*m)).collect()
        } else {
            vec![None]
        };
        for m in maps {
            if let Some(o) = results.get(&sc.name, method, model, v, m.unwrap_or_default()) {
                if let Ok(r) = &o.result {
                    out.push((v, m, r.as_ref()));
                }
            }
        }
    }
    out
}

fn circle(c: [f64; 2], r: f64) -> Vec<(f64, f64)> {
    (0..=72)
        .map(|k| {
            let a = 2.0 * std::f64::consts::PI * k as f64 / 72.0;
            (c[0] + r * a.cos(), c[1] + r * a.sin())
        })
        .collect()
}

fn lighten(c: RGBColor, f: f64) -> RGBColor {
    let l = |x: u8| (x as f64 + (255.0 - x as f64) * f).round() as u8;
    RGBColor(l(c.0), l(c.1), l(c.2))
}

/// Configuration outlines at one observation: the ring circle and the cylinders.
fn configuration(r: &RunResult, q: &[f64], color: RGBColor, shapes: &mut Vec<Series>) {
    let ring = &r.spec.scenario.ring;
    let centres = ring.centres(q);
    let rc = ring.centre(q);
    shapes.push(Series {
        label: String::new(),
        points: circle(rc, 1.0 / ring.epsilon),
        color: lighten(color, 0.7),
        width: 1,
        markers: false,
    });
    for (c, a) in centres.iter().zip(&ring.radii) {
        shapes.push(Series {
            label: String::new(),
            points: circle(*c, *a),
            color,
            width: 2,
            markers: false,
        });
    }
}

fn time_series(t: &[f64], y: &[f64]) -> Vec<(f64, f64)> {
    decimate(
        &t.iter().copied().zip(y.iter().copied()).collect::<Vec<_>>(),
        MAX_POINTS,
    )
}

fn subtitle(sc: &Scenario, model: &str, method: &str) -> String {
    format!("{} — {model}, {method}", sc.name)
}

/// Draw the panels of `sc` for one coupled model with `method`; returns the files written.
pub fn figure_panels(
    sink: &mut PlotSink,
    results: &Results,
    sc: &Scenario,
    method: &str,
    model: &str,
) -> Result<Vec<String>> {
    let mut files = Vec::new();
    let dir = &sc.name;
    let runs = variant_runs(results, sc, method, model, None);
    if runs.is_empty() {
        return Ok(files);
    }
    let sub = subtitle(sc, model, method);
    for panel in panels_for(sc) {
        match panel {
            Panel::Gamma(modes) => {
                for i in modes {
                    let mut ch = Chart::new(
                        format!("Γ{i}(t) = (VᵀΘ)_{i}  [{sub}]"),
                        "t (units 1/ω_n)",
                        format!("Γ{i} (units a)"),
                    );
                    for (v, m, r) in &runs {
                        let g = analysis::gamma(r);
                        if let Some(gi) = g.get(i - 1) {
                            ch.series.push(Series::line(
                                variant_label(*v, *m),
                                time_series(&analysis::times(r), gi),
                                variant_color(*v, *m),
                            ));
                        }
                    }
                    files.push(sink.write(&format!("{dir}/{model}-gamma{i}.svg"), &ch)?);
                }
            }
            Panel::AngularMomentum => {
                let Some((_, _, r)) = runs.iter().find(|x| x.0 == Variant::Coupled) else {
                    continue;
                };
                let t = analysis::times(r);
                let (hg, hr) = analysis::angular_momentum_split(r)?;
                let rm = analysis::running_mean(&t, &hr, super::claims::FIG3_WINDOW);
                let mut ch = Chart::new(
                    format!("angular momentum, coupled  [{sub}]"),
                    "t (units 1/ω_n)",
                    "∂L/∂Γ̇1 (units ρπa³ω_n)",
                );
                ch.series.push(Series::line(
                    "total h_Γ = (Vᵀp)₁",
                    time_series(&t, &hg),
                    RGBColor(0, 0, 0),
                ));
                ch.series.push(Series {
                    width: 1,
                    ..Series::line(
                        "h_rot = (VᵀMV)₁₁ Γ̇1",
                        time_series(&t, &hr),
                        RGBColor(31, 119, 180),
                    )
                });
                let (rt, rv): (Vec<f64>, Vec<f64>) = rm.iter().copied().unzip();
                ch.series.push(Series::line(
                    format!("running mean of h_rot, T = {}", super::claims::FIG3_WINDOW),
                    time_series(&rt, &rv),
                    RGBColor(214, 39, 40),
                ));
                files.push(sink.write(&format!("{dir}/{model}-angular-momentum.svg"), &ch)?);
                let mut ch = Chart::new(
                    format!(
                        "running mean of h_rot over T = {}  [{sub}]",
                        super::claims::FIG3_WINDOW
                    ),
                    "t (units 1/ω_n)",
                    "h̄_rot (units ρπa³ω_n)",
                );
                ch.series.push(Series::line(
                    "h̄_rot",
                    time_series(&rt, &rv),
                    RGBColor(214, 39, 40),
                ));
                files.push(sink.write(&format!("{dir}/{model}-running-mean.svg"), &ch)?);
            }
            Panel::Snapshots => {
                for (v, m, r) in &runs {
                    let label = variant_label(*v, *m);
                    let color = variant_color(*v, *m);
                    let mut ch = Chart::new(
                        format!(
                            "{label}: configurations at t = 0 (grey) and t = {}  [{sub}]",
                            r.spec.t_end
                        ),
                        "x (units a)",
                        "y (units a)",
                    );
                    ch.equal_aspect = true;
                    ch.size = (900, 640);
                    configuration(
                        r,
                        &r.output.initial.q,
                        RGBColor(150, 150, 150),
                        &mut ch.shapes,
                    );
                    configuration(r, &r.output.last.q, color, &mut ch.shapes);
                    for (p, c) in [
                        (Point::RingCentre, RGBColor(0, 0, 0)),
                        (Point::CentreOfMass, color),
                    ] {
                        let pts: Vec<(f64, f64)> =
                            analysis::path(r, p).iter().map(|v| (v[0], v[1])).collect();
                        ch.series
                            .push(Series::line(format!("{} path", p.label()), pts, c));
                    }
                    let slug = label.replace(['(', ')'], "").replace(' ', "-");
                    files.push(sink.write(&format!("{dir}/{model}-snapshots-{slug}.svg"), &ch)?);
                }
            }
            Panel::Paths(p, vars) => {
                let mut ch = Chart::new(
                    format!("path of the {}  [{sub}]", p.label()),
                    "x (units a)",
                    "y (units a)",
                );
                ch.equal_aspect = true;
                ch.size = (900, 640);
                for (v, m, r) in runs.iter().filter(|x| vars.contains(&x.0)) {
                    let pts: Vec<(f64, f64)> =
                        analysis::path(r, p).iter().map(|q| (q[0], q[1])).collect();
                    ch.series.push(Series::line(
                        variant_label(*v, *m),
                        pts,
                        variant_color(*v, *m),
                    ));
                }
                files.push(sink.write(&format!("{dir}/{model}-path-{}.svg", p.slug()), &ch)?);
            }
            Panel::XvsT(p) => {
                let mut ch = Chart::new(
                    format!("x of the {} against time  [{sub}]", p.label()),
                    "t (units 1/ω_n)",
                    "x (units a)",
                );
                for (v, m, r) in &runs {
                    let x: Vec<f64> = analysis::path(r, p).iter().map(|q| q[0]).collect();
                    ch.series.push(Series::line(
                        variant_label(*v, *m),
                        time_series(&analysis::times(r), &x),
                        variant_color(*v, *m),
                    ));
                }
                files.push(sink.write(&format!("{dir}/{model}-x-{}.svg", p.slug()), &ch)?);
            }
            Panel::Exchange => {
                let c = runs.iter().find(|x| x.0 == Variant::Coupled).map(|x| x.2);
                let d = runs.iter().find(|x| x.0 == Variant::Decoupled).map(|x| x.2);
                let Some(c) = c else { continue };
                type Get = fn(&crate::model::Invariants) -> Option<f64>;
                let qs: [(&str, &str, &str, Get); 4] = [
                    ("E", "energy", "E (units ρπa²ω_n²a²)", |i| {
                        Some(i.energy)
                    }),
                    ("h", "angular momentum", "h (units ρπa³ω_n)", |i| {
                        Some(i.h)
                    }),
                    ("px", "horizontal momentum", "p_x (units ρπa³ω_n)", |i| i.px),
                    ("py", "vertical momentum", "p_y (units ρπa³ω_n)", |i| {
                        i.py
                    }),
                ];
                for (slug, what, unit, get) in qs {
                    let mut ch = Chart::new(
                        format!("{what}: total and body only  [{sub}]"),
                        "t (units 1/ω_n)",
                        unit,
                    );
                    // One quantity (total or body part) of every sample of a run.
                    let series = |r: &RunResult, part: fn(&Observation) -> &Invariants| {
                        r.output
                            .samples
                            .iter()
                            .filter_map(|s| get(part(&s.obs)))
                            .collect::<Vec<f64>>()
                    };
                    let t = analysis::times(c);
                    let tot = series(c, |o| &o.total);
                    if tot.len() != t.len() {
                        continue;
                    }
                    let body = series(c, |o| &o.body);
                    ch.series.push(Series {
                        width: 3,
                        ..Series::line(
                            "coupled, fluid + bodies",
                            time_series(&t, &tot),
                            RGBColor(0, 0, 0),
                        )
                    });
                    ch.series.push(Series {
                        width: 1,
                        ..Series::line(
                            "coupled, bodies only",
                            time_series(&t, &body),
                            RGBColor(31, 119, 180),
                        )
                    });
                    if let Some(d) = d {
                        let td = analysis::times(d);
                        let bd = series(d, |o| &o.body);
                        ch.series.push(Series {
                            width: 1,
                            ..Series::line(
                                "decoupled, bodies only",
                                time_series(&td, &bd),
                                RGBColor(255, 127, 14),
                            )
                        });
                    }
                    files.push(sink.write(&format!("{dir}/{model}-exchange-{slug}.svg"), &ch)?);
                }
            }
        }
    }
    Ok(files)
}

/// `|ΔE|/E₀` and `|Δh|` against time (log axes), one series per method, for the coupled run of
/// `sc` under `model`; returns the files written.
pub fn conservation_panels(
    sink: &mut PlotSink,
    results: &Results,
    sc: &Scenario,
    methods: &[String],
    model: &str,
) -> Result<Vec<String>> {
    let mut files = Vec::new();
    for (slug, title, ylabel) in [
        ("energy", "relative energy error |E − E₀|/|E₀|", "|ΔE|/E₀"),
        (
            "h",
            "angular momentum error |h − h₀|",
            "|Δh| (units ρπa³ω_n)",
        ),
    ] {
        let mut ch = Chart::new(
            format!("{title}, coupled  [{} — {model}]", sc.name),
            "t (units 1/ω_n)",
            ylabel,
        );
        ch.x_log = true;
        ch.y_log = true;
        for (k, m) in methods.iter().enumerate() {
            let Some(o) = results.get(&sc.name, m, model, Variant::Coupled, LockedMomentum::Total)
            else {
                continue;
            };
            let Ok(r) = &o.result else { continue };
            let i0 = &r.output.initial.total;
            let pts: Vec<(f64, f64)> = r
                .output
                .samples
                .iter()
                .skip(1)
                .map(|s| {
                    let v = if slug == "energy" {
                        (s.obs.total.energy - i0.energy).abs() / i0.energy.abs().max(1e-300)
                    } else {
                        (s.obs.total.h - i0.h).abs()
                    };
                    (s.t, v)
                })
                .collect();
            ch.series.push(Series {
                width: 1,
                ..Series::line(m.clone(), decimate(&pts, MAX_POINTS), palette(k))
            });
        }
        if ch.series.is_empty() {
            continue;
        }
        files.push(sink.write(&format!("conservation/{}-{model}-{slug}.svg", sc.name), &ch)?);
    }
    Ok(files)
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
