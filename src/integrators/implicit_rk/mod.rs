//! One implicit Runge–Kutta core for every tableau ([`tableau::Tableau`]): Gauss–Legendre
//! ([`gauss`], `gauss2` = implicit midpoint … `gauss8`), Radau IIA ([`radau`]) and the
//! partitioned Lobatto IIIA–IIIB pair ([`lobatto`]), on the canonical state `y = (q, p)`
//! (Hamilton's equations, docs/model.md §4).
//!
//! ## Step equations
//!
//! Unknowns are the stage increments `Z_i = Y_i − y0` (length `s · state_len`); the coordinate
//! rows use `a_ij`, the momentum rows `ā_ij` (equal unless partitioned):
//!
//! ```text
//! G_i(Z) = Z_i − h Σ_j (a_ij | ā_ij) f(y0 + Z_j) = 0,      y1 = y0 + h Σ_i b_i f(y0 + Z_i)
//! ```
//!
//! (`y1` from the stage values of the last evaluation, so a linear invariant such as `p_x` is
//! updated by exactly `h Σ b_i · 0`). Simplified Newton ([`super::newton::Newton`]) with
//! iteration matrix `I − h (A | Ā) ⊗ J̃`, `J̃` a forward-difference Jacobian of `f` at the stage
//! mean, reused over many steps and rebuilt only when the contraction slows down; the first
//! guess extrapolates `Z` from the previous steps (`c_i h f(y0)` at the start).
//!
//! ## Dense output
//!
//! Where the stage order `q` is at least 3 and the tableau is not partitioned (Gauss6, Gauss8,
//! Radau5), the step's slopes `f(y0), f(Y_i), f(y1)` are interpolated and integrated
//! ([`dense`]): `O(h^{q+2})` between the steps, so the output-grid order is `min(p, q + 2)`
//! (5, 6, 5). Elsewhere the shared cubic Hermite interpolant ([`super::fixed_step`]),
//! `O(h⁴)`, is as accurate. The collocation polynomial itself,
//! `u(t0 + θh) = y0 + h Σ_j b_j(θ) f(Y_j)`, is only `O(h^{s+1})` between the steps (HLW Theorem
//! II.1.5): its quadrature on the `s` stage slopes alone misses the endpoint slopes.

pub mod dense;
pub mod gauss;
pub mod lobatto;
pub mod radau;
pub mod tableau;

use super::fixed_step::{require_dt, FixedStepMethod, OneStep, StepEnds};
use super::newton::{rhs_jacobian, Newton, NewtonOptions, Predictor};
use super::MethodConfig;
use crate::dynamics::Mechanical;
use crate::error::{Error, Result};
use dense::StageInterpolant;
use nalgebra::DMatrix;
use std::sync::Arc;
use tableau::{Tableau, TableauError};

/// A fixed-step implicit Runge–Kutta method given by its tableau.
#[derive(Debug, Clone, PartialEq)]
pub struct ImplicitRk {
    /// The checked tableau.
    pub tableau: Arc<Tableau>,
    /// Step size (scaled time, units 1/ω_n); required, no default.
    pub dt: f64,
    /// Nonlinear solve (defaults: [`NewtonOptions::default`]).
    pub newton: NewtonOptions,
}

impl ImplicitRk {
    /// From a method file and a tableau builder: `dt` (an input error naming `dt` if missing)
    /// and the Newton options.
    pub fn from_config(
        cfg: &MethodConfig,
        tableau: Result<Tableau, TableauError>,
    ) -> Result<ImplicitRk> {
        let tableau = tableau.map_err(|e| Error::Integrator {
            t: 0.0,
            method: cfg.name.clone(),
            reason: e.to_string(),
        })?;
        Ok(ImplicitRk {
            tableau: Arc::new(tableau),
            dt: require_dt(&cfg.name, cfg.dt)?,
            newton: cfg.newton_options(),
        })
    }
}

impl FixedStepMethod for ImplicitRk {
    type Scheme = RkScheme;

    fn dt(&self) -> f64 {
        self.dt
    }

    fn scheme(&self, sys: &dyn Mechanical) -> RkScheme {
        RkScheme::new(sys, self.tableau.clone(), self.newton)
    }
}

/// One implicit Runge–Kutta step (see the module doc).
#[derive(Debug, Clone)]
pub struct RkScheme {
    tableau: Arc<Tableau>,
    dof: usize,
    newton: Newton,
    predictor: Predictor,
    jac: Option<DMatrix<f64>>,
    h_matrix: f64,
    h_nom: f64,
    /// `(Z_1, …, Z_s)`.
    z: Vec<f64>,
    w: Vec<f64>,
    /// `(f(Y_1), …, f(Y_s))`.
    f: Vec<f64>,
    /// The stage-slope dense output, where it beats the cubic Hermite.
    dense: Option<StageInterpolant>,
}

