//! The explicit core on any vector field `ẏ = f(t, y)` ([`VectorField`]), step by step and
//! without the mechanical driver: [`ExplicitRk::solve`] integrates from `t = 0` to `t_end` with
//! the core's error control and step-size rule (module [`super`]) and shows every accepted step
//! `t_prev → t` to an observer as an [`ExplicitStep`], whose [`ExplicitStep::interpolate`] is
//! the pair's continuous extension inside the step (DOP853: order 7; its dense stages are
//! evaluated once per interpolated step). The stability analysis integrates its tangent
//! dynamics `(ẏ, Ẇ) = (f(y), J(y) W)` this way.

use super::{ExplicitRk, Rk};
use crate::dynamics::VectorField;
use crate::error::{Error, Result};

/// One accepted step of [`ExplicitRk::solve`], from `(t_prev, y_prev)` to `(t, y)`.
pub struct ExplicitStep<'a> {
    rk: &'a Rk<'a>,
    field: &'a dyn VectorField,
}

impl ExplicitStep<'_> {
    /// Start time of the step.
    pub fn t_prev(&self) -> f64 {
        self.rk.t_prev
    }

    /// End time of the step.
    pub fn t(&self) -> f64 {
        self.rk.t
    }

    /// State at [`ExplicitStep::t_prev`].
    pub fn y_prev(&self) -> &[f64] {
        &self.rk.y_prev
    }

    /// State at [`ExplicitStep::t`].
    pub fn y(&self) -> &[f64] {
        &self.rk.y
    }

    /// `f(t, y)` at the end of the step (the first-same-as-last stage).
    pub fn derivative(&self) -> &[f64] {
        &self.rk.f_now
    }

    /// The state at `t ∈ [t_prev, t]` into `out` (the pair's continuous extension).
    pub fn interpolate(&self, t: f64, out: &mut [f64]) -> Result<()> {
        self.rk.dense_at(self.field, t, out)
    }
}

/// Outcome of [`ExplicitRk::solve`].
#[derive(Debug, Clone, PartialEq)]
pub struct ExplicitSolution {
    /// Time reached: `t_end`, or the end of the step at which the observer stopped.
    pub t: f64,
    /// State at [`ExplicitSolution::t`].
    pub y: Vec<f64>,
    /// Accepted steps.
    pub steps: usize,
    /// Rejected trial steps.
    pub rejected: usize,
}

impl ExplicitRk {
    /// Integrate `ẏ = f(t, y)` from `y0` at `t = 0` to `t_end > 0`. `on_step` sees every
    /// accepted step and stops the integration early by returning `Ok(false)`. More than
    /// `max_steps` accepted + rejected steps is an error (a fixed `dt` steps without control).
    pub fn solve(
        &self,
        field: &dyn VectorField,
        y0: &[f64],
        t_end: f64,
        max_steps: usize,
        mut on_step: impl FnMut(&ExplicitStep) -> Result<bool>,
    ) -> Result<ExplicitSolution> {
        let fail = |t: f64, reason: String| Error::Integrator {
            t,
            method: self.tableau.name.into(),
            reason,
        };
        if !(t_end.is_finite() && t_end > 0.0) {
            return Err(fail(
                0.0,
                format!("end time must be finite and > 0, got {t_end}"),
            ));
        }
        if y0.len() != field.state_len() {
            let (got, want) = (y0.len(), field.state_len());
            return Err(fail(
                0.0,
                format!("state of length {got}, the field's is {want}"),
            ));
        }
        let mut rk = Rk::new(self, field, y0, t_end).map_err(|e| e.at_time(0.0))?;
        while rk.t < t_end {
            if rk.steps + rk.rejected >= max_steps {
                return Err(fail(rk.t, format!("more than {max_steps} steps")));
            }
            let t = rk.t;
            rk.advance(field).map_err(|e| e.at_time(t))?;
            if !on_step(&ExplicitStep { rk: &rk, field })? {
                break;
            }
        }
        Ok(ExplicitSolution {
            t: rk.t,
            y: rk.y,
            steps: rk.steps,
            rejected: rk.rejected,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::dop853::DOP853;
    use super::*;

    /// `ẏ = A y` with a closure for `A y` (tests only).
    struct Linear(usize, fn(f64, &[f64], &mut [f64]));

    impl VectorField for Linear {
        fn state_len(&self) -> usize {
            self.0
        }

        fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<()> {
            (self.1)(t, y, dy);
            Ok(())
        }
    }

    fn dop853(tol: f64) -> ExplicitRk {
        ExplicitRk {
            tableau: &DOP853,
            rtol: tol,
            atol: tol,
            dt: None,
        }
    }

    /// Harmonic oscillator over 10 periods, to the tolerance, landing exactly on `t_end`.
    #[test]
    fn oscillator_to_tolerance() {
        let f = Linear(2, |_, y, dy| {
            dy[0] = y[1];
            dy[1] = -y[0];
        });
        let t = 20.0 * std::f64::consts::PI;
        let s = dop853(1e-12)
            .solve(&f, &[1.0, 0.0], t, 1000, |_| Ok(true))
            .unwrap();
        assert_eq!(s.t, t);
        assert!(
            (s.y[0] - 1.0).abs() < 1e-10 && s.y[1].abs() < 1e-10,
            "{:?}",
            s.y
        );
    }

    /// Dense output at every step's midpoint of `ẏ = y`, and a non-autonomous field
    /// `ẏ = cos t` (stages at their own times).
    #[test]
    fn dense_output_inside_a_step_and_time_dependence() {
        let f = Linear(1, |_, y, dy| dy[0] = y[0]);
        let mut worst: f64 = 0.0;
        let mut out = [0.0];
        dop853(1e-12)
            .solve(&f, &[1.0], 2.0, 1000, |s| {
                let tm = 0.5 * (s.t_prev() + s.t());
                s.interpolate(tm, &mut out)?;
                worst = worst.max((out[0] - tm.exp()).abs() / tm.exp());
                Ok(true)
            })
            .unwrap();
        assert!(worst < 1e-11, "{worst}");
        let g = Linear(1, |t, _, dy| dy[0] = t.cos());
        let s = dop853(1e-12)
            .solve(&g, &[0.0], 3.0, 1000, |_| Ok(true))
            .unwrap();
        assert!((s.y[0] - 3f64.sin()).abs() < 1e-11, "{}", s.y[0]);
    }

    /// The observer stops early; a step budget and a bad end time are errors.
    #[test]
    fn early_stop_budget_and_bad_input() {
        let f = Linear(1, |_, y, dy| dy[0] = -y[0]);
        let s = dop853(1e-10)
            .solve(&f, &[1.0], 10.0, 1000, |s| Ok(s.t() < 1.0))
            .unwrap();
        assert!(s.t >= 1.0 && s.t < 10.0 && (s.y[0] - (-s.t).exp()).abs() < 1e-9);
        let e = dop853(1e-12)
            .solve(&f, &[1.0], 10.0, 3, |_| Ok(true))
            .unwrap_err();
        assert!(e.to_string().contains("more than 3 steps"), "{e}");
        for t in [0.0, -1.0, f64::NAN] {
            assert!(dop853(1e-12)
                .solve(&f, &[1.0], t, 10, |_| Ok(true))
                .is_err());
        }
        assert!(dop853(1e-12)
            .solve(&f, &[1.0, 2.0], 1.0, 10, |_| Ok(true))
            .is_err());
    }
}
