//! A method as a value: what the harness (runs, report, gate, bench) needs of a time-integration
//! method, whether it comes from a method file ([`MethodConfig`]) or from Rust code of its own
//! (docs/interface.md, "Extending").

use super::{Integrator, MethodConfig};
use crate::error::Result;
use std::sync::Arc;

/// How a method controls its step: what the harness checks against the work budget, coarsens in
/// quick mode and sweeps in the work–precision study.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepControl {
    /// A fixed step `dt` (scaled time, 1/ω_n): `⌈t_end/dt⌉` steps, checked against the budget
    /// before the run starts.
    Fixed {
        /// The step.
        dt: f64,
    },
    /// Error control with relative and absolute tolerances.
    Adaptive {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
    },
}

/// A time-integration method as the harness runs it: a named factory of [`Integrator`]s.
///
/// Contract: [`Method::integrator`] is called once per run, from any thread; the integrators it
/// returns must give the same numbers for the same system and initial state every time.
pub trait Method: Send + Sync + std::fmt::Debug {
    /// Name: what run keys, labels, tables, file names and `summary.json` show. Methods run
    /// side by side need different names.
    fn name(&self) -> &str;

    /// One line for the report's list of methods (`rk45: integrator rk45, rtol 1e-10, …`).
    fn description(&self) -> String;

    /// A configured integrator for one run (parameters checked: bad ones are input errors).
    fn integrator(&self) -> Result<Box<dyn Integrator>>;

    /// The step control.
    fn control(&self) -> StepControl;

    /// The same method under the name `name` with step control `control` (quick mode's coarse
    /// tolerances, the work–precision sweeps); `None` when the method cannot change it (then the
    /// harness runs it as it is and the study draws no curve for it).
    fn with_control(&self, name: &str, control: StepControl) -> Option<Arc<dyn Method>>;

    /// What `summary.json` and `report.json` record of the method. Default: its name and
    /// description ([`MethodRecord::Code`]).
    fn record(&self) -> MethodRecord {
        MethodRecord::Code {
            name: self.name().to_string(),
            description: self.description(),
        }
    }

    /// Everything that determines the method's numbers, not its name: runs whose method, model,
    /// scenario and settings have equal fingerprints are computed once. Default: the `Debug`
    /// text (which includes the name, so no two methods share runs).
    fn fingerprint(&self) -> String {
        format!("{self:?}")
    }
}

impl Method for MethodConfig {
    fn name(&self) -> &str {
        &self.name
    }

    fn description(&self) -> String {
        let mut p = vec![format!("integrator {}", self.integrator)];
        if let Some(r) = self.rtol {
            p.push(format!("rtol {}", short_e(r)));
        }
        if let Some(a) = self.atol {
            p.push(format!("atol {}", short_e(a)));
        }
        if let Some(d) = self.dt {
            p.push(format!("dt {d}"));
        }
        if let Some(b) = self
            .base
            .filter(|_| self.integrator == super::Kind::Adaptive)
        {
            p.push(format!("base {b}"));
        }
        if let Some(t) = self.tol {
            p.push(format!("tol {}", short_e(t)));
        }
        format!("{}: {}", self.name, p.join(", "))
    }

    fn integrator(&self) -> Result<Box<dyn Integrator>> {
        MethodConfig::integrator(self)
    }

    /// `dt` when the file sets one, else the tolerances (defaults 1e-10, 1e-12).
    fn control(&self) -> StepControl {
        if let (super::Kind::Adaptive, Some(t)) = (self.integrator, self.tol) {
            return StepControl::Adaptive { rtol: t, atol: t };
        }
        match self.dt {
            Some(dt) => StepControl::Fixed { dt },
            None => StepControl::Adaptive {
                rtol: self.rtol.unwrap_or(1e-10),
                atol: self.atol.unwrap_or(1e-12),
            },
        }
    }

    /// A fixed step for a method with `dt`, tolerances for one without (other changes: `None`);
    /// `integrator = "adaptive"` takes `rtol` as its `tol`, down to
    /// [`super::adaptive::SWEEP_TOL_MIN`].
    fn with_control(&self, name: &str, control: StepControl) -> Option<Arc<dyn Method>> {
        let mut m = MethodConfig {
            name: name.to_string(),
            ..self.clone()
        };
        match (control, self.dt) {
            (StepControl::Adaptive { rtol, .. }, _) if self.integrator == super::Kind::Adaptive => {
                if rtol < super::adaptive::SWEEP_TOL_MIN {
                    return None;
                }
                m.tol = Some(rtol)
            }
            (StepControl::Fixed { dt }, Some(_)) => m.dt = Some(dt),
            (StepControl::Adaptive { rtol, atol }, None) => {
                m.rtol = Some(rtol);
                m.atol = Some(atol);
            }
            _ => return None,
        }
        Some(Arc::new(m))
    }

    /// The method file itself.
    fn record(&self) -> MethodRecord {
        MethodRecord::File(self.clone())
    }

    /// Every field but the name.
    fn fingerprint(&self) -> String {
        format!(
            "{:?}",
            MethodConfig {
                name: String::new(),
                ..self.clone()
            }
        )
    }
}

/// What the outputs record of a method: its method file, or (a method written in Rust) its name
/// and description.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(untagged)]
pub enum MethodRecord {
    /// A method file (after command-line overrides).
    File(MethodConfig),
    /// A method of its own.
    Code {
        /// [`Method::name`].
        name: String,
        /// [`Method::description`].
        description: String,
    },
}

impl MethodRecord {
    /// The curve of the work–precision study an adaptive method belongs to (one rtol sweep per
    /// family, of its first method): the integrator kind of a method file, else the name.
    pub fn family(&self) -> String {
        match self {
            // A tableau file is its own family (its coefficients are not the kind's).
            MethodRecord::File(m) if m.integrator.tableau_file() => m.name.clone(),
            MethodRecord::File(m) => m.integrator.name().to_string(),
            MethodRecord::Code { name, .. } => name.clone(),
        }
    }
}

impl From<MethodConfig> for Arc<dyn Method> {
    fn from(m: MethodConfig) -> Arc<dyn Method> {
        Arc::new(m)
    }
}

/// A parameter in exponent form with at most 12 significant digits, so that float noise does
/// not show: `1e-14` (not `1.0000000000000002e-14`), `2.5e-3`.
pub fn short_e(x: f64) -> String {
    let s = format!("{x:.11e}");
    match s.split_once('e') {
        Some((m, e)) => {
            let m = if m.contains('.') {
                m.trim_end_matches('0').trim_end_matches('.')
            } else {
                m
            };
            format!("{m}e{e}")
        }
        None => s,
    }
}
