//! The SVG of each measure of a sweep: over one axis a line (the report's chart renderer,
//! [`crate::harness::plots::render`]), over two axes a heat map (one cell per point, a colour
//! bar; a log colour scale when the values are positive and span more than three decades).
//! Failed points are gaps in a line and grey crossed cells in a heat map. Axes with a single
//! value are ignored; with more than two varying axes no SVG is drawn.

use super::super::files::write_atomic;
use super::super::plots::{self, Chart, PlotSink, Series};
use super::{AxisInfo, Description, Measure, Row};
use crate::error::{Error, Result};
use plotters::prelude::*;
use std::path::Path;

/// Colour of `s` in [0, 1]: plotters' viridis (eight stops of matplotlib's map, linearly
/// interpolated in double precision); black for NaN.
fn colour(s: f64) -> RGBColor {
    if s.is_nan() {
        return RGBColor(0, 0, 0);
    }
    ColorMap::<RGBColor, f64>::get_color(&ViridisRGB, s.clamp(0.0, 1.0))
}

fn plot_err(e: impl std::fmt::Display) -> Error {
    Error::Io {
        path: "svg".into(),
        reason: format!("drawing failed: {e}"),
    }
}

/// Position and tick label of value `k` of an axis: the number when the axis is numeric.
fn position(a: &AxisInfo, k: usize) -> f64 {
    a.numeric.as_ref().map_or(k as f64, |v| v[k])
}

fn axis_label(a: &AxisInfo) -> String {
    match a.numeric {
        Some(_) => a.key.clone(),
        None => format!("{} (value number)", a.key),
    }
}

/// Write `MEASURE.svg` for every measure; returns the file names.
pub fn write_all(dir: &Path, d: &Description, rows: &[Row]) -> Result<Vec<String>> {
    let varying: Vec<usize> = (0..d.axes.len())
        .filter(|&k| d.axes[k].cells.len() > 1)
        .collect();
    let lens: Vec<usize> = d.axes.iter().map(|a| a.cells.len()).collect();
    let mut out = Vec::new();
    for (m, &measure) in d.measures.iter().enumerate() {
        let file = format!("{}.svg", measure.name());
        let value = |r: &Row| r.measures[m];
        let coords = |r: &Row| super::axes::coordinates(&lens, r.point);
        let title = format!("{}: {}", d.title, measure.label());
        match varying[..] {
            [a] => {
                let chart = line(&title, &d.axes[a], measure, rows, |r| {
                    (coords(r)[a], value(r))
                });
                PlotSink::new(dir).write(&file, &chart)?;
            }
            [a, b] => {
                let cells: Vec<(usize, usize, Option<f64>)> = rows
                    .iter()
                    .map(|r| (coords(r)[a], coords(r)[b], value(r)))
                    .collect();
                let svg = heat_map(&title, (&d.axes[a], &d.axes[b]), measure, &cells)?;
                write_atomic(&dir.join(&file), svg.as_bytes())?;
            }
            _ => continue,
        }
        out.push(file);
    }
    Ok(out)
}

/// A line over one axis, broken at failed points.
fn line(
    title: &str,
    axis: &AxisInfo,
    measure: Measure,
    rows: &[Row],
    pick: impl Fn(&Row) -> (usize, Option<f64>),
) -> Chart {
    let mut chart = Chart::new(title, axis_label(axis), measure.label());
    let mut run: Vec<(f64, f64)> = Vec::new();
    let flush = |run: &mut Vec<(f64, f64)>, chart: &mut Chart| {
        if !run.is_empty() {
            let mut s = Series::line("", std::mem::take(run), plots::palette(0));
            s.markers = true;
            chart.series.push(s);
        }
    };
    for r in rows {
        match pick(r) {
            (k, Some(v)) => run.push((position(axis, k), v)),
            (_, None) => flush(&mut run, &mut chart),
        }
    }
    flush(&mut run, &mut chart);
    chart
}

/// The colour scale of the finite values `v`: `(lo, hi, log)`.
fn scale(v: &[f64]) -> (f64, f64, bool) {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !lo.is_finite() {
        return (0.0, 1.0, false);
    }
    let log = lo > 0.0 && hi / lo > 1e3;
    if log {
        (lo.log10(), hi.log10(), true)
    } else {
        (lo, hi, false)
    }
}

