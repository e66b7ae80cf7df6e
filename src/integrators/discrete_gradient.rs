//! Gonzalez's midpoint discrete gradient method (Gonzalez, "Time integration and discrete
//! Hamiltonian systems", J. Nonlinear Sci. 6, 1996; McLachlan, Quispel & Robidoux, Phil. Trans.
//! R. Soc. A 357, 1999) on the canonical state `y = (q, p)`, `ẏ = S ∇H(y)`,
//! `S = [[0, I], [−I, 0]]`, `H = ½ pᵀM(q)⁻¹p + U(q)` (docs/model.md §4):
//!
//! ```text
//! y1 = y0 + h S ∇̄H(y0, y1),
//! ∇̄H(y0, y1) = ∇H(ȳ) + [H(y1) − H(y0) − ∇H(ȳ)·Δy] / |Δy|² · Δy,   ȳ = (y0 + y1)/2, Δy = y1 − y0
//! ```
//!
//! `∇̄H · Δy = H(y1) − H(y0)` and `S` is skew, so `H(y1) − H(y0) = h ∇̄Hᵀ S ∇̄H = 0`: the energy is
//! conserved up to the residual of the nonlinear solve. The map is symmetric and of order 2, but
//! not symplectic (Ge & Marsden 1988: a fixed-step method cannot be both for a generic `H`).
//! With `S∇H(ȳ) = f(ȳ)` and `SΔy = (Δp, −Δq)`:
//!
//! ```text
//! Δy = h [f(ȳ) + κ (Δp, −Δq)],   κ = [H(y1) − H(y0) − ∇H(ȳ)·Δy] / |Δy|²,   ∇H = (−ṗ, q̇)
//! ```
//!
//! The correction `κ (Δp, −Δq)` has a component along the centre coordinates: `Δp_x = −h κ Δx`.
//! `κ = O(|Δy|) = O(h)` (the midpoint rule's `O(|Δy|³)` error on `H(y1) − H(y0)`), a change
//! `O(h³)` per step, so `p_x, p_y` (free ring) and `h` are **not** conserved: their errors are
//! `O(h²)`, where the symplectic methods keep them to round-off. That is the trade-off the
//! report shows.
//!
//! A system with a prescribed motion (a gait) is refused: its energy is not conserved.
//!
//! ## Nonlinear solve
//!
//! Unknown `Δy`; simplified Newton ([`super::newton::Newton`]) with the midpoint rule's iteration
//! matrix `I − (h/2) J̃` (the `κ` term is neglected in the matrix, not in the residual); the first
//! guess extrapolates `Δy` from the previous steps (`h f(y0)` at the start). Each residual costs
//! one evaluation of `f` and one of `H` (a mass-matrix solve). Dense output: the shared cubic
//! Hermite interpolant ([`super::fixed_step`]).

use super::energy_momentum::Orbit;
use super::fixed_step::{require_dt, FixedStepMethod, OneStep};
use super::newton::{rhs_jacobian, Newton, NewtonOptions, Predictor};
use super::MethodConfig;
use crate::dynamics::{sup_norm, Mechanical, MomentumMap};
use crate::error::{Error, Result};
use nalgebra::DMatrix;

/// Kind name in `methods/*.toml`.
pub const KIND: &str = "discrete-gradient";

/// The midpoint discrete gradient method with a fixed step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiscreteGradient {
    /// Step size (scaled time, units 1/ω_n); required, no default.
    pub dt: f64,
    /// Nonlinear solve (defaults: [`NewtonOptions::default`]).
    pub newton: NewtonOptions,
}

impl DiscreteGradient {
    /// From a method file: `dt` (an input error naming `dt` if missing) and the Newton options.
    pub fn from_config(cfg: &MethodConfig) -> Result<DiscreteGradient> {
        Ok(DiscreteGradient {
            dt: require_dt(&cfg.name, cfg.dt)?,
            newton: cfg.newton_options(),
        })
    }
}

impl FixedStepMethod for DiscreteGradient {
    type Scheme = DgScheme;

    fn dt(&self) -> f64 {
        self.dt
    }

    fn scheme(&self, sys: &dyn Mechanical) -> DgScheme {
        DgScheme::new(sys, self.newton, KIND, Vec::new())
    }
}

