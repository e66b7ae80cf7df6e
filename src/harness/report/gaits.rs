//! The report's gait study, section "Swimming by shape change" (docs/model.md §9): every scenario
//! of the gaits directory (`--gaits DIR`, default `validation/gaits`) under each coupled
//! added-mass model and the settings' `[gaits] methods`, coupled variant, for `cycles` whole
//! periods of its gait. Per run: the motion per cycle against the small-amplitude
//! geometric-phase prediction (`Δs = K · S`, [`crate::model::connection::predicted_step`]), the
//! actuators' work per cycle, the energy balance `max |E − E0 − W|/scale` and the conservation of
//! `h`, `p_x`, `p_y`; the scenarios' checks judged as in the matrix
//! ([`crate::harness::claims`]); the panels they declare; and the comparison with the coasting of
//! the figures' free rings ([`super::locomotion`]): how far the gait carries the ring over a
//! figure's time window against how far that figure's ring coasts.
//!
//! The runs go through the report's run cache. Their scenarios are filed as `gaits/NAME`, so the
//! charts sit under `gaits/` and never meet a figure's of the same name.

use super::locomotion::Locomotion;
use super::matrix::{self, quick_value, scaled_samples, QuickSettings};
use super::Harness;
use crate::added_mass::AddedMass;
use crate::error::{Error, Result};
use crate::harness::claims::{self, Assessment};
use crate::harness::execute::{Outcome, Results};
use crate::harness::plots::{panels, PlotSink};
use crate::harness::scenario::Scenario;
use crate::integrators::Method;
use crate::model::{connection, GaitSystem, RingKind, Variant};
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use std::time::Instant;

/// Directory (below the report) and name prefix of the gait study's scenarios.
pub const PREFIX: &str = "gaits/";

/// A gait run below this displacement per cycle (units a) does not swim: the reciprocal
/// stroke's is ~1e-13 (round-off), the loop's ~4e-3.
const MOVES: f64 = 1e-8;

/// `[gaits]` of the settings file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaitSettings {
    /// Method files run on every gait; the first gives the panels and the comparison with
    /// coasting. Default `rk45` (adaptive Runge–Kutta at rtol 1e-10: `h` and the energy balance
    /// to its tolerance) and `gauss4` (symplectic, order 4 at dt = 0.01: `p_x`, `p_y`, `h` to
    /// round-off, and an energy balance of ~3e-11, below the checks' 1e-6, which the order-2
    /// rules at dt = 0.01 do not reach).
    #[serde(default = "GaitSettings::default_methods")]
    pub methods: Vec<String>,
    /// Whole periods run (default 1: the prediction is that of one cycle from the start, and
    /// the multipole runs cost 0.3–1.2 s per cycle each).
    #[serde(default = "GaitSettings::default_cycles")]
    pub cycles: usize,
    /// Periods run with `--quick` (default 1).
    #[serde(default = "GaitSettings::default_quick_cycles")]
    pub quick_cycles: usize,
}

impl GaitSettings {
    fn default_methods() -> Vec<String> {
        vec!["rk45".into(), "gauss4".into()]
    }
    fn default_cycles() -> usize {
        1
    }
    fn default_quick_cycles() -> usize {
        1
    }

    /// `cycles` and `quick_cycles` in 1..=1000, at most [`super::settings::MAX_LIST`] methods.
    pub fn check(&self, file: &str) -> Result<()> {
        for (key, n) in [
            ("gaits.cycles", self.cycles),
            ("gaits.quick_cycles", self.quick_cycles),
        ] {
            if !(1..=1000).contains(&n) {
                return Err(Error::input(
                    file,
                    key,
                    format!("must be 1 to 1000, got {n}"),
                ));
            }
        }
        if self.methods.len() > super::settings::MAX_LIST {
            let reason = format!("at most {} methods", super::settings::MAX_LIST);
            return Err(Error::input(file, "gaits.methods", reason));
        }
        Ok(())
    }
}

impl Default for GaitSettings {
    fn default() -> Self {
        GaitSettings {
            methods: Self::default_methods(),
            cycles: Self::default_cycles(),
            quick_cycles: Self::default_quick_cycles(),
        }
    }
}

/// The geometric-phase prediction of one gait under one model (zero initial momentum only).
#[derive(Debug, Clone, Serialize)]
pub struct Prediction {
    /// Scenario (`gaits/NAME`).
    pub scenario: String,
    /// Coupled model.
    pub added_mass: String,
    /// Predicted ring-centre step per cycle `(Δx0, Δy0)` (free ring; units a).
    pub ring_step: Option<[f64; 2]>,
    /// Predicted rotation per cycle `ε ΔΓ1/√n` (radians).
    pub rotation: Option<f64>,
    /// Why there is none (given initial velocities, a failed evaluation).
    pub error: Option<String>,
}

