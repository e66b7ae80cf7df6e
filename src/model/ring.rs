//! The ring of n cylinders: geometry, kinematics and springs (docs/model.md §1–3).
//!
//! Scaled variables: lengths in units of the reference radius `a`, `ε = a/R` (ring radius `1/ε`),
//! `Θ_i` the arc displacement of cylinder i (physical angle `εΘ_i`).
//!
//! Generalised coordinates: free ring `q = (x0, y0, Θ_1 … Θ_n)`, fixed ring `q = (Θ_1 … Θ_n)`.
//!
//! ```text
//! φ_i = α_i + ε Θ_i,   r_i = r0 + ε⁻¹ (cos φ_i, sin φ_i),   ṙ_i = ṙ0 + Θ̇_i t_i,   t_i = (−sin φ_i, cos φ_i)
//! U = ½ Σ_i k_i (Θ_{i+1} − Θ_i)²      (spring i joins cylinders i and i+1, indices mod n)
//! ```

use crate::added_mass::check_overlap;
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// Whether the ring centre is pinned or free to move.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RingKind {
    /// `q = (x0, y0, Θ_1 … Θ_n)`.
    Free,
    /// `q = (Θ_1 … Θ_n)`, centre at the origin.
    Fixed,
}

/// Parameters of the ring. Build with [`Ring::new`], which validates them.
#[derive(Debug, Clone, PartialEq)]
pub struct Ring {
    /// Number of cylinders, n ≥ 2.
    pub n: usize,
    /// `ε = a/R` (> 0); the ring radius is `1/ε` in units of `a`.
    pub epsilon: f64,
    /// Radii `a_i` in units of `a`.
    pub radii: Vec<f64>,
    /// Equilibrium angles `α_i` (radians).
    pub alpha: Vec<f64>,
    /// Spring constants `k_i` (dimensionless); spring i joins cylinders i and i+1 (mod n).
    pub springs: Vec<f64>,
    /// Free or fixed centre.
    pub kind: RingKind,
}

