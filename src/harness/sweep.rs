//! The run matrix of `hydroring report`: every scenario × method file × added-mass model ×
//! the scenario's variants (× both locked mappings where the scenario lists them), and the one
//! parallel executor (rayon) every batch of runs of the report goes through.
//!
//! - Models: every name in [`crate::added_mass::NAMES`] except `decoupled`, which is a variant:
//!   a decoupled run does not depend on the coupled model and is run once per scenario × method.
//! - Deduplication: runs are identified by a [`fingerprint`] of everything that determines their
//!   numbers (ring, initial state, model, order, method parameters, variant, mapping, `t_end`,
//!   samples), so a scenario with `base = "fig02.toml"` and identical parameters reuses its base's
//!   runs instead of recomputing them.
//! - Failures: a run that fails (collision, loss of positive definiteness, a failed Newton solve,
//!   even a panic inside an integrator) becomes an `Err(message)` outcome; it never aborts a batch.
//! - Budget: `--quick` cuts every run at `quick.t_end` and coarsens adaptive tolerances; `[[cap]]`
//!   entries of the settings file shorten named slow combinations. Both are recorded per run and
//!   listed in the report.

use super::run::{execute, RunResult, RunSpec};
use super::scenario::Scenario;
use crate::integrators::MethodConfig;
use crate::model::{LockedMomentum, Variant};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::io::IsTerminal;
use std::sync::Arc;

/// `--quick`: short runs, coarse tolerances.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuickSettings {
    /// Every run stops at `min(t_end, this)` (scaled time). Default 2.5.
    #[serde(default = "QuickSettings::default_t_end")]
    pub t_end: f64,
    /// Adaptive methods run at `rtol = max(rtol, rtol_min)`. Default 1e-6.
    #[serde(default = "QuickSettings::default_rtol")]
    pub rtol_min: f64,
    /// and `atol = max(atol, atol_min)`. Default 1e-8.
    #[serde(default = "QuickSettings::default_atol")]
    pub atol_min: f64,
}

impl QuickSettings {
    fn default_t_end() -> f64 {
        2.5
    }
    fn default_rtol() -> f64 {
        1e-6
    }
    fn default_atol() -> f64 {
        1e-8
    }
}

impl Default for QuickSettings {
    fn default() -> Self {
        QuickSettings {
            t_end: Self::default_t_end(),
            rtol_min: Self::default_rtol(),
            atol_min: Self::default_atol(),
        }
    }
}

/// A budget cap: runs matching every given filter stop at `t_end` instead of the scenario's.
/// An empty filter matches everything.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cap {
    /// Scenario names.
    #[serde(default)]
    pub scenarios: Vec<String>,
    /// Method names (method files).
    #[serde(default)]
    pub methods: Vec<String>,
    /// Coupled added-mass models.
    #[serde(default)]
    pub added_mass: Vec<String>,
    /// Variants (`coupled`, `decoupled`, `locked`).
    #[serde(default)]
    pub variants: Vec<String>,
    /// `"fixed"`: methods whose file sets `dt`; `"adaptive"`: the others (so new method files
    /// are covered without naming them).
    #[serde(default)]
    pub step: Option<String>,
    /// The shortened final time.
    pub t_end: f64,
    /// Why (shown in the report).
    pub reason: String,
}

impl Cap {
    fn matches(&self, key: &RunKey, method: &MethodConfig) -> bool {
        let ok = |list: &[String], v: &str| list.is_empty() || list.iter().any(|x| x == v);
        let step = match self.step.as_deref() {
            None => true,
            Some("fixed") => method.dt.is_some(),
            Some("adaptive") => method.dt.is_none(),
            Some(_) => false,
        };
        ok(&self.scenarios, &key.scenario)
            && ok(&self.methods, &key.method)
            && ok(&self.added_mass, &key.added_mass)
            && ok(&self.variants, key.variant.name())
            && step
    }

    /// The filters in words.
    pub fn describe(&self) -> String {
        let f = |name: &str, l: &[String]| {
            if l.is_empty() {
                None
            } else {
                Some(format!("{name} {}", l.join(", ")))
            }
        };
        let mut parts: Vec<String> = [
            f("scenarios", &self.scenarios),
            f("methods", &self.methods),
            f("added mass", &self.added_mass),
            f("variants", &self.variants),
        ]
        .into_iter()
        .flatten()
        .collect();
        if let Some(s) = &self.step {
            parts.push(format!("{s}-step methods"));
        }
        if parts.is_empty() {
            parts.push("every run".into());
        }
        format!(
            "t_end = {} for {}: {}",
            self.t_end,
            parts.join("; "),
            self.reason
        )
    }
}

