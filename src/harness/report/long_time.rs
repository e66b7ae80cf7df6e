//! Long-time study of the report: the scenarios' `[run] long_t_end` horizons, run with the
//! `[long_time]` table's methods per added-mass model, the window means of Γ1 with their
//! exponential growth rate ([`crate::harness::long_time`]), and the Floquet prediction of the
//! periodic orbit near each scenario's initial data ([`crate::stability::floquet`]).
//!
//! - Runs join the report's parallel batch and start before every other run (they are the
//!   longest); a long run identical to a matrix run (same horizon and samples) reuses it.
//! - `--quick`: every long run stops at `quick.t_end` and the Floquet analysis runs only for the
//!   models of `quick.floquet`.
//! - Verdict per scenario × model: the claim's verdict over the paper's window (the matrix's
//!   reference-method assessment) and, beyond it, the measured growth next to the Floquet
//!   prediction (multiplier, growth rate, doubling time, fitted rate, saturation).

use super::matrix::{quick_value, QuickSettings};
use crate::added_mass::{AddedMass, Model};
use crate::error::{Error, Result};
use crate::harness::claims::{Assessment, Verdict};
use crate::harness::execute::{Task, TaskResult};
use crate::harness::long_time::{charts, series_of, LongTimeSeries};
use crate::harness::plots::PlotSink;
use crate::harness::run::RunSpec;
use crate::harness::scenario::Scenario;
use crate::harness::stability::scenario_system;
use crate::integrators::{Kind, Method, MethodConfig, MethodRecord};
use crate::model::{LockedMomentum, Variant};
use crate::stability::{floquet, shooting};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use std::time::Instant;

/// The `[long_time]` table of the report settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LongTimeSettings {
    /// Scenarios studied; each needs `[run] long_t_end` (default fig02, fig04a, fig04b).
    #[serde(default = "LongTimeSettings::default_scenarios")]
    pub scenarios: Vec<String>,
    /// Window of the means ⟨Γ1⟩ (default 50, about ten periods of mode 2).
    #[serde(default = "LongTimeSettings::default_window")]
    pub window: f64,
    /// Output samples per unit time (default 2, the spacing of figs. 4a/4b, so a long run cut at
    /// their `t_end` is the matrix's run and is reused).
    #[serde(default = "LongTimeSettings::default_samples")]
    pub samples_per_unit: f64,
    /// Models whose Floquet prediction is computed (default far-field, multipole).
    #[serde(default = "LongTimeSettings::default_floquet")]
    pub floquet: Vec<Model>,
    /// Methods defined here, named by `runs` before the method files (default `gauss6-long`:
    /// Gauss6 at dt = 0.3).
    #[serde(default = "LongTimeSettings::default_methods")]
    pub method: Vec<MethodConfig>,
    /// The runs: per model, the methods and an optional shorter horizon (default: far-field
    /// `gauss6-long`, `rk45-tight` to `long_t_end`; multipole `gauss6-long` to 20000; multipole
    /// `rk45` to 2500, the matrix's run of figs. 4a/4b, reused).
    #[serde(default = "LongTimeSettings::default_runs")]
    pub runs: Vec<LongRuns>,
    /// `--quick`.
    #[serde(default)]
    pub quick: QuickLongTime,
}

/// One `[[long_time.runs]]` entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LongRuns {
    /// Coupled added-mass model.
    pub added_mass: Model,
    /// Method names (`[[long_time.method]]` first, then the method files); the first is the
    /// primary run, the others are compared with it.
    pub methods: Vec<String>,
    /// Horizon (default the scenario's `long_t_end`; never beyond it).
    #[serde(default)]
    pub t_end: Option<f64>,
    /// Why the horizon is shorter (shown in the report).
    #[serde(default)]
    pub reason: Option<String>,
}