/// One discrete-gradient step (see the module doc); with momentum maps, the energy–momentum
/// step of [`super::energy_momentum`].
#[derive(Debug, Clone)]
pub struct DgScheme {
    kind: &'static str,
    newton: Newton,
    predictor: Predictor,
    jac: Option<DMatrix<f64>>,
    h_matrix: f64,
    h_nom: f64,
    /// `Δy`.
    d: Vec<f64>,
    w: Vec<f64>,
    f: Vec<f64>,
    /// The momentum maps whose symmetry directions the correction avoids (none: Gonzalez's
    /// midpoint discrete gradient).
    orbit: Orbit,
}

impl DgScheme {
    /// A step of kind `kind` for `sys`, keeping the momentum maps `maps` (none: energy only).
    pub fn new(
        sys: &dyn Mechanical,
        options: NewtonOptions,
        kind: &'static str,
        maps: Vec<MomentumMap>,
    ) -> DgScheme {
        let m = sys.state_len();
        DgScheme {
            kind,
            newton: Newton::new(options, sys.dof(), m),
            predictor: Predictor::new(options.predictor_points),
            jac: None,
            h_matrix: f64::NAN,
            h_nom: f64::NAN,
            d: vec![0.0; m],
            w: vec![0.0; m],
            f: vec![0.0; m],
            orbit: Orbit::new(maps, m),
        }
    }
}

/// `H(t, q, p) = ½ q̇·p + U(t, q)`, `q̇ = M(t, q)⁻¹p`; `qdot` is scratch of length `dof`.
pub fn hamiltonian(sys: &dyn Mechanical, t: f64, y: &[f64], qdot: &mut [f64]) -> Result<f64> {
    let (q, p) = y.split_at(sys.dof());
    sys.velocity(t, q, p, qdot)?;
    let kinetic: f64 = qdot.iter().zip(p).map(|(a, b)| a * b).sum();
    Ok(0.5 * kinetic + sys.potential(t, q))
}

/// `G(Δ) = Δ − h [f(ȳ) + κ SΔ]` (module doc), or with momentum maps
/// `G(Δ) = Δ − h [f(ȳ) + κ' S PΔ]` ([`super::energy_momentum`], [`em_residual`]); `w`, `f`
/// scratch of the state's length.
#[allow(clippy::too_many_arguments)]
fn residual(
    sys: &dyn Mechanical,
    (t, h): (f64, f64),
    y0: &[f64],
    h0: f64,
    d: &[f64],
    (w, f, orbit): (&mut [f64], &mut [f64], &mut Orbit),
    g: &mut [f64],
) -> Result<()> {
    if !orbit.is_empty() {
        return em_residual(sys, (t, h), y0, h0, d, (w, f, orbit), g);
    }
    let (m, dof) = (y0.len(), sys.dof());
    for i in 0..m {
        w[i] = y0[i] + d[i];
    }
    let h1 = hamiltonian(sys, t + h, w, &mut g[..dof])?;
    for i in 0..m {
        w[i] = y0[i] + 0.5 * d[i];
    }
    sys.rhs(t + 0.5 * h, w, f)?;
    // ∇H(ȳ)·Δy with ∇H = (−ṗ, q̇).
    let grad_dot: f64 = (0..dof)
        .map(|i| -f[dof + i] * d[i] + f[i] * d[dof + i])
        .sum();
    let norm2: f64 = d.iter().map(|x| x * x).sum();
    let kappa = if norm2 > 0.0 {
        (h1 - h0 - grad_dot) / norm2
    } else {
        0.0
    };
    for i in 0..dof {
        g[i] = d[i] - h * (f[i] + kappa * d[dof + i]);
        g[dof + i] = d[dof + i] - h * (f[dof + i] - kappa * d[i]);
    }
    Ok(())
}

