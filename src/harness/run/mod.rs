//! One run: scenario × method × added-mass model × variant → trajectory and summary
//! (`hydroring run`, `docs/interface.md`). Output files are written whole or not at all.

pub mod csv;
pub mod gait;
pub mod output;
pub mod progress;
pub mod rings_output;
pub mod system;

use super::scenario::{Scenario, MAX_SAMPLES, MAX_SAMPLE_VALUES};
use crate::added_mass::{AddedMass, Decoupled};
use crate::error::{Error, Result};
use crate::integrators::{
    Drift, Method, MethodRecord, Observer, RunConfig, RunOutput, Stats, StepControl,
};
use crate::model::{Invariants, LockedMomentum, Variant};
use serde::Serialize;
use std::sync::Arc;

pub use output::{
    csv_columns, observation_row, scenario_columns, summary_json, trajectory_csv, write_outputs,
};

/// Everything that defines a run.
#[derive(Debug, Clone)]
pub struct RunSpec {
    /// The scenario (ring, initial state, defaults).
    pub scenario: Scenario,
    /// The time-integration method (a method file or a method of its own).
    pub method: Arc<dyn Method>,
    /// Added-mass model of the coupled and locked variants (any [`AddedMass`], named by
    /// [`AddedMass::name`]); each run evaluates a fresh copy of it ([`AddedMass::fresh`]).
    pub added_mass: Arc<dyn AddedMass>,
    /// Which variant to run.
    pub variant: Variant,
    /// Initial velocity mapping of the locked variant.
    pub locked_momentum: LockedMomentum,
    /// Final time (scaled).
    pub t_end: f64,
    /// Number of output samples, 0 and `t_end` included.
    pub samples: usize,
    /// Work budget in accepted steps ([`RunConfig::max_steps`]); `None`: the model's default
    /// ([`RunSpec::budget`]).
    pub max_steps: Option<usize>,
    /// Wall-clock limit in seconds (`--max-seconds`); `None`:
    /// [`super::limits::DEFAULT_MAX_SECONDS`].
    pub max_seconds: Option<f64>,
    /// Stops the run when set ([`super::limits::Cancel`]; the Python package's Ctrl-C).
    pub cancel: Option<super::limits::Cancel>,
}

impl RunSpec {
    /// The scenario's defaults (its added-mass model at its truncation order) with the given
    /// method.
    pub fn new(
        scenario: Scenario,
        method: impl Into<Arc<dyn Method>>,
        variant: Variant,
    ) -> RunSpec {
        RunSpec {
            added_mass: scenario.default_model(),
            method: method.into(),
            t_end: scenario.t_end,
            samples: scenario.samples,
            max_steps: scenario.max_steps,
            max_seconds: None,
            cancel: None,
            scenario,
            variant,
            locked_momentum: LockedMomentum::Total,
        }
    }

    /// The work budget in accepted steps: the explicit one, else the default of the model the
    /// variant uses ([`AddedMass::default_max_steps`]).
    pub fn budget(&self) -> usize {
        self.max_steps
            .unwrap_or_else(|| self.model_used().default_max_steps())
    }

    /// The model the variant actually uses ([`Decoupled`] for the decoupled variant).
    pub fn model_used(&self) -> Arc<dyn AddedMass> {
        match self.variant {
            Variant::Decoupled => Arc::new(Decoupled),
            _ => self.added_mass.clone(),
        }
    }

    /// A fresh copy of [`RunSpec::model_used`] for one evaluation sequence (a run, an analysis
    /// of its samples): [`AddedMass::fresh`], else the model itself.
    pub fn fresh_model(&self) -> Arc<dyn AddedMass> {
        fresh(&self.added_mass)
    }

    /// Everything that determines the numbers of a run (not the names it is filed under).
    pub fn fingerprint(&self) -> String {
        let sc = &self.scenario;
        let model = self.model_used();
        // The contents the initial energy is taken from (not the file's name: the run cache must
        // miss when that file changes).
        let energy_from = sc
            .energy_from
            .as_ref()
            .map(|s| format!("{:?}|{:?}|{}", s.ring, s.initial, s.zero_momentum));
        let locked = (self.variant == Variant::Locked).then_some(self.locked_momentum);
        format!(
            "{:?}|{:?}|{:?}|{:?}|{:?}|{}|{}|{:?}|{}|{:?}|{:?}|{:016x}|{}|{}",
            sc.ring,
            sc.rings,
            sc.gait,
            sc.initial,
            energy_from,
            sc.zero_momentum,
            model.name(),
            model,
            self.method.fingerprint(),
            self.variant,
            locked,
            self.t_end.to_bits(),
            self.samples,
            self.budget()
        )
    }
}