/// What identifies a run of the matrix. `added_mass` is the coupled model; decoupled runs carry
/// `"decoupled"` (they do not depend on it), and `locked` is set for locked runs only.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct RunKey {
    pub scenario: String,
    pub method: String,
    pub added_mass: String,
    pub variant: Variant,
    pub locked: Option<LockedMomentum>,
}

impl RunKey {
    /// `fig05 / rk45 / far-field / locked (bodies)`.
    pub fn label(&self) -> String {
        format!(
            "{} / {} / {} / {}",
            self.scenario,
            self.method,
            self.added_mass,
            variant_label(self.variant, self.locked)
        )
    }
}

/// `coupled`, `decoupled`, `locked (total)`, `locked (bodies)`.
pub fn variant_label(v: Variant, locked: Option<LockedMomentum>) -> String {
    match (v, locked) {
        (Variant::Locked, Some(m)) => format!("locked ({})", m.name()),
        (v, _) => v.name().to_string(),
    }
}

/// One run of the matrix, with any budget note (quick mode, cap).
#[derive(Debug, Clone)]
pub struct Job {
    pub key: RunKey,
    pub spec: RunSpec,
    /// Set when the run was shortened or coarsened.
    pub note: Option<String>,
    /// The budget cap's `t_end`, when a cap shortened the run.
    pub capped: Option<f64>,
}

/// A finished run of the matrix: the result or the error message.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub key: RunKey,
    pub spec: RunSpec,
    pub note: Option<String>,
    /// The budget cap's `t_end`, when a cap shortened the run.
    pub capped: Option<f64>,
    pub result: std::result::Result<Arc<RunResult>, String>,
    /// The first run of the batch with the same fingerprint, when this one reused it.
    pub reused_from: Option<RunKey>,
}

/// Added-mass models the report sweeps: the registry minus `decoupled` (a variant).
pub fn coupled_models() -> Vec<String> {
    crate::added_mass::NAMES
        .iter()
        .filter(|n| **n != "decoupled")
        .map(|s| s.to_string())
        .collect()
}

/// Number of samples that keeps the output spacing of `samples` over `t_end` when the run is cut
/// at `t_new` (at least 11).
pub fn scaled_samples(samples: usize, t_end: f64, t_new: f64) -> usize {
    if t_new >= t_end {
        return samples;
    }
    let n = ((samples - 1) as f64 * t_new / t_end).round() as usize + 1;
    n.max(11)
}

/// Coarsen a method for quick mode (adaptive tolerances only).
pub fn quick_method(m: &MethodConfig, q: &QuickSettings) -> MethodConfig {
    let mut m = m.clone();
    if m.dt.is_none() {
        m.rtol = Some(m.rtol.unwrap_or(1e-10).max(q.rtol_min));
        m.atol = Some(m.atol.unwrap_or(1e-12).max(q.atol_min));
    }
    m
}

/// The run matrix for `scenarios` × `methods` × `models`.
pub fn plan(
    scenarios: &[Scenario],
    methods: &[MethodConfig],
    models: &[String],
    caps: &[Cap],
    quick: Option<&QuickSettings>,
) -> Vec<Job> {
    let mut jobs = Vec::new();
    for sc in scenarios {
        for m in methods {
            for (k, model) in models.iter().enumerate() {
                for &v in &sc.variants {
                    let mappings: Vec<Option<LockedMomentum>> = match v {
                        Variant::Locked => sc.locked_momentum.iter().map(|m| Some(*m)).collect(),
                        _ => vec![None],
                    };
                    if v == Variant::Decoupled && k > 0 {
                        continue; // independent of the coupled model: once per method
                    }
                    for lm in mappings {
                        let key = RunKey {
                            scenario: sc.name.clone(),
                            method: m.name.clone(),
                            added_mass: if v == Variant::Decoupled {
                                "decoupled".into()
                            } else {
                                model.clone()
                            },
                            variant: v,
                            locked: lm,
                        };
                        jobs.push(make_job(sc, m, model, key, caps, quick));
                    }
                }
            }
        }
    }
    jobs
}

