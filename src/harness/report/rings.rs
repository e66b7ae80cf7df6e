//! The report's study of several rings in one fluid, section "Several rings in one fluid"
//! (docs/model.md §8, issue 22): every scenario of the rings directory (`--rings DIR`, default
//! `validation/rings`) under each coupled added-mass model with the settings' `[rings]` methods
//! (every method of the report by default; a shorter list per model, by default rk45 alone under
//! the multipole series, whose runs cost 5–16 s each), every variant the scenario lists. Per run:
//! the rings measures of rings 1 and 2 ([`crate::harness::rings_measures`]: centre distance at
//! the start and the end, closest approach and when, energy received by ring 2 from ring 1 and
//! when, the range of the relative phase of their Γ2 oscillations), the conservation of the
//! totals (E, h, p_x, p_y of bodies + fluid) judged by fig. 8's bound ([`CONSERVED`]); the
//! scenarios' checks judged as in the matrix ([`crate::harness::claims`]); and per scenario the
//! far field against the other models ([`ModelComparison`]: where the paths and the energy
//! shares part).
//!
//! The runs go through the report's run cache. Their scenarios are filed as `rings/NAME`.

use super::matrix::{self, QuickSettings};
use super::Harness;
use crate::added_mass::{AddedMass, Model};
use crate::error::{Error, Result};
use crate::harness::claims::{self, Assessment};
use crate::harness::execute::{Outcome, Results};
use crate::harness::plots::PlotSink;
use crate::harness::rings_measures as rm;
use crate::harness::run::RunResult;
use crate::harness::scenario::Scenario;
use crate::integrators::Method;
use crate::model::{LockedMomentum, RingKind, Variant};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Instant;

/// Directory (below the report) and name prefix of the study's scenarios.
pub const PREFIX: &str = "rings/";

/// The conservation bound of the totals, fig. 8's checks (validation/figures/fig08.toml):
/// `max |ΔE|/E0 ≤ 1e-6`, `max |Δh| ≤ 1e-6 · max(1, |h(0)|)`, likewise `p_x`, `p_y`.
pub const CONSERVED: f64 = 1e-6;

/// The paths of two models part where a ring centre differs by more than this (units a).
pub const PART_PATH: f64 = 0.1;

/// The energy shares of two models part where a ring's differs by more than this × `E(0)`.
pub const PART_ENERGY: f64 = 1e-2;

/// Normal mode whose relative phase the section shows (the mode the oscillators start in).
pub const PHASE_MODE: usize = 2;

/// `[rings]` of the settings file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RingsSettings {
    /// Method files run on every rings scenario under every coupled model without an entry in
    /// `models`; `None` (the default): every method of the report.
    #[serde(default)]
    pub methods: Option<Vec<String>>,
    /// Per coupled model (by name), the methods run instead. Default `multipole = ["rk45"]`: the
    /// series costs 5–16 s of CPU per run on these scenarios (50 s for the five with rk45), the
    /// far field 0.01–0.25 s.
    #[serde(default = "RingsSettings::default_models")]
    pub models: BTreeMap<String, Vec<String>>,
}

impl RingsSettings {
    fn default_models() -> BTreeMap<String, Vec<String>> {
        BTreeMap::from([("multipole".to_string(), vec!["rk45".to_string()])])
    }

    /// Every `models` key a coupled model, every list at most [`super::settings::MAX_LIST`]
    /// names.
    pub fn check(&self, file: &str) -> Result<()> {
        let long = |v: &Vec<String>| v.len() > super::settings::MAX_LIST;
        if self.methods.as_ref().is_some_and(long) {
            let reason = format!("at most {} methods", super::settings::MAX_LIST);
            return Err(Error::input(file, "rings.methods", reason));
        }
        for (name, list) in &self.models {
            let key = format!("rings.models.{name}");
            match Model::parse(name) {
                Some(Model::Decoupled) => {
                    let reason = "the decoupled model is a variant, not a coupled model";
                    return Err(Error::input(file, key, reason));
                }
                None => {
                    let reason = format!("unknown model {name:?} (known: {})", Model::known());
                    return Err(Error::input(file, key, reason));
                }
                Some(_) if long(list) => {
                    let reason = format!("at most {} methods", super::settings::MAX_LIST);
                    return Err(Error::input(file, key, reason));
                }
                Some(_) => {}
            }
        }
        Ok(())
    }