/// `summary.json` (`docs/interface.md`).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// The variant run.
    pub variant: Variant,
    /// The name of the model actually used (`decoupled` for the decoupled variant).
    pub added_mass: String,
    /// Truncation order used at t = 0 (series models).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub order: Option<usize>,
    /// Locked mapping (locked variant only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub locked_momentum: Option<LockedMomentum>,
    /// The method as run (its method file's fields, or name and description).
    pub method: MethodRecord,
    /// Final time.
    pub t_end: f64,
    /// State at `t_end`.
    #[serde(rename = "final")]
    pub final_state: FinalState,
    /// Totals of fluid + bodies.
    pub invariants: InvariantSummary,
    /// Body-only parts.
    pub body: BodySummary,
    /// Work done.
    pub stats: Stats,
    /// The swimming measures of a run with a gait ([`gait::GaitSummary`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gait: Option<gait::GaitSummary>,
}

/// The state at `t_end`.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct FinalState {
    /// Time.
    pub t: f64,
    /// Full generalised coordinates.
    pub q: Vec<f64>,
    /// Their rates.
    pub qdot: Vec<f64>,
    /// Conjugate momenta.
    pub p: Vec<f64>,
    /// Centre of mass of the cylinders.
    pub centre_of_mass: [f64; 2],
    /// Geometric ring centre.
    pub ring_centre: [f64; 2],
    /// Several rings in one fluid: each ring's state (empty, and not written, for one ring).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub rings: Vec<rings_output::RingFinal>,
}

/// `max |E − E₀| / |E₀|`.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct RelDrift {
    /// Relative energy deviation.
    #[serde(rename = "E")]
    pub energy: f64,
}

/// The total invariants at the start and end, and their largest deviations over every step.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct InvariantSummary {
    /// At t = 0.
    pub initial: Invariants,
    /// At `t_end`.
    #[serde(rename = "final")]
    pub last: Invariants,
    /// Largest absolute deviations.
    pub max_abs_drift: Drift,
    /// Largest relative energy deviation.
    pub max_rel_drift: RelDrift,
}

/// Body-only parts at t = 0 and at the end.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct BodySummary {
    /// At t = 0.
    pub initial: Invariants,
    /// At `t_end`.
    #[serde(rename = "final")]
    pub last: Invariants,
}

/// A finished run.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// What was run.
    pub spec: RunSpec,
    /// The driver's output (samples, drift, statistics).
    pub output: RunOutput,
    /// `summary.json`.
    pub summary: Summary,
    /// What a run with a gait records besides the samples (`None` without a gait).
    pub gait: Option<gait::GaitRun>,
}

/// Run `spec`.
pub fn execute(spec: &RunSpec) -> Result<RunResult> {
    execute_observed(spec, Vec::new())
}

/// Check the resources `spec` asks for before anything is allocated or integrated: the output
/// values ([`MAX_SAMPLE_VALUES`]) and, for a fixed step, the step count against the budget.
pub fn check_budget(spec: &RunSpec) -> Result<()> {
    let sc = &spec.scenario;
    let file = sc.path.display().to_string();
    let values = spec
        .samples
        .saturating_mul(output::scenario_columns(sc).len());
    if spec.samples > MAX_SAMPLES || values > MAX_SAMPLE_VALUES {
        return Err(Error::input(
            file,
            "run.samples",
            format!(
                "{} samples of {} values exceed the limits ({MAX_SAMPLES} samples, \
                 {MAX_SAMPLE_VALUES} values)",
                spec.samples,
                values / spec.samples.max(1)
            ),
        ));
    }
    if let StepControl::Fixed { dt } = spec.method.control() {
        let steps = (spec.t_end / dt).ceil();
        if steps.is_nan() || steps > spec.budget() as f64 {
            return Err(Error::input(
                file,
                "run.max_steps",
                format!(
                    "a fixed step dt = {dt} to t_end = {} takes {steps:e} steps, more than the \
                     work budget of {} (raise run.max_steps or --max-steps)",
                    spec.t_end,
                    spec.budget()
                ),
            ));
        }
    }
    Ok(())
}

