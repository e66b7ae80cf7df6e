//! One run: scenario × method × added-mass model × variant → trajectory and summary
//! (INTERFACE.md `hydroring run`). Output files are written whole or not at all.

use super::scenario::Scenario;
use crate::added_mass::{self, Order};
use crate::error::{Error, Result};
use crate::integrators::{Drift, MethodConfig, RunConfig, RunOutput, Stats};
use crate::model::{Invariants, LockedMomentum, Observation, RingKind, Variant};
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::Path;

/// Everything that defines a run.
#[derive(Debug, Clone)]
pub struct RunSpec {
    pub scenario: Scenario,
    pub method: MethodConfig,
    /// Added-mass model of the coupled and locked variants.
    pub added_mass: String,
    pub order: Order,
    pub variant: Variant,
    pub locked_momentum: LockedMomentum,
    pub t_end: f64,
    pub samples: usize,
}

impl RunSpec {
    /// The scenario's defaults with the given method.
    pub fn new(scenario: Scenario, method: MethodConfig, variant: Variant) -> RunSpec {
        RunSpec {
            added_mass: scenario.added_mass.clone(),
            order: scenario.order,
            t_end: scenario.t_end,
            samples: scenario.samples,
            scenario,
            method,
            variant,
            locked_momentum: LockedMomentum::Total,
        }
    }
}