    /// The method names run under `model` (`None`: every method).
    fn names_for(&self, model: &str) -> Option<&[String]> {
        self.models
            .get(model)
            .or(self.methods.as_ref())
            .map(Vec::as_slice)
    }
}

impl Default for RingsSettings {
    fn default() -> Self {
        RingsSettings {
            methods: None,
            models: Self::default_models(),
        }
    }
}

/// `(t, value)`: a measure and when.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Timed {
    /// When (units 1/ω_n).
    pub t: f64,
    /// The value.
    pub value: f64,
}

/// One run's numbers (rings 1 and 2).
#[derive(Debug, Clone, Serialize)]
pub struct RingsRow {
    /// Scenario (`rings/NAME`).
    pub scenario: String,
    /// Coupled model (`decoupled` for the decoupled variant).
    pub added_mass: String,
    /// Method.
    pub method: String,
    /// Variant.
    pub variant: String,
    /// Final time.
    pub t_end: f64,
    /// Distance between the centres of rings 1 and 2 at t = 0 and at `t_end` (units a).
    pub centre_distance: Option<[f64; 2]>,
    /// Smallest gap between their cylinders and when.
    pub closest_approach: Option<Timed>,
    /// `max (E_2 − E_2(0)) / E_1(0)` and when.
    pub energy_transfer: Option<Timed>,
    /// Relative phase of mode [`PHASE_MODE`] at the first and the last crossing (radians,
    /// unwrapped) and its range.
    pub relative_phase: Option<[f64; 3]>,
    /// `max |ΔE|/E0`, `max |Δh|`, `max |Δp_x|`, `max |Δp_y|` of the totals over every step.
    pub drift: Option<[Option<f64>; 4]>,
    /// Every invariant total within [`CONSERVED`] of its scale.
    pub conserved: Option<bool>,
    /// Whether `h` about the origin is an invariant of the scenario ([`h_invariant`]).
    pub h_invariant: bool,
    /// Accepted steps.
    pub steps: Option<usize>,
    /// Wall time of the run (one thread).
    pub wall_seconds: Option<f64>,
    /// The run was shared with an identical one.
    pub reused: bool,
    /// Why the run failed.
    pub error: Option<String>,
}

/// The first model against another on one scenario, one method, coupled variant.
#[derive(Debug, Clone, Default, Serialize)]
pub struct ModelComparison {
    /// Scenario (`rings/NAME`).
    pub scenario: String,
    /// Method.
    pub method: String,
    /// The two models.
    pub models: [String; 2],
    /// Largest distance between the two models' centres of the same ring (units a).
    pub max_path_separation: Option<f64>,
    /// First time it exceeds [`PART_PATH`].
    pub paths_part_at: Option<f64>,
    /// Largest difference of a ring's energy share `E_r / E(0)` (each model's own `E(0)`).
    pub max_share_difference: Option<f64>,
    /// First time it exceeds [`PART_ENERGY`].
    pub shares_part_at: Option<f64>,
    /// Differences (second − first) of closest gap, final centre distance and energy transfer.
    pub differences: Option<[Option<f64>; 3]>,
    /// Why there is no comparison (a failed run, different samples).
    pub error: Option<String>,
}