/// The energy–momentum residual `G(Δ) = Δ − h [f(ȳ) + κ' S PΔ]`,
/// `κ' = [ΔH − ∇H(ȳ)·PΔ] / |PΔ|²` ([`super::energy_momentum`]). Two choices keep the rounding of
/// the numerator of the size of `|PΔ|` when the step runs almost along the symmetry orbit (the
/// locked ring): `∇H(ȳ)·PΔ` in place of the equal `∇H(ȳ)·Δ` (`∇H(ȳ) ⊥ X_J(ȳ)`), whose
/// orbit part is rounding only, and the system's own [`Mechanical::energy_difference`] where
/// it has one (else `H(y0 + Δ) − H(y0)`). `κ'` is bounded by `K = ‖ȳ‖/(|h| ‖Δ‖∞)`
/// ([`Orbit::coefficient`], module doc of [`super::energy_momentum`], "Conditioning").
#[allow(clippy::too_many_arguments)]
fn em_residual(
    sys: &dyn Mechanical,
    (t, h): (f64, f64),
    y0: &[f64],
    h0: f64,
    d: &[f64],
    (w, f, orbit): (&mut [f64], &mut [f64], &mut Orbit),
    g: &mut [f64],
) -> Result<()> {
    let (m, dof) = (y0.len(), sys.dof());
    let dh = match sys.energy_difference(t, h, y0, d) {
        Some(r) => r?,
        None => {
            for i in 0..m {
                w[i] = y0[i] + d[i];
            }
            hamiltonian(sys, t + h, w, &mut g[..dof])? - h0
        }
    };
    for i in 0..m {
        w[i] = y0[i] + 0.5 * d[i];
    }
    sys.rhs(t + 0.5 * h, w, f)?;
    orbit.complement(dof, w, d);
    let u = orbit.projected();
    // ∇H(ȳ)·PΔy with ∇H = (−ṗ, q̇).
    let grad_dot: f64 = (0..dof)
        .map(|i| -f[dof + i] * u[i] + f[i] * u[dof + i])
        .sum();
    let bound = sys.tolerance_scale(t + 0.5 * h, w) / (h.abs() * sup_norm(d));
    let kappa = orbit.coefficient(dh - grad_dot, bound);
    for i in 0..dof {
        g[i] = d[i] - h * (f[i] + kappa * u[dof + i]);
        g[dof + i] = d[dof + i] - h * (f[dof + i] - kappa * u[i]);
    }
    Ok(())
}

impl OneStep for DgScheme {
    fn name(&self) -> &'static str {
        self.kind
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
        refuse_prescribed(sys, t, self.kind)?;
        let m = y0.len();
        if self.predictor.predict(&mut self.d) {
            if !nominal {
                let r = h / self.h_nom;
                self.d.iter_mut().for_each(|v| *v *= r);
            }
        } else {
            sys.rhs(t, y0, &mut self.f)?;
            for (d, f) in self.d.iter_mut().zip(&self.f) {
                *d = h * f;
            }
        }
        if h != self.h_matrix {
            match &self.jac {
                Some(j) => self.newton.set_matrix(shifted_identity(j, 0.5 * h)),
                None => self.newton.invalidate(),
            }
            self.h_matrix = h;
        }
        let h0 = hamiltonian(sys, t, y0, &mut self.w[..sys.dof()])?;
        let (w, f, jac) = (&mut self.w, &mut self.f, &mut self.jac);
        let orbit = &mut self.orbit;
        self.newton.solve(
            t,
            self.kind,
            sys.tolerance_scale(t, y0),
            &mut self.d,
            |d, g| residual(sys, (t, h), y0, h0, d, (w, f, orbit), g),
            |d| {
                let ym: Vec<f64> = (0..m).map(|i| y0[i] + 0.5 * d[i]).collect();
                let mut fm = vec![0.0; m];
                sys.rhs(t + 0.5 * h, &ym, &mut fm)?;
                let j = rhs_jacobian(sys, t + 0.5 * h, &ym, &fm)?;
                let it = shifted_identity(&j, 0.5 * h);
                *jac = Some(j);
                Ok(it)
            },
        )?;
        for i in 0..m {
            y1[i] = y0[i] + self.d[i];
        }
        if nominal {
            self.predictor.push(&self.d);
            self.h_nom = h;
        }
        Ok(())
    }

    fn newton_iterations(&self) -> usize {
        self.newton.iterations()
    }
}

/// The method (and the energy–momentum method built on it, `kind`) conserves `H = ½ q̇·p + U`,
/// which a system with a prescribed motion (a gait, [`Mechanical::prescribed_motion`]) neither
/// has (its momentum is affine in `q̇`) nor conserves (the actuator does work): such a system
/// is refused rather than given wrong numbers.
fn refuse_prescribed(sys: &dyn Mechanical, t: f64, kind: &str) -> Result<()> {
    if !sys.prescribed_motion() {
        return Ok(());
    }
    Err(Error::Integrator {
        t,
        method: kind.into(),
        reason: "this method conserves the energy H, which a system with a \
                 prescribed motion (a gait) does not: use a variational, implicit Runge-Kutta \
                 or explicit method"
            .into(),
    })
}

/// `I − c J`.
fn shifted_identity(jac: &DMatrix<f64>, c: f64) -> DMatrix<f64> {
    let mut m = jac * (-c);
    for i in 0..m.nrows() {
        m[(i, i)] += 1.0;
    }
    m
}