/// `[long_time.quick]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuickLongTime {
    /// Every long run stops at this (default 200).
    #[serde(default = "QuickLongTime::default_t_end")]
    pub t_end: f64,
    /// Models whose Floquet prediction is computed (default far-field).
    #[serde(default = "QuickLongTime::default_floquet")]
    pub floquet: Vec<Model>,
}

impl QuickLongTime {
    fn default_t_end() -> f64 {
        200.0
    }
    fn default_floquet() -> Vec<Model> {
        vec![Model::FarField]
    }
}

impl Default for QuickLongTime {
    fn default() -> Self {
        QuickLongTime {
            t_end: Self::default_t_end(),
            floquet: Self::default_floquet(),
        }
    }
}

impl LongTimeSettings {
    fn default_scenarios() -> Vec<String> {
        ["fig02", "fig04a", "fig04b"].map(String::from).to_vec()
    }
    fn default_window() -> f64 {
        50.0
    }
    fn default_samples() -> f64 {
        2.0
    }
    fn default_floquet() -> Vec<Model> {
        vec![Model::FarField, Model::Multipole]
    }
    fn default_methods() -> Vec<MethodConfig> {
        vec![MethodConfig {
            name: "gauss6-long".into(),
            integrator: Kind::Gauss6,
            rtol: None,
            atol: None,
            dt: Some(0.3),
            ..MethodConfig::default()
        }]
    }
    fn default_runs() -> Vec<LongRuns> {
        let run = |m: Model, methods: &[&str], t_end: Option<f64>| LongRuns {
            added_mass: m,
            methods: methods.iter().map(|s| s.to_string()).collect(),
            t_end,
            reason: None,
        };
        vec![
            run(Model::FarField, &["gauss6-long", "rk45-tight"], None),
            run(Model::Multipole, &["gauss6-long"], Some(20000.0)),
            run(Model::Multipole, &["rk45"], Some(2500.0)),
        ]
    }

    /// Check the values; errors name `file` and the key.
    pub fn check(&self, file: &str) -> Result<()> {
        let pos = |key: &str, v: f64| -> Result<()> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::input(file, key, format!("must be > 0, got {v}")))
            }
        };
        pos("long_time.window", self.window)?;
        pos("long_time.samples_per_unit", self.samples_per_unit)?;
        pos("long_time.quick.t_end", self.quick.t_end)?;
        for (k, r) in self.runs.iter().enumerate() {
            if let Some(t) = r.t_end {
                pos(&format!("long_time.runs[{}].t_end", k + 1), t)?;
            }
        }
        for (k, m) in self.method.iter().enumerate() {
            let key = format!("long_time.method[{}]", k + 1);
            let named = |e: Error| Error::input(file, &key, e.to_string());
            m.check_applicable().map_err(named)?;
            m.integrator().map_err(named)?;
        }
        Ok(())
    }
}

impl Default for LongTimeSettings {
    fn default() -> Self {
        LongTimeSettings {
            scenarios: Self::default_scenarios(),
            window: Self::default_window(),
            samples_per_unit: Self::default_samples(),
            floquet: Self::default_floquet(),
            method: Self::default_methods(),
            runs: Self::default_runs(),
            quick: QuickLongTime::default(),
        }
    }
}

/// One planned long run.
#[derive(Debug, Clone)]
pub struct LongJob {
    /// Scenario name.
    pub scenario: String,
    /// Coupled model's name.
    pub added_mass: String,
    /// The run.
    pub spec: RunSpec,
    /// Why the horizon is shorter than the scenario's `long_t_end`, or quick mode.
    pub note: Option<String>,
}

