//! Long runs: window means of the net rotation Γ1 beyond the paper's window, and the rate of
//! exponential growth of their drift,
//!
//! ```text
//! ⟨Γ1⟩_k = (1/W) ∫_{kW}^{(k+1)W} Γ1 dt = b + c e^{λ t_k} + (small oscillating rest)
//! D_k = |⟨Γ1⟩_{k+L} − ⟨Γ1⟩_k| = |c| (e^{λ L W} − 1) e^{λ t_k}          (L = 10 windows)
//! ```
//!
//! `λ` is the least-squares slope of `ln D_k` against `t_k`: lagged differences remove the
//! unknown baseline `b` exactly (a fit of `ln|⟨Γ1⟩_k − ⟨Γ1⟩_0|` is biased upwards while
//! `e^{λ t_0}` is not negligible). The fit uses the windows with `D_k` above ten times its
//! first five values and before `D_k` first reaches a fifth of its maximum (the linear regime
//! of an instability). A Floquet growth rate ([`super::floquet`]) predicts the same λ when the
//! run starts near an unstable periodic orbit. Window means are computed from the run's output
//! samples (trapezoidal rule).

use crate::added_mass::Model;
use crate::error::Result;
use crate::harness::analysis;
use crate::harness::files::write_atomic;
use crate::harness::plots::{palette, render, Chart, Series};
use crate::harness::run::{execute, RunSpec};
use crate::harness::Scenario;
use crate::integrators::MethodConfig;
use crate::model::Variant;
use serde::Serialize;
use std::path::Path;

/// Settings of [`study`].
#[derive(Debug, Clone, PartialEq)]
pub struct LongTimeOptions {
    /// End of the long run (scenario `[run] long_t_end`, else 30000).
    pub t_end: f64,
    /// Window length of the means (default 50, about ten periods of mode 2).
    pub window: f64,
    /// Output samples per unit time (default 2).
    pub samples_per_unit: f64,
}

/// Fitted exponential growth.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GrowthFit {
    /// λ (units ω_n).
    pub rate: f64,
    /// Coefficient of determination of the log-linear fit.
    pub r_squared: f64,
    /// Time range of the fit (window centres).
    pub t_from: f64,
    /// End of the fitted range.
    pub t_to: f64,
    /// Windows in the fit.
    pub windows: usize,
}

/// One long run's window means.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LongTimeSeries {
    /// Method file name.
    pub method: String,
    /// Added-mass model name.
    pub added_mass: String,
    /// Window centres and means of Γ1.
    pub t: Vec<f64>,
    /// ⟨Γ1⟩ of each window.
    pub mean_gamma1: Vec<f64>,
    /// Exponential growth fit, where the data show one.
    pub fit: Option<GrowthFit>,
    /// Wall time of the run (s).
    pub wall_seconds: f64,
}

/// Lag of the differences of [`fit_growth`], in windows.
pub const LAG: usize = 10;

/// The fit of the module doc; `None` without a clear linear regime (at least 5 windows).
pub fn fit_growth(t: &[f64], m: &[f64]) -> Option<GrowthFit> {
    if m.len() < LAG + 10 {
        return None;
    }
    let dev: Vec<f64> = (0..m.len() - LAG)
        .map(|k| (m[k + LAG] - m[k]).abs())
        .collect();
    let floor = 10.0 * dev[..5].iter().copied().fold(0.0, f64::max);
    let top = 0.2 * dev.iter().copied().fold(0.0, f64::max);
    let end = dev.iter().position(|d| *d >= top)?;
    let (mut tt, mut ll) = (Vec::new(), Vec::new());
    for k in 5..=end {
        if dev[k] > floor && dev[k] > 0.0 {
            tt.push(t[k]);
            ll.push(dev[k].ln());
        }
    }
    if tt.len() < 5 {
        return None;
    }
    let (rate, _, r2) = analysis::linear_fit(&tt, &ll);
    Some(GrowthFit {
        rate,
        r_squared: r2,
        t_from: tt[0],
        t_to: *tt.last().unwrap_or(&tt[0]),
        windows: tt.len(),
    })
}

/// Run `scenario` (coupled) to `opts.t_end` with `method` and `added_mass`; window means and fit.
pub fn study(
    sc: &Scenario,
    method: MethodConfig,
    added_mass: Model,
    opts: &LongTimeOptions,
) -> Result<LongTimeSeries> {
    let mut spec = RunSpec::new(sc.clone(), method, Variant::Coupled);
    spec.added_mass = added_mass;
    spec.t_end = opts.t_end;
    spec.samples = (opts.t_end * opts.samples_per_unit).ceil() as usize + 1;
    let r = execute(&spec)?;
    let times = analysis::times(&r);
    let g1 = &analysis::gamma(&r)[0];
    let windows = (opts.t_end / opts.window).floor() as usize;
    let rm = analysis::running_mean(&times, g1, opts.window);
    let (mut t, mut m) = (Vec::with_capacity(windows), Vec::with_capacity(windows));
    for k in 0..windows {
        let a = k as f64 * opts.window;
        let j = rm.partition_point(|(s, _)| *s < a - 1e-9);
        if let Some((_, v)) = rm.get(j) {
            t.push(a + 0.5 * opts.window);
            m.push(*v);
        }
    }
    Ok(LongTimeSeries {
        method: spec.method.name.clone(),
        added_mass: added_mass.name().into(),
        fit: fit_growth(&t, &m),
        t,
        mean_gamma1: m,
        wall_seconds: r.output.stats.wall_seconds,
    })
}

