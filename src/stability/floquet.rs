//! Floquet analysis of a (relative) periodic orbit: the monodromy matrix of the return map
//! `P = g_{−s} ∘ φ_T` ([`super::shooting`]),
//!
//! ```text
//! DP(y0) = (∂g_{−s}/∂y) · W(T),   Ẇ = J(y) W,  W(0) = I      (variational equations)
//! ```
//!
//! its eigenvalues (the Floquet multipliers μ) and growth rates `ln|μ|/T`.
//!
//! Structure checks. `DP` is symplectic (`DPᵀ 𝕁 DP = 𝕁`), so multipliers come in pairs
//! `μ, 1/μ`; the flow direction `f(y0)` and each symmetry generator `ξ_k(y0)` are eigenvectors
//! with μ = 1, and `∇H`, `∇J_k` left eigenvectors with μ = 1: `2(1 + g)` trivial multipliers
//! (`g` = number of symmetries). Eigenvalues of such Jordan blocks are computed only to about
//! `√ε`, so the *nontrivial* multipliers are taken from the quotient map instead: with `V =
//! [f, ξ_k]`, `W = 𝕁ᵀV = [∇H, ∇J_k]`, `DP` maps `W^⊥` into itself and `V` onto itself, and on an
//! orthonormal basis `U` of `W^⊥ ∩ V^⊥` the matrix `UᵀDP U` carries exactly the remaining
//! multipliers, computed to full accuracy. (This needs `WᵀV = 0`, the momenta in involution:
//! true for rotations alone and for the free ring at zero momentum; otherwise only the full set
//! is reported.)

use super::jacobian::{FdJacobian, JacobianCheck};
use super::shooting::PeriodicOrbit;
use super::symmetry::{symplectic_dual, Symmetry};
use super::variational::{self, Tolerances};
use crate::error::{Error, Result};
use crate::model::System;
use nalgebra::{Complex, DMatrix};

/// Result of [`analyse`].
#[derive(Debug, Clone, PartialEq)]
pub struct Floquet {
    /// The monodromy matrix `∂φ_T/∂y0` (system coordinates `(q, p)`).
    pub monodromy: DMatrix<f64>,
    /// All multipliers, largest modulus first.
    pub multipliers: Vec<Complex<f64>>,
    /// `ln|μ|/T` of [`Floquet::multipliers`].
    pub growth_rates: Vec<f64>,
    /// Multipliers of the quotient map (the trivial ones removed), largest modulus first.
    pub nontrivial: Option<Vec<Complex<f64>>>,
    /// Largest growth rate of the nontrivial multipliers (of all, if those are unavailable).
    pub max_growth_rate: f64,
    /// `max |DPᵀ𝕁DP − 𝕁|`.
    pub symplectic_defect: f64,
    /// `max_i min_j |μ_i μ_j − 1|` over all multipliers.
    pub reciprocal_defect: f64,
    /// The same over the nontrivial multipliers.
    pub nontrivial_reciprocal_defect: Option<f64>,
    /// `|μ − 1|` of the `2(1 + g)` multipliers closest to 1 (the trivial ones), ascending.
    pub unit_deviations: Vec<f64>,
    /// Convergence check of the finite-difference Jacobian at `φ_{T/4}(y0)` (a point in motion:
    /// at rest the central differences are exact and the check says nothing).
    pub jacobian_check: JacobianCheck,
}

fn symplectic_form(n: usize) -> DMatrix<f64> {
    let d = n / 2;
    let mut j = DMatrix::zeros(n, n);
    for i in 0..d {
        j[(i, d + i)] = 1.0;
        j[(d + i, i)] = -1.0;
    }
    j
}

/// Eigenvalues by faer's real Schur decomposition (nalgebra's stalls for minutes on the
/// defective eigenvalue 1 of a monodromy matrix), largest modulus first.
fn sorted_eigenvalues(m: &DMatrix<f64>) -> Result<Vec<Complex<f64>>> {
    let a = faer::Mat::<f64>::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)]);
    let ev = a.eigenvalues().map_err(|e| Error::NonFinite {
        t: 0.0,
        what: format!("the eigenvalues of the monodromy matrix ({e:?})"),
    })?;
    let mut ev: Vec<Complex<f64>> = ev.iter().map(|z| Complex::new(z.re, z.im)).collect();
    ev.sort_by(|a, b| b.norm().total_cmp(&a.norm()).then(b.im.total_cmp(&a.im)));
    Ok(ev)
}

