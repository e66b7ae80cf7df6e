//! `hydroring gate`: a short, gated subset of runs (`validation/gates.toml`) whose metrics are
//! compared with thresholds that encode theory and with committed baselines
//! (`validation/baselines.toml`).
//!
//! A metric passes when it is at most its theory threshold (if the entry gives one) and at most
//! `factor · baseline + floor` (accuracy metrics) or `cost_factor · baseline` (cost metrics: steps,
//! RHS evaluations, Newton iterations). A missing baseline, a failed run or an unknown method,
//! model, variant or metric is never skipped: the first two are violations, the others bad input.
//! `--bless` rewrites the baselines from the current code (never the thresholds); theory
//! thresholds are still checked.
//!
//! Metrics:
//! - `energy_rel`: `max |E − E₀|/|E₀|` over every step;
//! - `energy_growth`: `max |E − E₀|` over the samples of the second half of the run divided by its
//!   maximum over the first half: about 1 when the energy error stays bounded (symplectic
//!   methods), about 2 when it drifts linearly (RK45);
//! - `h`, `px`, `py`: `max |Δh|`, `max |Δp_x|`, `max |Δp_y|` over every step (p only for a free ring);
//! - `p0`: `|p(0)|` of fluid + bodies (MODEL.md §5 convention check, fig. 11);
//! - `closed_form`: `max_k max_i |Γ_i(t_k) − Γ_i^exact(t_k)|` for the decoupled fixed ring with equal
//!   radii and uniform springs (MODEL.md §6: `Γ̈_i + λ_i Γ_i = 0`);
//! - `steps`, `rhs_evals`, `newton_iterations`: cost.

use super::analysis;
use super::method::find_method;
use super::run::{write_atomic, RunResult, RunSpec};
use super::scenario::Scenario;
use super::sweep::{self, Progress, Task};
use crate::error::{Error, Result};
use crate::model::{LockedMomentum, RingKind, Variant};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The gated metrics, in table order.
pub const METRICS: &[&str] = &[
    "energy_rel",
    "energy_growth",
    "h",
    "px",
    "py",
    "p0",
    "closed_form",
    "steps",
    "rhs_evals",
    "newton_iterations",
];

/// Metrics compared with `cost_factor` (no theory, only regression).
pub const COST_METRICS: &[&str] = &["steps", "rhs_evals", "newton_iterations"];

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGates {
    regression: Regression,
    #[serde(default)]
    gate: Vec<RawGate>,
}

/// The regression rule against the baselines.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Regression {
    /// Accuracy metrics may be at most `factor · baseline + floor`.
    pub factor: f64,
    /// Absolute round-off floor added to the accuracy limit.
    pub floor: f64,
    /// Cost metrics may be at most `cost_factor · baseline`.
    pub cost_factor: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGate {
    id: String,
    scenario: String,
    method: String,
    #[serde(default)]
    added_mass: Option<String>,
    #[serde(default)]
    variant: Option<String>,
    #[serde(default)]
    locked_momentum: Option<String>,
    #[serde(default)]
    t_end: Option<f64>,
    #[serde(default)]
    samples: Option<usize>,
    #[serde(default)]
    theory: String,
    /// Theory thresholds: metric → largest allowed value.
    #[serde(default)]
    max: BTreeMap<String, f64>,
    /// Metrics compared with the baseline only.
    #[serde(default)]
    track: Vec<String>,
}

/// A validated gate entry.
#[derive(Debug, Clone)]
pub struct Gate {
    pub id: String,
    pub spec: RunSpec,
    pub theory: String,
    /// Metric → theory threshold (`None`: baseline only), in [`METRICS`] order.
    pub metrics: Vec<(String, Option<f64>)>,
}

/// `gates.toml` after validation.
#[derive(Debug, Clone)]
pub struct Gates {
    pub path: PathBuf,
    pub regression: Regression,
    pub gates: Vec<Gate>,
}

/// What `hydroring gate` was asked to do.
#[derive(Debug, Clone)]
pub struct GateOptions {
    pub gates: PathBuf,
    /// Default: `baselines.toml` beside the gates file.
    pub baselines: Option<PathBuf>,
    pub methods_dir: PathBuf,
    pub bless: bool,
    pub progress: bool,
}

/// One row of the gate table.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub gate: String,
    pub metric: String,
    pub value: Option<f64>,
    pub threshold: Option<f64>,
    pub baseline: Option<f64>,
    /// `factor · baseline + floor` (or `cost_factor · baseline`).
    pub limit: Option<f64>,
    pub ok: bool,
    pub verdict: String,
}

