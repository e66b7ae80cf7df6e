//! The panels of a scenario's figure, redrawn from the runs: normal-mode projections Γ, the
//! angular-momentum split, trajectories with configuration snapshots, paths, x(t) and the
//! body/fluid exchange; and the conservation plots (|ΔE|/E₀, |Δh| against time per method).
//!
//! The panels are declared by the scenario ([`Panel`], `panels = [...]`; the table of panels is
//! in [`crate::harness::scenario::panels`]).

use super::chart::{decimate, palette, variant_color, Chart, PlotSink, Series, MAX_POINTS};
use crate::error::Result;
use crate::harness::analysis;
use crate::harness::execute::{variant_label, Results};
use crate::harness::run::RunResult;
use crate::harness::scenario::measures::PathPoint;
use crate::harness::scenario::panels::Panel;
use crate::harness::scenario::Scenario;
use crate::model::{Invariants, LockedMomentum, Observation, Variant};
use plotters::style::RGBColor;

/// A run of a variant (and locked mapping) of the scenario being drawn.
type VariantRun<'a> = (Variant, Option<LockedMomentum>, &'a RunResult);

/// The runs of one scenario under one method and coupled model, per variant and mapping, in the
/// scenario's order (failed runs are left out; the report lists them).
pub fn variant_runs<'a>(
    results: &Results<'a>,
    sc: &Scenario,
    method: &str,
    model: &str,
) -> Vec<VariantRun<'a>> {
    let mut out = Vec::new();
    for &v in &sc.variants {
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

fn outline(points: Vec<(f64, f64)>, color: RGBColor, width: u32) -> Series {
    Series {
        label: String::new(),
        points,
        color,
        width,
        markers: false,
    }
}

/// Configuration outlines at one observation: the ring circle and the cylinders.
fn configuration(r: &RunResult, q: &[f64], color: RGBColor, shapes: &mut Vec<Series>) {
    let ring = &r.spec.scenario.ring;
    let rc = ring.centre(q);
    shapes.push(outline(
        circle(rc, 1.0 / ring.epsilon),
        lighten(color, 0.7),
        1,
    ));
    for (c, a) in ring.centres(q).iter().zip(&ring.radii) {
        shapes.push(outline(circle(*c, *a), color, 2));
    }
}

fn time_series(t: &[f64], y: &[f64]) -> Vec<(f64, f64)> {
    decimate(
        &t.iter().copied().zip(y.iter().copied()).collect::<Vec<_>>(),
        MAX_POINTS,
    )
}

fn with_width(width: u32, s: Series) -> Series {
    Series { width, ..s }
}

/// What a panel is drawn from: the runs, where to write, the subtitle and file prefix.
struct Canvas<'s, 'r> {
    sink: &'s mut PlotSink,
    runs: Vec<VariantRun<'r>>,
    /// `fig05 — far-field, rk45`.
    sub: String,
    /// `fig05/far-field`.
    prefix: String,
    files: Vec<String>,
}

impl<'r> Canvas<'_, 'r> {
    fn write(&mut self, name: &str, ch: &Chart) -> Result<()> {
        let f = self
            .sink
            .write(&format!("{}-{name}.svg", self.prefix), ch)?;
        self.files.push(f);
        Ok(())
    }

    fn coupled(&self) -> Option<&'r RunResult> {
        self.runs
            .iter()
            .find(|x| x.0 == Variant::Coupled)
            .map(|x| x.2)
    }

    fn gamma(&mut self, i: usize) -> Result<()> {
        let mut ch = Chart::new(
            format!("Γ{i}(t) = (VᵀΘ)_{i}  [{}]", self.sub),
            "t (units 1/ω_n)",
            format!("Γ{i} (units a)"),
        );
        for (v, m, r) in &self.runs {
            if let Some(gi) = analysis::gamma(r).get(i - 1) {
                ch.series.push(Series::line(
                    variant_label(*v, *m),
                    time_series(&analysis::times(r), gi),
                    variant_color(*v, *m),
                ));
            }
        }
        self.write(&format!("gamma{i}"), &ch)
    }

    fn angular_momentum(&mut self, window: f64) -> Result<()> {
        let Some(r) = self.coupled() else {
            return Ok(());
        };
        let t = analysis::times(r);
        let (hg, hr) = analysis::angular_momentum_split(r)?;
        let (rt, rv): (Vec<f64>, Vec<f64>) =
            analysis::running_mean(&t, &hr, window).into_iter().unzip();
        let sub = &self.sub;
        let mut ch = Chart::new(
            format!("angular momentum, coupled  [{sub}]"),
            "t (units 1/ω_n)",
            "h_Γ = ∂L/∂(dΓ1/dt) (units ρπa³ω_n)",
        );
        let red = RGBColor(214, 39, 40);
        ch.series.push(Series::line(
            "total h_Γ = (Vᵀp)₁",
            time_series(&t, &hg),
            RGBColor(0, 0, 0),
        ));
        ch.series.push(with_width(
            1,
            Series::line(
                "h_rot = (VᵀMV)₁₁ dΓ1/dt",
                time_series(&t, &hr),
                RGBColor(31, 119, 180),
            ),
        ));
        ch.series.push(Series::line(
            format!("running mean of h_rot, T = {window}"),
            time_series(&rt, &rv),
            red,
        ));
        let mut mean = Chart::new(
            format!("running mean of h_rot over T = {window}  [{sub}]"),
            "t (units 1/ω_n)",
            "mean h_rot (units ρπa³ω_n)",
        );
        mean.series
            .push(Series::line("mean h_rot", time_series(&rt, &rv), red));
        self.write("angular-momentum", &ch)?;
        self.write("running-mean", &mean)
    }

    fn snapshots(&mut self) -> Result<()> {
        for (v, m, r) in self.runs.clone() {
            let label = variant_label(v, m);
            let color = variant_color(v, m);
            let mut ch = Chart::new(
                format!(
                    "{label}: configurations at t = 0 (grey) and t = {}  [{}]",
                    r.spec.t_end, self.sub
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
                (PathPoint::RingCentre, RGBColor(0, 0, 0)),
                (PathPoint::CentreOfMass, color),
            ] {
                let pts = analysis::path(r, p).iter().map(|v| (v[0], v[1])).collect();
                ch.series
                    .push(Series::line(format!("{} path", p.label()), pts, c));
            }
            let slug = label.replace(['(', ')'], "").replace(' ', "-");
            self.write(&format!("snapshots-{slug}"), &ch)?;
        }
        Ok(())
    }

    fn paths(&mut self, p: PathPoint, only: &Option<Vec<Variant>>) -> Result<()> {
        let mut ch = Chart::new(
            format!("path of the {}  [{}]", p.label(), self.sub),
            "x (units a)",
            "y (units a)",
        );
        ch.equal_aspect = true;
        ch.size = (900, 640);
        for (v, m, r) in self
            .runs
            .iter()
            .filter(|x| only.as_ref().is_none_or(|o| o.contains(&x.0)))
        {
            let pts = analysis::path(r, p).iter().map(|q| (q[0], q[1])).collect();
            ch.series.push(Series::line(
                variant_label(*v, *m),
                pts,
                variant_color(*v, *m),
            ));
        }
        self.write(&format!("path-{}", p.slug()), &ch)?;
        self.difference(p, only, true)
    }

    /// Coupled minus each other drawn run against time, where the curves may coincide at plot
    /// resolution: the distance `|X_coupled − X_other|` of a path point (`norm`), else `Δx`.
    fn difference(&mut self, p: PathPoint, only: &Option<Vec<Variant>>, norm: bool) -> Result<()> {
        let Some(c) = self.coupled() else {
            return Ok(());
        };
        let (pc, t) = (analysis::path(c, p), analysis::times(c));
        let (sym, slug) = if norm {
            ("|X_coupled − X_other|", "path")
        } else {
            ("x_coupled − x_other", "x")
        };
        let mut ch = Chart::new(
            format!(
                "{} of the {}: coupled − other  [{}]",
                if norm { "distance" } else { "x difference" },
                p.label(),
                self.sub
            ),
            "t (units 1/ω_n)",
            format!("{sym} (units a)"),
        );
        let others = self
            .runs
            .iter()
            .filter(|x| x.0 != Variant::Coupled && only.as_ref().is_none_or(|o| o.contains(&x.0)));
        for (v, m, r) in others {
            let pv = analysis::path(r, p);
            if pv.len() != pc.len() {
                continue;
            }
            let d: Vec<f64> = pc
                .iter()
                .zip(&pv)
                .map(|(a, b)| {
                    if norm {
                        (a[0] - b[0]).hypot(a[1] - b[1])
                    } else {
                        a[0] - b[0]
                    }
                })
                .collect();
            ch.series.push(Series::line(
                format!("coupled − {}", variant_label(*v, *m)),
                time_series(&t, &d),
                variant_color(*v, *m),
            ));
        }
        if ch.series.is_empty() {
            return Ok(());
        }
        // Distances spanning decades (a ring that coasts beside one that stays in place): log y,
        // without the t = 0 sample where every distance is 0.
        let peaks: Vec<f64> = ch
            .series
            .iter()
            .map(|s| s.points.iter().fold(0.0, |m: f64, q| m.max(q.1.abs())))
            .collect();
        let (lo, hi) = peaks
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(l, h), &v| (l.min(v), h.max(v)));
        if norm && lo > 0.0 && hi / lo > 50.0 {
            ch.y_log = true;
            for s in &mut ch.series {
                s.points.retain(|q| q.0 > 0.0);
            }
        }
        self.write(&format!("{slug}-{}-difference", p.slug()), &ch)
    }

    fn x_vs_t(&mut self, p: PathPoint) -> Result<()> {
        let mut ch = Chart::new(
            format!("x of the {} against time  [{}]", p.label(), self.sub),
            "t (units 1/ω_n)",
            "x (units a)",
        );
        for (v, m, r) in &self.runs {
            let x: Vec<f64> = analysis::path(r, p).iter().map(|q| q[0]).collect();
            ch.series.push(Series::line(
                variant_label(*v, *m),
                time_series(&analysis::times(r), &x),
                variant_color(*v, *m),
            ));
        }
        self.write(&format!("x-{}", p.slug()), &ch)?;
        self.difference(p, &None, false)
    }

    fn exchange(&mut self) -> Result<()> {
        let Some(c) = self.coupled() else {
            return Ok(());
        };
        let d = self
            .runs
            .iter()
            .find(|x| x.0 == Variant::Decoupled)
            .map(|x| x.2);
        type Get = fn(&Invariants) -> Option<f64>;
        let qs: [(&str, &str, &str, Get); 4] = [
            ("E", "energy", "E (units ρπa²ω_n²a²)", |i| {
                Some(i.energy)
            }),
            ("h", "angular momentum", "h (units ρπa⁴ω_n)", |i| {
                Some(i.h)
            }),
            ("px", "horizontal momentum", "p_x (units ρπa³ω_n)", |i| i.px),
            ("py", "vertical momentum", "p_y (units ρπa³ω_n)", |i| {
                i.py
            }),
        ];
        for (slug, what, unit, get) in qs {
            // One quantity (total or body part) of every sample of a run.
            let series = |r: &RunResult, part: fn(&Observation) -> &Invariants| -> Vec<f64> {
                r.output
                    .samples
                    .iter()
                    .filter_map(|s| get(part(&s.obs)))
                    .collect()
            };
            let t = analysis::times(c);
            let tot = series(c, |o| &o.total);
            if tot.len() != t.len() {
                continue;
            }
            let mut ch = Chart::new(
                format!("{what}: total and body only  [{}]", self.sub),
                "t (units 1/ω_n)",
                unit,
            );
            let body = series(c, |o| &o.body);
            ch.series.push(with_width(
                3,
                Series::line(
                    "coupled, fluid + bodies",
                    time_series(&t, &tot),
                    RGBColor(0, 0, 0),
                ),
            ));
            ch.series.push(with_width(
                1,
                Series::line(
                    "coupled, bodies only",
                    time_series(&t, &body),
                    RGBColor(31, 119, 180),
                ),
            ));
            if let Some(d) = d {
                let bd = series(d, |o| &o.body);
                ch.series.push(with_width(
                    1,
                    Series::line(
                        "decoupled, bodies only",
                        time_series(&analysis::times(d), &bd),
                        RGBColor(255, 127, 14),
                    ),
                ));
            }
            self.write(&format!("exchange-{slug}"), &ch)?;
        }
        Ok(())
    }
}