/// `long_time.csv`, `long_time.svg` (linear), `long_time_log.svg` (|⟨Γ1⟩ − ⟨Γ1⟩_0|, log axis)
/// and `long_time.json` under `dir`. `paper_t_end` is marked; `floquet_rate`, if any, is drawn
/// through the middle of each fit.
pub fn write(
    dir: &Path,
    sc: &Scenario,
    runs: &[LongTimeSeries],
    floquet_rate: Option<f64>,
) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| crate::harness::files::io_error(dir, e))?;
    let mut lin = Chart::new(format!("{}: window means of Γ1", sc.name), "t", "⟨Γ1⟩");
    let mut log = Chart::new(
        format!("{}: |⟨Γ1⟩ − ⟨Γ1⟩₀|", sc.name),
        "t",
        "|⟨Γ1⟩ − ⟨Γ1⟩₀|",
    );
    log.y_log = true;
    let (mut lo, mut hi, mut llo, mut lhi) =
        (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, 0.0f64);
    for (k, r) in runs.iter().enumerate() {
        let label = format!("{} / {}", r.added_mass, r.method);
        let pts: Vec<(f64, f64)> =
            r.t.iter()
                .copied()
                .zip(r.mean_gamma1.iter().copied())
                .collect();
        let base = r.mean_gamma1.first().copied().unwrap_or(0.0);
        let dev: Vec<(f64, f64)> = pts
            .iter()
            .map(|(t, m)| (*t, (m - base).abs()))
            .filter(|p| p.1 > 0.0)
            .collect();
        for p in &pts {
            lo = lo.min(p.1);
            hi = hi.max(p.1);
        }
        for p in &dev {
            llo = llo.min(p.1);
            lhi = lhi.max(p.1);
        }
        lin.series
            .push(Series::line(label.clone(), pts, palette(k)));
        if let (Some(f), Some(rate)) = (&r.fit, floquet_rate) {
            log.series.extend(floquet_line(f, &dev, rate, &label, k));
        }
        log.series.push(Series::line(label, dev, palette(k)));
    }
    let te = sc.t_end;
    lin.series.push(Series::line(
        format!("paper's window t = {te}"),
        vec![(te, lo), (te, hi)],
        palette(7),
    ));
    if lhi > 0.0 {
        log.series.push(Series::line(
            format!("paper's window t = {te}"),
            vec![(te, llo), (te, lhi)],
            palette(7),
        ));
    }
    let json = serde_json::json!({ "scenario": sc.name, "paper_t_end": te, "floquet_rate": floquet_rate, "runs": runs });
    write_atomic(&dir.join("long_time.csv"), series_csv(runs).as_bytes())?;
    write_atomic(&dir.join("long_time.svg"), render(&lin)?.as_bytes())?;
    write_atomic(&dir.join("long_time_log.svg"), render(&log)?.as_bytes())?;
    write_atomic(
        &dir.join("long_time.json"),
        (serde_json::to_string_pretty(&json).expect("serialises") + "\n").as_bytes(),
    )
}

/// `series,t,mean_gamma1` rows of every run.
fn series_csv(runs: &[LongTimeSeries]) -> String {
    let mut csv = String::from("series,t,mean_gamma1\n");
    for r in runs {
        for (t, m) in r.t.iter().zip(&r.mean_gamma1) {
            csv.push_str(&format!("{}/{},{t},{m:.12e}\n", r.added_mass, r.method));
        }
    }
    csv
}

/// The Floquet prediction `v·exp(λ (t − t_mid))` over the fitted range, through the deviation
/// `dev` at the middle of the fit (series colour `k + 5`).
fn floquet_line(
    f: &GrowthFit,
    dev: &[(f64, f64)],
    rate: f64,
    label: &str,
    k: usize,
) -> Option<Series> {
    let mid = 0.5 * (f.t_from + f.t_to);
    let v = dev
        .iter()
        .min_by(|a, b| (a.0 - mid).abs().total_cmp(&(b.0 - mid).abs()))?
        .1;
    let line = [f.t_from, f.t_to].map(|t| (t, v * (rate * (t - mid)).exp()));
    Some(Series::line(
        format!("Floquet λ = {rate:.3e} ({label})"),
        line.to_vec(),
        palette(k + 5),
    ))
}