/// Result of a gate run.
#[derive(Debug, Clone)]
pub struct GateOutcome {
    pub rows: Vec<Row>,
    pub violations: usize,
    /// Notes (stale baselines, improvements, blessing).
    pub notes: Vec<String>,
    pub theory: Vec<(String, String)>,
}

impl Gates {
    /// Read and validate a gates file; methods are looked up in `methods_dir`.
    pub fn load(path: &Path, methods_dir: &Path) -> Result<Gates> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| Error::Io {
            path: file.clone(),
            reason: e.to_string(),
        })?;
        let raw: RawGates = toml::from_str(&text)
            .map_err(|e| Error::input(&file, "toml", e.to_string().trim_end().to_string()))?;
        let r = raw.regression;
        if !(r.factor >= 1.0 && r.floor >= 0.0 && r.cost_factor >= 1.0) {
            return Err(Error::input(
                &file,
                "regression",
                "need factor ≥ 1, floor ≥ 0, cost_factor ≥ 1",
            ));
        }
        let dir = path.parent().unwrap_or(Path::new("."));
        let mut gates = Vec::new();
        for g in raw.gate {
            let key = |k: &str| format!("gate {:?}: {k}", g.id);
            if gates.iter().any(|x: &Gate| x.id == g.id) {
                return Err(Error::input(&file, key("id"), "duplicate gate id"));
            }
            let sc = Scenario::load(dir.join(&g.scenario))
                .map_err(|e| Error::input(&file, key("scenario"), e.to_string()))?;
            let method = find_method(methods_dir, &g.method)
                .map_err(|e| Error::input(&file, key("method"), e.to_string()))?;
            let variant = match g.variant.as_deref() {
                None => Variant::Coupled,
                Some(v) => Variant::parse(v).ok_or_else(|| {
                    Error::input(&file, key("variant"), format!("unknown variant {v:?}"))
                })?,
            };
            let model = g.added_mass.clone().unwrap_or_else(|| "far-field".into());
            if !crate::added_mass::NAMES.contains(&model.as_str()) {
                return Err(Error::input(
                    &file,
                    key("added_mass"),
                    format!(
                        "unknown added-mass model {model:?} (known: {})",
                        crate::added_mass::NAMES.join(", ")
                    ),
                ));
            }
            let mut spec = RunSpec::new(sc, method, variant);
            spec.added_mass = model;
            if let Some(m) = &g.locked_momentum {
                spec.locked_momentum = LockedMomentum::parse(m).ok_or_else(|| {
                    Error::input(
                        &file,
                        key("locked_momentum"),
                        format!("unknown mapping {m:?}"),
                    )
                })?;
            }
            if let Some(t) = g.t_end {
                if !(t.is_finite() && t > 0.0) {
                    return Err(Error::input(
                        &file,
                        key("t_end"),
                        format!("must be > 0, got {t}"),
                    ));
                }
                spec.samples = sweep::scaled_samples(spec.samples, spec.t_end, t);
                spec.t_end = t;
            }
            if let Some(s) = g.samples {
                if s < 2 {
                    return Err(Error::input(&file, key("samples"), "need at least 2"));
                }
                spec.samples = s;
            }
            let mut metrics = Vec::new();
            for m in g.max.keys().chain(&g.track) {
                if !METRICS.contains(&m.as_str()) {
                    return Err(Error::input(
                        &file,
                        key("max/track"),
                        format!("unknown metric {m:?} (known: {})", METRICS.join(", ")),
                    ));
                }
            }
            for m in METRICS {
                let thr = g.max.get(*m).copied();
                let tracked = g.track.iter().any(|t| t == m);
                if thr.is_none() && !tracked {
                    continue;
                }
                let ring = &spec.scenario.ring;
                if matches!(*m, "px" | "py" | "p0") && ring.kind == RingKind::Fixed {
                    return Err(Error::input(
                        &file,
                        key(m),
                        "a fixed ring has no linear momentum",
                    ));
                }
                if *m == "closed_form" {
                    let uniform = ring.springs.iter().all(|k| *k == ring.springs[0])
                        && ring.radii.iter().all(|a| *a == 1.0);
                    if !(variant == Variant::Decoupled && ring.kind == RingKind::Fixed && uniform) {
                        return Err(Error::input(
                            &file,
                            key(m),
                            "the closed form holds for the decoupled fixed ring with unit radii and uniform springs only",
                        ));
                    }
                }
                metrics.push((m.to_string(), thr));
            }
            if metrics.is_empty() {
                return Err(Error::input(&file, key("max"), "gate checks no metric"));
            }
            gates.push(Gate {
                id: g.id,
                spec,
                theory: g.theory,
                metrics,
            });
        }
        if gates.is_empty() {
            return Err(Error::input(&file, "gate", "no [[gate]] entries"));
        }
        Ok(Gates {
            path: path.to_path_buf(),
            regression: r,
            gates,
        })
    }
}