/// A finished long run.
#[derive(Debug, Clone, Serialize)]
pub struct LongRun {
    /// Scenario name.
    pub scenario: String,
    /// Coupled model's name.
    pub added_mass: String,
    /// Method name.
    pub method: String,
    /// The method as run.
    pub method_config: MethodRecord,
    /// Horizon.
    pub t_end: f64,
    /// Output samples.
    pub samples: usize,
    /// Shortened horizon or quick mode.
    pub note: Option<String>,
    /// The run was computed once for an earlier task (a matrix run or another scenario's).
    pub reused: bool,
    /// Window means, fit, saturation.
    pub series: Option<LongTimeSeries>,
    /// `max |⟨Γ1⟩ − ⟨Γ1⟩_primary|` over the windows both runs have (not for the primary run).
    pub max_deviation_from_primary: Option<f64>,
    /// The run's error.
    pub error: Option<String>,
}

/// The Floquet prediction of the periodic orbit found from a scenario's initial data.
#[derive(Debug, Clone, Serialize)]
pub struct Prediction {
    /// Scenario name.
    pub scenario: String,
    /// Coupled model's name.
    pub added_mass: String,
    /// Period T.
    pub period: Option<f64>,
    /// Distance of the orbit from the initial data (`‖y0 − y_init‖∞`).
    pub distance: Option<f64>,
    /// Largest nontrivial multiplier modulus |μ|.
    pub multiplier: Option<f64>,
    /// Growth rate `ln|μ|/T`.
    pub rate: Option<f64>,
    /// Doubling time `ln 2 / rate`.
    pub doubling_time: Option<f64>,
    /// Wall time of orbit + monodromy (s).
    pub wall_seconds: f64,
    /// Why there is none.
    pub error: Option<String>,
}

/// The study's results.
#[derive(Debug, Clone, Default, Serialize)]
pub struct LongTimeResults {
    /// Every long run.
    pub runs: Vec<LongRun>,
    /// Floquet predictions.
    pub predictions: Vec<Prediction>,
    /// Verdicts over both windows (after the claims are judged).
    pub verdicts: Vec<LongVerdict>,
    /// `(scenario, files)` of the charts.
    #[serde(skip)]
    pub files: Vec<(String, Vec<String>)>,
}

/// The scenarios of the study that exist and declare `long_t_end` (others get a note).
fn studied<'a>(
    scenarios: &'a [Scenario],
    s: &LongTimeSettings,
    notes: &mut Vec<String>,
) -> Vec<&'a Scenario> {
    let mut out = Vec::new();
    for name in &s.scenarios {
        match scenarios.iter().find(|sc| &sc.name == name) {
            None => notes.push(format!("long-time study: no scenario named {name:?}")),
            Some(sc) if sc.long_t_end.is_none() => notes.push(format!(
                "long-time study: {name} declares no [run] long_t_end (skipped)"
            )),
            Some(sc) => out.push(sc),
        }
    }
    out
}

/// The method named `name`: `[[long_time.method]]`, else one of the report's methods.
fn resolve(
    name: &str,
    s: &LongTimeSettings,
    methods: &[Arc<dyn Method>],
) -> Option<Arc<dyn Method>> {
    match s.method.iter().find(|m| m.name == name) {
        Some(m) => Some(Arc::new(m.clone())),
        None => methods.iter().find(|m| m.name() == name).cloned(),
    }
}

/// The model of the report's list named `name`.
pub fn model_named<'a>(
    models: &'a [Arc<dyn AddedMass>],
    name: &str,
) -> Option<&'a Arc<dyn AddedMass>> {
    models.iter().find(|m| m.name() == name)
}

