//! The nonlinear solver shared by the implicit fixed-step integrators
//! ([`super::implicit_rk`], [`super::variational`], [`super::discrete_gradient`]):
//!
//! - [`Newton`]: a simplified Newton iteration `x ← x − J̃⁻¹ G(x)` for the step equations
//!   `G(x) = 0`, with an *approximate* iteration matrix `J̃` that is factorised once and reused
//!   (the fixed point `G(x) = 0`, not `J̃`, decides what the step conserves);
//! - [`Predictor`]: the initial guess, a polynomial extrapolation of the converged unknowns of the
//!   previous steps;
//! - [`rhs_jacobian`]: forward-difference Jacobian of Hamilton's equations, for the iteration
//!   matrices of the Runge–Kutta schemes on `(q, p)`.
//!
//! ## Convergence test
//!
//! The residual is measured in the max norm and the iteration runs until it reaches round-off,
//! `‖G(x)‖∞ ≤ tol = c · ‖y0‖∞` with `c = max(8, dof) · ε_machine` by default (`y0 = (q0, p0)` the
//! state at the start of the step, `dof` the number of coordinates). It stops early when
//!
//! - the residual stops decreasing (`‖G_k‖ ≥ ‖G_{k−1}‖`, a stall at the round-off floor): the
//!   iterate is accepted if `‖G_k‖ ≤ stall_factor · tol` ("already near round-off");
//! - the iteration cap is reached: accepted under the same condition.
//!
//! Otherwise, if the iteration matrix was reused from earlier steps, it is rebuilt at the best
//! iterate and the iteration continues; if it was already fresh, the solve fails with
//! [`Error::Newton`]. A successful solve whose observed contraction rate `‖G_k‖/‖G_{k−1}‖`
//! exceeded `refresh_contraction` marks the matrix for rebuilding before the next solve.
//!
use crate::dynamics::VectorField;
use crate::error::{Error, Result};
use nalgebra::{DMatrix, DVector, Dyn, LU};
use std::collections::VecDeque;

/// Parameters of the nonlinear solve. Every field documents its default; `Default` matches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonOptions {
    /// Residual tolerance relative to `‖y0‖∞` (the state at the start of the step).
    /// `None` (default): `max(8, dof) · ε_machine`, i.e. round-off.
    pub tolerance: Option<f64>,
    /// A stalled (or capped) iteration is accepted when its residual is at most this multiple of
    /// the tolerance (default 100).
    pub stall_factor: f64,
    /// Iterations allowed per solve, counted again after a rebuild of the matrix (default 50).
    pub max_iterations: usize,
    /// Observed contraction rate above which the reused iteration matrix is rebuilt before the
    /// next step (default 0.1).
    pub refresh_contraction: f64,
    /// Number of previous steps the initial guess extrapolates from, 1 (constant) to 4 (cubic)
    /// (default 4).
    pub predictor_points: usize,
}

impl Default for NewtonOptions {
    fn default() -> Self {
        NewtonOptions {
            tolerance: None,
            stall_factor: 100.0,
            max_iterations: 50,
            refresh_contraction: 0.1,
            predictor_points: 4,
        }
    }
}

impl NewtonOptions {
    /// The relative tolerance for a system with `dof` coordinates.
    pub fn relative_tolerance(&self, dof: usize) -> f64 {
        self.tolerance.unwrap_or(dof.max(8) as f64 * f64::EPSILON)
    }
}

/// Simplified Newton iteration with a factorised, reusable iteration matrix.
#[derive(Debug, Clone)]
pub struct Newton {
    options: NewtonOptions,
    /// Relative tolerance (from [`NewtonOptions::relative_tolerance`]).
    rtol: f64,
    lu: Option<LU<f64, Dyn, Dyn>>,
    stale: bool,
    iterations: usize,
    g: DVector<f64>,
    best: Vec<f64>,
}

impl Newton {
    /// A solver for `unknowns` unknowns of a system with `dof` coordinates.
    pub fn new(options: NewtonOptions, dof: usize, unknowns: usize) -> Newton {
        Newton {
            rtol: options.relative_tolerance(dof),
            options,
            lu: None,
            stale: true,
            iterations: 0,
            g: DVector::zeros(unknowns),
            best: vec![0.0; unknowns],
        }
    }

    /// Iterations (corrections `x ← x − J̃⁻¹G`) over every solve so far.
    pub fn iterations(&self) -> usize {
        self.iterations
    }

    /// Whether a factorised matrix is held and not marked for rebuilding.
    pub fn has_matrix(&self) -> bool {
        self.lu.is_some() && !self.stale
    }

    /// Force the next solve to ask for a new matrix.
    pub fn invalidate(&mut self) {
        self.stale = true;
    }

    /// Factorise `m` as the iteration matrix.
    pub fn set_matrix(&mut self, m: DMatrix<f64>) {
        self.lu = Some(LU::new(m));
        self.stale = false;
    }

