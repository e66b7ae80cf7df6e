//! `validation/gates.toml`: the regression rule and the gated runs, each with its theory
//! thresholds (`max`) and baseline-only metrics (`track`). Unknown methods, models, variants and
//! metrics are bad input naming the file and the gate.

use super::metrics::Metric;
use crate::added_mass::{AddedMass, Model};
use crate::error::{Error, Result};
use crate::harness::files::read_toml;
use crate::harness::method::find_method;
use crate::harness::report::matrix::scaled_samples;
use crate::harness::run::RunSpec;
use crate::harness::scenario::Scenario;
use crate::integrators::Method;
use crate::model::{LockedMomentum, RingKind, Variant};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGates {
    regression: Regression,
    #[serde(default)]
    gate: Vec<RawGate>,
}

/// The regression rule against the baselines.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Regression {
    /// Accuracy metrics may be at most `factor · baseline + floor`.
    pub factor: f64,
    /// Absolute round-off floor added to the accuracy limit.
    pub floor: f64,
    /// Cost metrics may be at most `cost_factor · baseline`.
    pub cost_factor: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGate {
    id: String,
    scenario: String,
    method: String,
    #[serde(default)]
    added_mass: Option<String>,
    #[serde(default)]
    variant: Option<Variant>,
    #[serde(default)]
    locked_momentum: Option<LockedMomentum>,
    #[serde(default)]
    t_end: Option<f64>,
    #[serde(default)]
    samples: Option<usize>,
    #[serde(default)]
    theory: String,
    /// Theory thresholds: metric → largest allowed value.
    #[serde(default)]
    max: BTreeMap<Metric, f64>,
    /// Metrics compared with the baseline only.
    #[serde(default)]
    track: Vec<Metric>,
}

/// A validated gate entry.
#[derive(Debug, Clone)]
pub struct Gate {
    /// Gate id (the baseline key).
    pub id: String,
    /// The run.
    pub spec: RunSpec,
    /// The theory behind the thresholds, in words.
    pub theory: String,
    /// Metric → theory threshold (`None`: baseline only), in [`Metric::ALL`] order.
    pub metrics: Vec<(Metric, Option<f64>)>,
}

/// `gates.toml` after validation.
#[derive(Debug, Clone)]
pub struct Gates {
    /// Where it was read from.
    pub path: PathBuf,
    /// The regression rule.
    pub regression: Regression,
    /// The gated runs.
    pub gates: Vec<Gate>,
}

/// Where the names of a gates file resolve: methods and models given as values first, then
/// the method files of `methods_dir` and the built-in models.
#[derive(Debug, Clone, Copy)]
pub struct Resolver<'a> {
    /// Methods as values.
    pub methods: &'a [Arc<dyn Method>],
    /// Directory of method files.
    pub methods_dir: &'a Path,
    /// Added-mass models as values.
    pub models: &'a [Arc<dyn AddedMass>],
}

impl Resolver<'_> {
    fn method(&self, name: &str) -> Result<Arc<dyn Method>> {
        match self.methods.iter().find(|m| m.name() == name) {
            Some(m) => Ok(m.clone()),
            None => Ok(Arc::new(find_method(self.methods_dir, name)?)),
        }
    }

    /// The model named `name` (default `far-field`) for `sc`.
    fn model(
        &self,
        name: Option<&str>,
        sc: &Scenario,
    ) -> std::result::Result<Arc<dyn AddedMass>, String> {
        let name = name.unwrap_or(Model::FarField.name());
        if let Some(m) = self.models.iter().find(|m| m.name() == name) {
            return Ok(sc.model_for(m));
        }
        match Model::parse(name) {
            Some(m) => Ok(m.build(sc.order)),
            None => {
                let mut known: Vec<&str> = self.models.iter().map(|m| m.name()).collect();
                known.extend(Model::ALL.map(Model::name));
                Err(format!(
                    "unknown added-mass model {name:?} (known: {})",
                    known.join(", ")
                ))
            }
        }
    }
}