impl RkScheme {
    fn new(sys: &dyn Mechanical, tableau: Arc<Tableau>, options: NewtonOptions) -> RkScheme {
        let (m, s) = (sys.state_len(), tableau.s);
        RkScheme {
            dense: StageInterpolant::for_tableau(&tableau),
            tableau,
            dof: sys.dof(),
            newton: Newton::new(options, sys.dof(), s * m),
            predictor: Predictor::new(options.predictor_points),
            jac: None,
            h_matrix: f64::NAN,
            h_nom: f64::NAN,
            z: vec![0.0; s * m],
            w: vec![0.0; m],
            f: vec![0.0; s * m],
        }
    }

    /// First guess of `Z`: extrapolated, or `c_i h f(y0)`.
    fn guess(
        &mut self,
        sys: &dyn Mechanical,
        (t, h): (f64, f64),
        nominal: bool,
        y0: &[f64],
    ) -> Result<()> {
        let m = y0.len();
        if self.predictor.predict(&mut self.z) {
            if !nominal {
                let r = h / self.h_nom;
                self.z.iter_mut().for_each(|v| *v *= r);
            }
            return Ok(());
        }
        sys.rhs(t, y0, &mut self.f[..m])?;
        for s in 0..self.tableau.s {
            for i in 0..m {
                self.z[s * m + i] = self.tableau.c[s] * h * self.f[i];
            }
        }
        Ok(())
    }
}

/// The coefficient of stage `j` in row `r` (a coordinate if `r < dof`, else a momentum) of
/// stage `i`.
fn coeff(t: &Tableau, dof: usize, r: usize, i: usize, j: usize) -> f64 {
    if r < dof {
        t.a(i, j)
    } else {
        t.a_bar(i, j)
    }
}

/// `I − h (A | Ā) ⊗ J` (block `(i, j)` row `r` is `δ_ij e_r − h a^{(r)}_ij J_r`).
fn iteration_matrix(t: &Tableau, dof: usize, jac: &DMatrix<f64>, h: f64) -> DMatrix<f64> {
    let (m, s) = (jac.nrows(), t.s);
    let mut out = DMatrix::identity(s * m, s * m);
    for bi in 0..s {
        for bj in 0..s {
            for r in 0..m {
                let a = coeff(t, dof, r, bi, bj);
                for col in 0..m {
                    out[(bi * m + r, bj * m + col)] -= h * a * jac[(r, col)];
                }
            }
        }
    }
    out
}

impl OneStep for RkScheme {
    fn name(&self) -> &str {
        &self.tableau.name
    }

    fn advance(
        &mut self,
        sys: &dyn Mechanical,
        t: f64,
        h: f64,
        nominal: bool,
        y0: &[f64],
        y1: &mut [f64],
    ) -> Result<()> {
        let (m, s) = (y0.len(), self.tableau.s);
        self.guess(sys, (t, h), nominal, y0)?;
        if h != self.h_matrix {
            if let Some(j) = &self.jac {
                self.newton
                    .set_matrix(iteration_matrix(&self.tableau, self.dof, j, h));
            } else {
                self.newton.invalidate();
            }
            self.h_matrix = h;
        }
        let (tab, dof) = (self.tableau.clone(), self.dof);
        let (w, f, jac) = (&mut self.w, &mut self.f, &mut self.jac);
        self.newton.solve(
            t,
            &tab.name,
            sys.tolerance_scale(t, y0),
            &mut self.z,
            |z, g| {
                for st in 0..s {
                    for i in 0..m {
                        w[i] = y0[i] + z[st * m + i];
                    }
                    sys.rhs(t + tab.c[st] * h, w, &mut f[st * m..(st + 1) * m])?;
                }
                for st in 0..s {
                    for r in 0..m {
                        let sum: f64 = (0..s)
                            .map(|j| coeff(&tab, dof, r, st, j) * f[j * m + r])
                            .sum();
                        g[st * m + r] = z[st * m + r] - h * sum;
                    }
                }
                Ok(())
            },
            |z| {
                let ym: Vec<f64> = (0..m)
                    .map(|i| y0[i] + (0..s).map(|st| z[st * m + i]).sum::<f64>() / s as f64)
                    .collect();
                let mut fm = vec![0.0; m];
                sys.rhs(t + 0.5 * h, &ym, &mut fm)?;
                let j = rhs_jacobian(sys, t + 0.5 * h, &ym, &fm)?;
                let it = iteration_matrix(&tab, dof, &j, h);
                *jac = Some(j);
                Ok(it)
            },
        )?;
        for i in 0..m {
            let sum: f64 = (0..s).map(|j| self.tableau.b[j] * self.f[j * m + i]).sum();
            y1[i] = y0[i] + h * sum;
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

    fn dense_output(&self, ends: &StepEnds<'_>, theta: f64, out: &mut [f64]) -> bool {
        match &self.dense {
            Some(d) => {
                d.eval(ends, &self.f, theta, out);
                true
            }
            None => false,
        }
    }
}