/// `max_k max_i |Γ_i(t_k) − Γ_i^exact(t_k)|` for a decoupled fixed ring (MODEL.md §6).
pub fn closed_form_error(r: &RunResult) -> f64 {
    let ring = &r.spec.scenario.ring;
    let lam = ring.mode_frequencies_squared();
    let g = analysis::gamma(r);
    let gd = analysis::gamma_dot(r);
    let t = analysis::times(r);
    let mut err: f64 = 0.0;
    for i in 0..ring.n {
        let (g0, v0) = (g[i][0], gd[i][0]);
        let w = lam[i].sqrt();
        for (k, tk) in t.iter().enumerate() {
            let exact = if w > 0.0 {
                g0 * (w * tk).cos() + v0 / w * (w * tk).sin()
            } else {
                g0 + v0 * tk
            };
            err = err.max((g[i][k] - exact).abs());
        }
    }
    err
}

/// `max_{t > T/2} |E − E₀| / max_{t ≤ T/2} |E − E₀|` over the samples.
pub fn energy_growth(r: &RunResult) -> f64 {
    let e0 = r.output.initial.total.energy;
    let half = 0.5 * r.spec.t_end;
    let (mut a, mut b) = (0.0f64, 0.0f64);
    for s in &r.output.samples {
        let d = (s.obs.total.energy - e0).abs();
        if s.t <= half {
            a = a.max(d);
        } else {
            b = b.max(d);
        }
    }
    b / a.max(f64::MIN_POSITIVE)
}

/// The value of `metric` for a finished run.
pub fn metric_value(r: &RunResult, metric: &str) -> Option<f64> {
    let s = &r.summary;
    let inv = &s.invariants;
    Some(match metric {
        "energy_rel" => inv.max_rel_drift.energy,
        "energy_growth" => energy_growth(r),
        "h" => inv.max_abs_drift.h,
        "px" => inv.max_abs_drift.px?,
        "py" => inv.max_abs_drift.py?,
        "p0" => {
            let p = &r.output.initial.total;
            p.px?.hypot(p.py?)
        }
        "closed_form" => closed_form_error(r),
        "steps" => s.stats.steps as f64,
        "rhs_evals" => s.stats.rhs_evals as f64,
        "newton_iterations" => s.stats.newton_iterations as f64,
        _ => return None,
    })
}

type Baselines = BTreeMap<String, BTreeMap<String, f64>>;

fn read_baselines(path: &Path) -> Result<Baselines> {
    if !path.exists() {
        return Ok(Baselines::new());
    }
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| Error::Io {
        path: file.clone(),
        reason: e.to_string(),
    })?;
    toml::from_str(&text)
        .map_err(|e| Error::input(&file, "toml", e.to_string().trim_end().to_string()))
}