/// `max_i min_j |μ_i μ_j − 1|`.
pub fn reciprocal_defect(mu: &[Complex<f64>]) -> f64 {
    mu.iter()
        .map(|a| {
            mu.iter()
                .map(|b| (a * b - 1.0).norm())
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max)
}

/// Orthonormal basis of the orthogonal complement of the columns of `a`.
fn complement(a: &DMatrix<f64>) -> DMatrix<f64> {
    let n = a.nrows();
    let mut full = DMatrix::zeros(n, n);
    full.view_mut((0, 0), (n, a.ncols())).copy_from(a);
    let svd = full.svd(true, false);
    let u = svd.u.expect("left singular vectors requested");
    let tol = 1e-10 * svd.singular_values.max();
    let rank = svd.singular_values.iter().filter(|s| **s > tol).count();
    // nalgebra's SVD orders singular values descending.
    u.columns(rank, n - rank).into_owned()
}

fn quotient_multipliers(
    sys: &System,
    orbit: &PeriodicOrbit,
    dp: &DMatrix<f64>,
) -> Result<Option<Vec<Complex<f64>>>> {
    let n = sys.state_len();
    let sym = Symmetry::of(sys);
    let mut f = vec![0.0; n];
    sys.rhs(&orbit.y0, &mut f)?;
    let xi = sym.generators(&orbit.y0);
    let mut v = DMatrix::zeros(n, 1 + xi.ncols());
    v.set_column(0, &nalgebra::DVector::from_vec(f));
    v.view_mut((0, 1), (n, xi.ncols())).copy_from(&xi);
    let w = symplectic_dual(&v);
    let scale = v.amax() * w.amax();
    if (w.transpose() * &v).amax() > 1e-8 * scale {
        return Ok(None);
    }
    let mut both = DMatrix::zeros(n, 2 * v.ncols());
    both.view_mut((0, 0), (n, v.ncols())).copy_from(&w);
    both.view_mut((0, v.ncols()), (n, v.ncols())).copy_from(&v);
    let u = complement(&both);
    if u.ncols() == 0 {
        return Ok(Some(Vec::new()));
    }
    Ok(Some(sorted_eigenvalues(&(u.transpose() * dp * &u))?))
}

/// Monodromy, multipliers and checks of `orbit`.
pub fn analyse(
    sys: &System,
    orbit: &PeriodicOrbit,
    jac: &FdJacobian,
    tol: &Tolerances,
) -> Result<Floquet> {
    let n = sys.state_len();
    let sym = Symmetry::of(sys);
    let eye = DMatrix::identity(n, n);
    let (_, w) =
        variational::propagate(sys, jac, &orbit.y0, &eye, orbit.period, tol, |_| Ok(true))?;
    let back: Vec<f64> = orbit.shift.iter().map(|s| -s).collect();
    let dp = sym.linear_part(&back) * w;
    let multipliers = sorted_eigenvalues(&dp)?;
    let t = orbit.period;
    let growth_rates: Vec<f64> = multipliers.iter().map(|m| m.norm().ln() / t).collect();
    let nontrivial = quotient_multipliers(sys, orbit, &dp)?;
    let max_growth_rate = match &nontrivial {
        Some(v) if !v.is_empty() => v[0].norm().ln() / t,
        _ => growth_rates
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max),
    };
    let jf = symplectic_form(n);
    let symplectic_defect = (dp.transpose() * &jf * &dp - &jf).amax();
    let mut unit: Vec<f64> = multipliers.iter().map(|m| (m - 1.0).norm()).collect();
    unit.sort_by(f64::total_cmp);
    unit.truncate(2 * (1 + sym.dim()));
    Ok(Floquet {
        reciprocal_defect: reciprocal_defect(&multipliers),
        nontrivial_reciprocal_defect: nontrivial.as_ref().map(|v| reciprocal_defect(v)),
        jacobian_check: jac.check(sys, &variational::orbit(sys, &orbit.y0, 0.25 * t, tol)?)?,
        monodromy: dp,
        multipliers,
        growth_rates,
        nontrivial,
        max_growth_rate,
        symplectic_defect,
        unit_deviations: unit,
    })
}
