//! The continuous symmetries of the ring and their momenta (MODEL.md §4–5). The Lagrangian
//! depends on the configuration only through relative positions, so
//!
//! - fixed ring: rotations about the centre, `Θ_i → Θ_i + θ/ε` (one parameter, momentum `h`);
//! - free ring: the Euclidean group, `(x0, y0) → R(θ)(x0, y0) + (a, b)`, `Θ_i → Θ_i + θ/ε`,
//!   `(p_x, p_y) → R(θ)(p_x, p_y)`, `p_Θ` unchanged (parameters `(a, b, θ)`, momenta
//!   `p_x, p_y, h`).
//!
//! The locked ring has the same groups on its reduced coordinates. Each generator
//! `ξ_k(y) = ∂(g_s y)/∂s_k |_{s=0}` is the Hamiltonian vector field of its momentum `J_k`, so
//! `∇J_k = (−ξ_{k,p}, ξ_{k,q})`. A periodic orbit of the reduced dynamics is a *relative*
//! periodic orbit, `φ_T(y0) = g_s(y0)`: fig. 2's net rotation per period is such a shift.

use crate::model::{RingKind, System};
use nalgebra::DMatrix;

/// The symmetry group of one system.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Symmetry {
    free: bool,
    /// Index of the first angular coordinate in `q`.
    offset: usize,
    dof: usize,
    epsilon: f64,
}

fn rot(th: f64, v: [f64; 2]) -> [f64; 2] {
    let (s, c) = th.sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

impl Symmetry {
    /// The group of `sys`.
    pub fn of(sys: &System) -> Symmetry {
        let free = sys.ring().kind == RingKind::Free;
        Symmetry {
            free,
            offset: sys.ring().offset(),
            dof: sys.dof(),
            epsilon: sys.ring().epsilon,
        }
    }

    /// Number of group parameters (1 fixed, 3 free).
    pub fn dim(&self) -> usize {
        if self.free {
            3
        } else {
            1
        }
    }

    /// The rotation angle of the parameters `s`.
    fn angle(&self, s: &[f64]) -> f64 {
        s[self.dim() - 1]
    }

    /// `g_s(y)`.
    pub fn act(&self, s: &[f64], y: &[f64]) -> Vec<f64> {
        let (d, o) = (self.dof, self.offset);
        let th = self.angle(s);
        let mut out = y.to_vec();
        for v in &mut out[o..d] {
            *v += th / self.epsilon;
        }
        if self.free {
            let c = rot(th, [y[0], y[1]]);
            let p = rot(th, [y[d], y[d + 1]]);
            out[0] = c[0] + s[0];
            out[1] = c[1] + s[1];
            out[d] = p[0];
            out[d + 1] = p[1];
        }
        out
    }

    /// `g_s⁻¹(y)`: undo the translation, then the rotation.
    pub fn act_inverse(&self, s: &[f64], y: &[f64]) -> Vec<f64> {
        let mut shifted = y.to_vec();
        if self.free {
            shifted[0] -= s[0];
            shifted[1] -= s[1];
        }
        let mut back = vec![0.0; s.len()];
        back[s.len() - 1] = -self.angle(s);
        self.act(&back, &shifted)
    }

    /// `∂(g_s y)/∂y` (independent of `y`: rotations of the centre and of `(p_x, p_y)`).
    pub fn linear_part(&self, s: &[f64]) -> DMatrix<f64> {
        let d = self.dof;
        let mut m = DMatrix::identity(2 * d, 2 * d);
        if self.free {
            let (sn, c) = self.angle(s).sin_cos();
            for b in [0, d] {
                m[(b, b)] = c;
                m[(b, b + 1)] = -sn;
                m[(b + 1, b)] = sn;
                m[(b + 1, b + 1)] = c;
            }
        }
        m
    }

    /// `∂(g_s y)/∂s_k` for every parameter k (columns).
    pub fn parameter_derivatives(&self, s: &[f64], y: &[f64]) -> DMatrix<f64> {
        let (d, o, g) = (self.dof, self.offset, self.dim());
        let mut m = DMatrix::zeros(2 * d, g);
        for r in o..d {
            m[(r, g - 1)] = 1.0 / self.epsilon;
        }
        if self.free {
            let th = self.angle(s);
            m[(0, 0)] = 1.0;
            m[(1, 1)] = 1.0;
            // d/dθ R(θ) v = R(θ + π/2) v
            let c = rot(th + std::f64::consts::FRAC_PI_2, [y[0], y[1]]);
            let p = rot(th + std::f64::consts::FRAC_PI_2, [y[d], y[d + 1]]);
            m[(0, 2)] = c[0];
            m[(1, 2)] = c[1];
            m[(d, 2)] = p[0];
            m[(d + 1, 2)] = p[1];
        }
        m
    }

    /// The generators `ξ_k(y)` (columns).
    pub fn generators(&self, y: &[f64]) -> DMatrix<f64> {
        self.parameter_derivatives(&vec![0.0; self.dim()], y)
    }

    /// The momenta `J_k(y)`: `h` (fixed), `(p_x, p_y, h)` (free), MODEL.md §5.
    pub fn momenta(&self, y: &[f64]) -> Vec<f64> {
        let (d, o) = (self.dof, self.offset);
        let sum_p: f64 = y[d + o..2 * d].iter().sum();
        let mut h = sum_p / self.epsilon;
        if self.free {
            h += y[0] * y[d + 1] - y[1] * y[d];
            vec![y[d], y[d + 1], h]
        } else {
            vec![h]
        }
    }

    /// Gradients `∇J_k(y)` (columns), from the generators.
    pub fn momentum_gradients(&self, y: &[f64]) -> DMatrix<f64> {
        symplectic_dual(&self.generators(y))
    }
}

/// `(−v_p, v_q)` for every column `v = (v_q, v_p)`: the gradient of the function whose
/// Hamiltonian vector field is `v` (`∇G = −𝕁 X_G`, `𝕁 = [[0, I], [−I, 0]]`).
pub fn symplectic_dual(v: &DMatrix<f64>) -> DMatrix<f64> {
    let d = v.nrows() / 2;
    let mut w = DMatrix::zeros(v.nrows(), v.ncols());
    for c in 0..v.ncols() {
        for i in 0..d {
            w[(i, c)] = -v[(d + i, c)];
            w[(d + i, c)] = v[(i, c)];
        }
    }
    w
}
