//! The energy change of a step of the locked ring, computed in its body frame (docs/model.md §6,
//! docs/methods.md "The energy–momentum method on the locked ring").
//!
//! The locked ring's configuration space is its symmetry group: `q = (x0, y0, Θ)` is the
//! translation by `r0` and the rotation by the physical angle `εΘ` of the configuration
//! `q = 0`, and `M(q) = T M(0) Tᵀ` with `T = diag(R(εΘ), 1)` (a fixed ring: `q = (Θ)`,
//! `M(Θ) = M(0)`). The kinetic energy is a fixed quadratic form of the body-frame momenta,
//! `H = ½ Πᵀ M(0)⁻¹ Π`, `Π = Tᵀ p = (R(−εΘ) (p_x, p_y), p_Θ)`, and the spring energy is 0. So
//!
//! ```text
//! H(y1) − H(y0) = ½ (Π1 − Π0)ᵀ M(0)⁻¹ (Π1 + Π0),
//! Π1 − Π0 = (R(−εΘ1) Δp_xy − 2 sin(εΔΘ/2) J R(−εΘ̄) p_xy0,  Δp_Θ),   J = R(π/2), Θ̄ = Θ0 + ΔΘ/2
//! ```
//!
//! exactly, evaluated with a rounding of the size of the difference itself (no difference of
//! two rounded energies `ε·H`, no `x0` at all).

use super::ring::RingKind;
use super::system::System;
use crate::error::Result;

impl System {
    /// `H(y0 + d) − H(y0)` of the locked ring by the body-frame formula of the module doc;
    /// `None` for the deformable ring (its shape changes, its configurations differ).
    pub fn locked_energy_difference(&self, y0: &[f64], d: &[f64]) -> Option<Result<f64>> {
        if !self.is_locked() {
            return None;
        }
        let ring = self.ring();
        let n = self.dof();
        let o = ring.offset();
        let (q0, p0) = y0.split_at(n);
        let (dq, dp) = d.split_at(n);
        // Body-frame momenta: sum Π0 + Π1 and difference Π1 − Π0.
        let mut sum = vec![0.0; n];
        let mut diff = vec![0.0; n];
        sum[o] = 2.0 * p0[o] + dp[o];
        diff[o] = dp[o];
        if ring.kind == RingKind::Free {
            let eps = ring.epsilon;
            let (a0, da) = (-eps * q0[o], -eps * dq[o]);
            let rot = |a: f64, v: [f64; 2]| {
                let (s, c) = a.sin_cos();
                [c * v[0] - s * v[1], s * v[0] + c * v[1]]
            };
            let p_xy0 = [p0[0], p0[1]];
            let dp_xy = [dp[0], dp[1]];
            let p_xy1 = [p0[0] + dp[0], p0[1] + dp[1]];
            let (b0, b1) = (rot(a0, p_xy0), rot(a0 + da, p_xy1));
            // R(a1) − R(a0) = 2 sin((a1 − a0)/2) R((a0 + a1)/2 + π/2).
            let turned = rot(a0 + 0.5 * da, p_xy0);
            let chord = 2.0 * (0.5 * da).sin();
            let moved = rot(a0 + da, dp_xy);
            for k in 0..2 {
                sum[k] = b0[k] + b1[k];
            }
            diff[0] = moved[0] - chord * turned[1];
            diff[1] = moved[1] + chord * turned[0];
        }
        let mut v = vec![0.0; n];
        if let Err(e) = self.velocity(&vec![0.0; n], &sum, &mut v) {
            return Some(Err(e));
        }
        Some(Ok(
            0.5 * diff.iter().zip(&v).map(|(a, b)| a * b).sum::<f64>()
        ))
    }
}