/// The long runs of the study, under the report's models (`models`; a `[[long_time.runs]]`
/// entry naming another model gets a note).
pub fn plan(
    scenarios: &[Scenario],
    methods: &[Arc<dyn Method>],
    models: &[Arc<dyn AddedMass>],
    s: &LongTimeSettings,
    quick: Option<&QuickSettings>,
    notes: &mut Vec<String>,
) -> Vec<LongJob> {
    let mut jobs = Vec::new();
    let mut missing = Vec::new();
    for entry in &s.runs {
        if model_named(models, entry.added_mass.name()).is_none() {
            notes.push(format!(
                "long-time study: added-mass model {} is not among the report's models (skipped)",
                entry.added_mass
            ));
        }
    }
    for sc in studied(scenarios, s, notes) {
        let long = sc.long_t_end.unwrap_or(sc.t_end);
        for entry in &s.runs {
            let Some(model) = model_named(models, entry.added_mass.name()) else {
                continue;
            };
            for name in &entry.methods {
                let Some(m) = resolve(name, s, methods) else {
                    if !missing.contains(name) {
                        missing.push(name.clone());
                    }
                    continue;
                };
                let mut spec = RunSpec::new(sc.clone(), m, Variant::Coupled);
                spec.added_mass = sc.model_for(model);
                spec.t_end = entry.t_end.unwrap_or(long).min(long);
                let mut note = (spec.t_end < long).then(|| {
                    let why = entry
                        .reason
                        .as_deref()
                        .unwrap_or("set in [[long_time.runs]]");
                    format!("to t = {} of {long} ({why})", spec.t_end)
                });
                if let Some(q) = quick {
                    spec.method = quick_value(&spec.method, q);
                    spec.t_end = spec.t_end.min(s.quick.t_end);
                    note = Some("quick".into());
                }
                spec.samples = (spec.t_end * s.samples_per_unit).round() as usize + 1;
                jobs.push(LongJob {
                    scenario: sc.name.clone(),
                    added_mass: model.name().to_string(),
                    spec,
                    note,
                });
            }
        }
    }
    for name in missing {
        notes.push(format!(
            "long-time study: no method named {name:?} in [[long_time.method]] or the method files"
        ));
    }
    jobs
}

/// The tasks of the jobs, for the report's batch.
pub fn tasks(jobs: &[LongJob]) -> Vec<Task> {
    jobs.iter()
        .map(|j| Task {
            label: format!(
                "long {} / {} / {}",
                j.scenario,
                j.spec.method.name(),
                j.added_mass
            ),
            spec: j.spec.clone(),
        })
        .collect()
}

/// Pair the jobs with their results; window means, fits and the comparison with the primary
/// (first) run of each scenario × model.
pub fn collect(jobs: &[LongJob], results: &[TaskResult], window: f64) -> Vec<LongRun> {
    let mut runs: Vec<LongRun> = jobs
        .iter()
        .zip(results)
        .map(|(j, (r, from))| LongRun {
            scenario: j.scenario.clone(),
            added_mass: j.added_mass.clone(),
            method: j.spec.method.name().to_string(),
            method_config: j.spec.method.record(),
            t_end: j.spec.t_end,
            samples: j.spec.samples,
            note: j.note.clone(),
            reused: from.is_some(),
            series: r.as_ref().ok().map(|r| series_of(r, window)),
            max_deviation_from_primary: None,
            error: r.as_ref().err().cloned(),
        })
        .collect();
    for k in 0..runs.len() {
        let primary = runs[..k]
            .iter()
            .find(|p| p.scenario == runs[k].scenario && p.added_mass == runs[k].added_mass);
        let dev = match (primary.and_then(|p| p.series.as_ref()), &runs[k].series) {
            (Some(a), Some(b)) => a
                .mean_gamma1
                .iter()
                .zip(&b.mean_gamma1)
                .map(|(x, y)| (x - y).abs())
                .reduce(f64::max),
            _ => None,
        };
        runs[k].max_deviation_from_primary = dev;
    }
    runs
}