impl Ring {
    /// Validate and build. Errors name the parameter (`key`) and the reason.
    pub fn new(
        epsilon: f64,
        radii: Vec<f64>,
        alpha: Vec<f64>,
        springs: Vec<f64>,
        kind: RingKind,
    ) -> Result<Ring> {
        let n = radii.len();
        let bad = |key: &str, reason: String| Err(Error::input("system", key, reason));
        if n < 2 {
            return bad("n", format!("need at least 2 cylinders, got {n}"));
        }
        if !(epsilon.is_finite() && epsilon > 0.0) {
            return bad("epsilon", format!("must be finite and > 0, got {epsilon}"));
        }
        for (key, v) in [("alpha", &alpha), ("springs", &springs)] {
            if v.len() != n {
                return bad(key, format!("expected {n} values, got {}", v.len()));
            }
        }
        for (key, v) in [("radii", &radii), ("alpha", &alpha), ("springs", &springs)] {
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return bad(key, format!("entry {} is not finite ({})", i + 1, v[i]));
            }
        }
        if let Some(i) = radii.iter().position(|&a| a <= 0.0) {
            return bad(
                "radii",
                format!("entry {} must be > 0, got {}", i + 1, radii[i]),
            );
        }
        if let Some(i) = springs.iter().position(|&k| k < 0.0) {
            return bad(
                "springs",
                format!("entry {} must be >= 0, got {}", i + 1, springs[i]),
            );
        }
        Ok(Ring {
            n,
            epsilon,
            radii,
            alpha,
            springs,
            kind,
        })
    }

    /// Number of generalised coordinates: n + 2 (free) or n (fixed).
    pub fn dof(&self) -> usize {
        self.n + self.offset()
    }

    /// Index of `Θ_1` in `q`: 2 for the free ring, 0 for the fixed one.
    pub fn offset(&self) -> usize {
        match self.kind {
            RingKind::Free => 2,
            RingKind::Fixed => 0,
        }
    }

    /// Ring centre `r0` (the origin for a fixed ring).
    pub fn centre(&self, q: &[f64]) -> [f64; 2] {
        match self.kind {
            RingKind::Free => [q[0], q[1]],
            RingKind::Fixed => [0.0, 0.0],
        }
    }

    /// Ring-centre velocity `ṙ0`.
    pub fn centre_velocity(&self, qdot: &[f64]) -> [f64; 2] {
        self.centre(qdot)
    }

    /// Centres `r_i` and unit tangents `t_i` at `q`.
    pub fn kinematics(&self, q: &[f64], centres: &mut [[f64; 2]], tangents: &mut [[f64; 2]]) {
        let r0 = self.centre(q);
        let o = self.offset();
        let inv_eps = 1.0 / self.epsilon;
        for i in 0..self.n {
            let (s, c) = (self.alpha[i] + self.epsilon * q[o + i]).sin_cos();
            centres[i] = [r0[0] + inv_eps * c, r0[1] + inv_eps * s];
            tangents[i] = [-s, c];
        }
    }

    /// Centres `r_i` at `q` (allocating convenience form of [`Ring::kinematics`]).
    pub fn centres(&self, q: &[f64]) -> Vec<[f64; 2]> {
        let mut c = vec![[0.0; 2]; self.n];
        let mut t = vec![[0.0; 2]; self.n];
        self.kinematics(q, &mut c, &mut t);
        c
    }

    /// Cartesian velocities `Ẋ = J(q) q̇` given the tangents at `q`.
    pub fn cartesian_velocity(&self, qdot: &[f64], tangents: &[[f64; 2]], v: &mut [f64]) {
        let v0 = self.centre_velocity(qdot);
        let o = self.offset();
        for i in 0..self.n {
            v[2 * i] = v0[0] + qdot[o + i] * tangents[i][0];
            v[2 * i + 1] = v0[1] + qdot[o + i] * tangents[i][1];
        }
    }

    /// `J(q) = ∂X/∂q` (2n × dof): block row i is `[I₂ | t_i e_iᵀ]` (free) or `[t_i e_iᵀ]` (fixed).
    pub fn jacobian(&self, q: &[f64]) -> nalgebra::DMatrix<f64> {
        let mut c = vec![[0.0; 2]; self.n];
        let mut t = vec![[0.0; 2]; self.n];
        self.kinematics(q, &mut c, &mut t);
        self.jacobian_from_tangents(&t)
    }

    /// [`Ring::jacobian`] given the tangents `t_i` at `q`.
    pub fn jacobian_from_tangents(&self, tangents: &[[f64; 2]]) -> nalgebra::DMatrix<f64> {
        let o = self.offset();
        let mut jac = nalgebra::DMatrix::zeros(2 * self.n, self.dof());
        for (i, t) in tangents.iter().enumerate() {
            if o == 2 {
                jac[(2 * i, 0)] = 1.0;
                jac[(2 * i + 1, 1)] = 1.0;
            }
            jac[(2 * i, o + i)] = t[0];
            jac[(2 * i + 1, o + i)] = t[1];
        }
        jac
    }

    /// Spring energy `U = ½ Σ_i k_i (Θ_{i+1} − Θ_i)²`.
    pub fn potential(&self, q: &[f64]) -> f64 {
        let th = &q[self.offset()..];
        (0..self.n)
            .map(|i| {
                let s = th[(i + 1) % self.n] - th[i];
                0.5 * self.springs[i] * s * s
            })
            .sum()
    }

    /// `∂U/∂q` into `g` (length dof; zero in the centre components).
    pub fn potential_gradient(&self, q: &[f64], g: &mut [f64]) {
        let o = self.offset();
        let th = &q[o..];
        g[..o].fill(0.0);
        g[o..].fill(0.0);
        for i in 0..self.n {
            let j = (i + 1) % self.n;
            let f = self.springs[i] * (th[j] - th[i]);
            g[o + j] += f;
            g[o + i] -= f;
        }
    }

    /// Error if any two cylinders overlap or touch at `q`.
    pub fn check_overlap(&self, q: &[f64]) -> Result<()> {
        check_overlap(&self.centres(q), &self.radii)
    }

    /// Orthonormal normal-mode basis `V` (n × n, column j = mode j+1) of the uniform-spring ring,
    /// `Θ = V Γ` (docs/model.md §6): column 1 is `(1,…,1)/√n`, then the real Fourier pairs
    /// `√(2/n) cos(2πjm/n)`, `√(2/n) sin(2πjm/n)`, and for even n the alternating mode. For n = 3
    /// this is `Γ1 = ΣΘ/√3`, `Γ2 = (2Θ1 − Θ2 − Θ3)/√6`, `Γ3 = (Θ2 − Θ3)/√2`.
    pub fn modes(&self) -> nalgebra::DMatrix<f64> {
        let n = self.n;
        let nf = n as f64;
        let mut v = nalgebra::DMatrix::zeros(n, n);
        let mut col = 0;
        for i in 0..n {
            v[(i, 0)] = 1.0 / nf.sqrt();
        }
        col += 1;
        let mut j = 1;
        while col < n {
            if 2 * j == n {
                for i in 0..n {
                    v[(i, col)] = (if i % 2 == 0 { 1.0 } else { -1.0 }) / nf.sqrt();
                }
                col += 1;
            } else {
                for i in 0..n {
                    let a = 2.0 * std::f64::consts::PI * (j * i) as f64 / nf;
                    v[(i, col)] = (2.0 / nf).sqrt() * a.cos();
                    v[(i, col + 1)] = (2.0 / nf).sqrt() * a.sin();
                }
                col += 2;
            }
            j += 1;
        }
        v
    }

    /// Eigenvalues `λ_j = k (1 − cos(2π(j−1)/n))` of the decoupled uniform ring (mass 2), matching
    /// the columns of [`Ring::modes`]; `k` is the first spring constant.
    pub fn mode_frequencies_squared(&self) -> Vec<f64> {
        let n = self.n;
        let k = self.springs[0];
        let mut lam = vec![0.0];
        let mut j = 1;
        while lam.len() < n {
            let l = k * (1.0 - (2.0 * std::f64::consts::PI * j as f64 / n as f64).cos());
            lam.push(l);
            if 2 * j != n && lam.len() < n {
                lam.push(l);
            }
            j += 1;
        }
        lam
    }
}
