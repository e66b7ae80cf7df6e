//! Dense output of a collocation step from its own slopes: the derivative is interpolated on
//! the nodes `0, c_1 … c_s, 1` (duplicates dropped) with the slopes `f(y0), f(Y_i), f(y1)`, and
//! integrated from `y0`:
//!
//! ```text
//! u(t0 + θh) = y0 + h Σ_j W_j(θ) F_j,     W_j(θ) = ∫_0^θ ℓ_j(τ) dτ
//! ```
//!
//! (`ℓ_j` the Lagrange basis on the nodes, `F_j` the slope at node `j`). Since the quadrature
//! `b` is exact for the degree of `ℓ_j` (degree `s + 1 ≤ 2s − 1` for Gauss with `s ≥ 2`, `s ≤
//! 2s − 2` for Radau IIA with `s ≥ 2`), `u(t0 + h) = y0 + h Σ b_i f(Y_i) = y1` to rounding: the
//! output is continuous across steps.
//!
//! ## Order between steps
//!
//! The stage values of a method of stage order `q` are `O(h^{q+1})` off the local solution, so
//! the slopes are too, and `h Σ W_j F_j` carries an `O(h^{q+2})` error; the interpolation of the
//! exact derivative on `n` nodes adds `O(h^{n+1})`, `n ≥ q + 1`. The local error between steps is
//! therefore `O(h^{q+2})` and the output-grid order `min(p, q + 2)`: 5 for Gauss6, 6 for Gauss8,
//! 5 for Radau5 (against 4 for the cubic Hermite on `y0, y1, f(y0), f(y1)`). It is used only
//! where `q + 2 > 4` and the tableau is not partitioned (the Lobatto IIIA–IIIB stages are not
//! collocation stages of one polynomial); everywhere else the cubic Hermite is as accurate.

use super::super::fixed_step::StepEnds;
use super::tableau::Tableau;
use nalgebra::DMatrix;

/// Where the slope of one interpolation node comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Slope {
    /// `f(y0)`.
    Start,
    /// `f(Y_i)` of stage `i`.
    Stage(usize),
    /// `f(y1)`.
    End,
}

/// The integrated Lagrange weights of one tableau (module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct StageInterpolant {
    /// Source of each node's slope.
    slopes: Vec<Slope>,
    /// `coef[j * n + k]`: coefficient of `θ^(k+1)` in `W_j(θ)`.
    coef: Vec<f64>,
}

impl StageInterpolant {
    /// The interpolant of `t` where theory makes it more accurate than the cubic Hermite
    /// (stage order `q + 2 > 4`, not partitioned; module doc), else `None`.
    pub fn for_tableau(t: &Tableau) -> Option<StageInterpolant> {
        if t.is_partitioned() || t.stage_order + 2 <= 4 {
            return None;
        }
        let eps = 1e-12;
        let mut nodes = vec![(0.0, Slope::Start)];
        for (i, &c) in t.c.iter().enumerate() {
            if c > eps && c < 1.0 - eps {
                nodes.push((c, Slope::Stage(i)));
            }
        }
        nodes.push((1.0, Slope::End));
        let n = nodes.len();
        let vander = DMatrix::from_fn(n, n, |r, k| nodes[r].0.powi(k as i32));
        // Column j of the inverse holds the monomial coefficients of ℓ_j.
        let inv = vander.try_inverse()?;
        let coef = (0..n)
            .flat_map(|j| (0..n).map(move |k| (j, k)))
            .map(|(j, k)| inv[(k, j)] / (k + 1) as f64)
            .collect();
        Some(StageInterpolant {
            slopes: nodes.into_iter().map(|(_, s)| s).collect(),
            coef,
        })
    }

    /// `u(t0 + θh)` into `out`, with the stage slopes `(f(Y_1), …, f(Y_s))` (stage-major).
    pub fn eval(&self, d: &StepEnds<'_>, stages: &[f64], theta: f64, out: &mut [f64]) {
        let (n, m) = (self.slopes.len(), d.y0.len());
        out.copy_from_slice(d.y0);
        for (j, slope) in self.slopes.iter().enumerate() {
            let w = (0..n)
                .rev()
                .fold(0.0, |acc, k| (acc + self.coef[j * n + k]) * theta);
            let f = match *slope {
                Slope::Start => d.f0,
                Slope::End => d.f1,
                Slope::Stage(i) => &stages[i * m..(i + 1) * m],
            };
            for (o, fi) in out.iter_mut().zip(f) {
                *o += d.h * w * fi;
            }
        }
    }
}
