//! Time integrators behind one trait, sharing one driver loop ([`driver::drive`]).
//!
//! A method implements [`Stepper`] (advance one step, dense output inside the last step, its own
//! counters); the driver owns the loop, the output grid, the invariant monitoring and the
//! statistics. [`Integrator`] is a configured method that builds a stepper for a run; [`Method`]
//! is a method as the harness runs it (a named factory of integrators, [`method`]). The registry
//! [`Kind`] / [`MethodConfig`] parses method files and command-line flags into methods.

pub mod adaptive;
pub mod composition;
pub mod deadline;
pub mod discrete_gradient;
pub mod driver;
pub mod energy_momentum;
pub mod explicit;
pub mod fixed_step;
pub mod implicit_rk;
pub mod method;
pub mod newton;
pub mod order_conditions;
pub mod properties;
pub mod rk45;
pub mod tableau_file;
pub mod variational;

pub use driver::{
    drive, Drift, DriftMonitor, Observer, RunConfig, RunOutput, Sample, Sampler, Stats, StepView,
    DEFAULT_MAX_STEPS,
};

pub use method::{Method, MethodRecord, StepControl};

use crate::dynamics::Mechanical;
use crate::error::{Error, Result};
use fixed_step::DynFixedStep;
use implicit_rk::{gauss, lobatto, radau, ImplicitRk};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// One step at a time. `y = (q, p)` in the system's coordinates; `sys` is the system the
/// stepper was built for (any [`Mechanical`] system, autonomous or not).
pub trait Stepper {
    /// Advance by one accepted step, never past the end time given at construction.
    fn step(&mut self, sys: &dyn Mechanical) -> Result<()>;
    /// Current time.
    fn time(&self) -> f64;
    /// Current state.
    fn state(&self) -> &[f64];
    /// The state at `t` in `[t_previous, t_now]` (dense output of the last step).
    fn interpolate(&self, sys: &dyn Mechanical, t: f64, out: &mut [f64]) -> Result<()>;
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
    /// Whether the method chooses its steps (then the driver reports `stats.dt_min`, `dt_max`).
    fn variable_steps(&self) -> bool {
        false
    }
}

/// A configured time-integration method.
pub trait Integrator: Send + Sync {
    /// Integrate `y0` from `t = 0` to `cfg.t_end` through the shared driver.
    fn integrate(&self, sys: &dyn Mechanical, y0: &[f64], cfg: &RunConfig) -> Result<RunOutput>;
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
    /// Hairer's DOP853: explicit 8(5,3) pair with 7th-order dense output, adaptive (`rtol`,
    /// `atol`; optional `dt` for a fixed step).
    Dop853,
    /// Verner's "most efficient" 9(8) pair with its 9th-order interpolant, adaptive (`rtol`,
    /// `atol`; optional `dt` for a fixed step).
    Verner98,
    /// Implicit midpoint rule (= `gauss2` under its usual name), fixed step (`dt`).
    ImplicitMidpoint,
    /// Variational integrator, trapezoidal discrete Lagrangian (`dt`).
    Variational,
    /// Variational integrator, midpoint discrete Lagrangian (`dt`).
    VariationalMidpoint,
    /// Gauss–Legendre collocation, 1 stage, order 2 (`dt`).
    Gauss2,
    /// Gauss–Legendre collocation, 2 stages, order 4 (`dt`).
    Gauss4,
    /// Gauss–Legendre collocation, 3 stages, order 6 (`dt`).
    Gauss6,
    /// Gauss–Legendre collocation, 4 stages, order 8 (`dt`).
    Gauss8,
    /// Radau IIA, 2 stages, order 3: stiffly accurate, not symplectic (`dt`).
    Radau3,
    /// Radau IIA, 3 stages, order 5: stiffly accurate, not symplectic (`dt`).
    Radau5,
    /// Lobatto IIIA–IIIB partitioned pair, 3 stages, order 4, symplectic (`dt`).
    Lobatto3ab,
    /// Composition of a symmetric `base` kind by a coefficient list `scheme` (`dt`).
    Compose,
    /// Gonzalez's midpoint discrete gradient: conserves E to the solver tolerance (`dt`).
    DiscreteGradient,
    /// The G-equivariant discrete gradient: conserves E, h, p_x, p_y to the solver tolerance
    /// (`dt`): [`energy_momentum`].
    EnergyMomentum,
    /// Reversible variable steps of a symmetric Runge–Kutta `base` by a Sundman time
    /// transformation (`tol`, Newton options): [`adaptive`].
    Adaptive,
    /// An explicit Butcher tableau from the method file (`c`, `a`, `b`, `order`; `dt`, or
    /// `b_hat`, `embedded_order` with `rtol`, `atol`): [`tableau_file::explicit_rk`].
    ExplicitRk,
    /// An implicit Butcher tableau from the method file (full `a`, `b`, `c`, `order`, `dt`,
    /// Newton options): [`tableau_file::implicit_rk`].
    ImplicitRk,
}

