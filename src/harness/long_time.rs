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
//! of an instability). A Floquet growth rate ([`crate::stability::floquet`]) predicts the same λ when the
//! run starts near an unstable periodic orbit. Window means are computed from the run's output
//! samples (trapezoidal rule). [`saturation`] finds where the growth stops; [`charts`] draws
//! the means on linear and log axes (`hydroring stability --long` and `hydroring report`).

use super::analysis;
use super::limits::{Deadline, TimeLimit};
use super::plots::{palette, render, Chart, Series};
use super::publish::Staging;
use super::run::{execute, execute_observed, RunResult, RunSpec};
use super::Scenario;
use crate::added_mass::AddedMass;
use crate::error::{Error, Result};
use crate::integrators::Method;
use crate::model::Variant;
use serde::Serialize;
use std::sync::Arc;

/// Settings of [`study`].
#[derive(Debug, Clone, PartialEq)]
pub struct LongTimeOptions {
    /// End of the long run (scenario `[run] long_t_end`, else 30000).
    pub t_end: f64,
    /// Window length of the means (default 50, about ten periods of mode 2).
    pub window: f64,
    /// Output samples per unit time (default 2).
    pub samples_per_unit: f64,
    /// Wall-clock limit of every run, started before them (the `stability` command's); `None`:
    /// each run's own default limit.
    pub time_limit: Option<TimeLimit>,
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

/// Where the growth stops: the centre `t` of the first lag interval after the fit over which
/// ⟨Γ1⟩ changes by less than a tenth of the largest change over any earlier lag interval, and
/// the window mean `level` at its end.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Saturation {
    /// Time of saturation (units 1/ω_n).
    pub t: f64,
    /// ⟨Γ1⟩ there.
    pub level: f64,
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
    /// End of the exponential growth, where the run shows one after the fit.
    pub saturation: Option<Saturation>,
    /// Wall time of the run (s).
    pub wall_seconds: f64,
}

/// Lag of the differences of [`fit_growth`], in windows.
pub const LAG: usize = 10;

/// `D_k = |⟨Γ1⟩_{k+L} − ⟨Γ1⟩_k|`.
fn lagged(m: &[f64]) -> Vec<f64> {
    (0..m.len().saturating_sub(LAG))
        .map(|k| (m[k + LAG] - m[k]).abs())
        .collect()
}

