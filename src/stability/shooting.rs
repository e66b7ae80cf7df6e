//! A periodic orbit near given initial data by shooting: Gauss–Newton on the return map with
//! the conditions that remove the orbit's neutral directions.
//!
//! **Brake orbits** (initial data at rest, `p0 = 0`). `H(q, −p) = H(q, p)`, so an orbit that is
//! at rest at `t = 0` and again at `t = τ` retraces itself and is periodic with `T = 2τ`
//! (no symmetry shift). Unknowns `(q0, τ)`; equations
//!
//! ```text
//! p(τ; q0) = 0,   U(q0) = E_ref,   ξ_k,q · (q0 − q_ref) = 0   (k over the symmetry group)
//! ```
//!
//! (the energy fixes the member of the one-parameter family; the slice fixes the position on
//! the group orbit). Derivatives: `∂p(τ)/∂q0` from [`super::variational`] with `d` tangent
//! vectors, `∂p(τ)/∂τ = ṗ(τ)`, `∇U(q0) = −ṗ(q0, 0)`.
//!
//! **General (relative) periodic orbits**: unknowns `(y0, T, s)`, equations
//!
//! ```text
//! φ_T(y0) − g_s(y0) = 0,   f(y_ref)·(y0 − y_ref) = 0   (phase),   H(y0) = H(y_ref),
//! J_k(y0) = J_k(y_ref),    ξ_k(y_ref)·(y0 − y_ref) = 0
//! ```
//!
//! with `g_s` the symmetry ([`super::symmetry`]): fig. 2's orbit returns rotated by a net angle.
//! Both systems are overdetermined but consistent; each Gauss–Newton step is the minimum-norm
//! least-squares solution (SVD), which converges quadratically at a zero residual.
//!
//! The first guess of the period is the first brake time (kinetic energy back near zero after
//! having exceeded half the energy) or the first return to the phase hyperplane in the same
//! direction.

use super::jacobian::FdJacobian;
use super::symmetry::Symmetry;
use super::variational::{self, Tolerances};
use crate::error::{Error, Result};
use crate::model::System;
use nalgebra::{DMatrix, DVector};

/// Settings of [`find`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShootingOptions {
    /// Integration tolerances (default rtol = atol = 1e-12).
    pub tol: Tolerances,
    /// Target of the shooting equations' residual, max norm (default 1e-10).
    pub residual_tol: f64,
    /// Gauss–Newton iteration cap (default 25).
    pub max_iterations: usize,
    /// Longest time searched for the first return (default 200).
    pub search_time: f64,
    /// Finite-difference Jacobian settings.
    pub jacobian: FdJacobian,
}

impl Default for ShootingOptions {
    fn default() -> Self {
        ShootingOptions {
            tol: Tolerances::default(),
            residual_tol: 1e-10,
            max_iterations: 25,
            search_time: 200.0,
            jacobian: FdJacobian::default(),
        }
    }
}

/// Which formulation found the orbit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Formulation {
    /// Initial data at rest: `p(T/2) = 0`.
    Brake,
    /// `φ_T(y0) = g_s(y0)` with a phase condition.
    General,
}

/// A converged (relative) periodic orbit.
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodicOrbit {
    /// Which formulation found it.
    pub formulation: Formulation,
    /// A point of the orbit (system coordinates `(q, p)`).
    pub y0: Vec<f64>,
    /// Period `T` (scaled time).
    pub period: f64,
    /// Symmetry shift per period (`φ_T(y0) = g_s(y0)`): `(θ)` or `(a, b, θ)`; zero for brake.
    pub shift: Vec<f64>,
    /// `‖g_{−s}(φ_T(y0)) − y0‖∞` from a separate integration over a full period.
    pub residual: f64,
    /// Max-norm residual of the shooting equations at the solution.
    pub equations_residual: f64,
    /// Residual of the shooting equations before each Gauss–Newton step.
    pub history: Vec<f64>,
    /// `‖y0 − y_init‖∞`.
    pub distance: f64,
}

/// Gauss–Newton on `r(z) = 0` with `eval(z) = (r, ∂r/∂z)`; returns the residual history.
fn gauss_newton(
    z: &mut [f64],
    opts: &ShootingOptions,
    what: &str,
    mut eval: impl FnMut(&[f64]) -> Result<(DVector<f64>, DMatrix<f64>)>,
) -> Result<Vec<f64>> {
    let mut history = Vec::new();
    loop {
        let (r, a) = eval(z)?;
        let res = r.amax();
        history.push(res);
        if !res.is_finite() {
            return Err(Error::NonFinite {
                t: 0.0,
                what: format!("the {what} shooting residual"),
            });
        }
        if res <= opts.residual_tol {
            return Ok(history);
        }
        if history.len() > opts.max_iterations {
            return Err(Error::Newton {
                t: 0.0,
                method: format!("shooting ({what})"),
                iterations: history.len() - 1,
                residual: res,
                tolerance: opts.residual_tol,
            });
        }
        let svd = a.svd(true, true);
        let cut = 1e-13 * svd.singular_values.max();
        let dz = svd.solve(&r, cut).map_err(|e| Error::Newton {
            t: 0.0,
            method: format!("shooting ({what}): {e}"),
            iterations: history.len(),
            residual: res,
            tolerance: opts.residual_tol,
        })?;
        for (zi, di) in z.iter_mut().zip(dz.iter()) {
            *zi -= di;
        }
    }
}