/// Orbit and Floquet multipliers from the initial data of `sc` under `model`.
fn predict(sc: &Scenario, model: &Arc<dyn AddedMass>) -> Prediction {
    let clock = Instant::now();
    let r = (|| {
        let mapping = LockedMomentum::Total;
        let (sys, y0) = scenario_system(sc, Variant::Coupled, model, mapping)?;
        let opts = shooting::ShootingOptions::default();
        let o = shooting::find(&sys, &y0, &opts)?;
        let f = floquet::analyse(&sys, &o, &opts.jacobian, &opts.tol)?;
        let mu = f.max_growth_rate * o.period;
        Ok::<_, Error>((o, f, mu.exp()))
    })();
    let mut p = Prediction {
        scenario: sc.name.clone(),
        added_mass: model.name().to_string(),
        period: None,
        distance: None,
        multiplier: None,
        rate: None,
        doubling_time: None,
        wall_seconds: 0.0,
        error: None,
    };
    match r {
        Ok((o, f, mu)) => {
            p.period = Some(o.period);
            p.distance = Some(o.distance);
            p.multiplier = Some(mu);
            p.rate = Some(f.max_growth_rate);
            p.doubling_time =
                (f.max_growth_rate > 0.0).then(|| std::f64::consts::LN_2 / f.max_growth_rate);
        }
        Err(e) => p.error = Some(e.to_string()),
    }
    p.wall_seconds = clock.elapsed().as_secs_f64();
    p
}

/// The Floquet predictions of the studied scenarios under the models of `s` that are among the
/// report's `models`, in parallel; scenarios with the same initial data (e.g. a `base` scenario
/// and its extension) share one computation.
pub fn predictions(
    scenarios: &[Scenario],
    models: &[Arc<dyn AddedMass>],
    s: &LongTimeSettings,
    quick: bool,
) -> Vec<Prediction> {
    let names = if quick { &s.quick.floquet } else { &s.floquet };
    let mut notes = Vec::new();
    let mut pairs: Vec<(&Scenario, Arc<dyn AddedMass>, String)> = Vec::new();
    for sc in studied(scenarios, s, &mut notes) {
        for m in names.iter().filter_map(|n| model_named(models, n.name())) {
            let mut spec = RunSpec::new(sc.clone(), MethodConfig::default(), Variant::Coupled);
            spec.added_mass = sc.model_for(m);
            (spec.t_end, spec.samples) = (0.0, 0);
            pairs.push((sc, spec.added_mass.clone(), spec.fingerprint()));
        }
    }
    let distinct: Vec<usize> = (0..pairs.len())
        .filter(|&i| pairs[..i].iter().all(|p| p.2 != pairs[i].2))
        .collect();
    let computed: Vec<Prediction> = distinct
        .par_iter()
        .with_max_len(1)
        .map(|&i| predict(pairs[i].0, &pairs[i].1))
        .collect();
    pairs
        .iter()
        .map(|(sc, _, f)| {
            let k = distinct
                .iter()
                .position(|&i| &pairs[i].2 == f)
                .expect("computed");
            Prediction {
                scenario: sc.name.clone(),
                ..computed[k].clone()
            }
        })
        .collect()
}

/// Beyond the paper's window.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Beyond {
    /// The window means grow exponentially.
    Unstable,
    /// No exponential regime in the runs.
    NoGrowthFound,
    /// No long run finished.
    NotRun,
}

/// The verdict of one scenario × model over both windows.
#[derive(Debug, Clone, Serialize)]
pub struct LongVerdict {
    /// Scenario name.
    pub scenario: String,
    /// Coupled model's name.
    pub added_mass: String,
    /// The paper's window `t ≤ paper_t_end` (the scenario's `t_end`).
    pub paper_t_end: f64,
    /// The claim's verdict there (reference method).
    pub paper_window: Option<Verdict>,
    /// Beyond it.
    pub beyond: Beyond,
    /// The primary run's method and horizon.
    pub method: Option<String>,
    /// Horizon of that run.
    pub t_end: Option<f64>,
    /// Fitted growth rate of ⟨Γ1⟩.
    pub fitted_rate: Option<f64>,
    /// Floquet growth rate.
    pub floquet_rate: Option<f64>,
    /// `(fitted − Floquet)/Floquet`.
    pub rate_difference: Option<f64>,
    /// Saturation time.
    pub saturation_t: Option<f64>,
    /// The sentence of the report.
    pub text: String,
}