fn spec_of(
    g: &RawGate,
    dir: &Path,
    names: &Resolver,
    err: &dyn Fn(&str, String) -> Error,
) -> Result<RunSpec> {
    let sc = Scenario::load(dir.join(&g.scenario)).map_err(|e| err("scenario", e.to_string()))?;
    // A path is relative to the gates file, as the scenario is.
    let method = if crate::harness::method::is_path(&g.method) {
        crate::harness::method::load_method(&dir.join(&g.method)).map(Arc::from)
    } else {
        names.method(&g.method)
    }
    .map_err(|e| err("method", e.to_string()))?;
    let model = names
        .model(g.added_mass.as_deref(), &sc)
        .map_err(|e| err("added_mass", e))?;
    let mut spec = RunSpec::new(sc, method, g.variant.unwrap_or(Variant::Coupled));
    spec.added_mass = model;
    spec.locked_momentum = g.locked_momentum.unwrap_or_default();
    if let Some(t) = g.t_end {
        if !(t.is_finite() && t > 0.0) {
            return Err(err("t_end", format!("must be > 0, got {t}")));
        }
        spec.samples = scaled_samples(spec.samples, spec.t_end, t);
        spec.t_end = t;
    }
    if let Some(s) = g.samples {
        let max = crate::harness::scenario::MAX_SAMPLES;
        if !(2..=max).contains(&s) {
            return Err(err("samples", format!("need 2 to {max}, got {s}")));
        }
        spec.samples = s;
    }
    if let Some((m, t)) = g.max.iter().find(|(_, t)| !(t.is_finite() && **t >= 0.0)) {
        return Err(err(
            &format!("max.{}", m.name()),
            format!("a threshold must be finite and ≥ 0, got {t}"),
        ));
    }
    Ok(spec)
}

fn metrics_of(
    g: &RawGate,
    spec: &RunSpec,
    err: &dyn Fn(&str, String) -> Error,
) -> Result<Vec<(Metric, Option<f64>)>> {
    let ring = &spec.scenario.ring;
    let rings = &spec.scenario.rings;
    // Several rings: p_x, p_y are invariants only when every ring is free (docs/model.md §8).
    let fixed = match rings.is_empty() {
        true => ring.kind == RingKind::Fixed,
        false => rings.iter().any(|r| r.ring.kind == RingKind::Fixed),
    };
    let mut metrics = Vec::new();
    for m in Metric::ALL {
        let thr = g.max.get(&m).copied();
        if thr.is_none() && !g.track.contains(&m) {
            continue;
        }
        if m.needs_free_ring() && fixed {
            return Err(err(m.name(), "a fixed ring has no linear momentum".into()));
        }
        if m == Metric::ClosedForm && !rings.is_empty() {
            let reason = "the closed form is of one decoupled fixed ring, not of several rings";
            return Err(err(m.name(), reason.into()));
        }
        if m == Metric::ClosedForm {
            let uniform = ring.springs.iter().all(|k| *k == ring.springs[0])
                && ring.radii.iter().all(|a| *a == 1.0);
            if !(spec.variant == Variant::Decoupled && ring.kind == RingKind::Fixed && uniform) {
                return Err(err(
                    m.name(),
                    "the closed form holds for the decoupled fixed ring with unit radii and uniform springs only".into(),
                ));
            }
        }
        metrics.push((m, thr));
    }
    if metrics.is_empty() {
        return Err(err("max", "gate checks no metric".into()));
    }
    Ok(metrics)
}

impl Gates {
    /// Read and validate a gates file; methods are looked up in `methods_dir`.
    pub fn load(path: &Path, methods_dir: &Path) -> Result<Gates> {
        let names = Resolver {
            methods: &[],
            methods_dir,
            models: &[],
        };
        Gates::load_with(path, &names)
    }

    /// Read and validate a gates file; method and model names resolve through `names`.
    pub fn load_with(path: &Path, names: &Resolver) -> Result<Gates> {
        let file = path.display().to_string();
        let raw: RawGates = read_toml(path)?;
        let r = raw.regression;
        let finite = r.factor.is_finite() && r.floor.is_finite() && r.cost_factor.is_finite();
        if !(finite && r.factor >= 1.0 && r.floor >= 0.0 && r.cost_factor >= 1.0) {
            return Err(Error::input(
                &file,
                "regression",
                "need finite factor ≥ 1, floor ≥ 0, cost_factor ≥ 1",
            ));
        }
        let dir = path.parent().unwrap_or(Path::new("."));
        let mut gates: Vec<Gate> = Vec::new();
        for g in raw.gate {
            let err = |k: &str, reason: String| {
                Error::input(&file, format!("gate {:?}: {k}", g.id), reason)
            };
            if gates.iter().any(|x| x.id == g.id) {
                return Err(err("id", "duplicate gate id".into()));
            }
            let spec = spec_of(&g, dir, names, &err)?;
            let metrics = metrics_of(&g, &spec, &err)?;
            gates.push(Gate {
                id: g.id,
                spec,
                theory: g.theory,
                metrics,
            });
        }
        if gates.is_empty() {
            return Err(Error::input(&file, "gate", "no [[gate]] entries"));
        }
        Ok(Gates {
            path: path.to_path_buf(),
            regression: r,
            gates,
        })
    }
}
