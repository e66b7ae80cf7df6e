//! The run matrix of `hydroring report`: every scenario × method file × added-mass model ×
//! the scenario's variants (× both locked mappings where the scenario lists them), executed by
//! [`crate::harness::execute`] and looked up by its [`Results`].
//!
//! - Models: the coupled added-mass models given (the command line: every [`Model`] except
//!   `decoupled`, which is a variant: a decoupled run does not depend on the coupled model and is
//!   run once per scenario × method). Methods and models are values ([`Method`],
//!   [`AddedMass`]), keyed by their names.
//! - Budget: `--quick` cuts every run at `quick.t_end` and coarsens adaptive tolerances; `[[cap]]`
//!   entries of the settings file shorten named slow combinations. Both are recorded per run and
//!   listed in the report.

use crate::added_mass::{AddedMass, Model};
use crate::harness::cache::RunCache;
use crate::harness::execute::{distinct_runs, run_tasks_cached, Task, TaskResult};
use crate::harness::execute::{Outcome, RunKey};
use crate::harness::run::progress::BatchProgress;
use crate::harness::run::RunSpec;
use crate::harness::scenario::Scenario;
use crate::integrators::{Method, MethodConfig, StepControl};
use crate::model::{LockedMomentum, Variant};
use serde::{Deserialize, Serialize};
use std::path::Path;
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
    pub added_mass: Vec<Model>,
    /// Variants.
    #[serde(default)]
    pub variants: Vec<Variant>,
    /// `"fixed"`: methods whose file sets `dt`; `"adaptive"`: the others (so new method files
    /// are covered without naming them).
    #[serde(default)]
    pub step: Option<Step>,
    /// The shortened final time.
    pub t_end: f64,
    /// Why (shown in the report).
    pub reason: String,
}

/// Step control of a method, for the cap filter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Step {
    /// Method files that set `dt`.
    Fixed,
    /// The others.
    Adaptive,
}

impl Step {
    fn name(self) -> &'static str {
        match self {
            Step::Fixed => "fixed",
            Step::Adaptive => "adaptive",
        }
    }
}

fn any_or<T: PartialEq>(list: &[T], v: &T) -> bool {
    list.is_empty() || list.contains(v)
}

impl Cap {
    fn matches(&self, key: &RunKey, method: &dyn Method) -> bool {
        let fixed = matches!(method.control(), StepControl::Fixed { .. });
        let step = match self.step {
            None => true,
            Some(Step::Fixed) => fixed,
            Some(Step::Adaptive) => !fixed,
        };
        let model = self.added_mass.is_empty()
            || self.added_mass.iter().any(|m| m.name() == key.added_mass);
        any_or(&self.scenarios, &key.scenario)
            && any_or(&self.methods, &key.method)
            && model
            && any_or(&self.variants, &key.variant)
            && step
    }