/// Draw the panels of `sc` for one coupled model with `method`; returns the files written.
pub fn figure_panels(
    sink: &mut PlotSink,
    results: &Results,
    sc: &Scenario,
    method: &str,
    model: &str,
) -> Result<Vec<String>> {
    let runs = variant_runs(results, sc, method, model);
    if runs.is_empty() {
        return Ok(Vec::new());
    }
    let mut cv = Canvas {
        sink,
        runs,
        sub: format!("{} — {model}, {method}", sc.name),
        prefix: format!("{}/{model}", sc.name),
        files: Vec::new(),
    };
    for panel in &sc.panels {
        match panel {
            Panel::Gamma(i) => cv.gamma(*i)?,
            Panel::AngularMomentum(w) => cv.angular_momentum(*w)?,
            Panel::Snapshots => cv.snapshots()?,
            Panel::Paths(p, only) => cv.paths(*p, only)?,
            Panel::XvsT(p) => cv.x_vs_t(*p)?,
            Panel::Exchange => cv.exchange()?,
        }
    }
    Ok(cv.files)
}

/// `|E − E₀|/|E₀|` or `|h − h₀|` at every sample after the first.
fn deviations(r: &RunResult, energy: bool) -> Vec<(f64, f64)> {
    let i0 = &r.output.initial.total;
    r.output
        .samples
        .iter()
        .skip(1)
        .map(|s| {
            let v = if energy {
                (s.obs.total.energy - i0.energy).abs() / i0.energy.abs().max(1e-300)
            } else {
                (s.obs.total.h - i0.h).abs()
            };
            (s.t, v)
        })
        .collect()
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
            "|Δh| (units ρπa⁴ω_n)",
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
            let pts = decimate(&deviations(r, slug == "energy"), MAX_POINTS);
            ch.series
                .push(with_width(1, Series::line(m.clone(), pts, palette(k))));
        }
        if ch.series.is_empty() {
            continue;
        }
        files.push(sink.write(&format!("conservation/{}-{model}-{slug}.svg", sc.name), &ch)?);
    }
    Ok(files)
}