/// One gait run's numbers.
#[derive(Debug, Clone, Serialize)]
pub struct GaitRow {
    /// Scenario (`gaits/NAME`).
    pub scenario: String,
    /// Coupled model.
    pub added_mass: String,
    /// Method.
    pub method: String,
    /// Whole cycles run and the period.
    pub cycles: usize,
    /// Period `T`.
    pub period: f64,
    /// `|X_com(kT) − X_com(0)|/k` (units a).
    pub displacement_per_cycle: Option<f64>,
    /// Ring-centre step per cycle `(r0(kT) − r0(0))/k`.
    pub ring_step_per_cycle: Option<[f64; 2]>,
    /// `|step − predicted|/|predicted|`.
    pub ring_step_relative_difference: Option<f64>,
    /// Rotation per cycle (radians).
    pub rotation_per_cycle: Option<f64>,
    /// `|rotation − predicted|/|predicted|`.
    pub rotation_relative_difference: Option<f64>,
    /// Net work per cycle and the actuators' input `W⁺` per cycle (units ρπa⁴ω_n²).
    pub work_per_cycle: Option<f64>,
    /// `W⁺` per cycle.
    pub positive_work_per_cycle: Option<f64>,
    /// `displacement_per_cycle / W⁺` per cycle.
    pub efficiency: Option<f64>,
    /// `max |E − E0 − W| / max(max |W|, |E0|)`.
    pub energy_balance_error: Option<f64>,
    /// Largest deviations of `h`, `p_x`, `p_y` (bodies + fluid) over every step.
    pub max_abs_drift: Option<[Option<f64>; 3]>,
    /// Accepted steps.
    pub steps: Option<usize>,
    /// Wall time of the run (one thread).
    pub wall_seconds: Option<f64>,
    /// The run was shared with an identical one.
    pub reused: bool,
    /// Why the run failed.
    pub error: Option<String>,
}

/// The figures' coasting against a gait's swimming, per figure × model.
#[derive(Debug, Clone, Serialize)]
pub struct CoastingComparison {
    /// Figure scenario (its [`Locomotion`] row).
    pub figure: String,
    /// Gait scenario.
    pub gait: String,
    /// Coupled model.
    pub added_mass: String,
    /// The figure's `t_end`.
    pub t_end: f64,
    /// The figure's locked-ring coasting displacement.
    pub coasting_displacement: f64,
    /// The figure's shape-driven displacement.
    pub shape_driven_displacement: f64,
    /// The gait's displacement per cycle and period.
    pub gait_displacement_per_cycle: f64,
    /// The gait's period.
    pub period: f64,
    /// `displacement_per_cycle · t_end / T`: how far the gait swims in the figure's window.
    pub gait_displacement_over_t_end: f64,
    /// `coasting / displacement_per_cycle`: cycles of the gait to cover the coasting.
    pub cycles_to_coasting: f64,
}

/// The whole study (the `gaits` key of `report.json`).
#[derive(Debug, Clone, Default, Serialize)]
pub struct GaitResults {
    /// Where the gait scenarios came from.
    pub source: Vec<String>,
    /// Methods run (the settings' that exist).
    pub methods: Vec<String>,
    /// Cycles per run.
    pub cycles: usize,
    /// Every run.
    pub runs: Vec<GaitRow>,
    /// Per scenario × model.
    pub predictions: Vec<Prediction>,
    /// The scenarios' checks, per method × model.
    pub assessments: Vec<Assessment>,
    /// Figures' coasting against the first method's swimming gaits.
    pub coasting: Vec<CoastingComparison>,
    /// `(scenario, model, files)` of the panels (first method).
    pub panels: Vec<(String, String, Vec<String>)>,
    /// Sum of the distinct runs' wall times (each on one thread; above their CPU time on a busy
    /// machine).
    pub wall_seconds_runs: f64,
    /// CPU time of the process during the study, every thread (runs, predictions), measured by
    /// `getrusage`: the study's cost (near zero when its runs come from the run cache; `None`
    /// where it cannot be read).
    pub wall_cpu_seconds: Option<f64>,
    /// Wall time of the study (runs and predictions).
    pub wall_seconds_total: f64,
    /// The scenarios as run (`gaits/NAME`).
    #[serde(skip)]
    pub scenarios: Vec<Scenario>,
    /// The runs.
    #[serde(skip)]
    pub outcomes: Vec<Outcome>,
}

