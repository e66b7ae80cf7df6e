//! Work–precision study of the report: accuracy at `t_end` against a tight reference run, versus
//! cost (RHS evaluations, wall time), for the coupled variant of the listed scenarios.
//!
//! - Adaptive methods (method files without `dt`): one curve per family (integrator kind,
//!   [`MethodRecord::family`]), the first method of that family with `rtol` swept over the
//!   settings' list and `atol = atol_per_rtol · rtol` ([`Method::with_control`]).
//! - Fixed-step methods (method files with `dt`): one curve per method, `dt` multiplied by
//!   each of the settings' `dt_factors`.
//! - Models: those of the settings' `added_mass` list among the report's models.
//! - Accuracy: `‖q(t_end) − q_ref(t_end)‖∞` over the full coordinates (units a), and the maximum
//!   relative energy error `max |E − E₀|/E₀` over every step (needs no reference).
//! - The reference is checked against a run at ten times its tolerances; their difference is an
//!   upper estimate of the reference's own error, printed beside the charts.
//!
//! Wall times are measured while the report runs other runs in parallel; they rank methods only
//! roughly.

use crate::added_mass::{AddedMass, Model};
use crate::error::Result;
use crate::harness::claims::short_e;
use crate::harness::execute::{Task, TaskResult};
use crate::harness::plots::{palette, Chart, PlotSink, Series};
use crate::harness::run::{RunResult, RunSpec};
use crate::harness::scenario::Scenario;
use crate::integrators::{Kind, Method, MethodConfig, MethodRecord, StepControl};
use crate::model::Variant;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The `[work_precision]` table of the report settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorkPrecisionSettings {
    /// Scenario names studied (coupled variant).
    #[serde(default = "WorkPrecisionSettings::default_scenarios")]
    pub scenarios: Vec<String>,
    /// Coupled added-mass models studied (`decoupled` is skipped with a note: it is a variant).
    #[serde(default = "WorkPrecisionSettings::default_models")]
    pub added_mass: Vec<Model>,
    /// Tolerances of the adaptive sweep.
    #[serde(default = "WorkPrecisionSettings::default_rtol")]
    pub rtol: Vec<f64>,
    /// `atol = atol_per_rtol · rtol`.
    #[serde(default = "WorkPrecisionSettings::default_atol_ratio")]
    pub atol_per_rtol: f64,
    /// Multipliers of each fixed-step method's `dt`.
    #[serde(default = "WorkPrecisionSettings::default_dt_factors")]
    pub dt_factors: Vec<f64>,
    /// The reference method.
    #[serde(default = "WorkPrecisionSettings::default_reference")]
    pub reference: MethodConfig,
    /// Reduced lists for `--quick`.
    #[serde(default)]
    pub quick: QuickWorkPrecision,
}

/// `[work_precision.quick]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuickWorkPrecision {
    #[serde(default = "QuickWorkPrecision::default_rtol")]
    /// Tolerances of the adaptive sweep.
    pub rtol: Vec<f64>,
    #[serde(default = "QuickWorkPrecision::default_dt_factors")]
    /// Multipliers of each fixed-step method's `dt`.
    pub dt_factors: Vec<f64>,
}

impl QuickWorkPrecision {
    fn default_rtol() -> Vec<f64> {
        vec![1e-3, 1e-6, 1e-9]
    }
    fn default_dt_factors() -> Vec<f64> {
        vec![2.0, 1.0, 0.5]
    }
}

impl Default for QuickWorkPrecision {
    fn default() -> Self {
        QuickWorkPrecision {
            rtol: Self::default_rtol(),
            dt_factors: Self::default_dt_factors(),
        }
    }
}

