//! Reversible variable steps for the symmetric Runge–Kutta kinds by a Sundman time
//! transformation (HLW, *Geometric Numerical Integration*, §VIII.2; Hairer, Appl. Numer. Math.
//! 25, 1997): `integrator = "adaptive"`, `base = "<kind>"`, `tol = …`.
//!
//! ## The transformation
//!
//! With a fictive time `τ`, `dt/dτ = g(y)`, Hamilton's equations `ẏ = f(y)` become
//!
//! ```text
//! y' = g(y) f(y),     t' = g(y),     g(y) = (1 + |ṗ(y) + ∇U(q)|² / (2H(y))²)^(−1/2)
//! ```
//!
//! and the base method takes **equal** steps `Δτ = tol^(1/p)` (`p` the base's order) of this
//! system; the physical steps are `Δt = ∫ g dτ`, small where the force of the fluid,
//! `ṗ + ∇U = ½ q̇ᵀ(∂M/∂q)q̇`, is large against the force scale of the motion, `2H/a` (`a = 1`, the
//! cylinder radius) — at close approaches of the cylinders — and about `Δτ` elsewhere. The
//! spring forces are left out on purpose: on a harmonic oscillation the local error of a
//! fixed step is the same in every phase, so a density that shrinks the steps at the turning
//! points (large spring force) and stretches them at the equilibrium crossings loses (measured
//! on fig. 5: 130× the error of a fixed step at the same number of steps, docs/methods.md).
//! Dividing by `H` makes `g` independent of the energy level (the fluid force is quadratic in
//! the velocities).
//! The time `t` rides along as one extra state component integrated by the base (its increment
//! over the step, from 0, so it does not enter the Newton tolerance's scale `‖y0‖∞`).
//!
//! **Why it stays geometric.** The step density is a function of the state that is
//!
//! - even in `p` (`ṗ` and `H` are quadratic in `p`): with the momentum flip `ρ(q, p) = (q, −p)`,
//!   `g(ρy) = g(y)`, so the transformed field is `ρ`-reversible like `f`, and a symmetric base
//!   (Gauss, Lobatto IIIA–IIIB) gives a reversible map: `ρ Φ_Δτ ρ = Φ_Δτ⁻¹` (HLW Theorem V.1.5).
//!   On the reversible near-integrable dynamics of the ring the energy error then stays bounded
//!   without drift (HLW §XI), with no step-size controller to break the symmetry;
//! - invariant under the symmetry (translations and rotations act on `(ṗ_x, ṗ_y)` as rotations
//!   and leave `ṗ_Θ` unchanged), so the transformed system keeps it; and every first integral
//!   `J` of `f` is one of `g f` (`∇J·gf = g ∇J·f = 0`): Gauss and Lobatto IIIA–IIIB keep the
//!   quadratic and linear ones, `h`, `p_x`, `p_y`, to round-off, with any `g`.
//!
//! What it gives up: the transformed system is not Hamiltonian (a Poincaré transformation
//! `K = g(q)(H − H0)` would be, but needs `∇g`, which the `Mechanical` trait does not give for a
//! density that sees the forces), so the map is reversible but not symplectic.
//!
//! ## The last step
//!
//! A step that would pass `t_end` is redone with the `Δτ` that lands on it (secant iteration on
//! `Δτ`, to `4ε t_end`), as a non-nominal step of the base. Dense output: the cubic Hermite
//! interpolant in physical time of `(y0, f(y0), y1, f(y1))`. The step sizes `Δt` are reported as
//! `stats.dt_min`, `stats.dt_max` (the last, landing step excluded).

use super::fixed_step::{DynFixedStep, OneStep};
use super::{drive, Integrator, RunConfig, RunOutput, Stepper};
use crate::dynamics::{Invariants, Mechanical, Observation, VectorField};
use crate::error::{Error, Result};
use nalgebra::DMatrix;
use std::cell::RefCell;
use std::sync::Arc;

/// Kind name in `methods/*.toml`.
pub const KIND: &str = "adaptive";

/// The smallest `tol` the harness's sweeps ask for ([`crate::integrators::Method::with_control`]
/// refuses smaller ones; a method file may still set any): `tol^(1/4) = 5.6e-3` for a Gauss4
/// base, 4.4·10⁵ steps on the report's longest run (fig. 4a, t = 2500), about 10 s; each decade
/// below costs `10^(1/4) = 1.8` times more.
pub const SWEEP_TOL_MIN: f64 = 1e-9;

/// A symmetric base on the Sundman-transformed system with fixed `Δτ` (module doc).
#[derive(Clone)]
pub struct Adaptive {
    /// The base (its own `dt` is ignored: it is called with `Δτ`).
    pub base: Arc<dyn DynFixedStep>,
    /// The base's order `p`.
    pub order: u32,
    /// The tolerance: `Δτ = tol^(1/p)`.
    pub tol: f64,
}

impl Adaptive {
    /// The fictive step `Δτ = tol^(1/p)`.
    pub fn dtau(&self) -> f64 {
        self.tol.powf(1.0 / self.order as f64)
    }