/// `summary.json` (INTERFACE.md).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Summary {
    pub scenario: String,
    pub variant: String,
    /// The model actually used (`decoupled` for the decoupled variant).
    pub added_mass: String,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub order: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub locked_momentum: Option<String>,
    pub method: MethodConfig,
    pub t_end: f64,
    #[serde(rename = "final")]
    pub final_state: FinalState,
    pub invariants: InvariantSummary,
    pub body: BodySummary,
    pub stats: StatsOut,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct FinalState {
    pub t: f64,
    pub q: Vec<f64>,
    pub qdot: Vec<f64>,
    pub p: Vec<f64>,
    pub centre_of_mass: [f64; 2],
    pub ring_centre: [f64; 2],
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Inv {
    #[serde(rename = "E")]
    pub energy: f64,
    pub h: f64,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub px: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub py: Option<f64>,
}

impl From<&Invariants> for Inv {
    fn from(i: &Invariants) -> Self {
        Inv {
            energy: i.energy,
            h: i.h,
            px: i.px,
            py: i.py,
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct RelDrift {
    #[serde(rename = "E")]
    pub energy: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct InvariantSummary {
    pub initial: Inv,
    #[serde(rename = "final")]
    pub last: Inv,
    pub max_abs_drift: Inv,
    pub max_rel_drift: RelDrift,
}

/// Body-only parts (MODEL.md §5) at t = 0 and at the end.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct BodySummary {
    pub initial: Inv,
    #[serde(rename = "final")]
    pub last: Inv,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct StatsOut {
    pub steps: usize,
    pub rejected: usize,
    pub rhs_evals: usize,
    pub newton_iterations: usize,
    pub wall_seconds: f64,
}

impl From<&Stats> for StatsOut {
    fn from(s: &Stats) -> Self {
        StatsOut {
            steps: s.steps,
            rejected: s.rejected,
            rhs_evals: s.rhs_evals,
            newton_iterations: s.newton_iterations,
            wall_seconds: s.wall_seconds,
        }
    }
}

fn drift_inv(d: &Drift) -> Inv {
    Inv {
        energy: d.energy,
        h: d.h,
        px: d.px,
        py: d.py,
    }
}

/// A finished run.
#[derive(Debug, Clone)]
pub struct RunResult {
    pub spec: RunSpec,
    pub output: RunOutput,
    pub summary: Summary,
}

/// Run `spec`. `progress` (if any) is advanced to 1000 at `t_end`.
pub fn execute(spec: &RunSpec, progress: Option<indicatif::ProgressBar>) -> Result<RunResult> {
    let sc = &spec.scenario;
    let model = added_mass::by_name(&spec.added_mass, spec.order)?;
    let sys = spec.variant.system(&sc.ring, &model);
    let deformable = crate::model::System::new(sc.ring.clone(), model.clone());
    let init = sc.initial_for(spec.variant, &model)?;
    let y0 = init
        .state(&sys, &deformable, spec.locked_momentum)
        .map_err(|e| e.at_time(0.0))?;
    let integrator = spec.method.integrator()?;
    let cfg = RunConfig {
        t_end: spec.t_end,
        samples: spec.samples,
        progress,
    };
    let out = integrator.integrate(&sys, &y0, &cfg)?;
    let order = sys
        .added_mass()
        .order_used(&sc.ring.centres(&init.q), &sc.ring.radii);
    let summary = Summary {
        scenario: sc.name.clone(),
        variant: spec.variant.name().into(),
        added_mass: sys.added_mass().name().into(),
        order,
        locked_momentum: (spec.variant == Variant::Locked)
            .then(|| spec.locked_momentum.name().to_string()),
        method: spec.method.clone(),
        t_end: spec.t_end,
        final_state: FinalState {
            t: spec.t_end,
            q: out.last.q.clone(),
            qdot: out.last.qdot.clone(),
            p: out.last.p.clone(),
            centre_of_mass: out.last.centre_of_mass,
            ring_centre: out.last.ring_centre,
        },
        invariants: InvariantSummary {
            initial: (&out.initial.total).into(),
            last: (&out.last.total).into(),
            max_abs_drift: drift_inv(&out.drift),
            max_rel_drift: RelDrift {
                energy: out.drift.energy_rel,
            },
        },
        body: BodySummary {
            initial: (&out.initial.body).into(),
            last: (&out.last.body).into(),
        },
        stats: (&out.stats).into(),
    };
    Ok(RunResult {
        spec: spec.clone(),
        output: out,
        summary,
    })
}

/// The cylinder centres, the added-mass matrix and the mass matrix at a scenario's initial
/// configuration (`hydroring mass`).
#[derive(Debug, Clone)]
pub struct InitialMatrices {
    pub centres: Vec<[f64; 2]>,
    /// `M_add` (2n × 2n, units ρπa²).
    pub added_mass: nalgebra::DMatrix<f64>,
    /// `M(q) = Jᵀ(M_cyl + M_add)J` (dof × dof).
    pub mass: nalgebra::DMatrix<f64>,
}

/// [`InitialMatrices`] of `sc` under the added-mass model `model`.
pub fn initial_matrices(sc: &Scenario, model: &str, order: Order) -> Result<InitialMatrices> {
    let model = added_mass::by_name(model, order)?;
    let sys = crate::model::System::new(sc.ring.clone(), model);
    let init = sc.initial_for(Variant::Coupled, sys.added_mass())?;
    let q = &init.q;
    Ok(InitialMatrices {
        centres: sys.centres(q),
        added_mass: sys.added_mass_matrix(q)?,
        mass: sys.mass_matrix(q)?,
    })
}

/// Column names of `trajectory.csv` for a ring.
pub fn csv_columns(kind: RingKind, n: usize) -> Vec<String> {
    let mut q: Vec<String> = Vec::new();
    if kind == RingKind::Free {
        q.push("x0".into());
        q.push("y0".into());
    }
    q.extend((1..=n).map(|i| format!("theta{i}")));
    let mut cols = vec!["t".to_string()];
    cols.extend(q.iter().cloned());
    cols.extend(q.iter().map(|c| format!("{c}_dot")));
    let inv = |pre: &str| -> Vec<String> {
        let mut v = vec![format!("E{pre}"), format!("h{pre}")];
        if kind == RingKind::Free {
            v.push(format!("px{pre}"));
            v.push(format!("py{pre}"));
        }
        v
    };
    cols.extend(inv(""));
    cols.extend(inv("_body"));
    cols.extend(["com_x", "com_y", "ring_x", "ring_y"].map(String::from));
    cols
}

fn csv_row(t: f64, o: &Observation, out: &mut String) {
    use std::fmt::Write as _;
    let s: Vec<String> = observation_row(t, o)
        .iter()
        .map(|v| format!("{v:.17e}"))
        .collect();
    let _ = writeln!(out, "{}", s.join(","));
}

/// The values of one `trajectory.csv` row, in the order of [`csv_columns`].
pub fn observation_row(t: f64, o: &Observation) -> Vec<f64> {
    let mut vals = vec![t];
    vals.extend(&o.q);
    vals.extend(&o.qdot);
    for inv in [&o.total, &o.body] {
        vals.push(inv.energy);
        vals.push(inv.h);
        vals.extend(inv.px);
        vals.extend(inv.py);
    }
    vals.extend(o.centre_of_mass);
    vals.extend(o.ring_centre);
    vals
}

/// The trajectory as CSV text (header row, one row per sample).
pub fn trajectory_csv(r: &RunResult) -> String {
    let ring = &r.spec.scenario.ring;
    let mut s = csv_columns(ring.kind, ring.n).join(",");
    s.push('\n');
    for smp in &r.output.samples {
        csv_row(smp.t, &smp.obs, &mut s);
    }
    s
}

/// Write `contents` to `path` atomically (temporary file in the same directory, then rename).
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<()> {
    let io = |e: std::io::Error| Error::Io {
        path: path.display().to_string(),
        reason: e.to_string(),
    };
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
    let mut f = std::fs::File::create(&tmp).map_err(io)?;
    f.write_all(contents).map_err(io)?;
    f.sync_all().ok();
    drop(f);
    std::fs::rename(&tmp, path).map_err(io)
}

/// Write `DIR/trajectory.csv` and `DIR/summary.json`, both or neither.
pub fn write_outputs(dir: &Path, r: &RunResult) -> Result<()> {
    let io = |e: std::io::Error| Error::Io {
        path: dir.display().to_string(),
        reason: e.to_string(),
    };
    std::fs::create_dir_all(dir).map_err(io)?;
    let csv = trajectory_csv(r);
    let json = serde_json::to_string_pretty(&r.summary).expect("summary serialises") + "\n";
    let (a, b) = (dir.join("trajectory.csv"), dir.join("summary.json"));
    write_atomic(&a, csv.as_bytes())?;
    if let Err(e) = write_atomic(&b, json.as_bytes()) {
        let _ = std::fs::remove_file(&a);
        return Err(e);
    }
    Ok(())
}