/// The fit of the module doc; `None` without a clear linear regime (at least 5 windows).
pub fn fit_growth(t: &[f64], m: &[f64]) -> Option<GrowthFit> {
    if m.len() < LAG + 10 {
        return None;
    }
    let dev = lagged(m);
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

/// [`Saturation`] after `fit` (window centres `t`, means `m`); `None` if the growth is still
/// on at the end of the run.
pub fn saturation(t: &[f64], m: &[f64], fit: &GrowthFit) -> Option<Saturation> {
    let dev = lagged(m);
    let start = t.iter().position(|x| *x >= fit.t_to)?;
    let mut peak = 0.0f64;
    for (k, d) in dev.iter().enumerate().skip(start) {
        peak = peak.max(*d);
        if *d < 0.1 * peak {
            return Some(Saturation {
                t: 0.5 * (t[k] + t[k + LAG]),
                level: m[k + LAG],
            });
        }
    }
    None
}

/// Window centres and means `⟨Γ1⟩_k` of windows `[kW, (k+1)W]` of a run (trapezoidal rule over
/// its samples).
pub fn window_means(r: &RunResult, window: f64) -> (Vec<f64>, Vec<f64>) {
    let times = analysis::times(r);
    let g1 = &analysis::gamma(r)[0];
    let windows = (r.spec.t_end / window + 1e-9).floor() as usize;
    let rm = analysis::running_mean(&times, g1, window);
    let (mut t, mut m) = (Vec::with_capacity(windows), Vec::with_capacity(windows));
    for k in 0..windows {
        let a = k as f64 * window;
        let j = rm.partition_point(|(s, _)| *s < a - 1e-9);
        if let Some((_, v)) = rm.get(j) {
            t.push(a + 0.5 * window);
            m.push(*v);
        }
    }
    (t, m)
}

/// Window means, fit and saturation of a finished run.
pub fn series_of(r: &RunResult, window: f64) -> LongTimeSeries {
    let (t, m) = window_means(r, window);
    let fit = fit_growth(&t, &m);
    LongTimeSeries {
        method: r.spec.method.name().to_string(),
        added_mass: r.spec.model_used().name().into(),
        saturation: fit.as_ref().and_then(|f| saturation(&t, &m, f)),
        fit,
        t,
        mean_gamma1: m,
        wall_seconds: r.output.stats.wall_seconds,
    }
}

/// Run `scenario` (coupled) to `opts.t_end` with `method` and `added_mass`; window means and fit.
pub fn study(
    sc: &Scenario,
    method: Arc<dyn Method>,
    added_mass: &Arc<dyn AddedMass>,
    opts: &LongTimeOptions,
) -> Result<LongTimeSeries> {
    let mut spec = RunSpec::new(sc.clone(), method, Variant::Coupled);
    spec.added_mass = added_mass.clone();
    spec.t_end = opts.t_end;
    spec.samples = (opts.t_end * opts.samples_per_unit).ceil() as usize + 1;
    let run = match opts.time_limit {
        Some(limit) => execute_observed(&spec, vec![&mut Deadline::of(limit)])?,
        None => execute(&spec)?,
    };
    Ok(series_of(&run, opts.window))
}

/// The two charts of a scenario's long runs: ⟨Γ1⟩ against t (linear) and
/// `|⟨Γ1⟩ − ⟨Γ1⟩₀|` (log axis), the paper's window `t ≤ paper_t_end` marked by a vertical
/// line. `floquet(model)` is the Floquet rate of a model, drawn through the middle of the fit of
/// the model's first run.
pub fn charts(
    name: &str,
    paper_t_end: f64,
    runs: &[&LongTimeSeries],
    floquet: &dyn Fn(&str) -> Option<f64>,
) -> (Chart, Chart) {
    let mut lin = Chart::new(
        format!("{name}: window means of Γ1"),
        "t (units 1/ω_n)",
        "⟨Γ1⟩",
    );
    let mut log = Chart::new(
        format!("{name}: |⟨Γ1⟩ − ⟨Γ1⟩₀|"),
        "t (units 1/ω_n)",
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
        let first_of_model = runs[..k].iter().all(|p| p.added_mass != r.added_mass);
        if let (true, Some(f), Some(rate)) = (first_of_model, &r.fit, floquet(&r.added_mass)) {
            log.series.extend(floquet_line(f, &dev, rate, &label, k));
        }
        log.series.push(Series::line(label, dev, palette(k)));
    }
    let mark = format!("paper's window t ≤ {paper_t_end}");
    if hi >= lo {
        let line = vec![(paper_t_end, lo), (paper_t_end, hi)];
        lin.series
            .push(Series::line(mark.clone(), line, palette(7)));
    }
    if lhi > 0.0 {
        let line = vec![(paper_t_end, llo), (paper_t_end, lhi)];
        log.series.push(Series::line(mark, line, palette(7)));
    }
    (lin, log)
}

/// `long_time.csv`, `long_time.svg` (linear), `long_time_log.svg` (|⟨Γ1⟩ − ⟨Γ1⟩_0|, log axis)
/// and `long_time.json` into `out` (published with the command's other files). The paper's
/// window is marked; `floquet_rate`, if any, is drawn through the middle of each fit.
pub fn write(
    out: &Staging,
    sc: &Scenario,
    runs: &[LongTimeSeries],
    floquet_rate: Option<f64>,
) -> Result<()> {
    let refs: Vec<&LongTimeSeries> = runs.iter().collect();
    let (lin, log) = charts(&sc.name, sc.t_end, &refs, &|_| floquet_rate);
    let te = sc.t_end;
    let json = serde_json::json!({ "scenario": sc.name, "paper_t_end": te, "floquet_rate": floquet_rate, "runs": runs });
    let json = serde_json::to_string_pretty(&json).map_err(|e| Error::Io {
        path: "long_time.json".into(),
        reason: e.to_string(),
    })? + "\n";
    out.write("long_time.csv", series_csv(runs).as_bytes(), true)?;
    out.write("long_time.svg", render(&lin)?.as_bytes(), false)?;
    out.write("long_time_log.svg", render(&log)?.as_bytes(), false)?;
    out.write("long_time.json", json.as_bytes(), false)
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Window means of a logistic `b − A/(1 + e^{−λ(t − t0)})`: early on a pure exponential of
    /// rate λ; its lagged differences follow `m'`, which falls below a tenth of its peak where
    /// `σ(1 − σ) < 0.025`, i.e. `σ > 0.9737`, `t − t0 > ln(0.9737/0.0263)/λ ≈ 3.61/λ`. The fit
    /// ends where the differences reach a fifth of their maximum, where the logistic is already
    /// about 4 % below its exponential, so the fitted rate is biased low by a few per cent (on
    /// the ring's runs the regime is cleaner: 0.01 % from the Floquet rate for fig. 4b).
    #[test]
    fn fit_and_saturation_of_a_logistic() {
        let (lambda, t0, a, b, w) = (1e-3, 10000.0, 12.0, -0.003, 50.0);
        let t: Vec<f64> = (0..600).map(|k| (k as f64 + 0.5) * w).collect();
        let m: Vec<f64> = t
            .iter()
            .map(|x| b - a / (1.0 + (-lambda * (x - t0)).exp()))
            .collect();
        let fit = fit_growth(&t, &m).expect("an exponential regime");
        assert!((fit.rate - lambda).abs() < 0.03 * lambda, "{fit:?}");
        let s = saturation(&t, &m, &fit).expect("saturates");
        let expected = t0 + (0.9737f64 / 0.0263).ln() / lambda;
        assert!(
            (s.t - expected).abs() < LAG as f64 * w,
            "{s:?} vs {expected}"
        );
        assert!((s.level - (b - a)).abs() < 0.05 * a, "{s:?}");
    }
}