/// Run the gates.
pub fn run(opts: &GateOptions) -> Result<GateOutcome> {
    let gates = Gates::load(&opts.gates, &opts.methods_dir)?;
    let baseline_path = opts.baselines.clone().unwrap_or_else(|| {
        opts.gates
            .parent()
            .unwrap_or(Path::new("."))
            .join("baselines.toml")
    });
    let baselines = read_baselines(&baseline_path)?;
    let tasks: Vec<Task> = gates
        .gates
        .iter()
        .map(|g| Task {
            label: g.id.clone(),
            spec: g.spec.clone(),
        })
        .collect();
    let progress = Progress::new(sweep::distinct_runs(&tasks) as u64, opts.progress);
    let results = sweep::run_tasks(&tasks, &progress);
    progress.finish();
    let reg = gates.regression;
    let mut rows = Vec::new();
    let mut notes = Vec::new();
    let mut blessed = Baselines::new();
    for (g, (res, _)) in gates.gates.iter().zip(&results) {
        let base = baselines.get(&g.id);
        let r = match res {
            Err(e) => {
                rows.push(Row {
                    gate: g.id.clone(),
                    metric: "run".into(),
                    value: None,
                    threshold: None,
                    baseline: None,
                    limit: None,
                    ok: false,
                    verdict: format!("RUN FAILED: {e}"),
                });
                if let Some(b) = base {
                    blessed.insert(g.id.clone(), b.clone()); // keep the old baseline
                }
                continue;
            }
            Ok(r) => r,
        };
        let mut entry = BTreeMap::new();
        for (m, thr) in &g.metrics {
            let value = metric_value(r, m);
            let baseline = base.and_then(|b| b.get(m)).copied();
            let cost = COST_METRICS.contains(&m.as_str());
            let limit = baseline.map(|b| {
                if cost {
                    reg.cost_factor * b
                } else {
                    reg.factor * b + reg.floor
                }
            });
            let (ok, verdict) = match value {
                None => (
                    false,
                    "VIOLATION: metric undefined for this run".to_string(),
                ),
                Some(v) if !v.is_finite() => (false, "VIOLATION: not finite".to_string()),
                Some(v) => {
                    entry.insert(m.clone(), v);
                    let over_theory = thr.is_some_and(|t| v > t);
                    let over_base = !opts.bless && limit.is_some_and(|l| v > l);
                    let missing = !opts.bless && baseline.is_none();
                    if over_theory {
                        (false, "VIOLATION: above threshold".into())
                    } else if over_base {
                        (false, "REGRESSION: above baseline limit".into())
                    } else if missing {
                        (false, "NO BASELINE (run --bless)".into())
                    } else {
                        if let Some(b) = baseline {
                            if !opts.bless && !cost && v * reg.factor + reg.floor < b {
                                notes.push(format!(
                                    "{} {m}: {v:.3e} is more than {}× better than the baseline {b:.3e} (consider --bless)",
                                    g.id, reg.factor
                                ));
                            }
                        }
                        (
                            true,
                            if opts.bless {
                                "ok (blessed)".into()
                            } else {
                                "ok".into()
                            },
                        )
                    }
                }
            };
            rows.push(Row {
                gate: g.id.clone(),
                metric: m.clone(),
                value,
                threshold: *thr,
                baseline,
                limit,
                ok,
                verdict,
            });
        }
        blessed.insert(g.id.clone(), entry);
    }
    for id in baselines.keys() {
        if !gates.gates.iter().any(|g| &g.id == id) {
            notes.push(format!(
                "baseline entry {id:?} has no gate in {} (ignored{})",
                gates.path.display(),
                if opts.bless { ", dropped" } else { "" }
            ));
        }
    }
    if opts.bless {
        let mut text = String::from(
            "# Baselines of `hydroring gate`: the gated metrics as the code computed them when blessed.\n\
             # Written by `hydroring gate --bless`; do not edit by hand (thresholds live in gates.toml).\n\n",
        );
        for (id, metrics) in &blessed {
            text.push_str(&format!("[{}]\n", toml_key(id)));
            for (m, v) in metrics {
                let num = if v.fract() == 0.0 && v.abs() < 1e15 {
                    format!("{v:.1}")
                } else {
                    format!("{v:e}")
                };
                text.push_str(&format!("{m} = {num}\n"));
            }
            text.push('\n');
        }
        write_atomic(&baseline_path, text.as_bytes())?;
        notes.push(format!("baselines written to {}", baseline_path.display()));
    }
    let violations = rows.iter().filter(|r| !r.ok).count();
    Ok(GateOutcome {
        rows,
        violations,
        notes,
        theory: gates
            .gates
            .iter()
            .map(|g| (g.id.clone(), g.theory.clone()))
            .collect(),
    })
}

/// A TOML table key: bare when it can be, quoted otherwise.
fn toml_key(k: &str) -> String {
    if !k.is_empty()
        && k.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        k.to_string()
    } else {
        format!("{k:?}")
    }
}

fn fmt(x: Option<f64>) -> String {
    match x {
        None => "—".into(),
        Some(v) if v.fract() == 0.0 && v.abs() < 1e9 => format!("{v:.0}"),
        Some(v) => format!("{v:.3e}"),
    }
}

/// The gate table as text (one row per gate × metric).
pub fn table(o: &GateOutcome) -> String {
    let head = [
        "gate",
        "metric",
        "value",
        "threshold",
        "baseline",
        "limit",
        "verdict",
    ];
    let rows: Vec<[String; 7]> = o
        .rows
        .iter()
        .map(|r| {
            [
                r.gate.clone(),
                r.metric.clone(),
                fmt(r.value),
                fmt(r.threshold),
                fmt(r.baseline),
                fmt(r.limit),
                r.verdict.clone(),
            ]
        })
        .collect();
    let mut w = head.map(|h| h.chars().count());
    for r in &rows {
        for (k, c) in r.iter().enumerate() {
            w[k] = w[k].max(c.chars().count());
        }
    }
    let line = |cells: &[String]| -> String {
        cells
            .iter()
            .enumerate()
            .map(|(k, c)| {
                if k == cells.len() - 1 {
                    c.clone()
                } else {
                    format!("{c}{}", " ".repeat(w[k] - c.chars().count()))
                }
            })
            .collect::<Vec<_>>()
            .join("  ")
    };
    let mut s = line(&head.map(String::from));
    s.push('\n');
    s.push_str(&"-".repeat(w.iter().sum::<usize>() + 2 * (w.len() - 1)));
    s.push('\n');
    for r in &rows {
        s.push_str(&line(r));
        s.push('\n');
    }
    s
}