impl WorkPrecisionSettings {
    fn default_scenarios() -> Vec<String> {
        vec!["fig07".into(), "fig04a".into()]
    }
    fn default_models() -> Vec<Model> {
        vec![Model::FarField]
    }
    fn default_rtol() -> Vec<f64> {
        (3..=12).map(|k| 10f64.powi(-k)).collect()
    }
    fn default_atol_ratio() -> f64 {
        1e-2
    }
    fn default_dt_factors() -> Vec<f64> {
        vec![4.0, 2.0, 1.0, 0.5, 0.25]
    }
    fn default_reference() -> MethodConfig {
        MethodConfig {
            name: "reference".into(),
            integrator: Kind::Rk45,
            rtol: Some(1e-13),
            atol: Some(1e-15),
            ..MethodConfig::default()
        }
    }
}

impl Default for WorkPrecisionSettings {
    fn default() -> Self {
        WorkPrecisionSettings {
            scenarios: Self::default_scenarios(),
            added_mass: Self::default_models(),
            rtol: Self::default_rtol(),
            atol_per_rtol: Self::default_atol_ratio(),
            dt_factors: Self::default_dt_factors(),
            reference: Self::default_reference(),
            quick: QuickWorkPrecision::default(),
        }
    }
}

/// What a point of the study is.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Role {
    /// The tight reference run.
    Reference,
    /// The reference at ten times its tolerances (estimates the reference's own error).
    ReferenceCheck,
    /// A point of the curve with this label.
    Curve(String),
}

/// One planned run of the study.
#[derive(Debug, Clone)]
pub struct WorkPoint {
    /// Scenario name.
    pub scenario: String,
    /// Coupled added-mass model's name.
    pub added_mass: String,
    /// What the point is.
    pub role: Role,
    /// `rtol = 1e-6` or `dt = 0.05`.
    pub parameter: String,
    /// The run.
    pub spec: RunSpec,
}

/// A finished point.
#[derive(Debug, Clone, Serialize)]
pub struct PointResult {
    /// Scenario name.
    pub scenario: String,
    /// Coupled added-mass model's name.
    pub added_mass: String,
    /// What the point is.
    pub role: Role,
    /// `rtol = 1e-6` or `dt = 0.05`.
    pub parameter: String,
    /// The method as run.
    pub method: MethodRecord,
    /// Accepted steps.
    pub steps: Option<usize>,
    /// Right-hand side evaluations.
    pub rhs_evals: Option<usize>,
    /// Newton iterations.
    pub newton_iterations: Option<usize>,
    /// Wall time (measured while other runs share the machine).
    pub wall_seconds: Option<f64>,
    /// `‖q(t_end) − q_ref(t_end)‖∞`.
    pub error: Option<f64>,
    /// `max |E − E₀|/E₀` over every step.
    pub energy_error: Option<f64>,
    /// The error message of a failed run.
    pub failure: Option<String>,
}

type PointOf<'a> = dyn Fn(Role, String, Arc<dyn Method>) -> WorkPoint + 'a;

/// The curves of one scenario and model: an rtol sweep per adaptive family (its first method),
/// a dt sweep per fixed-step method (methods that cannot change their step draw none).
fn curves(
    methods: &[Arc<dyn Method>],
    settings: &WorkPrecisionSettings,
    rtols: &[f64],
    factors: &[f64],
    point: &PointOf,
) -> Vec<WorkPoint> {
    let mut out = Vec::new();
    let mut families: Vec<String> = Vec::new();
    let fixed = |m: &Arc<dyn Method>| match m.control() {
        StepControl::Fixed { dt } => Some(dt),
        StepControl::Adaptive { .. } => None,
    };
    for m in methods.iter().filter(|m| fixed(m).is_none()) {
        let family = m.record().family();
        if families.contains(&family) {
            continue;
        }
        families.push(family.clone());
        let label = format!("{family} (rtol sweep)");
        for &rt in rtols {
            let control = StepControl::Adaptive {
                rtol: rt,
                atol: rt * settings.atol_per_rtol,
            };
            let Some(mc) = m.with_control(&format!("{family}-rtol{rt:e}"), control) else {
                continue;
            };
            let parameter = format!("rtol = {}", short_e(rt));
            out.push(point(Role::Curve(label.clone()), parameter, mc));
        }
    }
    for m in methods {
        let Some(dt0) = fixed(m) else { continue };
        let label = format!("{} (dt = {} × factor)", m.name(), dt0);
        for &f in factors {
            let dt = dt0 * f;
            let name = format!("{}-dt{dt}", m.name());
            let Some(mc) = m.with_control(&name, StepControl::Fixed { dt }) else {
                continue;
            };
            out.push(point(Role::Curve(label.clone()), format!("dt = {dt}"), mc));
        }
    }
    out
}