fn make_job(
    sc: &Scenario,
    m: &MethodConfig,
    model: &str,
    key: RunKey,
    caps: &[Cap],
    quick: Option<&QuickSettings>,
) -> Job {
    let method = match quick {
        Some(q) => quick_method(m, q),
        None => m.clone(),
    };
    let mut spec = RunSpec::new(sc.clone(), method, key.variant);
    spec.added_mass = if key.variant == Variant::Decoupled {
        "decoupled".into()
    } else {
        model.to_string()
    };
    spec.locked_momentum = key.locked.unwrap_or_default();
    let mut notes = Vec::new();
    let mut capped = None;
    if let Some(cap) = caps.iter().find(|c| c.matches(&key, m)) {
        if cap.t_end < spec.t_end {
            capped = Some(cap.t_end);
            notes.push(format!(
                "capped at t = {} of {} ({})",
                cap.t_end, spec.t_end, cap.reason
            ));
            spec.samples = scaled_samples(spec.samples, spec.t_end, cap.t_end);
            spec.t_end = cap.t_end;
        }
    }
    if let Some(q) = quick {
        if q.t_end < spec.t_end {
            spec.samples = scaled_samples(spec.samples, spec.t_end, q.t_end);
            spec.t_end = q.t_end;
        }
        notes.push("quick".into());
    }
    Job {
        key,
        spec,
        note: (!notes.is_empty()).then(|| notes.join("; ")),
        capped,
    }
}

/// Everything that determines the numbers of a run (not the names it is filed under).
pub fn fingerprint(spec: &RunSpec) -> String {
    let sc = &spec.scenario;
    let model = if spec.variant == Variant::Decoupled {
        "decoupled"
    } else {
        spec.added_mass.as_str()
    };
    let method = MethodConfig {
        name: String::new(),
        ..spec.method.clone()
    };
    let energy_from = sc
        .energy_from
        .as_ref()
        .map(|p| std::fs::canonicalize(p).unwrap_or_else(|_| p.clone()));
    let locked = (spec.variant == Variant::Locked).then_some(spec.locked_momentum);
    format!(
        "{:?}|{:?}|{:?}|{}|{:?}|{:?}|{:?}|{:?}|{:016x}|{}",
        sc.ring,
        sc.initial,
        energy_from,
        model,
        spec.order,
        method,
        spec.variant,
        locked,
        spec.t_end.to_bits(),
        spec.samples
    )
}

/// One progress bar for a whole sweep on standard error, drawn only when it is a terminal.
#[derive(Clone)]
pub struct Progress(Option<indicatif::ProgressBar>);