impl Kind {
    /// Every kind, in documentation order.
    pub const ALL: [Kind; 19] = [
        Kind::Rk45,
        Kind::Dop853,
        Kind::Verner98,
        Kind::ImplicitMidpoint,
        Kind::Variational,
        Kind::VariationalMidpoint,
        Kind::Gauss2,
        Kind::Gauss4,
        Kind::Gauss6,
        Kind::Gauss8,
        Kind::Radau3,
        Kind::Radau5,
        Kind::Lobatto3ab,
        Kind::Compose,
        Kind::DiscreteGradient,
        Kind::EnergyMomentum,
        Kind::Adaptive,
        Kind::ExplicitRk,
        Kind::ImplicitRk,
    ];

    /// The name in method files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Rk45 => "rk45",
            Kind::ImplicitMidpoint => "implicit-midpoint",
            Kind::Variational => "variational",
            Kind::VariationalMidpoint => "variational-midpoint",
            Kind::Gauss2 => "gauss2",
            Kind::Gauss4 => "gauss4",
            Kind::Gauss6 => "gauss6",
            Kind::Gauss8 => "gauss8",
            Kind::Radau3 => "radau3",
            Kind::Radau5 => "radau5",
            Kind::Lobatto3ab => "lobatto3ab",
            Kind::Compose => "compose",
            Kind::DiscreteGradient => "discrete-gradient",
            Kind::EnergyMomentum => "energy-momentum",
            Kind::Adaptive => "adaptive",
            Kind::Dop853 => "dop853",
            Kind::Verner98 => "verner98",
            Kind::ExplicitRk => "explicit-rk",
            Kind::ImplicitRk => "implicit-rk",
        }
    }

    /// The kind called `name` in files and on the command line, if any.
    pub fn parse(name: &str) -> Option<Kind> {
        Kind::ALL.into_iter().find(|k| k.name() == name)
    }

    /// Whether the kind takes a fixed step `dt` (else it is adaptive, with `rtol` and `atol`).
    pub fn fixed_step(self) -> bool {
        !self.explicit() && self != Kind::Adaptive
    }

    /// Whether the kind is an explicit Runge–Kutta pair (adaptive; `dop853`, `verner98` and
    /// `explicit-rk` also take a fixed `dt`).
    pub fn explicit(self) -> bool {
        matches!(
            self,
            Kind::Rk45 | Kind::Dop853 | Kind::Verner98 | Kind::ExplicitRk
        )
    }

    /// Whether the kind reads its Butcher tableau from the method file (`explicit-rk`,
    /// `implicit-rk`).
    pub fn tableau_file(self) -> bool {
        matches!(self, Kind::ExplicitRk | Kind::ImplicitRk)
    }

    /// Whether the kind solves a nonlinear system per step (reads the Newton options).
    pub fn implicit(self) -> bool {
        self.fixed_step() || self == Kind::Adaptive
    }

    fn build(self, cfg: &MethodConfig) -> Result<Box<dyn Integrator>> {
        Ok(match self {
            Kind::Rk45 => Box::new(rk45::Rk45 {
                rtol: cfg.rtol.unwrap_or(1e-10),
                atol: cfg.atol.unwrap_or(1e-12),
            }),
            Kind::ExplicitRk => Box::new(tableau_file::explicit_rk(cfg)?),
            Kind::ImplicitRk => Box::new(tableau_file::implicit_rk(cfg)?),
            Kind::Dop853 | Kind::Verner98 => Box::new(explicit::ExplicitRk {
                tableau: Arc::new(
                    explicit::tableau(self)
                        .ok_or_else(|| {
                            Error::input(&cfg.name, "integrator", format!("{self} has no tableau"))
                        })?
                        .clone(),
                ),
                rtol: cfg.rtol.unwrap_or(1e-10),
                atol: cfg.atol.unwrap_or(1e-12),
                dt: cfg.dt,
            }),
            Kind::Radau3 => Box::new(ImplicitRk::from_config(cfg, radau::radau3())?),
            Kind::Radau5 => Box::new(ImplicitRk::from_config(cfg, radau::radau5())?),
            Kind::Compose => Box::new(cfg.composition()?),
            Kind::Adaptive => Box::new(cfg.adaptive()?),
            k => match cfg.symmetric(k)? {
                Some(m) => Box::new(m),
                None => {
                    return Err(Error::input(
                        &cfg.name,
                        "integrator",
                        format!("{k} has no builder"),
                    ))
                }
            },
        })
    }
}