/// The planned runs: for every scenario and model (of the settings, among the report's
/// `models`), the reference, its check, and the curves.
pub fn plan(
    scenarios: &[Scenario],
    methods: &[Arc<dyn Method>],
    models: &[Arc<dyn AddedMass>],
    settings: &WorkPrecisionSettings,
    quick: Option<f64>,
    notes: &mut Vec<String>,
) -> Vec<WorkPoint> {
    let (rtols, factors) = match quick {
        Some(_) => (&settings.quick.rtol, &settings.quick.dt_factors),
        None => (&settings.rtol, &settings.dt_factors),
    };
    let mut out = Vec::new();
    for name in &settings.scenarios {
        let Some(sc) = scenarios.iter().find(|s| &s.name == name) else {
            notes.push(format!(
                "work–precision: no scenario named {name:?}; skipped"
            ));
            continue;
        };
        for &model in &settings.added_mass {
            if model == Model::Decoupled {
                notes.push(format!(
                    "work–precision: added-mass model {model:?} is a variant, not a coupled model; skipped"
                ));
                continue;
            }
            let Some(am) = models.iter().find(|m| m.name() == model.name()) else {
                notes.push(format!(
                    "work–precision: added-mass model {model} is not among the report's models; skipped"
                ));
                continue;
            };
            let point = |role: Role, parameter: String, m: Arc<dyn Method>| {
                let mut spec = RunSpec::new(sc.clone(), m, Variant::Coupled);
                spec.added_mass = sc.model_for(am);
                spec.samples = 2;
                if let Some(t) = quick {
                    spec.t_end = spec.t_end.min(t);
                }
                WorkPoint {
                    scenario: sc.name.clone(),
                    added_mass: am.name().to_string(),
                    role,
                    parameter,
                    spec,
                }
            };
            let r = &settings.reference;
            out.push(point(Role::Reference, format_tol(r), Arc::new(r.clone())));
            let check = MethodConfig {
                name: "reference-check".into(),
                rtol: r.rtol.map(|x| x * 10.0),
                atol: r.atol.map(|x| x * 10.0),
                ..r.clone()
            };
            out.push(point(
                Role::ReferenceCheck,
                format_tol(&check),
                Arc::new(check.clone()),
            ));
            out.extend(curves(methods, settings, rtols, factors, &point));
        }
    }
    out
}

fn format_tol(m: &MethodConfig) -> String {
    match (m.rtol, m.atol, m.dt) {
        (_, _, Some(dt)) => format!("dt = {dt}"),
        (Some(r), Some(a), None) => format!("rtol = {}, atol = {}", short_e(r), short_e(a)),
        _ => "defaults".into(),
    }
}

