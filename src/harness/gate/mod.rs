//! `hydroring gate`: a short, gated subset of runs ([`config`], `validation/gates.toml`) whose
//! metrics ([`metrics`]) are compared ([`compare`]) with thresholds that encode theory and with
//! committed baselines (`validation/baselines.toml`).
//!
//! A metric passes when it is at most its theory threshold (if the entry gives one) and at most
//! `factor · baseline + floor` (accuracy metrics) or `cost_factor · baseline` (cost metrics: steps,
//! RHS evaluations, Newton iterations). A missing baseline, a failed run or an unknown method,
//! model, variant or metric is never skipped: the first two are violations, the others bad input.
//! `--bless` rewrites the baselines from the current code (never the thresholds); theory
//! thresholds are still checked.

pub mod compare;
pub mod config;
pub mod metrics;

use crate::error::Result;
use crate::harness::execute::{distinct_runs, run_tasks, Task};
use crate::harness::report::Harness;
use crate::harness::run::progress::BatchProgress;
use crate::harness::run::RunResult;
pub use compare::table;
use compare::{judge, limit, read_baselines, write_baselines, Baselines, Row};
use config::{Gate, Gates, Regression};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What `hydroring gate` was asked to do.
#[derive(Debug, Clone)]
pub struct GateOptions {
    /// The gates file.
    pub gates: PathBuf,
    /// Default: `baselines.toml` beside the gates file.
    pub baselines: Option<PathBuf>,
    /// Directory of method files.
    pub methods_dir: PathBuf,
    /// Rewrite the baselines.
    pub bless: bool,
    /// Show the progress bar.
    pub progress: bool,
}

/// How the gate runs besides its gates file.
#[derive(Debug, Clone, Default)]
pub struct GateRun {
    /// Default: `baselines.toml` beside the gates file.
    pub baselines: Option<PathBuf>,
    /// Directory of method files for names the harness has no method for (default `methods`).
    pub methods_dir: Option<PathBuf>,
    /// Rewrite the baselines.
    pub bless: bool,
}

/// Result of a gate run.
#[derive(Debug, Clone)]
pub struct GateOutcome {
    /// One row per gate × metric.
    pub rows: Vec<Row>,
    /// Rows that failed.
    pub violations: usize,
    /// Notes (stale baselines, improvements, blessing).
    pub notes: Vec<String>,
    /// `(gate id, theory)`.
    pub theory: Vec<(String, String)>,
}

/// The rows of one gate whose run succeeded; the measured values go into `entry`.
fn gate_rows(
    g: &Gate,
    r: &RunResult,
    base: Option<&BTreeMap<String, f64>>,
    reg: &Regression,
    bless: bool,
    entry: &mut BTreeMap<String, f64>,
    notes: &mut Vec<String>,
) -> Vec<Row> {
    let mut rows = Vec::new();
    for &(m, thr) in &g.metrics {
        let value = m.value(r);
        let baseline = base.and_then(|b| b.get(m.name())).copied();
        if let Some(v) = value.filter(|v| v.is_finite()) {
            entry.insert(m.name().to_string(), v);
        }
        let (ok, verdict, note) = judge(m, thr, value, baseline, reg, bless);
        notes.extend(note.map(|n| format!("{} {n}", g.id)));
        rows.push(Row {
            gate: g.id.clone(),
            metric: m.name().to_string(),
            value,
            threshold: thr,
            baseline,
            limit: limit(m, baseline, reg),
            ok,
            verdict,
        });
    }
    rows
}

fn failed_row(g: &Gate, e: &str) -> Row {
    Row {
        gate: g.id.clone(),
        metric: "run".into(),
        value: None,
        threshold: None,
        baseline: None,
        limit: None,
        ok: false,
        verdict: format!("RUN FAILED: {e}"),
    }
}

/// Run the gates of the command line: [`run_with`] of a [`Harness`] without methods or models
/// of its own (every name resolves to a method file or a built-in model).
pub fn run(opts: &GateOptions) -> Result<GateOutcome> {
    let run = GateRun {
        baselines: opts.baselines.clone(),
        methods_dir: Some(opts.methods_dir.clone()),
        bless: opts.bless,
    };
    Harness::new()
        .progress(opts.progress)
        .gate(&opts.gates, &run)
}

/// Run the gates of the file `gates_file` with the methods and models of `h` ([`Harness::gate`]).
pub fn run_with(h: &Harness, gates_file: &Path, opts: &GateRun) -> Result<GateOutcome> {
    let methods_dir = opts.methods_dir.clone().unwrap_or_else(|| "methods".into());
    let names = config::Resolver {
        methods: &h.methods,
        methods_dir: &methods_dir,
        models: &h.models,
    };
    let gates = Gates::load_with(gates_file, &names)?;
    let baseline_path = opts.baselines.clone().unwrap_or_else(|| {
        gates_file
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
    let progress = BatchProgress::new(distinct_runs(&tasks) as u64, h.progress);
    let results = run_tasks(&tasks, &progress);
    progress.finish();
    let (mut rows, mut notes, mut blessed) = (Vec::new(), Vec::new(), Baselines::new());
    for (g, (res, _)) in gates.gates.iter().zip(&results) {
        let base = baselines.get(&g.id);
        match res {
            Err(e) => {
                rows.push(failed_row(g, e));
                if let Some(b) = base {
                    blessed.insert(g.id.clone(), b.clone()); // keep the old baseline
                }
            }
            Ok(r) => {
                let mut entry = BTreeMap::new();
                rows.extend(gate_rows(
                    g,
                    r,
                    base,
                    &gates.regression,
                    opts.bless,
                    &mut entry,
                    &mut notes,
                ));
                blessed.insert(g.id.clone(), entry);
            }
        }
    }
    for id in baselines
        .keys()
        .filter(|id| !gates.gates.iter().any(|g| &g.id == *id))
    {
        notes.push(format!(
            "baseline entry {id:?} has no gate in {} (ignored{})",
            gates.path.display(),
            if opts.bless { ", dropped" } else { "" }
        ));
    }
    if opts.bless {
        write_baselines(&baseline_path, &blessed)?;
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
