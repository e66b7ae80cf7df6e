//! Two-stage Gauss–Legendre Runge–Kutta method (order 4) on the canonical state `y = (q, p)`
//! (Hamilton's equations, docs/model.md §4). Butcher tableau (Butcher, "Implicit Runge–Kutta
//! processes", Math. Comp. 18, 1964; Hairer, Lubich & Wanner, *Geometric Numerical
//! Integration*, 2nd ed. 2006, Table II.1.1):
//!
//! ```text
//! c1 = 1/2 − √3/6 | 1/4          1/4 − √3/6
//! c2 = 1/2 + √3/6 | 1/4 + √3/6   1/4
//! ----------------+-------------------------
//!                 | 1/2          1/2
//! ```
//!
//! Symplectic (`b_i a_ij + b_j a_ji = b_i b_j`), symmetric; conserves quadratic first integrals
//! (`p_x, p_y, h`) exactly; bounded energy error `O(h⁴)` (HLW §VI.4, §IX.8).
//!
//! ## Step equations
//!
//! Unknowns are the stage increments `Z_i = Y_i − y0` (length `2 · state_len`):
//!
//! ```text
//! G_i(Z) = Z_i − h Σ_j a_ij f(y0 + Z_j) = 0,      y1 = y0 + h Σ_i b_i f(y0 + Z_i)
//! ```
//!
//! (`y1` from the stage values of the last evaluation). Simplified Newton
//! ([`super::newton::Newton`]) with iteration matrix `I − h A ⊗ J̃`, `J̃` a forward-difference
//! Jacobian of `f` reused over many steps; the first guess extrapolates `Z` from the previous
//! steps (`c_i h f(y0)` at the start).
//!
//! Dense output: cubic Hermite on `y0, y1, f(y0), f(y1)` (see [`super::newton`]); its `O(h⁴)`
//! error matches the method's order.

use super::fixed_step::{require_dt, state_scale, FixedStepMethod, OneStep};
use super::newton::{rhs_jacobian, Newton, NewtonOptions, Predictor};
use super::MethodConfig;
use crate::error::Result;
use crate::model::System;
use nalgebra::DMatrix;

/// Kind name in `methods/*.toml`.
pub const KIND: &str = "gauss4";

const SQRT3_6: f64 = 0.288_675_134_594_812_9; // √3/6

/// Gauss–Legendre coefficients `a_ij`.
pub const A: [[f64; 2]; 2] = [[0.25, 0.25 - SQRT3_6], [0.25 + SQRT3_6, 0.25]];
/// Weights `b_i`.
pub const B: [f64; 2] = [0.5, 0.5];
/// Nodes `c_i = Σ_j a_ij`.
pub const C: [f64; 2] = [0.5 - SQRT3_6, 0.5 + SQRT3_6];

/// Two-stage Gauss–Legendre with a fixed step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gauss4 {
    /// Step size (scaled time, units 1/ω_n); required, no default.
    pub dt: f64,
    /// Nonlinear solve (defaults: [`NewtonOptions::default`]).
    pub newton: NewtonOptions,
}

impl Gauss4 {
    /// From a method file: `dt` (an input error naming `dt` if missing) and the Newton options.
    pub fn from_config(cfg: &MethodConfig) -> Result<Gauss4> {
        Ok(Gauss4 {
            dt: require_dt(&cfg.name, cfg.dt)?,
            newton: cfg.newton_options(),
        })
    }
}

impl FixedStepMethod for Gauss4 {
    type Scheme = GaussScheme;

    fn dt(&self) -> f64 {
        self.dt
    }

    fn scheme(&self, sys: &System) -> GaussScheme {
        GaussScheme::new(sys, self.newton)
    }
}