/// Tasks for the executor, in the order of `points`.
pub fn tasks(points: &[WorkPoint]) -> Vec<Task> {
    points
        .iter()
        .map(|p| Task {
            label: format!(
                "work–precision {} {} {}",
                p.scenario, p.added_mass, p.parameter
            ),
            spec: p.spec.clone(),
        })
        .collect()
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Combine the planned points with their results (same order).
pub fn collect(points: &[WorkPoint], results: &[TaskResult]) -> Vec<PointResult> {
    let reference = |sc: &str, model: &str| -> Option<Arc<RunResult>> {
        points
            .iter()
            .zip(results)
            .find(|(p, _)| p.scenario == sc && p.added_mass == model && p.role == Role::Reference)
            .and_then(|(_, r)| r.0.as_ref().ok().cloned())
    };
    points
        .iter()
        .zip(results)
        .map(|(p, (r, _))| {
            let refr = reference(&p.scenario, &p.added_mass);
            let mut pr = PointResult {
                scenario: p.scenario.clone(),
                added_mass: p.added_mass.clone(),
                role: p.role.clone(),
                parameter: p.parameter.clone(),
                method: p.spec.method.record(),
                steps: None,
                rhs_evals: None,
                newton_iterations: None,
                wall_seconds: None,
                error: None,
                energy_error: None,
                failure: None,
            };
            match r {
                Err(e) => pr.failure = Some(e.clone()),
                Ok(r) => {
                    let s = &r.summary.stats;
                    pr.steps = Some(s.steps);
                    pr.rhs_evals = Some(s.rhs_evals);
                    pr.newton_iterations = Some(s.newton_iterations);
                    pr.wall_seconds = Some(s.wall_seconds);
                    pr.energy_error = Some(r.summary.invariants.max_rel_drift.energy);
                    if p.role != Role::Reference {
                        pr.error = refr.map(|f| max_diff(&r.output.last.q, &f.output.last.q));
                    }
                }
            }
            pr
        })
        .collect()
}

/// Draw the four charts (error and energy error, against RHS evaluations and wall time) of each
/// studied scenario and model; returns `(scenario, model, files)`.
pub fn charts(
    sink: &mut PlotSink,
    results: &[PointResult],
) -> Result<Vec<(String, String, Vec<String>)>> {
    let mut groups: Vec<(String, String)> = Vec::new();
    for r in results {
        let g = (r.scenario.clone(), r.added_mass.clone());
        if !groups.contains(&g) {
            groups.push(g);
        }
    }
    let mut out = Vec::new();
    for (sc, model) in groups {
        let mine: Vec<&PointResult> = results
            .iter()
            .filter(|r| r.scenario == sc && r.added_mass == model)
            .collect();
        let mut labels: Vec<String> = Vec::new();
        for r in &mine {
            if let Role::Curve(l) = &r.role {
                if !labels.contains(l) {
                    labels.push(l.clone());
                }
            }
        }
        let mut files = Vec::new();
        type Acc = fn(&PointResult) -> Option<f64>;
        type Cost = fn(&PointResult) -> Option<f64>;
        let accs: [(&str, &str, Acc); 2] = [
            ("error", "‖q(t_end) − q_ref(t_end)‖∞ (units a)", |r| r.error),
            ("energy", "max |E − E₀|/E₀", |r| r.energy_error),
        ];
        let costs: [(&str, &str, Cost); 2] = [
            ("rhs", "RHS evaluations", |r| r.rhs_evals.map(|x| x as f64)),
            ("wall", "wall time (s)", |r| r.wall_seconds),
        ];
        for (aslug, alabel, acc) in accs {
            for (cslug, clabel, cost) in costs {
                let mut ch = Chart::new(
                    format!("work–precision, coupled  [{sc} — {model}]"),
                    clabel,
                    alabel,
                );
                ch.x_log = true;
                ch.y_log = true;
                for (k, l) in labels.iter().enumerate() {
                    let pts: Vec<(f64, f64)> = mine
                        .iter()
                        .filter(|r| r.role == Role::Curve(l.clone()))
                        .filter_map(|r| Some((cost(r)?, acc(r)?)))
                        .filter(|p| p.0 > 0.0)
                        .collect();
                    if pts.is_empty() {
                        continue;
                    }
                    ch.series.push(Series {
                        markers: true,
                        ..Series::line(l.clone(), pts, palette(k))
                    });
                }
                if ch.series.is_empty() {
                    continue;
                }
                files.push(sink.write(
                    &format!("work-precision/{sc}-{model}-{aslug}-vs-{cslug}.svg"),
                    &ch,
                )?);
            }
        }
        out.push((sc, model, files));
    }
    Ok(out)
}
