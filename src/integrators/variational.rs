//! Variational integrators (Marsden & West, "Discrete mechanics and variational integrators",
//! Acta Numerica 10, 2001, §1.3, §2.1) for `L(q, q̇) = ½ q̇ᵀ M(q) q̇ − U(q)` (docs/model.md §4), in
//! position–momentum form on the state `(q, p)`:
//!
//! ```text
//! p0 = −D1 L_d(q0, q1)   (solved for q1),      p1 = D2 L_d(q0, q1)
//! ```
//!
//! With `v = (q1 − q0)/h`, `F(q, v) = ∂L/∂q (q, v)` ([`Mechanical::lagrangian_force`]) and
//! `∂L/∂q̇ (q, v) = M(q) v` ([`Mechanical::momentum`]), the chain rule (`∂v/∂q0 = −1/h`,
//! `∂v/∂q1 = 1/h`) gives exactly:
//!
//! **Trapezoidal** (`variational`), `L_d = (h/2) [L(q0, v) + L(q1, v)]`:
//!
//! ```text
//! D1 L_d = (h/2) F(q0, v) − ½ [M(q0) + M(q1)] v
//! D2 L_d = (h/2) F(q1, v) + ½ [M(q0) + M(q1)] v
//! step:  ½ [M(q0) + M(q0 + h v)] v − (h/2) F(q0, v) = p0          (solve for v)
//!        q1 = q0 + h v,   p1 = p0 + (h/2) [F(q0, v) + F(q1, v)]
//! ```
//!
//! **Midpoint** (`variational-midpoint`), `L_d = h L(q̄, v)`, `q̄ = (q0 + q1)/2`
//! (`∂q̄/∂q0 = ∂q̄/∂q1 = ½`):
//!
//! ```text
//! D1 L_d = (h/2) F(q̄, v) − M(q̄) v,    D2 L_d = (h/2) F(q̄, v) + M(q̄) v
//! step:  M(q0 + h v/2) v − (h/2) F(q0 + h v/2, v) = p0            (solve for v)
//!        q1 = q0 + h v,   p1 = p0 + h F(q̄, v)
//! ```
//!
//! `p1` is written as `p0 + (D1 + D2) L_d`, which equals `D2 L_d` when the step equation holds;
//! this form updates `p_x, p_y` by exactly zero (`F` has no centre components) and lets the
//! solve's residual enter `h` only multiplied by `O(h)`.
//!
//! Both discrete Lagrangians are invariant under translations and rotations of the ring (affine
//! actions on `q`), so the discrete Noether theorem conserves `p_x, p_y` and `h` exactly; both
//! maps are symplectic and of order 2. The midpoint map is, for any regular Lagrangian, the
//! implicit midpoint rule on `(q, p)` (Marsden & West §2.6.2): `p̄ = (p0 + p1)/2 = M(q̄) v` and
//! `p1 − p0 = h ∂L/∂q(q̄, M(q̄)⁻¹ p̄)`. It is computed here from the Lagrangian side (unknown `v`,
//! `dof` equations) instead of the Hamiltonian one (`2 dof`). For constant `M` the trapezoidal
//! rule is Störmer–Verlet.
//!
//! ## Nonlinear solve
//!
//! Simplified Newton ([`super::newton::Newton`]) on `v` with the mass matrix as the iteration
//! matrix, rebuilt every step (`M(q0)` for the trapezoid, which its residual needs anyway;
//! `M(q0 + h v_guess/2)` for the midpoint). The neglected terms are `O(h |v| |∂M/∂q|)`. The first
//! guess extrapolates `v` from the previous steps (`M(q0)⁻¹ p0` at the start).
//!
//! ## Prescribed motion
//!
//! For a system with a prescribed motion (a gait, [`Mechanical::prescribed_motion`]) the
//! Lagrangian depends on `t` and has terms linear in `q̇`, so the momentum is affine,
//! `∂L/∂q̇ = M v + b(t, q)`: the trapezoid then takes `∂L/∂q̇ (t0, q0, v)` from
//! [`Mechanical::momentum`] instead of `M(q0) v`, and both rules evaluate `L` at the times of
//! their nodes (`t0`, `t1`; `t0 + h/2`). The discrete Lagrangians stay invariant under the
//! translations and rotations, so `p_x, p_y, h` are still conserved to round-off. Components of
//! the state after `(q, p)` (the gait's work) are integrated by the trapezoidal rule.
//!
//! These schemes evaluate `F` and `M v`, not Hamilton's equations, so `System::rhs` (and the
//! `rhs_evals` statistic) is used only by the dense output: cubic Hermite on `y0, y1, f(y0),
//! f(y1)` (see [`super::newton`]).