impl std::fmt::Display for Kind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The kinds that are symmetric one-step maps, usable as `base` of `integrator = "compose"`.
pub fn symmetric_kinds() -> Vec<Kind> {
    let cfg = MethodConfig {
        dt: Some(1.0),
        ..MethodConfig::default()
    };
    Kind::ALL
        .into_iter()
        .filter(|&k| matches!(cfg.symmetric(k), Ok(Some(_))))
        .collect()
}

/// The bases of `integrator = "adaptive"`: the symmetric Runge–Kutta kinds, whose steps
/// integrate every component of the state (the time too).
pub const ADAPTIVE_BASES: [Kind; 6] = [
    Kind::ImplicitMidpoint,
    Kind::Gauss2,
    Kind::Gauss4,
    Kind::Gauss6,
    Kind::Gauss8,
    Kind::Lobatto3ab,
];

fn kind_list(kinds: &[Kind]) -> String {
    kinds
        .iter()
        .map(|k| k.name())
        .collect::<Vec<_>>()
        .join(", ")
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
    /// Step of fixed-step methods (every kind but `rk45`, `dop853`, `verner98`: required, scaled
    /// time units 1/ω_n; for `compose`, the step of the composed method). For `dop853` and
    /// `verner98` optional: a fixed step instead of error control.
    #[serde(default)]
    pub dt: Option<f64>,
    /// Base method of `integrator = "compose"`, a symmetric kind ([`symmetric_kinds`];
    /// required there), and of `integrator = "adaptive"` ([`ADAPTIVE_BASES`]; required there).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base: Option<Kind>,
    /// Tolerance of `integrator = "adaptive"`: the fictive step is `tol^(1/p)` (required there,
    /// finite and > 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tol: Option<f64>,
    /// Coefficient list of `integrator = "compose"`, one of [`composition::Scheme::ALL`]
    /// (`triple-jump`, `suzuki5`, `kahan-li9`; required there).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scheme: Option<composition::Scheme>,
    /// Newton residual tolerance of implicit methods, relative to `‖y0‖∞`
    /// (default: round-off, `max(8, dof)·ε_machine`; see [`newton::NewtonOptions`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub newton_tolerance: Option<f64>,
    /// Newton iteration cap per solve of implicit methods (default 50).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub newton_max_iterations: Option<usize>,
    /// Nodes `c_i` of a tableau file (`explicit-rk`, `implicit-rk`; docs/methods.md).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c: Option<Vec<tableau_file::Coef>>,
    /// Rows of `a` of a tableau file: the strictly lower triangle for `explicit-rk`
    /// (`[[], [a21], [a31, a32], …]`), the full `s × s` matrix for `implicit-rk`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a: Option<Vec<Vec<tableau_file::Coef>>>,
    /// Weights `b_i` of a tableau file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub b: Option<Vec<tableau_file::Coef>>,
    /// Embedded weights `b̂_i` of an `explicit-rk` pair (error estimate `h Σ (b_i − b̂_i) k_i`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub b_hat: Option<Vec<tableau_file::Coef>>,
    /// The order of `b` a tableau file claims (checked against the order conditions).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub order: Option<u32>,
    /// The order of `b_hat` (checked likewise; required with `b_hat`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub embedded_order: Option<u32>,
}