/// One verdict per scenario × model that has a long run, from its primary (first finished) run;
/// models in the order of `order` (the report's model names).
pub fn verdicts(
    d: &LongTimeResults,
    scenarios: &[Scenario],
    assessments: &[Assessment],
    reference: &str,
    order: &[&str],
) -> Vec<LongVerdict> {
    let mut out = Vec::new();
    for sc in scenarios {
        let mut models: Vec<&str> = Vec::new();
        for r in d.runs.iter().filter(|r| r.scenario == sc.name) {
            if !models.contains(&r.added_mass.as_str()) {
                models.push(&r.added_mass);
            }
        }
        // In the order of the report's model list.
        models.sort_by_key(|m| order.iter().position(|o| o == m));
        for m in models {
            let paper = assessments
                .iter()
                .find(|a| a.scenario == sc.name && a.method == reference && a.added_mass == m)
                .map(|a| a.verdict);
            let mine: Vec<&LongRun> = d
                .runs
                .iter()
                .filter(|r| r.scenario == sc.name && r.added_mass == m && r.series.is_some())
                .collect();
            let pred = d
                .predictions
                .iter()
                .find(|p| p.scenario == sc.name && p.added_mass == m);
            let mut v = verdict(sc, m, paper, mine.first().copied(), pred);
            v.text.push_str(&cross_checks(&mine));
            out.push(v);
        }
    }
    out
}

fn verdict(
    sc: &Scenario,
    m: &str,
    paper: Option<Verdict>,
    run: Option<&LongRun>,
    pred: Option<&Prediction>,
) -> LongVerdict {
    let series = run.and_then(|r| r.series.as_ref());
    let fit = series.and_then(|s| s.fit);
    let floquet_rate = pred.and_then(|p| p.rate);
    let beyond = match (series, fit) {
        (None, _) => Beyond::NotRun,
        (Some(_), None) => Beyond::NoGrowthFound,
        (Some(_), Some(_)) => Beyond::Unstable,
    };
    let mut v = LongVerdict {
        scenario: sc.name.clone(),
        added_mass: m.to_string(),
        paper_t_end: sc.t_end,
        paper_window: paper,
        beyond,
        method: run.map(|r| r.method.clone()),
        t_end: run.map(|r| r.t_end),
        fitted_rate: fit.map(|f| f.rate),
        floquet_rate,
        rate_difference: fit.zip(floquet_rate).map(|(f, p)| (f.rate - p) / p),
        saturation_t: series.and_then(|s| s.saturation).map(|s| s.t),
        text: String::new(),
    };
    v.text = sentence(&v, series, pred);
    v
}

/// ` Cross-check: rk45-tight (to t = 30000) fits λ = …, its ⟨Γ1⟩ within … of the primary's.`
fn cross_checks(runs: &[&LongRun]) -> String {
    let items: Vec<String> = runs
        .iter()
        .skip(1)
        .map(|r| {
            let fit = r.series.as_ref().and_then(|s| s.fit);
            let rate = fit.map_or("no exponential regime".into(), |f| {
                format!("fitted λ = {:.4e}", f.rate)
            });
            let dev = r.max_deviation_from_primary.map_or(String::new(), |x| {
                format!(", ⟨Γ1⟩ within {x:.1e} of the primary run's")
            });
            format!("{} (to t = {}): {rate}{dev}", r.method, r.t_end)
        })
        .collect();
    if items.is_empty() {
        String::new()
    } else {
        format!(" Cross-check {}.", items.join("; "))
    }
}