impl Progress {
    /// A bar of `total` runs (hidden unless standard error is a terminal and `enabled`).
    pub fn new(total: u64, enabled: bool) -> Progress {
        if !enabled || !std::io::stderr().is_terminal() {
            return Progress(None);
        }
        let pb = indicatif::ProgressBar::new(total);
        pb.set_style(
            indicatif::ProgressStyle::with_template(
                "report [{bar:40}] {pos}/{len} runs, {elapsed} elapsed, eta {eta}  {msg}",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        Progress(Some(pb))
    }

    /// No bar.
    pub fn hidden() -> Progress {
        Progress(None)
    }

    fn done(&self, what: &str) {
        if let Some(pb) = &self.0 {
            pb.set_message(what.to_string());
            pb.inc(1);
        }
    }

    pub fn finish(&self) {
        if let Some(pb) = &self.0 {
            pb.finish_and_clear();
        }
    }
}

/// A run to execute, with the label the progress bar shows.
#[derive(Debug, Clone)]
pub struct Task {
    pub label: String,
    pub spec: RunSpec,
}

/// Result of [`run_tasks`] for one task: the shared result or the error message, and the index
/// of the first task with the same fingerprint when this one reused it.
pub type TaskResult = (std::result::Result<Arc<RunResult>, String>, Option<usize>);

/// Number of distinct runs among `tasks` (what [`run_tasks`] actually executes).
pub fn distinct_runs(tasks: &[Task]) -> usize {
    let mut seen = std::collections::HashSet::new();
    tasks
        .iter()
        .filter(|t| seen.insert(fingerprint(&t.spec)))
        .count()
}

fn cost_estimate(spec: &RunSpec) -> f64 {
    // The multipole series costs far more per evaluation than the closed-form models.
    let model = if spec.variant == Variant::Decoupled || spec.added_mass == "far-field" {
        1.0
    } else {
        30.0
    };
    let tol = match spec.method.dt {
        Some(dt) => 1.0 / dt,
        None => spec.method.rtol.unwrap_or(1e-10).powf(-0.2),
    };
    spec.t_end * model * tol
}

/// Execute every distinct run of `tasks` in parallel (longest first), one progress tick each.
/// The output is in the order of `tasks` and does not depend on the scheduling.
pub fn run_tasks(tasks: &[Task], progress: &Progress) -> Vec<TaskResult> {
    let mut first: HashMap<String, usize> = HashMap::new();
    let mut origin = Vec::with_capacity(tasks.len());
    let mut unique: Vec<usize> = Vec::new();
    for (i, t) in tasks.iter().enumerate() {
        let f = fingerprint(&t.spec);
        match first.get(&f) {
            Some(&j) => origin.push(Some(j)),
            None => {
                first.insert(f, i);
                unique.push(i);
                origin.push(None);
            }
        }
    }
    let mut order = unique.clone();
    order.sort_by(|&a, &b| {
        cost_estimate(&tasks[b].spec)
            .partial_cmp(&cost_estimate(&tasks[a].spec))
            .unwrap_or(std::cmp::Ordering::Equal)
            .then(a.cmp(&b))
    });
    let done: Vec<(usize, std::result::Result<Arc<RunResult>, String>)> = order
        .par_iter()
        .with_max_len(1)
        .map(|&i| {
            let t = &tasks[i];
            let r =
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| execute(&t.spec, None)));
            let r = match r {
                Ok(Ok(r)) => Ok(Arc::new(r)),
                Ok(Err(e)) => Err(e.to_string()),
                Err(p) => Err(format!(
                    "panic: {}",
                    p.downcast_ref::<String>()
                        .cloned()
                        .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                        .unwrap_or_else(|| "unknown".into())
                )),
            };
            progress.done(&t.label);
            (i, r)
        })
        .collect();
    let mut by_index: HashMap<usize, std::result::Result<Arc<RunResult>, String>> =
        done.into_iter().collect();
    let mut out: Vec<Option<TaskResult>> = vec![None; tasks.len()];
    for &i in &unique {
        out[i] = Some((by_index.remove(&i).expect("every unique run done"), None));
    }
    for i in 0..tasks.len() {
        if let Some(j) = origin[i] {
            let r = out[j].as_ref().expect("origin ran").0.clone();
            out[i] = Some((r, Some(j)));
        }
    }
    out.into_iter().map(|o| o.expect("filled")).collect()
}

/// Execute the jobs of [`plan`].
pub fn execute_jobs(jobs: &[Job], progress: &Progress) -> Vec<Outcome> {
    let tasks: Vec<Task> = jobs
        .iter()
        .map(|j| Task {
            label: j.key.label(),
            spec: j.spec.clone(),
        })
        .collect();
    let results = run_tasks(&tasks, progress);
    outcomes(jobs, results)
}

/// Pair jobs with the results of [`run_tasks`] on their tasks (same order).
pub fn outcomes(jobs: &[Job], results: Vec<TaskResult>) -> Vec<Outcome> {
    jobs.iter()
        .zip(results)
        .map(|(j, (result, from))| Outcome {
            key: j.key.clone(),
            spec: j.spec.clone(),
            note: j.note.clone(),
            capped: j.capped,
            result,
            reused_from: from.map(|k| jobs[k].key.clone()),
        })
        .collect()
}

/// Look-up of outcomes by key.
pub struct Results<'a> {
    map: HashMap<&'a RunKey, &'a Outcome>,
}

impl<'a> Results<'a> {
    pub fn new(outcomes: &'a [Outcome]) -> Results<'a> {
        Results {
            map: outcomes.iter().map(|o| (&o.key, o)).collect(),
        }
    }

    /// The outcome of `scenario / method / model / variant (mapping)`; `model` is the coupled
    /// model (ignored for the decoupled variant), `mapping` is ignored unless `variant` is locked.
    pub fn get(
        &self,
        scenario: &str,
        method: &str,
        model: &str,
        variant: Variant,
        mapping: LockedMomentum,
    ) -> Option<&'a Outcome> {
        let key = RunKey {
            scenario: scenario.into(),
            method: method.into(),
            added_mass: if variant == Variant::Decoupled {
                "decoupled".into()
            } else {
                model.into()
            },
            variant,
            locked: (variant == Variant::Locked).then_some(mapping),
        };
        self.map.get(&key).copied()
    }
}