impl Default for MethodConfig {
    fn default() -> Self {
        MethodConfig {
            rtol: Some(1e-10),
            atol: Some(1e-12),
            ..MethodConfig::of_kind(Kind::Rk45)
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
            base: None,
            tol: None,
            scheme: None,
            newton_tolerance: None,
            newton_max_iterations: None,
            c: None,
            a: None,
            b: None,
            b_hat: None,
            order: None,
            embedded_order: None,
        }
    }

    /// Reject parameters the kind does not read (`rtol`/`atol` of a fixed-step method, `dt` of an
    /// adaptive one, Newton options of an explicit one): the key names the parameter.
    pub fn check_applicable(&self) -> Result<()> {
        let k = self.integrator;
        let own = k.fixed_step() || k == Kind::Adaptive;
        let unused = [
            ("rtol", self.rtol.is_some() && own),
            ("atol", self.atol.is_some() && own),
            (
                "dt",
                self.dt.is_some()
                    && !k.fixed_step()
                    && !matches!(k, Kind::Dop853 | Kind::Verner98 | Kind::ExplicitRk),
            ),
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
                    match k {
                        Kind::Adaptive => "reversible variable steps: give tol",
                        k if k.fixed_step() => "a fixed-step method: give dt",
                        _ => "an adaptive method: give rtol, atol",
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
        self.check_tableau_keys()?;
        if self.integrator != Kind::Compose && self.scheme.is_some() {
            return Err(bad("scheme", "only for integrator = \"compose\"".into()));
        }
        if !matches!(self.integrator, Kind::Compose | Kind::Adaptive) && self.base.is_some() {
            let reason = "only for integrator = \"compose\" or \"adaptive\"";
            return Err(bad("base", reason.into()));
        }
        if self.integrator != Kind::Adaptive && self.tol.is_some() {
            return Err(bad("tol", "only for integrator = \"adaptive\"".into()));
        }
        self.integrator.build(self)
    }

    /// Tableau keys (`c`, `a`, `b`, `b_hat`, `order`, `embedded_order`) only with a tableau kind.
    fn check_tableau_keys(&self) -> Result<()> {
        if self.integrator.tableau_file() {
            return Ok(());
        }
        let given = [
            ("c", self.c.is_some()),
            ("a", self.a.is_some()),
            ("b", self.b.is_some()),
            ("b_hat", self.b_hat.is_some()),
            ("order", self.order.is_some()),
            ("embedded_order", self.embedded_order.is_some()),
        ];
        match given.iter().find(|g| g.1) {
            Some((key, _)) => Err(Error::input(
                &self.name,
                *key,
                "only for integrator = \"explicit-rk\" or \"implicit-rk\" (a tableau file)",
            )),
            None => Ok(()),
        }
    }

    /// The symmetric fixed-step method of kind `kind` with this file's parameters, `None` for
    /// the other kinds.
    fn symmetric(&self, kind: Kind) -> Result<Option<Arc<dyn DynFixedStep>>> {
        let rk = |s| -> Result<Arc<dyn DynFixedStep>> {
            Ok(Arc::new(ImplicitRk::from_config(self, gauss::tableau(s))?))
        };
        let vi = |rule| -> Result<Arc<dyn DynFixedStep>> {
            Ok(Arc::new(variational::Variational::from_config(rule, self)?))
        };
        Ok(Some(match kind {
            Kind::ImplicitMidpoint => Arc::new(ImplicitRk::from_config(
                self,
                gauss::tableau(1).map(|t| implicit_rk::tableau::Tableau {
                    name: "implicit-midpoint".into(),
                    ..t
                }),
            )?),
            Kind::Gauss2 => rk(1)?,
            Kind::Gauss4 => rk(2)?,
            Kind::Gauss6 => rk(3)?,
            Kind::Gauss8 => rk(4)?,
            Kind::Lobatto3ab => Arc::new(ImplicitRk::from_config(self, lobatto::tableau())?),
            Kind::Variational => vi(variational::Rule::Trapezoidal)?,
            Kind::VariationalMidpoint => vi(variational::Rule::Midpoint)?,
            Kind::DiscreteGradient => {
                Arc::new(discrete_gradient::DiscreteGradient::from_config(self)?)
            }
            Kind::EnergyMomentum => Arc::new(energy_momentum::EnergyMomentum::from_config(self)?),
            _ => return Ok(None),
        }))
    }

    /// `integrator = "adaptive"`: `base` (one of [`ADAPTIVE_BASES`]) on the Sundman-transformed
    /// system with `Δτ = tol^(1/p)`.
    fn adaptive(&self) -> Result<adaptive::Adaptive> {
        let bad = |key: &str, reason: String| Error::input(&self.name, key, reason);
        let known = || kind_list(&ADAPTIVE_BASES);
        let kind = self.base.ok_or_else(|| {
            bad(
                "base",
                format!(
                    "required for integrator = \"adaptive\" (one of {})",
                    known()
                ),
            )
        })?;
        if !ADAPTIVE_BASES.contains(&kind) {
            let why = if kind == Kind::Compose {
                "a composition (not a base of adaptive steps here)"
            } else if symmetric_kinds().contains(&kind) {
                "symmetric, but not a Runge–Kutta kind (its step does not integrate the time component)"
            } else {
                "not symmetric (variable steps would not be reversible)"
            };
            return Err(bad("base", format!("{kind} is {why}; one of {}", known())));
        }
        let tol = match self.tol {
            Some(x) if x.is_finite() && x > 0.0 => x,
            Some(x) => return Err(bad("tol", format!("must be finite and > 0, got {x}"))),
            None => {
                return Err(bad(
                    "tol",
                    "required for integrator = \"adaptive\" (e.g. tol = 1e-6)".into(),
                ))
            }
        };
        let one = MethodConfig {
            dt: Some(1.0),
            ..self.clone()
        };
        let base = one.symmetric(kind)?.expect("an adaptive base is symmetric");
        let order = MethodConfig::of_kind(kind).properties()?.order.unwrap_or(2);
        Ok(adaptive::Adaptive { base, order, tol })
    }

    /// `integrator = "compose"`: `base` (a symmetric kind) composed by `scheme`.
    fn composition(&self) -> Result<composition::Composition> {
        let bad = |key: &str, reason: String| Error::input(&self.name, key, reason);
        let symmetric = || kind_list(&symmetric_kinds());
        let scheme = self.scheme.ok_or_else(|| {
            bad(
                "scheme",
                format!(
                    "required for integrator = \"compose\" (one of {})",
                    composition::Scheme::ALL.map(|s| s.name()).join(", ")
                ),
            )
        })?;
        let kind = self.base.ok_or_else(|| {
            bad(
                "base",
                format!(
                    "required for integrator = \"compose\" (one of {})",
                    symmetric()
                ),
            )
        })?;
        let base = self.symmetric(kind)?.ok_or_else(|| {
            bad(
                "base",
                format!(
                    "{kind} is not a symmetric one-step kind (known: {})",
                    symmetric()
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
