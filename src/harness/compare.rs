//! Methods compared at matched accuracy (the compare bench, `benches/compare.rs`): for each
//! scenario (coupled variant, to its `run.t_end`), method and accuracy level (max-norm error of
//! the final coordinates `q` against a reference run), the loosest step or tolerance that
//! reaches the level ([`calibrate`], written to `benches/compare/settings.toml` by
//! `examples/calibrate_compare.rs`), then the wall time of a whole run at that setting
//! ([`time`], or criterion in the bench). Methods and models are values, so a method or model of
//! one's own is compared like the built-in ones ([`crate::harness::Harness::compare`]).
//!
//! Search: fixed-step methods from dt = 0.5 by halving down to [`DT_MIN`], then refined by
//! factors 2^(1/4); adaptive methods at rtol = 10^(−k/2), k = 6..28, atol = rtol/100.

use super::run::{execute, RunSpec};
use super::scenario::Scenario;
use crate::added_mass::AddedMass;
use crate::integrators::{Method, StepControl};
use crate::model::Variant;
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use std::time::Instant;

/// Accuracy levels of the bench: max-norm error of the final `q` against the reference.
pub const LEVELS: [f64; 3] = [1e-6, 1e-8, 1e-10];
/// Smallest step tried (below it a run of t = 100 costs more than 10⁵ steps).
pub const DT_MIN: f64 = 1e-3;

/// The settings of a comparison (`benches/compare/settings.toml`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CompareFile {
    /// How the reference solutions were computed.
    pub reference: String,
    /// One line per scenario, method and level.
    pub entry: Vec<Entry>,
}

/// The loosest setting of one method that reaches one accuracy level on one scenario.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Entry {
    /// Scenario name.
    pub scenario: String,
    /// Method name (a method file stem in `methods/` for the bench).
    pub method: String,
    /// Added-mass model (default and omitted: `far-field`).
    #[serde(default = "far_field", skip_serializing_if = "is_far_field")]
    pub added_mass: String,
    /// Accuracy level.
    pub level: f64,
    /// The chosen step (fixed-step methods) ...
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt: Option<f64>,
    /// ... or relative tolerance (adaptive; `atol = rtol / 100`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rtol: Option<f64>,
    /// Final-position error of that setting against the reference; absent when the level was
    /// not reached within the search range (then neither `dt` nor `rtol` is given).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<f64>,
}

fn far_field() -> String {
    "far-field".into()
}

fn is_far_field(s: &str) -> bool {
    s == "far-field"
}

/// `m` at step `dt` or tolerance `rtol` (atol = rtol/100), whichever applies (`m` itself when
/// it cannot change its step).
pub fn with_setting(m: &Arc<dyn Method>, dt: Option<f64>, rtol: Option<f64>) -> Arc<dyn Method> {
    let control = match (m.control(), dt, rtol) {
        (StepControl::Fixed { .. }, Some(dt), _) => StepControl::Fixed { dt },
        (StepControl::Adaptive { .. }, _, Some(r)) => StepControl::Adaptive {
            rtol: r,
            atol: r * 1e-2,
        },
        _ => return m.clone(),
    };
    m.with_control(m.name(), control)
        .unwrap_or_else(|| m.clone())
}

/// Final state of a coupled run of `sc` to its `t_end` under `model` (`None` if the run failed,
/// e.g. a Newton solve at a step too large).
pub fn final_state(
    sc: &Scenario,
    m: Arc<dyn Method>,
    model: &Arc<dyn AddedMass>,
) -> Option<Vec<f64>> {
    let mut spec = RunSpec::new(sc.clone(), m, Variant::Coupled);
    spec.added_mass = sc.model_for(model);
    spec.samples = 2;
    execute(&spec).ok().map(|r| r.output.final_state)
}

/// Max-norm error of the final `q` against `reference` (infinite if the run failed).
pub fn q_error(
    sc: &Scenario,
    m: Arc<dyn Method>,
    model: &Arc<dyn AddedMass>,
    reference: &[f64],
) -> f64 {
    let d = sc.ring.dof();
    match final_state(sc, m, model) {
        Some(y) => y[..d]
            .iter()
            .zip(reference)
            .fold(0.0, |e, (a, b)| e.max((a - b).abs())),
        None => f64::INFINITY,
    }
}