    /// A stepper at `y0`, `t = 0`, that ends exactly at `t_end`.
    pub fn stepper(&self, sys: &dyn Mechanical, y0: &[f64], t_end: f64) -> AdaptiveStepper {
        let m = sys.state_len();
        let scheme = self.base.boxed_scheme(&Sundman { sys, t0: 0.0 });
        let mut y = y0.to_vec();
        y.push(0.0);
        AdaptiveStepper {
            scheme,
            dtau: self.dtau(),
            t_end,
            t: 0.0,
            t_prev: 0.0,
            y_prev: y.clone(),
            y_next: vec![0.0; m + 1],
            y,
            slopes: RefCell::new(None),
            steps: 0,
        }
    }
}

impl Integrator for Adaptive {
    fn integrate(&self, sys: &dyn Mechanical, y0: &[f64], cfg: &RunConfig) -> Result<RunOutput> {
        let mut s = self.stepper(sys, y0, cfg.t_end);
        drive(sys, &mut s, cfg)
    }
}

/// Step of the central differences of `U` in the step density (fixed, so that the density is a
/// smooth function of `q`; its rounding, `ε U / δ`, stays near 1e-14 relative).
const POTENTIAL_STEP: f64 = 1e-2;

/// The step density `g = (1 + |ṗ + ∇U|²/(2H)²)^(−1/2)` of the state `y` and its rates
/// `f = (q̇, ṗ)`, `H = ½ q̇·p + U(t, q)`: `ṗ + ∇U = ½ q̇ᵀ(∂M/∂q)q̇` is the force of the fluid (and of
/// the configuration-dependent mass), `∇U` by central differences (module doc; `g = 1` where it
/// vanishes).
pub fn density(sys: &dyn Mechanical, t: f64, y: &[f64], f: &[f64]) -> f64 {
    let dof = sys.dof();
    let mut q = y[..dof].to_vec();
    let mut fluid2 = 0.0;
    for i in 0..dof {
        let qi = q[i];
        q[i] = qi + POTENTIAL_STEP;
        let up = sys.potential(t, &q);
        q[i] = qi - POTENTIAL_STEP;
        let um = sys.potential(t, &q);
        q[i] = qi;
        let force = f[dof + i] + (up - um) / (2.0 * POTENTIAL_STEP);
        fluid2 += force * force;
    }
    if fluid2 == 0.0 {
        return 1.0;
    }
    let kinetic: f64 = 0.5 * (0..dof).map(|i| f[i] * y[dof + i]).sum::<f64>();
    let scale = 2.0 * (kinetic + sys.potential(t, &q));
    1.0 / (1.0 + fluid2 / (scale * scale).max(f64::MIN_POSITIVE)).sqrt()
}

/// The Sundman-transformed system `(y, s)' = g(y) (f(t0 + s, y), 1)` of one step that starts at
/// physical time `t0`. Only the vector field is transformed (the Runge–Kutta bases use nothing
/// else); the other methods answer for the original system's `(q, p)`.
struct Sundman<'a> {
    sys: &'a dyn Mechanical,
    t0: f64,
}

impl VectorField for Sundman<'_> {
    fn state_len(&self) -> usize {
        self.sys.state_len() + 1
    }

    fn rhs(&self, _tau: f64, y: &[f64], dy: &mut [f64]) -> Result<()> {
        let m = self.sys.state_len();
        let t = self.t0 + y[m];
        self.sys.rhs(t, &y[..m], &mut dy[..m])?;
        let g = density(self.sys, t, y, dy);
        dy[..m].iter_mut().for_each(|v| *v *= g);
        dy[m] = g;
        Ok(())
    }

    fn evaluations(&self) -> usize {
        self.sys.evaluations()
    }
}

impl Mechanical for Sundman<'_> {
    fn dof(&self) -> usize {
        self.sys.dof()
    }
    fn velocity(&self, t: f64, q: &[f64], p: &[f64], qdot: &mut [f64]) -> Result<()> {
        self.sys.velocity(t, q, p, qdot)
    }
    fn momentum(&self, t: f64, q: &[f64], qdot: &[f64]) -> Result<Vec<f64>> {
        self.sys.momentum(t, q, qdot)
    }
    fn lagrangian_force(&self, t: f64, q: &[f64], qdot: &[f64], f: &mut [f64]) -> Result<()> {
        self.sys.lagrangian_force(t, q, qdot, f)
    }
    fn mass_matrix(&self, t: f64, q: &[f64]) -> Result<DMatrix<f64>> {
        self.sys.mass_matrix(t, q)
    }
    fn potential(&self, t: f64, q: &[f64]) -> f64 {
        self.sys.potential(t, q)
    }
    fn check_configuration(&self, t: f64, q: &[f64]) -> Result<()> {
        self.sys.check_configuration(t, q)
    }
    fn invariants(&self, t: f64, y: &[f64], qdot: Option<&[f64]>) -> Result<Invariants> {
        self.sys.invariants(t, &y[..self.sys.state_len()], qdot)
    }
    fn observe(&self, t: f64, y: &[f64]) -> Result<Observation> {
        self.sys.observe(t, &y[..self.sys.state_len()])
    }
}