use super::fixed_step::{require_dt, FixedStepMethod, OneStep};
use super::newton::{Newton, NewtonOptions, Predictor};
use super::MethodConfig;
use crate::dynamics::Mechanical;
use crate::error::Result;
use nalgebra::{DMatrix, DVector};

/// Which discrete Lagrangian.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rule {
    /// `L_d = (h/2)[L(q0, v) + L(q1, v)]`, kind `variational`.
    Trapezoidal,
    /// `L_d = h L((q0 + q1)/2, v)`, kind `variational-midpoint`.
    Midpoint,
}

impl Rule {
    /// Kind name in `methods/*.toml`.
    pub fn kind(self) -> &'static str {
        match self {
            Rule::Trapezoidal => "variational",
            Rule::Midpoint => "variational-midpoint",
        }
    }
}

/// A variational integrator with a fixed step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variational {
    /// The discrete Lagrangian.
    pub rule: Rule,
    /// Step size (scaled time, units 1/ω_n); required, no default.
    pub dt: f64,
    /// Nonlinear solve (defaults: [`NewtonOptions::default`]).
    pub newton: NewtonOptions,
}

impl Variational {
    /// From a method file: `dt` (an input error naming `dt` if missing) and the Newton options.
    pub fn from_config(rule: Rule, cfg: &MethodConfig) -> Result<Variational> {
        Ok(Variational {
            rule,
            dt: require_dt(&cfg.name, cfg.dt)?,
            newton: cfg.newton_options(),
        })
    }
}

impl FixedStepMethod for Variational {
    type Scheme = VariationalScheme;

    fn dt(&self) -> f64 {
        self.dt
    }

    fn scheme(&self, sys: &dyn Mechanical) -> VariationalScheme {
        VariationalScheme::new(sys, self.rule, self.newton)
    }
}

/// One variational step (see the module doc).
#[derive(Debug, Clone)]
pub struct VariationalScheme {
    rule: Rule,
    newton: Newton,
    predictor: Predictor,
    v: Vec<f64>,
    q: Vec<f64>,
    /// `F` at `(q0, v)` (trapezoid) or `(q̄, v)` (midpoint) from the last residual evaluation.
    force: Vec<f64>,
    force1: Vec<f64>,
}

impl VariationalScheme {
    fn new(sys: &dyn Mechanical, rule: Rule, options: NewtonOptions) -> VariationalScheme {
        let d = sys.dof();
        VariationalScheme {
            rule,
            newton: Newton::new(options, d, d),
            predictor: Predictor::new(options.predictor_points),
            v: vec![0.0; d],
            q: vec![0.0; d],
            force: vec![0.0; d],
            force1: vec![0.0; d],
        }
    }
}

/// The components of the state after `(q, p)` (quadratures such as a gait's work `W`, whose
/// rates depend on `(t, q, p)` only, [`Mechanical`]): the trapezoidal rule
/// `w1 = w0 + (h/2) [ẇ(t, y0) + ẇ(t + h, y1)]`, of order 2 like the step and symmetric, so
/// that compositions raise its order with the step's.
fn extra_components(
    sys: &dyn Mechanical,
    t: f64,
    h: f64,
    y0: &[f64],
    y1: &mut [f64],
) -> Result<()> {
    let (m, d2) = (y0.len(), 2 * sys.dof());
    let (mut f0, mut f1) = (vec![0.0; m], vec![0.0; m]);
    y1[d2..].copy_from_slice(&y0[d2..]);
    sys.rhs(t, y0, &mut f0)?;
    sys.rhs(t + h, y1, &mut f1)?;
    for i in d2..m {
        y1[i] = y0[i] + 0.5 * h * (f0[i] + f1[i]);
    }
    Ok(())
}

fn mat_vec(m: &DMatrix<f64>, v: &[f64]) -> DVector<f64> {
    m * DVector::from_column_slice(v)
}