/// The whole study (the `rings` key of `report.json`).
#[derive(Debug, Clone, Default, Serialize)]
pub struct RingsResults {
    /// Where the scenarios came from.
    pub source: Vec<String>,
    /// Per coupled model, the methods run.
    pub methods: Vec<(String, Vec<String>)>,
    /// Every run.
    pub runs: Vec<RingsRow>,
    /// The scenarios' checks, per model × method.
    pub assessments: Vec<Assessment>,
    /// The first model against the others, per scenario.
    pub comparisons: Vec<ModelComparison>,
    /// `(scenario, files)` of the panels ([`super::rings_panels`], comparison method).
    pub panels: Vec<(String, Vec<String>)>,
    /// Sum of the distinct runs' wall times (each on one thread).
    pub wall_seconds_runs: f64,
    /// CPU time of the process during the study, every thread (`getrusage`): its cost (near
    /// zero when its runs come from the run cache; `None` where it cannot be read).
    pub wall_cpu_seconds: Option<f64>,
    /// Wall time of the study.
    pub wall_seconds_total: f64,
    /// The scenarios as run (`rings/NAME`).
    #[serde(skip)]
    pub scenarios: Vec<Scenario>,
    /// The runs.
    #[serde(skip)]
    pub outcomes: Vec<Outcome>,
}

/// The settings' methods for `model` among the report's (a missing one is a note).
fn methods_for(
    set: &RingsSettings,
    model: &str,
    methods: &[Arc<dyn Method>],
    notes: &mut Vec<String>,
) -> Vec<Arc<dyn Method>> {
    let Some(names) = set.names_for(model) else {
        return methods.to_vec();
    };
    matrix::methods_named("rings", names, methods, notes)
}

/// Run the study (`quick`: the report's quick mode); no rings scenarios give an empty study.
pub fn run(
    h: &Harness,
    set: &RingsSettings,
    quick: Option<&QuickSettings>,
    methods: &[Arc<dyn Method>],
    models: &[Arc<dyn AddedMass>],
    notes: &mut Vec<String>,
) -> RingsResults {
    if h.ring_scenarios.is_empty() {
        notes.push(
            "rings: no [[rings]] scenarios (`--rings DIR` absent or empty): no section \"Several rings in one fluid\""
                .into(),
        );
        return RingsResults::default();
    }
    let scenarios: Vec<Scenario> = h
        .ring_scenarios
        .iter()
        .map(|sc| {
            let mut s = sc.clone();
            s.name = format!("{PREFIX}{}", sc.name);
            s
        })
        .collect();
    let wall0 = Instant::now();
    let cpu0 = super::gaits::process_cpu_seconds();
    let mut jobs = Vec::new();
    let mut run_methods = Vec::new();
    for model in models {
        let ms = methods_for(set, model.name(), methods, notes);
        run_methods.push((
            model.name().to_string(),
            ms.iter().map(|m| m.name().to_string()).collect(),
        ));
        jobs.extend(matrix::plan(
            &scenarios,
            &ms,
            std::slice::from_ref(model),
            &[],
            quick,
        ));
    }
    // A decoupled run does not depend on the coupled model: planned once per method.
    let mut seen = std::collections::HashSet::new();
    jobs.retain(|j| seen.insert(j.key.clone()));
    let outcomes = matrix::execute_jobs(&jobs, "rings", h.progress, h.cache.as_deref());
    let runs: Vec<RingsRow> = outcomes.iter().map(row).collect();
    let wall_runs = runs
        .iter()
        .filter(|r| !r.reused)
        .filter_map(|r| r.wall_seconds)
        .sum();
    let cpu = super::gaits::process_cpu_seconds()
        .zip(cpu0)
        .map(|(b, a)| b - a);
    RingsResults {
        source: h.rings_source.clone(),
        methods: run_methods,
        runs,
        wall_seconds_runs: wall_runs,
        wall_cpu_seconds: cpu,
        wall_seconds_total: wall0.elapsed().as_secs_f64(),
        scenarios,
        outcomes,
        ..Default::default()
    }
}