/// `(step, f(y0), f(y1))` of one step.
type Slopes = (usize, Vec<f64>, Vec<f64>);

/// The driver's view of [`Adaptive`]: state `(q, p, s)`, `s` the physical time since the step's
/// start (0 between steps).
pub struct AdaptiveStepper {
    scheme: Box<dyn OneStep>,
    dtau: f64,
    t_end: f64,
    t: f64,
    t_prev: f64,
    y: Vec<f64>,
    y_prev: Vec<f64>,
    y_next: Vec<f64>,
    /// `f(y0)`, `f(y1)` of step `.0` for the dense output (computed once per step that holds a
    /// sample).
    slopes: RefCell<Option<Slopes>>,
    steps: usize,
}

impl AdaptiveStepper {
    /// One base step of `dtau` from the current state into `y_next`; its physical length.
    fn trial(&mut self, sys: &dyn Mechanical, dtau: f64, nominal: bool) -> Result<f64> {
        let w = Sundman { sys, t0: self.t };
        self.scheme
            .advance(&w, 0.0, dtau, nominal, &self.y, &mut self.y_next)?;
        Ok(*self.y_next.last().expect("time component"))
    }

    /// The `Δτ` whose step lands on `t_end` (secant on `Δτ ↦ Δt`), starting from a step of
    /// `dtau` that covered `dt`.
    fn land(&mut self, sys: &dyn Mechanical, (dtau, dt): (f64, f64)) -> Result<()> {
        let target = self.t_end - self.t;
        let tol = 4.0 * f64::EPSILON * self.t_end.abs().max(1.0);
        let (mut a, mut fa) = (0.0, -target);
        let (mut b, mut fb) = (dtau, dt - target);
        for _ in 0..20 {
            if fb.abs() <= tol {
                return Ok(());
            }
            let c = b - fb * (b - a) / (fb - fa);
            (a, fa) = (b, fb);
            b = c;
            fb = self.trial(sys, b, false)? - target;
        }
        Err(Error::Integrator {
            t: self.t,
            method: KIND.into(),
            reason: format!(
                "the last step does not land on t_end = {}: off by {fb:e}",
                self.t_end
            ),
        })
    }

    /// The fictive step.
    pub fn dtau(&self) -> f64 {
        self.dtau
    }
}

impl Stepper for AdaptiveStepper {
    fn step(&mut self, sys: &dyn Mechanical) -> Result<()> {
        if self.t >= self.t_end {
            return Err(Error::Integrator {
                t: self.t,
                method: KIND.into(),
                reason: format!("asked to step past t_end = {}", self.t_end),
            });
        }
        let dt = self.trial(sys, self.dtau, true)?;
        let last = self.t + dt >= self.t_end - 1e-9 * dt;
        if last {
            self.land(sys, (self.dtau, dt))?;
        }
        let m = self.y.len() - 1;
        self.y_next[m] = 0.0;
        std::mem::swap(&mut self.y_prev, &mut self.y);
        std::mem::swap(&mut self.y, &mut self.y_next);
        self.t_prev = self.t;
        self.t = if last { self.t_end } else { self.t + dt };
        self.steps += 1;
        Ok(())
    }

    fn time(&self) -> f64 {
        self.t
    }

    fn state(&self) -> &[f64] {
        &self.y[..self.y.len() - 1]
    }

    fn interpolate(&self, sys: &dyn Mechanical, t: f64, out: &mut [f64]) -> Result<()> {
        let h = self.t - self.t_prev;
        let m = out.len();
        if h <= 0.0 {
            out.copy_from_slice(&self.y[..m]);
            return Ok(());
        }
        let mut cache = self.slopes.borrow_mut();
        if cache.as_ref().is_none_or(|c| c.0 != self.steps) {
            let (mut f0, mut f1) = (vec![0.0; m], vec![0.0; m]);
            sys.rhs(self.t_prev, &self.y_prev[..m], &mut f0)?;
            sys.rhs(self.t, &self.y[..m], &mut f1)?;
            *cache = Some((self.steps, f0, f1));
        }
        let (_, f0, f1) = cache.as_ref().expect("filled above");
        let s = ((t - self.t_prev) / h).clamp(0.0, 1.0);
        let (s2, s3) = (s * s, s * s * s);
        let (h00, h01) = (2.0 * s3 - 3.0 * s2 + 1.0, -2.0 * s3 + 3.0 * s2);
        let (h10, h11) = ((s3 - 2.0 * s2 + s) * h, (s3 - s2) * h);
        for (i, o) in out.iter_mut().enumerate() {
            *o = h00 * self.y_prev[i] + h10 * f0[i] + h01 * self.y[i] + h11 * f1[i];
        }
        Ok(())
    }

    fn newton_iterations(&self) -> usize {
        self.scheme.newton_iterations()
    }

    fn variable_steps(&self) -> bool {
        true
    }
}