impl VariationalScheme {
    /// One step of the trapezoidal rule: solve `½(M(q0) + M(q1)) v − ½h ∂L/∂q(q0, v) = p0` for
    /// `v` with `q1 = q0 + h v`, then `p1 = p0 + ½h (∂L/∂q(q0, v) + ∂L/∂q(q1, v))`.
    fn trapezoidal(
        &mut self,
        sys: &dyn Mechanical,
        t: f64,
        h: f64,
        y0: &[f64],
        y1: &mut [f64],
    ) -> Result<()> {
        let d = sys.dof();
        let (q0, p0) = y0.split_at(d);
        let (kind, scale) = (self.rule.kind(), sys.tolerance_scale(t, y0));
        let (q, force) = (&mut self.q, &mut self.force);
        let t1 = t + h;
        let affine = sys.prescribed_motion();
        let m0 = sys.mass_matrix(t, q0)?;
        self.newton.set_matrix(m0.clone());
        self.newton.solve(
            t,
            kind,
            scale,
            &mut self.v,
            |v, g| {
                for i in 0..d {
                    q[i] = q0[i] + h * v[i];
                }
                let a = if affine {
                    DVector::from_vec(sys.momentum(t, q0, v)?)
                } else {
                    mat_vec(&m0, v)
                };
                let b = sys.momentum(t1, q, v)?;
                sys.lagrangian_force(t, q0, v, force)?;
                for i in 0..d {
                    g[i] = 0.5 * (a[i] + b[i]) - 0.5 * h * force[i] - p0[i];
                }
                Ok(())
            },
            |v| {
                let q1: Vec<f64> = (0..d).map(|i| q0[i] + h * v[i]).collect();
                Ok((&m0 + sys.mass_matrix(t1, &q1)?) * 0.5)
            },
        )?;
        for ((q1, q0), v) in self.q.iter_mut().zip(q0).zip(&self.v) {
            *q1 = q0 + h * v;
        }
        sys.lagrangian_force(t1, &self.q, &self.v, &mut self.force1)?;
        let (q1, p1) = y1.split_at_mut(d);
        q1.copy_from_slice(&self.q);
        for i in 0..d {
            p1[i] = p0[i] + 0.5 * h * (self.force[i] + self.force1[i]);
        }
        Ok(())
    }

    /// One step of the midpoint rule: solve `M(q̄) v − ½h ∂L/∂q(q̄, v) = p0` for `v` with
    /// `q̄ = q0 + ½h v`, then `q1 = q0 + h v`, `p1 = p0 + h ∂L/∂q(q̄, v)`.
    fn midpoint(
        &mut self,
        sys: &dyn Mechanical,
        t: f64,
        h: f64,
        y0: &[f64],
        y1: &mut [f64],
    ) -> Result<()> {
        let d = sys.dof();
        let (q0, p0) = y0.split_at(d);
        let (kind, scale) = (self.rule.kind(), sys.tolerance_scale(t, y0));
        let (q, force) = (&mut self.q, &mut self.force);
        let tm = t + 0.5 * h;
        let qbar = |v: &[f64], q: &mut [f64]| {
            for i in 0..d {
                q[i] = q0[i] + 0.5 * h * v[i];
            }
        };
        qbar(&self.v, q);
        self.newton.set_matrix(sys.mass_matrix(tm, q)?);
        self.newton.solve(
            t,
            kind,
            scale,
            &mut self.v,
            |v, g| {
                qbar(v, q);
                let a = sys.momentum(tm, q, v)?;
                sys.lagrangian_force(tm, q, v, force)?;
                for i in 0..d {
                    g[i] = a[i] - 0.5 * h * force[i] - p0[i];
                }
                Ok(())
            },
            |v| {
                let mut qm = vec![0.0; d];
                qbar(v, &mut qm);
                sys.mass_matrix(tm, &qm)
            },
        )?;
        let (q1, p1) = y1.split_at_mut(d);
        for i in 0..d {
            q1[i] = q0[i] + h * self.v[i];
            p1[i] = p0[i] + h * self.force[i];
        }
        Ok(())
    }
}

impl OneStep for VariationalScheme {
    fn name(&self) -> &'static str {
        self.rule.kind()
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
        let d = sys.dof();
        let (q0, p0) = y0.split_at(d);
        if !self.predictor.predict(&mut self.v) {
            sys.velocity(t, q0, p0, &mut self.v)?;
        }
        match self.rule {
            Rule::Trapezoidal => self.trapezoidal(sys, t, h, y0, y1)?,
            Rule::Midpoint => self.midpoint(sys, t, h, y0, y1)?,
        }
        if y0.len() > 2 * d {
            extra_components(sys, t, h, y0, y1)?;
        }
        if nominal {
            self.predictor.push(&self.v);
        }
        Ok(())
    }

    fn newton_iterations(&self) -> usize {
        self.newton.iterations()
    }
}
