//! Implicit midpoint rule on the canonical state `y = (q, p)` (Hamilton's equations, docs/model.md §4):
//!
//! ```text
//! y1 = y0 + h f((y0 + y1)/2)
//! ```
//!
//! Symplectic, symmetric, order 2; conserves every quadratic first integral exactly — here the
//! linear momenta `p_x, p_y` and the angular momentum `h = ε⁻¹ Σ p_Θ + x0 p_y − y0 p_x`
//! (docs/model.md §5); the energy error stays bounded, `O(h²)`, without drift (Hairer, Lubich &
//! Wanner, *Geometric Numerical Integration*, 2nd ed. 2006, §VI.3 and §IV.2).
//!
//! ## Step equations
//!
//! The unknown is the half increment `z = ȳ − y0` of the midpoint `ȳ = (y0 + y1)/2`:
//!
//! ```text
//! G(z) = z − (h/2) f(y0 + z) = 0,      y1 = y0 + h f(y0 + z)
//! ```
//!
//! (`y1` from the last evaluation of `f`, so `p_x, p_y` are updated by exactly `h · 0` and the
//! residual of the solve enters `h` only multiplied by `h`). Simplified Newton
//! ([`super::newton::Newton`]) with iteration matrix `I − (h/2) J̃`, `J̃` a forward-difference
//! Jacobian of `f` that is reused over many steps and rebuilt only when the contraction slows
//! down; the first guess extrapolates `z` from the previous steps (`(h/2) f(y0)` at the start).
//!
//! Dense output: cubic Hermite on `y0, y1, f(y0), f(y1)` (see [`super::newton`]).

use super::fixed_step::{require_dt, state_scale, FixedStepMethod, OneStep};
use super::newton::{rhs_jacobian, Newton, NewtonOptions, Predictor};
use super::MethodConfig;
use crate::error::Result;
use crate::model::System;
use nalgebra::DMatrix;

/// Kind name in `methods/*.toml`.
pub const KIND: &str = "implicit-midpoint";

/// The implicit midpoint rule with a fixed step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImplicitMidpoint {
    /// Step size (scaled time, units 1/ω_n); required, no default.
    pub dt: f64,
    /// Nonlinear solve (defaults: [`NewtonOptions::default`]).
    pub newton: NewtonOptions,
}

impl ImplicitMidpoint {
    /// From a method file: `dt` (an input error naming `dt` if missing) and the Newton options.
    pub fn from_config(cfg: &MethodConfig) -> Result<ImplicitMidpoint> {
        Ok(ImplicitMidpoint {
            dt: require_dt(&cfg.name, cfg.dt)?,
            newton: cfg.newton_options(),
        })
    }
}

impl FixedStepMethod for ImplicitMidpoint {
    type Scheme = MidpointScheme;

    fn dt(&self) -> f64 {
        self.dt
    }

    fn scheme(&self, sys: &System) -> MidpointScheme {
        MidpointScheme::new(sys, self.newton)
    }
}

/// One implicit midpoint step (see the module doc).
#[derive(Debug, Clone)]
pub struct MidpointScheme {
    newton: Newton,
    predictor: Predictor,
    /// Reused Jacobian of `f` and the step it was combined with.
    jac: Option<DMatrix<f64>>,
    h_matrix: f64,
    /// Step of the steps recorded by the predictor.
    h_nom: f64,
    z: Vec<f64>,
    w: Vec<f64>,
    f: Vec<f64>,
}

impl MidpointScheme {
    fn new(sys: &System, options: NewtonOptions) -> MidpointScheme {
        let m = sys.state_len();
        MidpointScheme {
            newton: Newton::new(options, sys.dof(), m),
            predictor: Predictor::new(options.predictor_points),
            jac: None,
            h_matrix: f64::NAN,
            h_nom: f64::NAN,
            z: vec![0.0; m],
            w: vec![0.0; m],
            f: vec![0.0; m],
        }
    }
}

/// `I − c J`.
pub(crate) fn shifted_identity(jac: &DMatrix<f64>, c: f64) -> DMatrix<f64> {
    let mut m = jac * (-c);
    for i in 0..m.nrows() {
        m[(i, i)] += 1.0;
    }
    m
}

impl OneStep for MidpointScheme {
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
        let half = 0.5 * h;
        if self.predictor.predict(&mut self.z) {
            if !nominal {
                // z ≈ (h/2) f: rescale the nominal-step prediction to the shortened step.
                let r = h / self.h_nom;
                self.z.iter_mut().for_each(|v| *v *= r);
            }
        } else {
            sys.rhs(y0, &mut self.f)?;
            for (z, f) in self.z.iter_mut().zip(&self.f) {
                *z = half * f;
            }
        }
        if h != self.h_matrix {
            if let Some(j) = &self.jac {
                self.newton.set_matrix(shifted_identity(j, half));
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
                for i in 0..z.len() {
                    w[i] = y0[i] + z[i];
                }
                sys.rhs(w, f)?;
                for i in 0..z.len() {
                    g[i] = z[i] - half * f[i];
                }
                Ok(())
            },
            |z| {
                let yz: Vec<f64> = y0.iter().zip(z).map(|(a, b)| a + b).collect();
                let mut fz = vec![0.0; yz.len()];
                sys.rhs(&yz, &mut fz)?;
                let j = rhs_jacobian(sys, &yz, &fz)?;
                let m = shifted_identity(&j, half);
                *jac = Some(j);
                Ok(m)
            },
        )?;
        for i in 0..y1.len() {
            y1[i] = y0[i] + h * self.f[i];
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
