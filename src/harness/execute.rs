//! The one parallel executor of the harness (rayon), shared by the report and the gate: every
//! batch of runs goes through [`run_tasks`].
//!
//! - Deduplication: runs are identified by a [`RunSpec::fingerprint`] of everything that determines their
//!   numbers (ring, initial state, model, order, method parameters, variant, mapping, `t_end`,
//!   samples, work budget), so a scenario with `base = "fig02.toml"` and identical parameters reuses its base's
//!   runs instead of recomputing them.
//! - Failures: a run that fails (collision, loss of positive definiteness, a failed Newton solve,
//!   even a panic inside an integrator) becomes an `Err(message)` result; it never aborts a batch.
//! - Results: a batch's runs are keyed by [`RunKey`] (scenario, method, model, variant, mapping);
//!   each finished run is an [`Outcome`], looked up by key in [`Results`].
//! - Order: the longest runs (by an estimate, or named by the caller) start first, taken from one
//!   shared queue; the output is in the order of the tasks.

use super::cache::RunCache;
use super::run::progress::BatchProgress;
use super::run::{execute, RunResult, RunSpec};
use crate::integrators::StepControl;
use crate::model::{LockedMomentum, Variant};
use rayon::prelude::*;
use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

/// A run to execute, with the label the progress bar shows.
#[derive(Debug, Clone)]
pub struct Task {
    /// Shown by the progress bar.
    pub label: String,
    /// The run.
    pub spec: RunSpec,
}

/// Result of [`run_tasks`] for one task: the shared result or the error message, and the index
/// of the first task with the same fingerprint when this one reused it.
pub type TaskResult = (std::result::Result<Arc<RunResult>, String>, Option<usize>);

/// The distinct runs among `tasks` (what [`run_tasks`] actually executes): the first task of
/// each fingerprint.
pub fn unique_tasks(tasks: &[Task]) -> impl Iterator<Item = &Task> {
    let mut seen = std::collections::HashSet::new();
    tasks
        .iter()
        .filter(move |t| seen.insert(t.spec.fingerprint()))
}

/// Number of distinct runs among `tasks` (what [`run_tasks`] actually executes).
pub fn distinct_runs(tasks: &[Task]) -> usize {
    unique_tasks(tasks).count()
}

/// The expected cost of a run (arbitrary units, for ordering and the progress ETA): `t_end` ×
/// the model's cost per evaluation (a model with its own velocity solve, the multipole series,
/// ≈ 30 × the closed forms) × the steps per unit time (`1/dt`, or `rtol^(-1/5)` for adaptive
/// methods).
pub fn cost_estimate(spec: &RunSpec) -> f64 {
    let model = if spec.model_used().solves_velocity() {
        30.0
    } else {
        1.0
    };
    let tol = match spec.method.control() {
        StepControl::Fixed { dt } => 1.0 / dt,
        StepControl::Adaptive { rtol, .. } => rtol.powf(-0.2),
    };
    spec.t_end * model * tol
}

/// Execute every distinct run of `tasks` in parallel (longest first), one progress tick each.
/// The output is in the order of `tasks` and does not depend on the scheduling.
pub fn run_tasks(tasks: &[Task], progress: &BatchProgress) -> Vec<TaskResult> {
    run_tasks_first(tasks, 0..0, progress)
}

/// [`run_tasks`], with the tasks of `first` started before all others (the report's long runs):
/// each worker thread takes the next run of one shared queue, so the order is kept exactly
/// (rayon's splitting of a slice would start its halves at once).
pub fn run_tasks_first(
    tasks: &[Task],
    first: std::ops::Range<usize>,
    progress: &BatchProgress,
) -> Vec<TaskResult> {
    run_tasks_cached(tasks, first, progress, None)
}