/// `⟨Γ1⟩ = … at t = …` for the window centred nearest `t`.
fn mean_at(s: &LongTimeSeries, t: f64) -> String {
    let k = s.t.partition_point(|x| *x <= t).saturating_sub(1);
    match (s.t.get(k), s.mean_gamma1.get(k)) {
        (Some(tk), Some(m)) => format!("⟨Γ1⟩ = {m:.3e} at t = {tk}"),
        _ => "—".into(),
    }
}

fn floquet_text(p: &Prediction) -> String {
    match (p.period, p.multiplier, p.rate, p.distance) {
        (Some(t), Some(mu), Some(r), Some(dist)) => {
            let doubling = p
                .doubling_time
                .map(|d| format!(", doubling time ln 2/λ = {d:.0}"))
                .unwrap_or_default();
            format!(
                "the periodic orbit {dist:.1e} from the initial data (period T = {t:.10}) has the Floquet \
                 multiplier |μ| = {mu:.7}, growth rate λ = ln|μ|/T = {r:.4e}{doubling}"
            )
        }
        _ => format!(
            "no periodic orbit found ({})",
            p.error.as_deref().unwrap_or("—")
        ),
    }
}

fn sentence(v: &LongVerdict, s: Option<&LongTimeSeries>, p: Option<&Prediction>) -> String {
    let paper = match v.paper_window {
        Some(x) => format!(
            "{} over the paper's window (t ≤ {})",
            x.label(),
            v.paper_t_end
        ),
        None => format!("no verdict over the paper's window (t ≤ {})", v.paper_t_end),
    };
    let floquet = p
        .map(floquet_text)
        .unwrap_or_else(|| "no Floquet analysis".into());
    let (method, t_end) = (v.method.as_deref().unwrap_or("—"), v.t_end.unwrap_or(0.0));
    let beyond = match (v.beyond, s, s.and_then(|s| s.fit)) {
        (Beyond::Unstable, Some(s), Some(f)) => {
            let diff = v
                .rate_difference
                .map(|d| format!(" ({:+.2} % from the Floquet rate)", 100.0 * d))
                .unwrap_or_default();
            let sat = match s.saturation {
                Some(x) => format!("it saturates at t ≈ {:.0} near ⟨Γ1⟩ = {:.3}", x.t, x.level),
                None => format!("it has not saturated by t = {t_end}"),
            };
            format!(
                "unstable beyond it: {floquet}; the window means grow exponentially at the fitted rate \
                 {:.4e}{diff} ({method}, t {}–{}, R² {:.5}), {} and {}; {sat}",
                f.rate,
                f.t_from,
                f.t_to,
                f.r_squared,
                mean_at(s, v.paper_t_end),
                mean_at(s, f.t_to),
            )
        }
        (Beyond::NotRun, ..) => format!("no long run finished; {floquet}"),
        _ => format!(
            "no exponential growth of the window means found up to t = {t_end} ({method}); {floquet}"
        ),
    };
    format!("{} ({}): {paper}; {beyond}.", v.scenario, v.added_mass)
}

/// Draw the two charts of every studied scenario.
pub fn draw(sink: &mut PlotSink, d: &mut LongTimeResults, scenarios: &[Scenario]) -> Result<()> {
    for sc in scenarios {
        let runs: Vec<&LongTimeSeries> = d
            .runs
            .iter()
            .filter(|r| r.scenario == sc.name)
            .filter_map(|r| r.series.as_ref())
            .collect();
        if runs.is_empty() {
            continue;
        }
        let preds = &d.predictions;
        let rate = |model: &str| {
            preds
                .iter()
                .find(|p| p.scenario == sc.name && p.added_mass == model)
                .and_then(|p| p.rate)
        };
        let (lin, log) = charts(&sc.name, sc.t_end, &runs, &rate);
        let files = vec![
            sink.write(&format!("long_time/{}-linear.svg", sc.name), &lin)?,
            sink.write(&format!("long_time/{}-log.svg", sc.name), &log)?,
        ];
        d.files.push((sc.name.clone(), files));
    }
    Ok(())
}
