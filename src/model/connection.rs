//! The mechanical connection of a ring with a gait and its small-amplitude prediction
//! (docs/model.md §9). At zero momentum, `p_s = 0` gives `ṡ = A(s, Γ_s) Γ̇_s` with
//!
//! ```text
//! A(s, Γ_s) = −I⁻¹ J,   I = BᵀM(Q)B,   J = BᵀM(Q)V_s,   Q = B s + V_s Γ_s
//! ```
//!
//! (the connection; `A` depends on `s` only through the orientation `Γ_1`). Expanding to second
//! order about the loop's mean shape `Γ̄` and the start `s_0` (`s − s_0 = A (Γ − Γ_start) + O(a²)`),
//! the change of `s` over one closed loop of size `a` is
//!
//! ```text
//! Δs^α = Σ_ij K^α_ij S_ij + O(a³),   K^α_ij = ∂A^α_i/∂Γ_j + Σ_β (∂A^α_i/∂s_β) A^β_j,
//! S_ij = ∮ (Γ_j − Γ̄_j) dΓ_i        (antisymmetric: signed areas of the loop)
//! ```
//!
//! so only the antisymmetric part `K_ij − K_ji` counts: the curvature of the connection
//! (`dA` plus the bracket term of the rotation) times the signed area. A reciprocal (one-
//! dimensional) stroke has `S = 0`: no net motion (the scallop theorem in potential flow). The
//! derivatives of `A` are central differences of step [`STEP`].

use super::gait_system::GaitSystem;
use crate::error::Result;
use nalgebra::DMatrix;

/// Step of the central differences of `A` (shape and orientation; `A` is smooth, the error is
/// `O(STEP²)` relative).
pub const STEP: f64 = 1e-4;

/// `A(s, Γ_s) = −I⁻¹ J` (`ns × (n − 1)`).
pub fn connection(sys: &GaitSystem, s: &[f64], gamma: &[f64]) -> Result<DMatrix<f64>> {
    let q = sys.full_configuration(s, gamma);
    let m = sys.ring_system().mass_matrix(&q)?;
    let (b, vs) = sys.directions();
    let inertia = b.transpose() * &m * b;
    let j = b.transpose() * &m * vs;
    let lu = inertia.lu();
    let a = lu
        .solve(&j)
        .ok_or_else(|| crate::error::Error::input("gait", "gamma", "singular locked inertia"))?;
    Ok(-a)
}

/// `K^α_ij` at `(s, Γ̄)` as one matrix per free coordinate `α` (module doc).
pub fn curvature(sys: &GaitSystem, s: &[f64], gbar: &[f64]) -> Result<Vec<DMatrix<f64>>> {
    let (ns, k) = (s.len(), gbar.len());
    let a0 = connection(sys, s, gbar)?;
    let shifted = |which: usize, by_shape: bool, h: f64| -> Result<DMatrix<f64>> {
        let (mut s1, mut g1) = (s.to_vec(), gbar.to_vec());
        if by_shape {
            g1[which] += h;
        } else {
            s1[which] += h;
        }
        connection(sys, &s1, &g1)
    };
    let diff = |which: usize, by_shape: bool| -> Result<DMatrix<f64>> {
        Ok((shifted(which, by_shape, STEP)? - shifted(which, by_shape, -STEP)?) / (2.0 * STEP))
    };
    let d_shape: Vec<DMatrix<f64>> = (0..k).map(|j| diff(j, true)).collect::<Result<_>>()?;
    let d_free: Vec<DMatrix<f64>> = (0..ns).map(|b| diff(b, false)).collect::<Result<_>>()?;
    let mut out = vec![DMatrix::zeros(k, k); ns];
    for (alpha, ka) in out.iter_mut().enumerate() {
        for i in 0..k {
            for j in 0..k {
                let mut v = d_shape[j][(alpha, i)];
                for (beta, db) in d_free.iter().enumerate() {
                    v += db[(alpha, i)] * a0[(beta, j)];
                }
                ka[(i, j)] = v;
            }
        }
    }
    Ok(out)
}

/// The predicted change of the free coordinates per cycle, `Δs^α = Σ_ij K^α_ij S_ij`, of the
/// gait of `sys` started at the free coordinates `s0` (the loop's mean shape and areas by
/// [`super::gait::Gait::loop_moments`] on 2048 nodes).
pub fn predicted_step(sys: &GaitSystem, s0: &[f64]) -> Result<Vec<f64>> {
    let (gbar, area) = sys.gait().loop_moments(2048)?;
    let k = curvature(sys, s0, &gbar)?;
    Ok(k.iter().map(|ka| ka.component_mul(&area).sum()).collect())
}
