//! Tangent dynamics: the variational equations of Hamilton's equations,
//!
//! ```text
//! ẏ = f(y),    Ẇ = J(y) W,    y(0) = y0,  W(0) = W0  (2d × k)
//! ```
//!
//! so that `W(t) = (∂φ_t/∂y)(y0) W0` (φ_t the flow). The augmented state `(y, W)` (W column by
//! column) is integrated by [`super::flow`] with the error control on every component, so the
//! tangent vectors are as accurate as the orbit; `J v` comes from [`super::jacobian`].

use super::flow::{self, FlowStats, StepView, Tolerances};
use super::jacobian::FdJacobian;
use crate::error::Result;
use crate::model::System;
use nalgebra::DMatrix;

/// The augmented field `(y, W) ↦ (f(y), J(y) W)` for `k` tangent vectors.
pub fn field<'a>(
    sys: &'a System,
    jac: &'a FdJacobian,
    k: usize,
) -> impl Fn(&[f64], &mut [f64]) -> Result<()> + 'a {
    let n = sys.state_len();
    move |z: &[f64], dz: &mut [f64]| {
        let (y, w) = z.split_at(n);
        let (dy, dw) = dz.split_at_mut(n);
        sys.rhs(y, dy)?;
        for c in 0..k {
            jac.jvp(sys, y, &w[c * n..(c + 1) * n], &mut dw[c * n..(c + 1) * n])?;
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
    on_step: impl FnMut(&StepView) -> Result<bool>,
) -> Result<(Vec<f64>, DMatrix<f64>, FlowStats)> {
    let n = sys.state_len();
    let f = field(sys, jac, w0.ncols());
    let (_, z, stats) = flow::integrate(&f, &pack(y0, w0), t, tol, on_step)?;
    let (y, w) = unpack(&z, n);
    Ok((y, w, stats))
}

/// The state `y(t)` alone.
pub fn orbit(sys: &System, y0: &[f64], t: f64, tol: &Tolerances) -> Result<Vec<f64>> {
    let f = |y: &[f64], dy: &mut [f64]| sys.rhs(y, dy);
    Ok(flow::integrate(&f, y0, t, tol, |_| Ok(true))?.1)
}