fn rhs(sys: &System, y: &[f64]) -> Result<Vec<f64>> {
    let mut f = vec![0.0; y.len()];
    sys.rhs(y, &mut f)?;
    Ok(f)
}

/// First brake time: kinetic energy back at a local minimum below 1 % of its peak.
fn first_brake(sys: &System, y0: &[f64], opts: &ShootingOptions) -> Result<Option<f64>> {
    let d = sys.dof();
    let kinetic = |y: &[f64]| -> Result<f64> {
        let f = rhs(sys, y)?;
        Ok(0.5 * (0..d).map(|i| y[d + i] * f[i]).sum::<f64>())
    };
    let (mut peak, mut prev, mut falling, mut found) = (0.0f64, 0.0f64, false, None);
    variational::integrate(sys, y0, opts.search_time, &opts.tol, |s| {
        let k = kinetic(s.y())?;
        peak = peak.max(k);
        if falling && k > prev && prev < 0.01 * peak {
            found = Some(s.t_prev());
            return Ok(false);
        }
        falling = k < prev;
        prev = k;
        Ok(true)
    })?;
    Ok(found)
}

/// First return to the hyperplane `f(y0)·(y − y0) = 0` crossing in the same direction.
fn first_return(sys: &System, y0: &[f64], opts: &ShootingOptions) -> Result<Option<f64>> {
    let f0 = rhs(sys, y0)?;
    let g = |y: &[f64]| -> f64 {
        f0.iter()
            .zip(y)
            .zip(y0)
            .map(|((a, b), c)| a * (b - c))
            .sum()
    };
    let mut found = None;
    let mut left = false;
    variational::integrate(sys, y0, opts.search_time, &opts.tol, |s| {
        let (a, b) = (g(s.y_prev()), g(s.y()));
        left |= a < 0.0;
        if left && a < 0.0 && b >= 0.0 {
            found = Some(s.t_prev() + (s.t() - s.t_prev()) * (-a) / (b - a));
            return Ok(false);
        }
        Ok(true)
    })?;
    Ok(found)
}

fn no_return(what: &str, t: f64) -> Error {
    Error::Integrator {
        t,
        method: "shooting".into(),
        reason: format!("no {what} found within t = {t} to start from"),
    }
}

/// A periodic orbit near `y_init` (brake formulation when `p = 0`).
pub fn find(sys: &System, y_init: &[f64], opts: &ShootingOptions) -> Result<PeriodicOrbit> {
    let d = sys.dof();
    if y_init[d..].iter().all(|p| *p == 0.0) {
        brake(sys, y_init, opts)
    } else {
        general(sys, y_init, opts)
    }
}

fn brake(sys: &System, y_init: &[f64], opts: &ShootingOptions) -> Result<PeriodicOrbit> {
    let d = sys.dof();
    let sym = Symmetry::of(sys);
    let tau0 =
        first_brake(sys, y_init, opts)?.ok_or_else(|| no_return("brake time", opts.search_time))?;
    let q_ref = y_init[..d].to_vec();
    let e_ref = sys.potential(&q_ref);
    let xi = sym.generators(y_init);
    let mut z = [q_ref.clone(), vec![tau0]].concat();
    let mut w0 = DMatrix::zeros(2 * d, d);
    w0.view_mut((0, 0), (d, d)).fill_with_identity();
    let g = sym.dim();
    let history = gauss_newton(&mut z, opts, "brake orbit", |z| {
        let (q0, tau) = (&z[..d], z[d]);
        let y0 = [q0.to_vec(), vec![0.0; d]].concat();
        let (y, w) =
            variational::propagate(sys, &opts.jacobian, &y0, &w0, tau, &opts.tol, |_| Ok(true))?;
        let (f1, f0) = (rhs(sys, &y)?, rhs(sys, &y0)?);
        let rows = d + 1 + g;
        let (mut r, mut a) = (DVector::zeros(rows), DMatrix::zeros(rows, d + 1));
        for i in 0..d {
            r[i] = y[d + i];
            for j in 0..d {
                a[(i, j)] = w[(d + i, j)];
            }
            a[(i, d)] = f1[d + i];
            a[(d, i)] = -f0[d + i];
        }
        r[d] = sys.potential(q0) - e_ref;
        for k in 0..g {
            r[d + 1 + k] = (0..d).map(|i| xi[(i, k)] * (q0[i] - q_ref[i])).sum();
            for i in 0..d {
                a[(d + 1 + k, i)] = xi[(i, k)];
            }
        }
        Ok((r, a))
    })?;
    let y0 = [z[..d].to_vec(), vec![0.0; d]].concat();
    let period = 2.0 * z[d];
    finish(
        sys,
        Formulation::Brake,
        y0,
        period,
        vec![0.0; g],
        history,
        y_init,
        opts,
    )
}