/// One Gauss–Legendre step (see the module doc).
#[derive(Debug, Clone)]
pub struct GaussScheme {
    newton: Newton,
    predictor: Predictor,
    jac: Option<DMatrix<f64>>,
    h_matrix: f64,
    h_nom: f64,
    /// `(Z_1, Z_2)`.
    z: Vec<f64>,
    w: Vec<f64>,
    /// `(f(Y_1), f(Y_2))`.
    f: Vec<f64>,
}

impl GaussScheme {
    fn new(sys: &System, options: NewtonOptions) -> GaussScheme {
        let m = sys.state_len();
        GaussScheme {
            newton: Newton::new(options, sys.dof(), 2 * m),
            predictor: Predictor::new(options.predictor_points),
            jac: None,
            h_matrix: f64::NAN,
            h_nom: f64::NAN,
            z: vec![0.0; 2 * m],
            w: vec![0.0; m],
            f: vec![0.0; 2 * m],
        }
    }
}

/// `I − h A ⊗ J` (block `(i, j)` is `δ_ij I − h a_ij J`).
fn iteration_matrix(jac: &DMatrix<f64>, h: f64) -> DMatrix<f64> {
    let m = jac.nrows();
    let mut out = DMatrix::zeros(2 * m, 2 * m);
    for (bi, row) in A.iter().enumerate() {
        for (bj, a) in row.iter().enumerate() {
            let mut blk = out.view_mut((bi * m, bj * m), (m, m));
            blk.copy_from(&(jac * (-h * a)));
            if bi == bj {
                for d in 0..m {
                    blk[(d, d)] += 1.0;
                }
            }
        }
    }
    out
}

impl OneStep for GaussScheme {
    fn name(&self) -> &'static str {
        KIND
    }

    fn advance(
        &mut self,
        sys: &System,
        t: f64,
        h: f64,
        nominal: bool,
        y0: &[f64],
        y1: &mut [f64],
    ) -> Result<()> {
        let m = y0.len();
        if self.predictor.predict(&mut self.z) {
            if !nominal {
                let r = h / self.h_nom;
                self.z.iter_mut().for_each(|v| *v *= r);
            }
        } else {
            let f0 = &mut self.f[..m];
            sys.rhs(y0, f0)?;
            for (s, c) in C.iter().enumerate() {
                for i in 0..m {
                    self.z[s * m + i] = c * h * self.f[i];
                }
            }
        }
        if h != self.h_matrix {
            if let Some(j) = &self.jac {
                self.newton.set_matrix(iteration_matrix(j, h));
            } else {
                self.newton.invalidate();
            }
            self.h_matrix = h;
        }
        let (w, f, jac) = (&mut self.w, &mut self.f, &mut self.jac);
        self.newton.solve(
            t,
            KIND,
            state_scale(y0),
            &mut self.z,
            |z, g| {
                for s in 0..2 {
                    for i in 0..m {
                        w[i] = y0[i] + z[s * m + i];
                    }
                    sys.rhs(w, &mut f[s * m..(s + 1) * m])?;
                }
                for s in 0..2 {
                    for i in 0..m {
                        g[s * m + i] = z[s * m + i] - h * (A[s][0] * f[i] + A[s][1] * f[m + i]);
                    }
                }
                Ok(())
            },
            |z| {
                // Jacobian of f at the stage mean ≈ the step's midpoint.
                let ym: Vec<f64> = (0..m).map(|i| y0[i] + 0.5 * (z[i] + z[m + i])).collect();
                let mut fm = vec![0.0; m];
                sys.rhs(&ym, &mut fm)?;
                let j = rhs_jacobian(sys, &ym, &fm)?;
                let it = iteration_matrix(&j, h);
                *jac = Some(j);
                Ok(it)
            },
        )?;
        for i in 0..m {
            y1[i] = y0[i] + h * (B[0] * self.f[i] + B[1] * self.f[m + i]);
        }
        if nominal {
            self.predictor.push(&self.z);
            self.h_nom = h;
        }
        Ok(())
    }

    fn newton_iterations(&self) -> usize {
        self.newton.iterations()
    }
}