/// [`run_tasks_first`] through a run cache: a run found in `cache` is read back instead of
/// computed, and a computed one is stored in it ([`RunCache`]).
pub fn run_tasks_cached(
    tasks: &[Task],
    first: std::ops::Range<usize>,
    progress: &BatchProgress,
    cache: Option<&RunCache>,
) -> Vec<TaskResult> {
    let mut first_seen: HashMap<String, usize> = HashMap::new();
    let mut origin = Vec::with_capacity(tasks.len());
    let mut unique: Vec<usize> = Vec::new();
    for (i, t) in tasks.iter().enumerate() {
        let f = t.spec.fingerprint();
        match first_seen.get(&f) {
            Some(&j) => origin.push(Some(j)),
            None => {
                first_seen.insert(f, i);
                unique.push(i);
                origin.push(None);
            }
        }
    }
    let mut order = unique.clone();
    order.sort_by(|&a, &b| {
        first
            .contains(&b)
            .cmp(&first.contains(&a))
            .then(
                cost_estimate(&tasks[b].spec)
                    .partial_cmp(&cost_estimate(&tasks[a].spec))
                    .unwrap_or(std::cmp::Ordering::Equal),
            )
            .then(a.cmp(&b))
    });
    let next = AtomicUsize::new(0);
    let done: Vec<(usize, std::result::Result<Arc<RunResult>, String>)> = (0
        ..rayon::current_num_threads())
        .into_par_iter()
        .with_max_len(1)
        .flat_map_iter(|_| {
            std::iter::from_fn(|| {
                let &i = order.get(next.fetch_add(1, Ordering::Relaxed))?;
                let r = run_cached(&tasks[i].spec, cache);
                progress.done(&tasks[i].label);
                Some((i, r))
            })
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

/// One run, from `cache` if it holds it (a computed run is stored there).
fn run_cached(
    spec: &RunSpec,
    cache: Option<&RunCache>,
) -> std::result::Result<Arc<RunResult>, String> {
    let Some(cache) = cache else {
        return run_one(spec);
    };
    if let Some(r) = cache.get(spec) {
        return Ok(Arc::new(r));
    }
    let r = run_one(spec)?;
    cache.put(spec, &r);
    Ok(r)
}

/// One run; a panic inside becomes an error message.
fn run_one(spec: &RunSpec) -> std::result::Result<Arc<RunResult>, String> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| execute(spec))) {
        Ok(Ok(r)) => Ok(Arc::new(r)),
        Ok(Err(e)) => Err(e.to_string()),
        Err(p) => Err(format!(
            "panic: {}",
            p.downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown".into())
        )),
    }
}

/// What identifies a run of the matrix. `added_mass` is the coupled model's name; decoupled runs
/// carry `decoupled` (they do not depend on it), and `locked` is set for locked runs only.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct RunKey {
    /// Scenario name.
    pub scenario: String,
    /// Method name.
    pub method: String,
    /// Coupled model's name (`decoupled` for decoupled runs).
    pub added_mass: String,
    /// Variant.
    pub variant: Variant,
    /// Locked mapping (locked runs only).
    pub locked: Option<LockedMomentum>,
}

impl RunKey {
    /// The key of `scenario / method / model / variant (mapping)`; `model` is the coupled model
    /// (ignored for the decoupled variant), `mapping` is ignored unless `variant` is locked.
    pub fn new(
        scenario: &str,
        method: &str,
        model: &str,
        variant: Variant,
        mapping: LockedMomentum,
    ) -> RunKey {
        RunKey {
            scenario: scenario.into(),
            method: method.into(),
            added_mass: if variant == Variant::Decoupled {
                crate::added_mass::Model::Decoupled.name().to_string()
            } else {
                model.to_string()
            },
            variant,
            locked: (variant == Variant::Locked).then_some(mapping),
        }
    }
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

/// A finished run of the matrix: the result or the error message.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// What identifies the run.
    pub key: RunKey,
    /// The run as executed (after budget and quick mode).
    pub spec: RunSpec,
    /// Set when the run was shortened or coarsened.
    pub note: Option<String>,
    /// The budget cap's `t_end`, when a cap shortened the run.
    pub capped: Option<f64>,
    /// The shared result or the error message.
    pub result: std::result::Result<Arc<RunResult>, String>,
    /// The first run of the batch with the same fingerprint, when this one reused it.
    pub reused_from: Option<RunKey>,
}

/// Look-up of outcomes by key.
pub struct Results<'a> {
    map: HashMap<&'a RunKey, &'a Outcome>,
}

impl<'a> Results<'a> {
    /// Look-up over `outcomes`.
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
        let key = RunKey::new(scenario, method, model, variant, mapping);
        self.map.get(&key).copied()
    }
}