#[allow(clippy::too_many_arguments)]
fn finish(
    sys: &System,
    formulation: Formulation,
    y0: Vec<f64>,
    period: f64,
    shift: Vec<f64>,
    history: Vec<f64>,
    y_init: &[f64],
    opts: &ShootingOptions,
) -> Result<PeriodicOrbit> {
    let sym = Symmetry::of(sys);
    let y_t = variational::orbit(sys, &y0, period, &opts.tol)?;
    let undo = sym.act_inverse(&shift, &y_t);
    let residual = undo
        .iter()
        .zip(&y0)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let distance = y0
        .iter()
        .zip(y_init)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    Ok(PeriodicOrbit {
        formulation,
        equations_residual: *history.last().unwrap_or(&f64::NAN),
        y0,
        period,
        shift,
        residual,
        history,
        distance,
    })
}

fn general(sys: &System, y_init: &[f64], opts: &ShootingOptions) -> Result<PeriodicOrbit> {
    let n = sys.state_len();
    let sym = Symmetry::of(sys);
    let g = sym.dim();
    let t0 = first_return(sys, y_init, opts)?
        .ok_or_else(|| no_return("return to the phase plane", opts.search_time))?;
    let f_ref = rhs(sys, y_init)?;
    let h_ref = energy(sys, y_init)?;
    let j_ref = sym.momenta(y_init);
    let xi_ref = sym.generators(y_init);
    let mut z = [y_init.to_vec(), vec![t0], vec![0.0; g]].concat();
    let eye = DMatrix::identity(n, n);
    let history = gauss_newton(&mut z, opts, "periodic orbit", |z| {
        let (y0, t, s) = (&z[..n], z[n], &z[n + 1..]);
        let (y, phi) =
            variational::propagate(sys, &opts.jacobian, y0, &eye, t, &opts.tol, |_| Ok(true))?;
        let (f1, f0) = (rhs(sys, &y)?, rhs(sys, y0)?);
        let gy = sym.act(s, y0);
        let dg = sym.linear_part(s);
        let ds = sym.parameter_derivatives(s, y0);
        let rows = n + 2 + 2 * g;
        let (mut r, mut a) = (DVector::zeros(rows), DMatrix::zeros(rows, n + 1 + g));
        a.view_mut((0, 0), (n, n)).copy_from(&(&phi - &dg));
        for i in 0..n {
            r[i] = y[i] - gy[i];
            a[(i, n)] = f1[i];
            for k in 0..g {
                a[(i, n + 1 + k)] = -ds[(i, k)];
            }
        }
        let dh = super::symmetry::symplectic_dual(&DMatrix::from_column_slice(n, 1, &f0));
        let dj = sym.momentum_gradients(y0);
        let jm = sym.momenta(y0);
        r[n] = (0..n).map(|i| f_ref[i] * (y0[i] - y_init[i])).sum();
        r[n + 1] = energy(sys, y0)? - h_ref;
        for i in 0..n {
            a[(n, i)] = f_ref[i];
            a[(n + 1, i)] = dh[(i, 0)];
        }
        for k in 0..g {
            r[n + 2 + k] = jm[k] - j_ref[k];
            r[n + 2 + g + k] = (0..n).map(|i| xi_ref[(i, k)] * (y0[i] - y_init[i])).sum();
            for i in 0..n {
                a[(n + 2 + k, i)] = dj[(i, k)];
                a[(n + 2 + g + k, i)] = xi_ref[(i, k)];
            }
        }
        Ok((r, a))
    })?;
    let y0 = z[..n].to_vec();
    finish(
        sys,
        Formulation::General,
        y0,
        z[n],
        z[n + 1..].to_vec(),
        history,
        y_init,
        opts,
    )
}

/// `H(q, p) = ½ p·q̇ + U(q)`.
pub fn energy(sys: &System, y: &[f64]) -> Result<f64> {
    let d = sys.dof();
    let f = rhs(sys, y)?;
    Ok(0.5 * (0..d).map(|i| y[d + i] * f[i]).sum::<f64>() + sys.potential(&y[..d]))
}
