//! Tangent dynamics: the variational equations of Hamilton's equations,
//!
//! ```text
//! ẏ = f(y),    Ẇ = J(y) W,    y(0) = y0,  W(0) = W0  (2d × k)
//! ```
//!
//! so that `W(t) = (∂φ_t/∂y)(y0) W0` (φ_t the flow). The augmented state `(y, W)` (W column by
//! column) is a [`VectorField`] ([`Tangent`]) integrated by the crate's explicit core with the
//! DOP853 pair ([`integrate`]), with the error control on every component, so the tangent
//! vectors are as accurate as the orbit; `J v` comes from [`super::jacobian`].

use super::jacobian::FdJacobian;
use crate::dynamics::VectorField;
use crate::error::Result;
use crate::integrators::deadline::{Deadline, TimeLimit};
use crate::integrators::explicit::{dop853::DOP853, ExplicitRk, ExplicitSolution, ExplicitStep};
use crate::model::System;
use nalgebra::DMatrix;

/// Tolerances of the stability integrations ([`integrate`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerances {
    /// Relative tolerance (default 1e-12).
    pub rtol: f64,
    /// Absolute tolerance (default 1e-12).
    pub atol: f64,
    /// Cap on accepted + rejected steps (default 10⁸): a run that needs more is an error.
    pub max_steps: usize,
    /// Wall-clock limit of the integration (default none); one limit may span several
    /// integrations (the `stability` command's, `--max-seconds`). Reaching it is
    /// [`crate::error::Error::Stopped`] naming `t` and the limit.
    pub time_limit: Option<TimeLimit>,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            rtol: 1e-12,
            atol: 1e-12,
            max_steps: 100_000_000,
            time_limit: None,
        }
    }
}

/// Integrate `field` from `y0` at `t = 0` to `t_end > 0` with DOP853 (the explicit core's
/// adaptive 8(5,3) pair, [`ExplicitRk::solve`]) at `tol`; `on_step` sees every accepted step and
/// stops early by returning `Ok(false)`. Every accepted step is checked against
/// `tol.time_limit` ([`Deadline`]) before `on_step` sees it.
pub fn integrate(
    field: &dyn VectorField,
    y0: &[f64],
    t_end: f64,
    tol: &Tolerances,
    mut on_step: impl FnMut(&ExplicitStep) -> Result<bool>,
) -> Result<ExplicitSolution> {
    let rk = ExplicitRk {
        tableau: std::sync::Arc::new(DOP853),
        rtol: tol.rtol,
        atol: tol.atol,
        dt: None,
    };
    let mut deadline = tol.time_limit.map(Deadline::of);
    rk.solve(field, y0, t_end, tol.max_steps, |s| {
        if let Some(d) = &mut deadline {
            d.check(s.t(), t_end)?;
        }
        on_step(s)
    })
}

/// The augmented field `(y, W) ↦ (f(y), J(y) W)` of `k` tangent vectors (autonomous: `t` is
/// not used).
pub struct Tangent<'a> {
    /// The system of `f`.
    pub sys: &'a System,
    /// How `J v` is computed.
    pub jac: &'a FdJacobian,
    /// Number of tangent vectors.
    pub k: usize,
}

impl VectorField for Tangent<'_> {
    fn state_len(&self) -> usize {
        self.sys.state_len() * (1 + self.k)
    }

    fn rhs(&self, _t: f64, z: &[f64], dz: &mut [f64]) -> Result<()> {
        let n = self.sys.state_len();
        let (y, w) = z.split_at(n);
        let (dy, dw) = dz.split_at_mut(n);
        self.sys.rhs(y, dy)?;
        for (wc, dwc) in w.chunks_exact(n).zip(dw.chunks_exact_mut(n)) {
            self.jac.jvp(self.sys, y, wc, dwc)?;
        }
        Ok(())
    }
}

/// Pack `(y, W)` into one vector.
pub fn pack(y: &[f64], w: &DMatrix<f64>) -> Vec<f64> {
    [y, w.as_slice()].concat()
}

/// Split an augmented state into `(y, W)`.
pub fn unpack(z: &[f64], n: usize) -> (Vec<f64>, DMatrix<f64>) {
    let k = (z.len() - n) / n;
    (z[..n].to_vec(), DMatrix::from_column_slice(n, k, &z[n..]))
}

/// `(y(t), W(t))` from `(y0, W0)`; `on_step` sees the augmented steps.
pub fn propagate(
    sys: &System,
    jac: &FdJacobian,
    y0: &[f64],
    w0: &DMatrix<f64>,
    t: f64,
    tol: &Tolerances,
    on_step: impl FnMut(&ExplicitStep) -> Result<bool>,
) -> Result<(Vec<f64>, DMatrix<f64>)> {
    let n = sys.state_len();
    let field = Tangent {
        sys,
        jac,
        k: w0.ncols(),
    };
    let z = integrate(&field, &pack(y0, w0), t, tol, on_step)?.y;
    Ok(unpack(&z, n))
}

/// The state `y(t)` alone.
pub fn orbit(sys: &System, y0: &[f64], t: f64, tol: &Tolerances) -> Result<Vec<f64>> {
    Ok(integrate(sys, y0, t, tol, |_| Ok(true))?.y)
}
