//! Time integrators behind one trait, sharing one driver loop ([`driver::drive`]).
//!
//! A method implements [`Stepper`] (advance one step, dense output inside the last step, its own
//! counters); the driver owns the loop, the output grid, the invariant monitoring and the
//! statistics. [`Integrator`] is the configured method (a [`MethodConfig`]) that builds a stepper
//! for a run. The registry [`KINDS`] / [`MethodConfig::integrator`] is what the CLI and the harness use.

pub mod composition;
pub mod discrete_gradient;
pub mod driver;
pub mod fixed_step;
pub mod implicit_rk;
pub mod newton;
pub mod rk45;
pub mod variational;

pub use driver::{drive, Drift, RunConfig, RunOutput, Sample, Stats};

use crate::error::{Error, Result};
use crate::model::System;
use fixed_step::DynFixedStep;
use implicit_rk::{gauss, lobatto, radau, ImplicitRk};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// One step at a time. `y = (q, p)` in the system's coordinates.
pub trait Stepper {
    /// Advance by one accepted step, never past the end time given at construction.
    fn step(&mut self, sys: &System) -> Result<()>;
    /// Current time.
    fn time(&self) -> f64;
    /// Current state.
    fn state(&self) -> &[f64];
    /// The state at `t` in `[t_previous, t_now]` (dense output of the last step).
    fn interpolate(&self, sys: &System, t: f64, out: &mut [f64]) -> Result<()>;
    /// Rejected steps so far (adaptive methods).
    fn rejected(&self) -> usize {
        0
    }
    /// Newton (or fixed-point) iterations so far (implicit methods).
    fn newton_iterations(&self) -> usize {
        0
    }
}

/// A configured time-integration method.
pub trait Integrator: Send + Sync {
    /// Integrate `y0` from `t = 0` to `cfg.t_end` through the shared driver.
    fn integrate(&self, sys: &System, y0: &[f64], cfg: &RunConfig) -> Result<RunOutput>;
}

/// Integrator kinds known to [`MethodConfig::integrator`].
pub const KINDS: &[&str] = &[
    "rk45",
    "implicit-midpoint",
    "variational",
    "variational-midpoint",
    "gauss2",
    "gauss4",
    "gauss6",
    "gauss8",
    "radau3",
    "radau5",
    "lobatto3ab",
    "compose",
    "discrete-gradient",
];

/// The kinds that are symmetric one-step maps, usable as `base` of `integrator = "compose"`.
pub fn symmetric_kinds() -> Vec<&'static str> {
    let symmetric = |k: &str| {
        let m = MethodConfig {
            integrator: k.into(),
            dt: Some(1.0),
            ..MethodConfig::default()
        };
        matches!(m.symmetric(), Ok(Some(_)))
    };
    KINDS.iter().copied().filter(|k| symmetric(k)).collect()
}

/// A method file (`methods/*.toml`, INTERFACE.md) after command-line overrides.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MethodConfig {
    /// Name of the method file (or of the integrator when none was given); default the file stem.
    #[serde(default)]
    pub name: String,
    /// Integrator kind, one of [`KINDS`].
    pub integrator: String,
    /// Relative tolerance of adaptive methods (default 1e-10).
    #[serde(default)]
    pub rtol: Option<f64>,
    /// Absolute tolerance of adaptive methods (default 1e-12).
    #[serde(default)]
    pub atol: Option<f64>,
    /// Step of fixed-step methods (every kind but `rk45`: required, scaled time units 1/ω_n;
    /// for `compose`, the step of the composed method).
    #[serde(default)]
    pub dt: Option<f64>,
    /// Base method of `integrator = "compose"`, a symmetric kind ([`symmetric_kinds`];
    /// required there).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base: Option<String>,
    /// Coefficient list of `integrator = "compose"`, one of [`composition::Scheme::ALL`]
    /// (`triple-jump`, `suzuki5`, `kahan-li9`; required there).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scheme: Option<String>,
    /// Newton residual tolerance of implicit methods, relative to `‖y0‖∞`
    /// (default: round-off, `max(8, dof)·ε_machine`; see [`newton::NewtonOptions`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub newton_tolerance: Option<f64>,
    /// Newton iteration cap per solve of implicit methods (default 50).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub newton_max_iterations: Option<usize>,
}

impl Default for MethodConfig {
    fn default() -> Self {
        MethodConfig {
            name: "rk45".into(),
            integrator: "rk45".into(),
            rtol: Some(1e-10),
            atol: Some(1e-12),
            dt: None,
            base: None,
            scheme: None,
            newton_tolerance: None,
            newton_max_iterations: None,
        }
    }
}