/// Run `spec` with extra observers of the driver (progress, monitors).
pub fn execute_observed(spec: &RunSpec, observers: Vec<&mut dyn Observer>) -> Result<RunResult> {
    // The wall-clock limit and the cancellation flag watch every run, a gait's too.
    let limit = spec
        .max_seconds
        .unwrap_or(super::limits::DEFAULT_MAX_SECONDS);
    let mut deadline = super::limits::Deadline::new(limit);
    let mut cancel = spec.cancel.clone().unwrap_or_default();
    let mut all: Vec<&mut dyn Observer> = vec![&mut deadline, &mut cancel];
    for o in observers {
        all.push(o);
    }
    if let Some(g) = &spec.scenario.gait {
        return gait::execute(spec, g, all);
    }
    check_budget(spec)?;
    let built = system::build(spec)?;
    let integrator = spec.method.integrator()?;
    let mut cfg = RunConfig::new(spec.t_end, spec.samples);
    cfg.max_steps = spec.budget();
    cfg.observers.borrow_mut().extend(all);
    let out = integrator.integrate(&*built.sys, &built.y0, &cfg)?;
    let summary = summarise(spec, &out, built.order);
    Ok(RunResult {
        spec: spec.clone(),
        output: out,
        summary,
        gait: None,
    })
}

/// The cylinder centres, the added-mass matrix and the mass matrix at a scenario's initial
/// configuration (`hydroring mass`).
#[derive(Debug, Clone)]
pub struct InitialMatrices {
    /// Cylinder centres (units a).
    pub centres: Vec<[f64; 2]>,
    /// `M_add` (2n × 2n, units ρπa²).
    pub added_mass: nalgebra::DMatrix<f64>,
    /// `M(q) = Jᵀ(M_cyl + M_add)J` (dof × dof).
    pub mass: nalgebra::DMatrix<f64>,
}

/// [`InitialMatrices`] of `sc` under the added-mass model `model`.
pub fn initial_matrices(sc: &Scenario, model: &Arc<dyn AddedMass>) -> Result<InitialMatrices> {
    if sc.has_rings() {
        return system::rings_matrices(sc, model);
    }
    let sys = crate::model::System::new(sc.ring.clone(), fresh(model));
    let init = sc.initial_for(Variant::Coupled, sys.added_mass())?;
    let q = &init.q;
    Ok(InitialMatrices {
        centres: sys.centres(q),
        added_mass: sys.added_mass_matrix(q)?,
        mass: sys.mass_matrix(q)?,
    })
}

/// A fresh copy of `model` ([`AddedMass::fresh`]), else `model` itself (stateless models).
pub fn fresh(model: &Arc<dyn AddedMass>) -> Arc<dyn AddedMass> {
    model.fresh().unwrap_or_else(|| model.clone())
}

/// `summary.json` of a finished run of `spec` (`order`: the truncation order used at t = 0, for
/// series models).
pub fn summarise(spec: &RunSpec, out: &RunOutput, order: Option<usize>) -> Summary {
    Summary {
        scenario: spec.scenario.name.clone(),
        variant: spec.variant,
        added_mass: spec.model_used().name().to_string(),
        order,
        locked_momentum: (spec.variant == Variant::Locked).then_some(spec.locked_momentum),
        method: spec.method.record(),
        t_end: spec.t_end,
        final_state: FinalState {
            t: spec.t_end,
            q: out.last.q.clone(),
            qdot: out.last.qdot.clone(),
            p: out.last.p.clone(),
            centre_of_mass: out.last.centre_of_mass,
            ring_centre: out.last.ring_centre,
            rings: out.last.rings.iter().map(Into::into).collect(),
        },
        invariants: InvariantSummary {
            initial: out.initial.total,
            last: out.last.total,
            max_abs_drift: out.drift,
            max_rel_drift: RelDrift {
                energy: out.drift.energy_rel,
            },
        },
        body: BodySummary {
            initial: out.initial.body,
            last: out.last.body,
        },
        stats: out.stats,
        gait: None,
    }
}