/// Whether `h` about the origin is an invariant of the rings: every fixed ring pinned at the
/// origin (rotations about it are then a symmetry). Two pinned rings, or one pinned elsewhere,
/// exert a torque about the origin through their pins.
pub fn h_invariant(sc: &Scenario) -> bool {
    sc.rings
        .iter()
        .all(|s| s.ring.kind == RingKind::Free || s.centre == [0.0, 0.0])
}

/// Every invariant total within [`CONSERVED`] of its scale (`None`: a deviation not recorded);
/// `h` counts only where it is an invariant ([`h_invariant`]), `p_x`, `p_y` where given (every
/// ring free).
fn conserved(r: &RunResult, d: &[Option<f64>; 4]) -> Option<bool> {
    let t0 = &r.output.initial.total;
    let h = h_invariant(&r.spec.scenario);
    let scales = [
        Some(1.0),
        h.then(|| t0.h.abs().max(1.0)),
        t0.px.map(|p| p.abs().max(1.0)),
        t0.py.map(|p| p.abs().max(1.0)),
    ];
    let mut ok = true;
    for (dev, scale) in d.iter().zip(scales) {
        match (dev, scale) {
            (Some(x), Some(s)) => ok &= *x <= CONSERVED * s,
            (_, None) => {}
            (None, Some(_)) => return None,
        }
    }
    Some(ok)
}

/// The rings measures of rings 1 and 2 of `r`.
fn measures_of(r: &RunResult, row: &mut RingsRow) {
    let timed = |x: Result<(f64, f64)>| x.ok().map(|(t, value)| Timed { t, value });
    row.centre_distance = rm::centre_distance(r, 0, 1)
        .ok()
        .and_then(|d| Some([d.first()?.1, d.last()?.1]));
    row.closest_approach = timed(rm::closest_approach(r, 0, 1));
    row.energy_transfer = timed(rm::energy_transfer(r, 0, 1));
    row.relative_phase = rm::relative_phase(r, 0, 1, PHASE_MODE).ok().and_then(|p| {
        let u = rm::unwrap_phase(&p);
        Some([u.first()?.1, u.last()?.1, rm::phase_range(&p)?])
    });
}

fn row(o: &Outcome) -> RingsRow {
    let mut row = RingsRow {
        scenario: o.key.scenario.clone(),
        added_mass: o.key.added_mass.clone(),
        method: o.key.method.clone(),
        variant: o.key.variant.name().to_string(),
        t_end: o.spec.t_end,
        centre_distance: None,
        closest_approach: None,
        energy_transfer: None,
        relative_phase: None,
        drift: None,
        conserved: None,
        h_invariant: h_invariant(&o.spec.scenario),
        steps: None,
        wall_seconds: None,
        reused: o.reused_from.is_some(),
        error: o.result.as_ref().err().cloned(),
    };
    if let Ok(r) = &o.result {
        measures_of(r, &mut row);
        let inv = &r.summary.invariants;
        let d = [
            Some(inv.max_rel_drift.energy),
            Some(inv.max_abs_drift.h),
            inv.max_abs_drift.px,
            inv.max_abs_drift.py,
        ];
        row.conserved = conserved(r, &d);
        row.drift = Some(d);
        row.steps = Some(r.output.stats.steps);
        row.wall_seconds = Some(r.output.stats.wall_seconds);
    }
    row
}

/// Where the two runs `a`, `b` (same scenario and samples, two models) part.
fn compare_runs(a: &RunResult, b: &RunResult, c: &mut ModelComparison) {
    let (sa, sb) = (&a.output.samples, &b.output.samples);
    if sa.len() != sb.len() || sa.iter().zip(sb).any(|(x, y)| x.t != y.t) {
        c.error = Some("the two runs have different samples".into());
        return;
    }
    let e0 = |r: &RunResult| r.output.initial.total.energy.abs().max(1e-300);
    let (ea, eb) = (e0(a), e0(b));
    let (mut path, mut share) = (0.0f64, 0.0f64);
    for (x, y) in sa.iter().zip(sb) {
        for (p, q) in x.obs.rings.iter().zip(&y.obs.rings) {
            let (pc, qc) = (p.ring_centre, q.ring_centre);
            path = path.max((pc[0] - qc[0]).hypot(pc[1] - qc[1]));
            share = share.max((p.energy / ea - q.energy / eb).abs());
        }
        if path > PART_PATH && c.paths_part_at.is_none() {
            c.paths_part_at = Some(x.t);
        }
        if share > PART_ENERGY && c.shares_part_at.is_none() {
            c.shares_part_at = Some(x.t);
        }
    }
    c.max_path_separation = Some(path);
    c.max_share_difference = Some(share);
}