impl MethodConfig {
    /// The Newton options of implicit methods: defaults with this file's overrides.
    pub fn newton_options(&self) -> newton::NewtonOptions {
        let mut o = newton::NewtonOptions::default();
        if self.newton_tolerance.is_some() {
            o.tolerance = self.newton_tolerance;
        }
        if let Some(k) = self.newton_max_iterations {
            o.max_iterations = k;
        }
        o
    }

    /// Build the integrator this configuration describes, checking its parameters.
    pub fn integrator(&self) -> Result<Box<dyn Integrator>> {
        let bad = |key: &str, reason: String| Error::input(&self.name, key, reason);
        let positive = |key: &str, v: Option<f64>| -> Result<()> {
            match v {
                Some(x) if !(x.is_finite() && x > 0.0) => {
                    Err(bad(key, format!("must be finite and > 0, got {x}")))
                }
                _ => Ok(()),
            }
        };
        positive("rtol", self.rtol)?;
        positive("atol", self.atol)?;
        positive("dt", self.dt)?;
        positive("newton_tolerance", self.newton_tolerance)?;
        if self.newton_max_iterations == Some(0) {
            return Err(bad("newton_max_iterations", "must be at least 1".into()));
        }
        if self.integrator != composition::KIND && (self.base.is_some() || self.scheme.is_some()) {
            let key = if self.base.is_some() {
                "base"
            } else {
                "scheme"
            };
            return Err(bad(key, "only for integrator = \"compose\"".into()));
        }
        match self.integrator.as_str() {
            "rk45" => Ok(Box::new(rk45::Rk45 {
                rtol: self.rtol.unwrap_or(1e-10),
                atol: self.atol.unwrap_or(1e-12),
            })),
            "radau3" => Ok(Box::new(ImplicitRk::from_config(self, radau::radau3())?)),
            "radau5" => Ok(Box::new(ImplicitRk::from_config(self, radau::radau5())?)),
            composition::KIND => Ok(Box::new(self.composition()?)),
            other => match self.symmetric()? {
                Some(m) => Ok(Box::new(m)),
                None => Err(bad(
                    "integrator",
                    format!("unknown integrator {other:?} (known: {})", KINDS.join(", ")),
                )),
            },
        }
    }

    /// The symmetric fixed-step method of this kind, `None` for the others.
    fn symmetric(&self) -> Result<Option<Arc<dyn DynFixedStep>>> {
        let rk = |s| -> Result<Arc<dyn DynFixedStep>> {
            Ok(Arc::new(ImplicitRk::from_config(self, gauss::tableau(s))?))
        };
        let vi = |rule| -> Result<Arc<dyn DynFixedStep>> {
            Ok(Arc::new(variational::Variational::from_config(rule, self)?))
        };
        Ok(Some(match self.integrator.as_str() {
            "implicit-midpoint" => Arc::new(ImplicitRk::from_config(
                self,
                gauss::tableau(1).map(|t| implicit_rk::tableau::Tableau {
                    name: "implicit-midpoint",
                    ..t
                }),
            )?),
            "gauss2" => rk(1)?,
            "gauss4" => rk(2)?,
            "gauss6" => rk(3)?,
            "gauss8" => rk(4)?,
            "lobatto3ab" => Arc::new(ImplicitRk::from_config(self, lobatto::tableau())?),
            "variational" => vi(variational::Rule::Trapezoidal)?,
            "variational-midpoint" => vi(variational::Rule::Midpoint)?,
            "discrete-gradient" => {
                Arc::new(discrete_gradient::DiscreteGradient::from_config(self)?)
            }
            _ => return Ok(None),
        }))
    }

    /// `integrator = "compose"`: `base` (a symmetric kind) composed by `scheme`.
    fn composition(&self) -> Result<composition::Composition> {
        let bad = |key: &str, reason: String| Error::input(&self.name, key, reason);
        let scheme = composition::Composition::parse_scheme(&self.name, self.scheme.as_deref())?;
        let kind = self.base.as_deref().ok_or_else(|| {
            bad(
                "base",
                format!(
                    "required for integrator = \"compose\" (one of {})",
                    symmetric_kinds().join(", ")
                ),
            )
        })?;
        let base_cfg = MethodConfig {
            integrator: kind.to_string(),
            base: None,
            scheme: None,
            ..self.clone()
        };
        let base = base_cfg.symmetric()?.ok_or_else(|| {
            bad(
                "base",
                format!(
                    "{kind:?} is not a symmetric one-step kind (known: {})",
                    symmetric_kinds().join(", ")
                ),
            )
        })?;
        Ok(composition::Composition {
            base,
            scheme,
            dt: fixed_step::require_dt(&self.name, self.dt)?,
        })
    }
}