/// The scenarios of the study: coupled variant only, `cycles` whole periods, filed as
/// `gaits/NAME`.
fn study_scenarios(h: &Harness, cycles: usize) -> Vec<Scenario> {
    h.gait_scenarios
        .iter()
        .filter_map(|sc| {
            let g = sc.gait.as_ref()?;
            let mut s = sc.clone();
            s.name = format!("{PREFIX}{}", sc.name);
            s.variants = vec![Variant::Coupled];
            let t = cycles as f64 * g.gait.period;
            s.samples = scaled_samples(s.samples, s.t_end, t).max(11 * cycles + 1);
            s.t_end = t;
            Some(s)
        })
        .collect()
}

/// The settings' methods among the report's (a missing one is a note).
fn study_methods(
    set: &GaitSettings,
    methods: &[Arc<dyn Method>],
    quick: Option<&QuickSettings>,
    notes: &mut Vec<String>,
) -> Vec<Arc<dyn Method>> {
    let found = matrix::methods_named("gaits", &set.methods, methods, notes);
    match quick {
        Some(q) => found.iter().map(|m| quick_value(m, q)).collect(),
        None => found,
    }
}

/// Run the study (`quick`: the settings' quick mode, coarse tolerances and `quick_cycles`); no
/// gait scenarios (no gaits directory, or an empty one) give an empty study.
pub fn run(
    h: &Harness,
    set: &GaitSettings,
    quick: Option<&QuickSettings>,
    methods: &[Arc<dyn Method>],
    models: &[Arc<dyn AddedMass>],
    notes: &mut Vec<String>,
) -> GaitResults {
    let cycles = if h.quick {
        set.quick_cycles
    } else {
        set.cycles
    };
    let scenarios = study_scenarios(h, cycles);
    if scenarios.is_empty() {
        return GaitResults::default();
    }
    let wall0 = Instant::now();
    let cpu0 = process_cpu_seconds();
    let methods = study_methods(set, methods, quick, notes);
    let jobs = matrix::plan(&scenarios, &methods, models, &[], None);
    let mut outcomes = matrix::execute_jobs(&jobs, "gaits", h.progress, h.cache.as_deref());
    for o in &mut outcomes {
        o.note = quick.map(|_| "quick".to_string());
    }
    let predictions: Vec<Prediction> = scenarios
        .iter()
        .flat_map(|sc| models.iter().map(move |m| predict(sc, m)))
        .collect();
    let runs: Vec<GaitRow> = outcomes.iter().map(|o| row(o, &predictions)).collect();
    let wall_runs = runs
        .iter()
        .filter(|r| !r.reused)
        .filter_map(|r| r.wall_seconds)
        .sum();
    let cpu = process_cpu_seconds().zip(cpu0).map(|(b, a)| b - a);
    GaitResults {
        source: h.gaits_source.clone(),
        methods: methods.iter().map(|m| m.name().to_string()).collect(),
        cycles,
        runs,
        predictions,
        wall_seconds_runs: wall_runs,
        wall_cpu_seconds: cpu,
        wall_seconds_total: wall0.elapsed().as_secs_f64(),
        scenarios,
        outcomes,
        ..Default::default()
    }
}

/// User + system CPU time of this process so far (every thread), `getrusage(RUSAGE_SELF)`.
pub(super) fn process_cpu_seconds() -> Option<f64> {
    // SAFETY: `getrusage` only writes the `rusage` it is given, which lives on this stack.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    if unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) } != 0 {
        return None;
    }
    let s = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    Some(s(u.ru_utime) + s(u.ru_stime))
}

/// The geometric-phase prediction of `sc` under `model` ([`connection::predicted_step`]).
fn predict(sc: &Scenario, model: &Arc<dyn AddedMass>) -> Prediction {
    let mut p = Prediction {
        scenario: sc.name.clone(),
        added_mass: model.name().to_string(),
        ring_step: None,
        rotation: None,
        error: None,
    };
    let Some(g) = &sc.gait else {
        return p;
    };
    if g.rates_given {
        p.error = Some("initial velocities given: the connection holds at zero momentum".into());
        return p;
    }
    let m = sc.model_for(model);
    let ds = GaitSystem::new(Variant::Coupled.system(&sc.ring, &m), g.gait.clone())
        .and_then(|gs| connection::predicted_step(&gs, &g.free));
    match ds {
        Ok(ds) => {
            let n = sc.ring.n as f64;
            p.rotation = ds.last().map(|d| sc.ring.epsilon * d / n.sqrt());
            p.ring_step = (ds.len() == 3).then(|| [ds[0], ds[1]]);
        }
        Err(e) => p.error = Some(e.to_string()),
    }
    p
}