fn tick_label(a: &AxisInfo, v: f64) -> String {
    let k = v.round();
    if (v - k).abs() > 1e-6 || k < 0.0 || k as usize >= a.cells.len() {
        return String::new();
    }
    match &a.numeric {
        Some(x) => plots::chart::tick(x[k as usize]),
        None => format!("{}", k as usize + 1),
    }
}

/// A heat map: cell `(i, j)` of `cells` at value `i` of axis x, value `j` of axis y.
fn heat_map(
    title: &str,
    (ax, ay): (&AxisInfo, &AxisInfo),
    measure: Measure,
    cells: &[(usize, usize, Option<f64>)],
) -> Result<String> {
    let vals: Vec<f64> = cells.iter().filter_map(|c| c.2).collect();
    let (lo, hi, log) = scale(&vals);
    let unit = |v: f64| {
        let v = if log { v.log10() } else { v };
        if hi > lo {
            (v - lo) / (hi - lo)
        } else {
            0.5
        }
    };
    let (nx, ny) = (ax.cells.len() as f64, ay.cells.len() as f64);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 560)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let (main, bar) = root.split_horizontally(720);
        let mut cc = ChartBuilder::on(&main)
            .caption(title, ("sans-serif", 20))
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(-0.5..nx - 0.5, -0.5..ny - 0.5)
            .map_err(plot_err)?;
        let xf = |v: &f64| tick_label(ax, *v);
        let yf = |v: &f64| tick_label(ay, *v);
        cc.configure_mesh()
            .disable_mesh()
            .x_desc(axis_label(ax))
            .y_desc(axis_label(ay))
            .x_labels(ax.cells.len().clamp(2, 12) * 2)
            .y_labels(ay.cells.len().clamp(2, 12) * 2)
            .x_label_formatter(&xf)
            .y_label_formatter(&yf)
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 15))
            .draw()
            .map_err(plot_err)?;
        let rect = |i: usize, j: usize| {
            let (x, y) = (i as f64, j as f64);
            [(x - 0.5, y - 0.5), (x + 0.5, y + 0.5)]
        };
        for &(i, j, v) in cells {
            let fill = v.map_or(RGBColor(220, 220, 220), |v| colour(unit(v)));
            cc.draw_series(std::iter::once(Rectangle::new(rect(i, j), fill.filled())))
                .map_err(plot_err)?;
            if v.is_none() {
                let [a, b] = rect(i, j);
                let grey = ShapeStyle::from(&RGBColor(150, 150, 150)).stroke_width(1);
                for p in [vec![a, b], vec![(a.0, b.1), (b.0, a.1)]] {
                    cc.draw_series(std::iter::once(PathElement::new(p, grey)))
                        .map_err(plot_err)?;
                }
            }
        }
        colour_bar(&bar, measure, (lo, hi, log))?;
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

/// The colour bar with its end and middle values.
fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    measure: Measure,
    (lo, hi, log): (f64, f64, bool),
) -> Result<()> {
    let (top, bottom, steps) = (60i32, 470i32, 64);
    let h = (bottom - top) as f64 / steps as f64;
    for s in 0..steps {
        let y0 = bottom - ((s + 1) as f64 * h).round() as i32;
        let y1 = bottom - (s as f64 * h).round() as i32;
        let c = colour((s as f64 + 0.5) / steps as f64);
        area.draw(&Rectangle::new([(10, y0), (34, y1)], c.filled()))
            .map_err(plot_err)?;
    }
    let value = |u: f64| {
        let v = lo + u * (hi - lo);
        plots::chart::tick(if log { 10f64.powf(v) } else { v })
    };
    for (u, y) in [(1.0, top), (0.5, (top + bottom) / 2), (0.0, bottom)] {
        area.draw(&Text::new(value(u), (40, y - 7), ("sans-serif", 13)))
            .map_err(plot_err)?;
    }
    area.draw(&Text::new(measure.name(), (4, 22), ("sans-serif", 12)))
        .map_err(plot_err)?;
    if log {
        area.draw(&Text::new("(log scale)", (4, 38), ("sans-serif", 12)))
            .map_err(plot_err)?;
    }
    Ok(())
}
