//! The Jacobian `J(y) = ∂f/∂y` of Hamilton's equations `f(q, p) = (M⁻¹p, ∂L/∂q)` (MODEL.md §4)
//! by central differences of the exact right-hand side with one Richardson extrapolation:
//!
//! ```text
//! D(h) v = [f(y + h v) − f(y − h v)] / 2h = J v + c₂ h² + c₄ h⁴ + …
//! R(h) v = [4 D(h/2) v − D(h) v] / 3      = J v + O(h⁴)
//! ```
//!
//! The model supplies `M(q)` and exact `∂M/∂q` but no second derivatives, so this is the
//! most accurate option without a second differentiation of every added-mass model: with
//! `h = 10⁻³·max(1, ‖y‖∞)/‖v‖∞` the truncation error is `O(10⁻¹²)` and the round-off
//! `O(ε_mach/h) ≈ 10⁻¹³` relative to `|f|`.
//!
//! **Convergence check** ([`FdJacobian::check`]): the central differences must converge at
//! second order — `‖D(h) − D(h/2)‖ / ‖D(h/2) − D(h/4)‖ ≈ 4` — unless both differences are
//! already at round-off, and the extrapolated matrices at `h` and `h/2` must agree; the check
//! reports that difference as the error estimate. Tests compare the result with the exact
//! constant Jacobian of the linear (decoupled fixed) ring and confirm the fourth-order
//! convergence on the coupled ring.

use crate::error::Result;
use crate::model::System;
use nalgebra::DMatrix;

/// Richardson-extrapolated central differences of [`System::rhs`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FdJacobian {
    /// Difference step relative to `max(1, ‖y‖∞)` for a direction with `‖v‖∞ = 1`
    /// (default 1e-3).
    pub step: f64,
}

impl Default for FdJacobian {
    fn default() -> Self {
        FdJacobian { step: 1e-3 }
    }
}

/// Outcome of [`FdJacobian::check`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct JacobianCheck {
    /// `max |R(h) − R(h/2)| / max |R(h/2)|`: error estimate of the extrapolated Jacobian.
    pub error_estimate: f64,
    /// `‖D(h) − D(h/2)‖ / ‖D(h/2) − D(h/4)‖` (4 for second-order convergence; meaningless when
    /// both are at round-off).
    pub central_ratio: f64,
    /// Whether the differences converge as they must (ratio in [3, 5], or round-off reached).
    pub converged: bool,
}

impl FdJacobian {
    fn central(&self, sys: &System, y: &[f64], v: &[f64], h: f64, out: &mut [f64]) -> Result<()> {
        let n = y.len();
        let (mut yp, mut ym) = (vec![0.0; n], vec![0.0; n]);
        for i in 0..n {
            yp[i] = y[i] + h * v[i];
            ym[i] = y[i] - h * v[i];
        }
        let mut fm = vec![0.0; n];
        sys.rhs(&yp, out)?;
        sys.rhs(&ym, &mut fm)?;
        for i in 0..n {
            out[i] = (out[i] - fm[i]) / (2.0 * h);
        }
        Ok(())
    }

    fn base_step(&self, y: &[f64], v: &[f64]) -> f64 {
        let ny = y.iter().fold(1.0f64, |a, x| a.max(x.abs()));
        let nv = v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        self.step * ny / nv.max(f64::MIN_POSITIVE)
    }

    fn extrapolated(
        &self,
        sys: &System,
        y: &[f64],
        v: &[f64],
        h: f64,
        out: &mut [f64],
    ) -> Result<()> {
        let mut half = vec![0.0; y.len()];
        self.central(sys, y, v, h, out)?;
        self.central(sys, y, v, 0.5 * h, &mut half)?;
        for (o, d2) in out.iter_mut().zip(&half) {
            *o = (4.0 * d2 - *o) / 3.0;
        }
        Ok(())
    }

    /// `J(y) v` into `out` (four right-hand sides). A zero `v` gives zero.
    pub fn jvp(&self, sys: &System, y: &[f64], v: &[f64], out: &mut [f64]) -> Result<()> {
        if v.iter().all(|x| *x == 0.0) {
            out.fill(0.0);
            return Ok(());
        }
        self.extrapolated(sys, y, v, self.base_step(y, v), out)
    }

    /// The full `2d × 2d` Jacobian at `y`.
    pub fn matrix(&self, sys: &System, y: &[f64]) -> Result<DMatrix<f64>> {
        self.matrix_at(sys, y, 1.0)
    }

    /// Column by column with `column(e_c, step)`: extrapolated or plain central differences.
    fn columns(
        &self,
        y: &[f64],
        scale: f64,
        mut column: impl FnMut(&[f64], f64, &mut [f64]) -> Result<()>,
    ) -> Result<DMatrix<f64>> {
        let n = y.len();
        let mut j = DMatrix::zeros(n, n);
        let (mut e, mut col) = (vec![0.0; n], vec![0.0; n]);
        for c in 0..n {
            e.fill(0.0);
            e[c] = 1.0;
            column(&e, scale * self.base_step(y, &e), &mut col)?;
            j.set_column(c, &nalgebra::DVector::from_column_slice(&col));
        }
        Ok(j)
    }

    fn matrix_at(&self, sys: &System, y: &[f64], scale: f64) -> Result<DMatrix<f64>> {
        self.columns(y, scale, |e, h, out| self.extrapolated(sys, y, e, h, out))
    }

    fn central_matrix(&self, sys: &System, y: &[f64], scale: f64) -> Result<DMatrix<f64>> {
        self.columns(y, scale, |e, h, out| self.central(sys, y, e, h, out))
    }

    /// The convergence check of the module doc at `y`.
    pub fn check(&self, sys: &System, y: &[f64]) -> Result<JacobianCheck> {
        let d: Vec<DMatrix<f64>> = [1.0, 0.5, 0.25]
            .iter()
            .map(|s| self.central_matrix(sys, y, *s))
            .collect::<Result<_>>()?;
        let r1 = self.matrix_at(sys, y, 1.0)?;
        let r2 = self.matrix_at(sys, y, 0.5)?;
        let size = r2.amax().max(f64::MIN_POSITIVE);
        let (e1, e2) = ((&d[0] - &d[1]).amax(), (&d[1] - &d[2]).amax());
        let ratio = e1 / e2.max(f64::MIN_POSITIVE);
        let roundoff = e1 <= 1e-9 * size;
        Ok(JacobianCheck {
            error_estimate: (&r1 - &r2).amax() / size,
            central_ratio: ratio,
            converged: roundoff || (3.0..=5.0).contains(&ratio),
        })
    }
}