    /// Solve `G(x) = 0` from the initial guess in `x`. `residual(x, g)` writes `G(x)` into `g`;
    /// after success, its last call was at the returned `x` (schemes keep by-products of that
    /// call, e.g. `f` at the stages). `matrix(x)` builds the approximate Jacobian `J̃ ≈ ∂G/∂x` at
    /// `x`; it is called when no usable matrix is held, or to rebuild a reused one after a failed
    /// iteration. `scale` is `‖y0‖∞`; `t` and `method` go into the error.
    pub fn solve<R, M>(
        &mut self,
        t: f64,
        method: &str,
        scale: f64,
        x: &mut [f64],
        mut residual: R,
        mut matrix: M,
    ) -> Result<()>
    where
        R: FnMut(&[f64], &mut [f64]) -> Result<()>,
        M: FnMut(&[f64]) -> Result<DMatrix<f64>>,
    {
        let tol = self.rtol * scale;
        let accept = self.options.stall_factor * tol;
        let mut fresh = false;
        if !self.has_matrix() {
            let m = matrix(x)?;
            self.set_matrix(m);
            fresh = true;
        }
        let mut k = 0;
        let mut limit = self.options.max_iterations;
        let mut r_prev = f64::INFINITY;
        let mut r_best = f64::INFINITY;
        let mut theta_max: f64 = 0.0;
        loop {
            residual(x, self.g.as_mut_slice())?;
            let r = self.g.amax();
            let r = if r.is_finite() { r } else { f64::INFINITY };
            if r <= tol {
                break;
            }
            let stalled = r >= r_prev;
            if stalled || k >= limit {
                if r <= accept {
                    break;
                }
                if fresh {
                    return Err(failure(t, method.into(), k, r, tol));
                }
                // The reused matrix is not good enough here: rebuild it at the best iterate.
                if r_best < r {
                    x.copy_from_slice(&self.best);
                }
                let m = matrix(x)?;
                self.set_matrix(m);
                fresh = true;
                limit = k + self.options.max_iterations;
                r_prev = f64::INFINITY;
                theta_max = 0.0;
                continue;
            }
            if r_prev.is_finite() && r_prev > 1e3 * tol {
                theta_max = theta_max.max(r / r_prev);
            }
            if r < r_best {
                r_best = r;
                self.best.copy_from_slice(x);
            }
            if !self.correct(x) {
                let method = format!("{method} (singular iteration matrix)");
                return Err(failure(t, method, k, r, tol));
            }
            r_prev = r;
            k += 1;
            self.iterations += 1;
        }
        if theta_max > self.options.refresh_contraction {
            self.stale = true;
        }
        Ok(())
    }

    /// One correction `x ← x − J̃⁻¹ G(x)` with the held factorisation (`self.g` holds `G(x)`);
    /// `false` when the iteration matrix is singular (or none is held).
    fn correct(&mut self, x: &mut [f64]) -> bool {
        let Some(lu) = self.lu.as_ref() else {
            return false;
        };
        if !lu.solve_mut(&mut self.g) {
            return false;
        }
        for (xi, d) in x.iter_mut().zip(self.g.iter()) {
            *xi -= d;
        }
        true
    }
}

/// The error of a solve that stopped at iteration `k` with residual `r` above `tol`.
fn failure(t: f64, method: String, k: usize, r: f64, tol: f64) -> Error {
    Error::Newton {
        t,
        method,
        iterations: k,
        residual: r,
        tolerance: tol,
    }
}

/// Initial guesses by polynomial extrapolation, at equal spacing, of the unknowns converged in
/// the previous steps: with `x_{n−1}, x_{n−2}, …` the prediction is `x_{n−1}` (1 point),
/// `2x_{n−1} − x_{n−2}` (2), `3x_{n−1} − 3x_{n−2} + x_{n−3}` (3),
/// `4x_{n−1} − 6x_{n−2} + 4x_{n−3} − x_{n−4}` (4). Unknowns that are smooth functions of the
/// step's start time are then predicted with error `O(h^points)`.
#[derive(Debug, Clone)]
pub struct Predictor {
    points: usize,
    history: VecDeque<Vec<f64>>,
}

impl Predictor {
    /// Extrapolate from at most `points` (1 to 4) previous values.
    pub fn new(points: usize) -> Predictor {
        Predictor {
            points: points.clamp(1, 4),
            history: VecDeque::new(),
        }
    }

    /// Record the converged unknowns of a step (of the nominal size).
    pub fn push(&mut self, x: &[f64]) {
        if self.history.len() == self.points {
            let mut old = self.history.pop_back().expect("non-empty");
            old.copy_from_slice(x);
            self.history.push_front(old);
        } else {
            self.history.push_front(x.to_vec());
        }
    }

    /// Write the prediction into `out`; `false` (and `out` untouched) without history.
    pub fn predict(&self, out: &mut [f64]) -> bool {
        const COEFFS: [&[f64]; 4] = [
            &[1.0],
            &[2.0, -1.0],
            &[3.0, -3.0, 1.0],
            &[4.0, -6.0, 4.0, -1.0],
        ];
        let k = self.history.len();
        if k == 0 {
            return false;
        }
        let c = COEFFS[k - 1];
        for (i, o) in out.iter_mut().enumerate() {
            *o = c.iter().zip(&self.history).map(|(ci, x)| ci * x[i]).sum();
        }
        true
    }
}

/// Forward-difference Jacobian `∂f/∂y` of a vector field at `(t, y)`, given `fy = f(t, y)`:
/// column j is `(f(y + δ_j e_j) − f(y))/δ_j`, `δ_j = √ε · max(|y_j|, 1)`. Costs
/// `state_len` right-hand side evaluations.
pub fn rhs_jacobian(sys: &dyn VectorField, t: f64, y: &[f64], fy: &[f64]) -> Result<DMatrix<f64>> {
    let m = y.len();
    let mut jac = DMatrix::zeros(m, m);
    let mut yp = y.to_vec();
    let mut fp = vec![0.0; m];
    for j in 0..m {
        let delta = f64::EPSILON.sqrt() * y[j].abs().max(1.0);
        yp[j] = y[j] + delta;
        let dj = yp[j] - y[j];
        sys.rhs(t, &yp, &mut fp)?;
        for i in 0..m {
            jac[(i, j)] = (fp[i] - fy[i]) / dj;
        }
        yp[j] = y[j];
    }
    Ok(jac)
}
