//! Time integrators behind one trait, sharing one driver loop ([`driver::drive`]).
//!
//! A method implements [`Stepper`] (advance one step, dense output inside the last step, its own
//! counters); the driver owns the loop, the output grid, the invariant monitoring and the
//! statistics. [`Integrator`] is the configured method (a [`MethodConfig`]) that builds a stepper
//! for a run. The registry [`Kind`] / [`MethodConfig::integrator`] is what the CLI and the harness use.

pub mod driver;
pub mod fixed_step;
pub mod gauss4;
pub mod implicit_midpoint;
pub mod newton;
pub mod rk45;
pub mod variational;

pub use driver::{
    drive, Drift, DriftMonitor, Observer, RunConfig, RunOutput, Sample, Sampler, Stats, StepView,
};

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

/// The integrator kinds: the `integrator = "…"` of a method file and `--integrator` on the command
/// line (one typed registry shared by serde and clap, so `--help` lists every kind).
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    Serialize,
    Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum Kind {
    /// Explicit Runge–Kutta 5(4) (Tsitouras, diffsol), adaptive (`rtol`, `atol`).
    Rk45,
    /// Implicit midpoint rule, fixed step (`dt`).
    ImplicitMidpoint,
    /// Variational integrator, trapezoidal discrete Lagrangian (`dt`).
    Variational,
    /// Variational integrator, midpoint discrete Lagrangian (`dt`).
    VariationalMidpoint,
    /// Two-stage Gauss–Legendre collocation, order 4 (`dt`).
    Gauss4,
}

impl Kind {
    /// Every kind, in documentation order.
    pub const ALL: [Kind; 5] = [
        Kind::Rk45,
        Kind::ImplicitMidpoint,
        Kind::Variational,
        Kind::VariationalMidpoint,
        Kind::Gauss4,
    ];

    /// The name in method files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Rk45 => "rk45",
            Kind::ImplicitMidpoint => "implicit-midpoint",
            Kind::Variational => "variational",
            Kind::VariationalMidpoint => "variational-midpoint",
            Kind::Gauss4 => "gauss4",
        }
    }

    /// Whether the kind takes a fixed step `dt` (else it is adaptive, with `rtol` and `atol`).
    pub fn fixed_step(self) -> bool {
        !matches!(self, Kind::Rk45)
    }

    /// Whether the kind solves a nonlinear system per step (reads the Newton options).
    pub fn implicit(self) -> bool {
        self.fixed_step()
    }

    fn build(self, cfg: &MethodConfig) -> Result<Box<dyn Integrator>> {
        Ok(match self {
            Kind::Rk45 => Box::new(rk45::Rk45 {
                rtol: cfg.rtol.unwrap_or(1e-10),
                atol: cfg.atol.unwrap_or(1e-12),
            }),
            Kind::ImplicitMidpoint => {
                Box::new(implicit_midpoint::ImplicitMidpoint::from_config(cfg)?)
            }
            Kind::Variational => Box::new(variational::Variational::from_config(
                variational::Rule::Trapezoidal,
                cfg,
            )?),
            Kind::VariationalMidpoint => Box::new(variational::Variational::from_config(
                variational::Rule::Midpoint,
                cfg,
            )?),
            Kind::Gauss4 => Box::new(gauss4::Gauss4::from_config(cfg)?),
        })
    }
}

impl std::fmt::Display for Kind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A method file (`methods/*.toml`, docs/interface.md) after command-line overrides.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MethodConfig {
    /// Name of the method file (or of the integrator when none was given); default the file stem.
    #[serde(default)]
    pub name: String,
    /// Integrator kind.
    pub integrator: Kind,
    /// Relative tolerance of adaptive methods (default 1e-10).
    #[serde(default)]
    pub rtol: Option<f64>,
    /// Absolute tolerance of adaptive methods (default 1e-12).
    #[serde(default)]
    pub atol: Option<f64>,
    /// Step of fixed-step methods (`implicit-midpoint`, `variational`, `variational-midpoint`,
    /// `gauss4`: required, scaled time units 1/ω_n).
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
            integrator: Kind::Rk45,
            rtol: Some(1e-10),
            atol: Some(1e-12),
            dt: None,
            newton_tolerance: None,
            newton_max_iterations: None,
        }
    }
}

impl MethodConfig {
    /// A method of `kind` with its default parameters and nothing set (name = the kind).
    pub fn of_kind(kind: Kind) -> MethodConfig {
        MethodConfig {
            name: kind.name().into(),
            integrator: kind,
            rtol: None,
            atol: None,
            dt: None,
            newton_tolerance: None,
            newton_max_iterations: None,
        }
    }

    /// Reject parameters the kind does not read (`rtol`/`atol` of a fixed-step method, `dt` of an
    /// adaptive one, Newton options of an explicit one): the key names the parameter.
    pub fn check_applicable(&self) -> Result<()> {
        let k = self.integrator;
        let unused = [
            ("rtol", self.rtol.is_some() && k.fixed_step()),
            ("atol", self.atol.is_some() && k.fixed_step()),
            ("dt", self.dt.is_some() && !k.fixed_step()),
            (
                "newton_tolerance",
                self.newton_tolerance.is_some() && !k.implicit(),
            ),
            (
                "newton_max_iterations",
                self.newton_max_iterations.is_some() && !k.implicit(),
            ),
        ];
        match unused.iter().find(|u| u.1) {
            Some((key, _)) => Err(Error::input(
                &self.name,
                *key,
                format!(
                    "does not apply to integrator {k} ({})",
                    if k.fixed_step() {
                        "a fixed-step method: give dt"
                    } else {
                        "an adaptive method: give rtol, atol"
                    }
                ),
            )),
            None => Ok(()),
        }
    }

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
        self.integrator.build(self)
    }
}