/// `|a − b|/|b|` (`None` when the prediction `b` is no motion: `|b| ≤` [`MOVES`], a reciprocal
/// stroke's zero area).
fn relative(a: f64, b: f64) -> Option<f64> {
    (b.abs() > MOVES).then(|| (a - b).abs() / b.abs())
}

fn row(o: &Outcome, predictions: &[Prediction]) -> GaitRow {
    let r = o.result.as_ref().ok();
    let g = r.and_then(|r| r.summary.gait.as_ref());
    let p = predictions
        .iter()
        .find(|p| p.scenario == o.key.scenario && p.added_mass == o.key.added_mass);
    let step = g.and_then(|g| g.ring_displacement_per_cycle);
    let step_rel = match (step, p.and_then(|p| p.ring_step)) {
        (Some(s), Some(q)) => {
            let size = q[0].hypot(q[1]);
            (size > MOVES).then(|| (s[0] - q[0]).hypot(s[1] - q[1]) / size)
        }
        _ => None,
    };
    let rot = g.and_then(|g| g.rotation_per_cycle);
    let rot_rel = match (rot, p.and_then(|p| p.rotation)) {
        (Some(x), Some(y)) => relative(x, y),
        _ => None,
    };
    let d = r.map(|r| &r.output.drift);
    GaitRow {
        scenario: o.key.scenario.clone(),
        added_mass: o.key.added_mass.clone(),
        method: o.key.method.clone(),
        cycles: g.map_or(0, |g| g.cycles),
        period: o
            .spec
            .scenario
            .gait
            .as_ref()
            .map_or(f64::NAN, |g| g.gait.period),
        displacement_per_cycle: g
            .and_then(|g| g.displacement_per_cycle)
            .map(|d| d[0].hypot(d[1])),
        ring_step_per_cycle: step,
        ring_step_relative_difference: step_rel,
        rotation_per_cycle: rot,
        rotation_relative_difference: rot_rel,
        work_per_cycle: g.and_then(|g| g.work_per_cycle),
        positive_work_per_cycle: g.and_then(|g| g.positive_work_per_cycle),
        efficiency: g.and_then(|g| g.efficiency),
        energy_balance_error: g.map(|g| g.energy_balance_error),
        max_abs_drift: d.map(|d| [Some(d.h), d.px, d.py]),
        steps: r.map(|r| r.output.stats.steps),
        wall_seconds: r.map(|r| r.output.stats.wall_seconds),
        reused: o.reused_from.is_some(),
        error: o.result.as_ref().err().cloned(),
    }
}

/// Judge the study's scenarios, draw their panels (first method) and compare the swimming
/// gaits with the figures' coasting (`locomotion`, the report's own rows).
pub fn judge_and_draw(g: &mut GaitResults, sink: &mut PlotSink, loco: &[Locomotion]) -> Result<()> {
    let lookup = Results::new(&g.outcomes);
    let order: Vec<&str> =
        g.runs
            .iter()
            .map(|r| r.added_mass.as_str())
            .fold(Vec::new(), |mut v, m| {
                if !v.contains(&m) {
                    v.push(m);
                }
                v
            });
    for sc in &g.scenarios {
        g.assessments
            .extend(claims::assess_scenario(&lookup, sc, &g.methods, &order));
        let Some(first) = g.methods.first() else {
            continue;
        };
        for &model in &order {
            let files = panels::figure_panels(sink, &lookup, sc, first, model)?;
            g.panels.push((sc.name.clone(), model.to_string(), files));
        }
    }
    g.coasting = coasting(g, loco);
    Ok(())
}

/// The figures' coasting against the first method's free-ring gaits that move.
fn coasting(g: &GaitResults, loco: &[Locomotion]) -> Vec<CoastingComparison> {
    let Some(first) = g.methods.first() else {
        return Vec::new();
    };
    let free = |name: &str| {
        g.scenarios
            .iter()
            .any(|s| s.name == name && s.ring.kind == RingKind::Free)
    };
    let mut out = Vec::new();
    for l in loco {
        for r in g
            .runs
            .iter()
            .filter(|r| &r.method == first && r.added_mass == l.added_mass)
        {
            let Some(d) = r.displacement_per_cycle.filter(|d| *d > MOVES) else {
                continue;
            };
            if !free(&r.scenario) {
                continue;
            }
            out.push(CoastingComparison {
                figure: l.scenario.clone(),
                gait: r.scenario.clone(),
                added_mass: l.added_mass.clone(),
                t_end: l.t_end,
                coasting_displacement: l.coasting_displacement,
                shape_driven_displacement: l.shape_driven_displacement,
                gait_displacement_per_cycle: d,
                period: r.period,
                gait_displacement_over_t_end: d * l.t_end / r.period,
                cycles_to_coasting: l.coasting_displacement / d,
            });
        }
    }
    out
}