    /// The filters in words.
    pub fn describe(&self) -> String {
        fn f<T: ToString>(name: &str, l: &[T]) -> Option<String> {
            let l: Vec<String> = l.iter().map(T::to_string).collect();
            (!l.is_empty()).then(|| format!("{name} {}", l.join(", ")))
        }
        let variants: Vec<&str> = self.variants.iter().map(|v| v.name()).collect();
        let mut parts: Vec<String> = [
            f("scenarios", &self.scenarios),
            f("methods", &self.methods),
            f("added mass", &self.added_mass),
            f("variants", &variants),
        ]
        .into_iter()
        .flatten()
        .collect();
        if let Some(s) = self.step {
            parts.push(format!("{}-step methods", s.name()));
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

/// One run of the matrix, with any budget note (quick mode, cap).
#[derive(Debug, Clone)]
pub struct Job {
    /// What identifies the run.
    pub key: RunKey,
    /// The run as executed (after budget and quick mode).
    pub spec: RunSpec,
    /// Set when the run was shortened or coarsened.
    pub note: Option<String>,
    /// The budget cap's `t_end`, when a cap shortened the run.
    pub capped: Option<f64>,
}

/// Added-mass models the command line's report sweeps: the registry minus `decoupled` (a
/// variant), built at the default truncation order.
pub fn coupled_models() -> Vec<Arc<dyn AddedMass>> {
    Model::ALL
        .into_iter()
        .filter(|m| *m != Model::Decoupled)
        .map(|m| m.build(crate::added_mass::Order::Auto))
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

/// Coarsen a method file for quick mode, as [`quick_value`] does.
pub fn quick_method(m: &MethodConfig, q: &QuickSettings) -> MethodConfig {
    let mut m = m.clone();
    if m.dt.is_none() {
        m.rtol = Some(m.rtol.unwrap_or(1e-10).max(q.rtol_min));
        m.atol = Some(m.atol.unwrap_or(1e-12).max(q.atol_min));
    }
    m
}

/// Coarsen a method for quick mode (adaptive tolerances only: `rtol = max(rtol, rtol_min)`,
/// `atol = max(atol, atol_min)`; a method that cannot change them runs as it is).
pub fn quick_value(m: &Arc<dyn Method>, q: &QuickSettings) -> Arc<dyn Method> {
    match m.control() {
        StepControl::Adaptive { rtol, atol } => {
            let coarse = StepControl::Adaptive {
                rtol: rtol.max(q.rtol_min),
                atol: atol.max(q.atol_min),
            };
            m.with_control(m.name(), coarse)
                .unwrap_or_else(|| m.clone())
        }
        StepControl::Fixed { .. } => m.clone(),
    }
}

/// The run matrix for `scenarios` × `methods` × `models` (coupled models).
pub fn plan(
    scenarios: &[Scenario],
    methods: &[Arc<dyn Method>],
    models: &[Arc<dyn AddedMass>],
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
                        let key = RunKey::new(
                            &sc.name,
                            m.name(),
                            model.name(),
                            v,
                            lm.unwrap_or_default(),
                        );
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
    m: &Arc<dyn Method>,
    model: &Arc<dyn AddedMass>,
    key: RunKey,
    caps: &[Cap],
    quick: Option<&QuickSettings>,
) -> Job {
    let method = match quick {
        Some(q) => quick_value(m, q),
        None => m.clone(),
    };
    let mut spec = RunSpec::new(sc.clone(), method, key.variant);
    // A decoupled run does not depend on the coupled model: it carries the decoupled one.
    spec.added_mass = match key.variant {
        Variant::Decoupled => Arc::new(crate::added_mass::Decoupled),
        _ => sc.model_for(model),
    };
    spec.locked_momentum = key.locked.unwrap_or_default();
    let mut notes = Vec::new();
    let mut capped = None;
    if let Some(cap) = caps.iter().find(|c| c.matches(&key, m.as_ref())) {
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

/// The methods named `names` among the report's `methods`, in the order of `names`; a name
/// that is not there becomes a note of the study `study` (and is not run).
pub fn methods_named(
    study: &str,
    names: &[String],
    methods: &[Arc<dyn Method>],
    notes: &mut Vec<String>,
) -> Vec<Arc<dyn Method>> {
    let mut out = Vec::new();
    for name in names {
        match methods.iter().find(|m| m.name() == name) {
            Some(m) => out.push(m.clone()),
            None => notes.push(format!("{study}: no method named {name:?} (not run)")),
        }
    }
    out
}

/// Execute the jobs of [`plan`] for the study `study` (its progress bar's name; drawn when
/// `show`) through the run cache in `cache`, if any.
pub fn execute_jobs(jobs: &[Job], study: &str, show: bool, cache: Option<&Path>) -> Vec<Outcome> {
    let tasks: Vec<Task> = jobs
        .iter()
        .map(|j| Task {
            label: j.key.label(),
            spec: j.spec.clone(),
        })
        .collect();
    let progress = BatchProgress::named(study, "runs", distinct_runs(&tasks) as u64, show);
    let cache = cache.and_then(RunCache::open);
    let results = run_tasks_cached(&tasks, 0..0, &progress, cache.as_ref());
    progress.finish();
    outcomes(jobs, results)
}

/// Pair jobs with the results of [`run_tasks_cached`] on their tasks (same order).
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