/// The largest `dt` with error ≤ `level`, and that error.
fn search_dt(err: &dyn Fn(Option<f64>, Option<f64>) -> f64, level: f64) -> Option<(f64, f64)> {
    let mut dt = 0.5;
    let mut e = err(Some(dt), None);
    while e > level {
        dt /= 2.0;
        if dt < DT_MIN {
            return None;
        }
        e = err(Some(dt), None);
    }
    // Refine inside (dt, 2 dt] by factors 2^(1/4): the largest that still meets the level.
    for k in [3, 2, 1] {
        let cand = dt * 2f64.powf(k as f64 / 4.0);
        if cand <= 0.5 {
            let ec = err(Some(cand), None);
            if ec <= level {
                return Some((cand, ec));
            }
        }
    }
    Some((dt, e))
}

/// The loosest `rtol = 10^(−k/2)` with error ≤ `level`, and that error.
fn search_rtol(err: &dyn Fn(Option<f64>, Option<f64>) -> f64, level: f64) -> Option<(f64, f64)> {
    (6..=28)
        .map(|k| 10f64.powf(-(k as f64) / 2.0))
        .map(|rtol| (rtol, err(None, Some(rtol))))
        .find(|&(_, e)| e <= level)
}

/// The entry of `m` on `sc` under `model` at `level` against the final `q` `reference`.
pub fn search(
    sc: &Scenario,
    m: &Arc<dyn Method>,
    model: &Arc<dyn AddedMass>,
    level: f64,
    reference: &[f64],
) -> Entry {
    let err = |dt, rtol| q_error(sc, with_setting(m, dt, rtol), model, reference);
    let fixed = matches!(m.control(), StepControl::Fixed { .. });
    let found = if fixed {
        search_dt(&err, level)
    } else {
        search_rtol(&err, level)
    };
    Entry {
        scenario: sc.name.clone(),
        method: m.name().to_string(),
        added_mass: model.name().to_string(),
        level,
        dt: found.filter(|_| fixed).map(|f| f.0),
        rtol: found.filter(|_| !fixed).map(|f| f.0),
        error: found.map(|f| f.1),
    }
}

/// The entries of every scenario × model × method × level; `reference(dt)` is the reference
/// method at step `dt` (run at `dt` and, for its own error, at `2 dt`). `None` when a reference
/// run fails.
pub fn calibrate(
    scenarios: &[Scenario],
    methods: &[Arc<dyn Method>],
    models: &[Arc<dyn AddedMass>],
    levels: &[f64],
    reference: &dyn Fn(f64) -> Arc<dyn Method>,
    dt: f64,
) -> Option<CompareFile> {
    let (mut entry, mut notes) = (Vec::new(), Vec::new());
    for sc in scenarios {
        let d = sc.ring.dof();
        for model in models {
            let r = final_state(sc, reference(dt), model)?;
            let own = q_error(sc, reference(2.0 * dt), model, &r[..d]);
            notes.push(format!(
                "{}{}: |q(dt {}) − q(dt {dt})| = {own:.1e}",
                sc.name,
                if is_far_field(model.name()) {
                    String::new()
                } else {
                    format!(" {}", model.name())
                },
                2.0 * dt
            ));
            for m in methods {
                for &level in levels {
                    entry.push(search(sc, m, model, level, &r[..d]));
                }
            }
        }
    }
    let name = reference(dt).record().family();
    let names: Vec<&str> = models.iter().map(|m| m.name()).collect();
    Some(CompareFile {
        reference: format!(
            "coupled, {}, t = run.t_end; error = max |q − q_ref| at t_end; q_ref: {name} dt = {dt} ({})",
            names.join(", "),
            notes.join("; ")
        ),
        entry,
    })
}

/// Median wall time (s) of `repeats` whole runs of each reached entry, in the order of `file`
/// (methods and models looked up by name; entries without a setting or a method are skipped).
pub fn time(
    file: &CompareFile,
    scenarios: &[Scenario],
    methods: &[Arc<dyn Method>],
    models: &[Arc<dyn AddedMass>],
    repeats: usize,
) -> Vec<(Entry, f64)> {
    let mut out = Vec::new();
    for e in file.entry.iter().filter(|e| e.error.is_some()) {
        let sc = scenarios.iter().find(|s| s.name == e.scenario);
        let m = methods.iter().find(|m| m.name() == e.method);
        let model = models.iter().find(|m| m.name() == e.added_mass);
        let (Some(sc), Some(m), Some(model)) = (sc, m, model) else {
            continue;
        };
        let m = with_setting(m, e.dt, e.rtol);
        let mut t: Vec<f64> = (0..repeats.max(1))
            .map(|_| {
                let clock = Instant::now();
                let _ = final_state(sc, m.clone(), model);
                clock.elapsed().as_secs_f64()
            })
            .collect();
        t.sort_by(f64::total_cmp);
        out.push((e.clone(), t[t.len() / 2]));
    }
    out
}
