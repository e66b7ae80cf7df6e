//! Time integrators behind one trait, sharing one driver loop ([`driver::drive`]).
//!
//! A method implements [`Stepper`] (advance one step, dense output inside the last step, its own
//! counters); the driver owns the loop, the output grid, the invariant monitoring and the
//! statistics. [`Integrator`] is the configured method (a [`MethodConfig`]) that builds a stepper
//! for a run. The registry [`KINDS`] / [`MethodConfig::integrator`] is what the CLI and the harness use.

pub mod driver;
pub mod explicit;
pub mod fixed_step;
pub mod gauss4;
pub mod implicit_midpoint;
pub mod newton;
pub mod rk45;
pub mod variational;

pub use driver::{drive, Drift, RunConfig, RunOutput, Sample, Stats};

use crate::error::{Error, Result};
use crate::model::System;
use serde::{Deserialize, Serialize};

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
    /// `f(y)` at the current state if the method already has it (the first-same-as-last stage
    /// of an explicit step): the driver reads `q̇` from it to monitor the energy without a solve.
    fn derivative(&self) -> Option<&[f64]> {
        None
    }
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
    "gauss4",
    "dop853",
    "verner98",
];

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
    /// Step of fixed-step methods (`implicit-midpoint`, `variational`, `variational-midpoint`,
    /// `gauss4`: required, scaled time units 1/ω_n). For `dop853` and `verner98` optional: a
    /// fixed step instead of error control.
    #[serde(default)]
    pub dt: Option<f64>,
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
        match self.integrator.as_str() {
            "rk45" => Ok(Box::new(rk45::Rk45 {
                rtol: self.rtol.unwrap_or(1e-10),
                atol: self.atol.unwrap_or(1e-12),
            })),
            "implicit-midpoint" => Ok(Box::new(implicit_midpoint::ImplicitMidpoint::from_config(
                self,
            )?)),
            "variational" => Ok(Box::new(variational::Variational::from_config(
                variational::Rule::Trapezoidal,
                self,
            )?)),
            "variational-midpoint" => Ok(Box::new(variational::Variational::from_config(
                variational::Rule::Midpoint,
                self,
            )?)),
            "gauss4" => Ok(Box::new(gauss4::Gauss4::from_config(self)?)),
            "dop853" | "verner98" => Ok(Box::new(explicit::ExplicitRk {
                tableau: explicit::tableau(&self.integrator).expect("listed kind"),
                rtol: self.rtol.unwrap_or(1e-10),
                atol: self.atol.unwrap_or(1e-12),
                dt: self.dt,
            })),
            other => Err(bad(
                "integrator",
                format!("unknown integrator {other:?} (known: {})", KINDS.join(", ")),
            )),
        }
    }
}