/// The first model against each other one, per scenario, with `method` (coupled variant).
fn comparisons(g: &RingsResults, lookup: &Results, method: &str) -> Vec<ModelComparison> {
    let models: Vec<&str> = g.methods.iter().map(|(m, _)| m.as_str()).collect();
    let Some((&first, others)) = models.split_first() else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for sc in &g.scenarios {
        for &other in others {
            let get =
                |m: &str| lookup.get(&sc.name, method, m, Variant::Coupled, LockedMomentum::Total);
            let (Some(oa), Some(ob)) = (get(first), get(other)) else {
                continue;
            };
            let mut c = ModelComparison {
                scenario: sc.name.clone(),
                method: method.to_string(),
                models: [first.to_string(), other.to_string()],
                ..Default::default()
            };
            match (&oa.result, &ob.result) {
                (Ok(a), Ok(b)) => {
                    compare_runs(a, b, &mut c);
                    c.differences = Some(differences(g, &oa.key, &ob.key));
                }
                (Err(e), _) => c.error = Some(format!("the {first} run failed: {e}")),
                (_, Err(e)) => c.error = Some(format!("the {other} run failed: {e}")),
            }
            out.push(c);
        }
    }
    out
}

/// `b − a` of closest gap, final centre distance and energy transfer of two runs' rows.
fn differences(
    g: &RingsResults,
    a: &crate::harness::execute::RunKey,
    b: &crate::harness::execute::RunKey,
) -> [Option<f64>; 3] {
    let find = |k: &crate::harness::execute::RunKey| {
        g.runs.iter().find(|r| {
            r.scenario == k.scenario
                && r.method == k.method
                && r.added_mass == k.added_mass
                && r.variant == k.variant.name()
        })
    };
    let (Some(ra), Some(rb)) = (find(a), find(b)) else {
        return [None; 3];
    };
    let diff = |x: Option<f64>, y: Option<f64>| Some(y? - x?);
    [
        diff(
            ra.closest_approach.map(|c| c.value),
            rb.closest_approach.map(|c| c.value),
        ),
        diff(
            ra.centre_distance.map(|c| c[1]),
            rb.centre_distance.map(|c| c[1]),
        ),
        diff(
            ra.energy_transfer.map(|c| c.value),
            rb.energy_transfer.map(|c| c.value),
        ),
    ]
}

/// Judge the study's scenarios (every model with its methods), compare the models with the
/// `reference` method (else the first method run under every model) and draw the panels with it.
pub fn judge_and_draw(g: &mut RingsResults, sink: &mut PlotSink, reference: &str) -> Result<()> {
    let lookup = Results::new(&g.outcomes);
    for sc in &g.scenarios {
        for (model, methods) in &g.methods {
            g.assessments.extend(claims::assess_scenario(
                &lookup,
                sc,
                methods,
                &[model.as_str()],
            ));
        }
    }
    let everywhere = |m: &str| g.methods.iter().all(|(_, l)| l.iter().any(|x| x == m));
    let method = if everywhere(reference) {
        Some(reference.to_string())
    } else {
        g.methods
            .first()
            .and_then(|(_, l)| l.iter().find(|m| everywhere(m)).cloned())
    };
    if let Some(m) = method {
        g.comparisons = comparisons(g, &lookup, &m);
        g.panels = super::rings_panels::draw(g, sink, &m)?;
    }
    Ok(())
}
