//! What a time integrator needs of a system: the bottom layer of the crate, below the ring model
//! and the integrators, so that any system (the ring of `model`, a ring with a prescribed gait,
//! several rings in one fluid, the tangent dynamics of the stability analysis, a user's own) runs
//! through every method and the one driver.
//!
//! Two traits, because the methods need two things:
//!
//! - [`VectorField`]: `ẏ = f(t, y)`, all the explicit Runge–Kutta methods use;
//! - [`Mechanical`]: a mechanical system with configuration-dependent mass, `y = (q, p)` with
//!   `H(t, q, p) = ½ pᵀ M(t, q)⁻¹ p + U(t, q)` and Hamilton's equations
//!   `q̇ = M⁻¹p`, `ṗ = ∂L/∂q (t, q, q̇)` (docs/model.md §4): the pieces the implicit, variational
//!   and discrete-gradient methods use (velocity from momentum and back, the Lagrangian force,
//!   the mass matrix, the potential), the admissibility check of a state and the invariants the
//!   driver monitors.
//!
//! Time is scaled (units 1/ω_n), lengths in cylinder radii `a`, masses in ρπa² (docs/model.md §2).

use crate::error::Result;
use nalgebra::DMatrix;

/// Default work budget of a run, in accepted steps: 10⁷, about a minute for the cheapest models
/// at a few µs a step (the driver's `RunConfig::max_steps`, the added-mass models' default).
pub const DEFAULT_MAX_STEPS: usize = 10_000_000;

/// A vector field `ẏ = f(t, y)` on states of a fixed length.
pub trait VectorField {
    /// Length of the state `y`.
    fn state_len(&self) -> usize;

    /// `dy = f(t, y)`. Counts one evaluation ([`VectorField::evaluations`]).
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<()>;

    /// Field evaluations so far (right-hand sides, and for a [`Mechanical`] system also its
    /// Lagrangian forces, each about one right-hand side of work). Default 0: not counted.
    fn evaluations(&self) -> usize {
        0
    }
}

/// Energy `E`, angular momentum `h` about the origin and linear momentum `(p_x, p_y)` of a
/// state (docs/model.md §5); `p_x`, `p_y` are `None` where the system has no translation
/// symmetry (a fixed ring).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Invariants {
    #[serde(rename = "E")]
    /// Energy `E`.
    pub energy: f64,
    /// Angular momentum `h`.
    pub h: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    /// Linear momentum `p_x` (free ring).
    pub px: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    /// Linear momentum `p_y` (free ring).
    pub py: Option<f64>,
}

/// Everything recorded about one state of bodies in a fluid, in the system's full coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// Full generalised coordinates (a ring: `(x0, y0, Θ…)` or `(Θ…)`).
    pub q: Vec<f64>,
    /// Their rates.
    pub qdot: Vec<f64>,
    /// Full canonical momenta `M(Q) Q̇`.
    pub p: Vec<f64>,
    /// Fluid + bodies.
    pub total: Invariants,
    /// Bodies only (`M_cyl`): `E_body = ½ẊᵀM_cylẊ + U`, `P_body = Σa_i²ṙ_i`, `h_body = Σa_i² r_i×ṙ_i`.
    pub body: Invariants,
    /// Centre of mass of the cylinders, `Σ a_i² r_i / Σ a_i²`.
    pub centre_of_mass: [f64; 2],
    /// Ring centre `r0` (several rings: the mean of their centres).
    pub ring_centre: [f64; 2],
    /// Several rings in one fluid: each ring's part, in the order of the rings (empty for a
    /// single ring, whose parts are the fields above).
    pub rings: Vec<RingObservation>,
}

/// One ring of several in one fluid (docs/model.md §8): its coordinates in the single-ring
/// layout (free: `x_O, y_O` absolute, then `Θ`; fixed: `Θ`), its share of the energy and its
/// body parts.
#[derive(Debug, Clone, PartialEq)]
pub struct RingObservation {
    /// The ring's generalised coordinates.
    pub q: Vec<f64>,
    /// Their rates.
    pub qdot: Vec<f64>,
    /// Their conjugate momenta (rows of `M q̇` of the whole system).
    pub p: Vec<f64>,
    /// The ring's share of the total energy, `E_r = ½ q̇_r·p_r + U_r` (the shares sum to `E`;
    /// the fluid's kinetic energy is split by the rows of `M`).
    pub energy: f64,
    /// Bodies of this ring only: `E_body = ½ Σ a_i²|ṙ_i|² + U_r`, `h_body = Σ a_i² r_i × ṙ_i`
    /// about the origin, `P_body = Σ a_i² ṙ_i` (`p_x`, `p_y` always given).
    pub body: Invariants,
    /// Centre of mass of the ring's cylinders.
    pub centre_of_mass: [f64; 2],
    /// The ring's centre.
    pub ring_centre: [f64; 2],
}

impl Observation {
    /// Fluid parts of the invariants: total minus bodies (docs/model.md §5).
    pub fn fluid(&self) -> Invariants {
        let d = |a: Option<f64>, b: Option<f64>| Some(a? - b?);
        Invariants {
            energy: self.total.energy - self.body.energy,
            h: self.total.h - self.body.h,
            px: d(self.total.px, self.body.px),
            py: d(self.total.py, self.body.py),
        }
    }
}

/// A mechanical system with configuration-dependent mass in canonical coordinates
/// `y = (q, p)`, `q` and `p` of length [`Mechanical::dof`] (the state may carry further
/// components after them, which [`VectorField::rhs`] integrates too: quadratures such as a
/// gait's work `W`, whose rates depend on `(t, q, p)` only and never feed back into `(q, p)`).
///
/// Contract: `rhs` is Hamilton's equations `(q̇, ṗ) = (M⁻¹p, ∂L/∂q(t, q, M⁻¹p))` of the
/// Lagrangian `L = ½ q̇ᵀ M(t, q) q̇ − U(t, q)`; [`Mechanical::velocity`] and
/// [`Mechanical::momentum`] are inverse to each other; [`Mechanical::mass_matrix`] is symmetric
/// positive definite wherever [`Mechanical::check_configuration`] accepts `q`. Interior
/// mutability (workspaces, counters) is allowed: the methods take `&self`.
pub trait Mechanical: VectorField {
    /// Number of generalised coordinates `d`.
    fn dof(&self) -> usize;

    /// `q̇ = M(t, q)⁻¹ p`.
    fn velocity(&self, t: f64, q: &[f64], p: &[f64], qdot: &mut [f64]) -> Result<()>;

    /// `p = M(t, q) q̇`.
    fn momentum(&self, t: f64, q: &[f64], qdot: &[f64]) -> Result<Vec<f64>>;

    /// The generalised force `∂L/∂q (t, q, q̇)`. Counts one evaluation.
    fn lagrangian_force(&self, t: f64, q: &[f64], qdot: &[f64], f: &mut [f64]) -> Result<()>;

    /// The mass matrix `M(t, q)` (`d × d`, symmetric positive definite).
    fn mass_matrix(&self, t: f64, q: &[f64]) -> Result<DMatrix<f64>>;

    /// The potential energy `U(t, q)`.
    fn potential(&self, t: f64, q: &[f64]) -> f64;

    /// Whether `q` is an admissible configuration (the driver checks every accepted step): an
    /// error saying why not (bodies overlapping, a mass matrix that is not positive definite).
    fn check_configuration(&self, t: f64, q: &[f64]) -> Result<()>;

    /// The total invariants of the state `y`; `qdot` is `M⁻¹p` when the caller has it (then no
    /// second solve is needed).
    fn invariants(&self, t: f64, y: &[f64], qdot: Option<&[f64]>) -> Result<Invariants>;

    /// Invariants and diagnostics of the state `y` (what the driver samples).
    fn observe(&self, t: f64, y: &[f64]) -> Result<Observation>;

    /// The momentum maps of the system's continuous symmetries as data (a ring: `h`, and
    /// `p_x`, `p_y` when free, docs/model.md §5), each equal to the corresponding field of
    /// [`Mechanical::invariants`]. The energy–momentum method keeps them exactly. Default: none
    /// (then that method keeps the energy only).
    fn momentum_maps(&self) -> Vec<MomentumMap> {
        Vec::new()
    }

    /// `H(t + h, y0 + d) − H(t, y0)` with a rounding error of the size of the difference and of
    /// `|d|`, not of `H`, where the system can compute it so: the energy–momentum method divides
    /// `ΔH − ∇H·PΔy` by `|PΔy|²`, which is tiny when a step runs almost along a symmetry orbit
    /// (the locked ring, whose configuration space is its symmetry group), and the difference of
    /// two energies, each rounded to `ε·H`, would be amplified far above the Newton tolerance.
    /// Default `None`: the caller subtracts two energies.
    fn energy_difference(&self, _t: f64, _h: f64, _y0: &[f64], _d: &[f64]) -> Option<Result<f64>> {
        None
    }

    /// Whether part of the motion is prescribed in time (a gait, docs/model.md §9): then the
    /// Lagrangian has terms linear in `q̇`, the momentum is affine, `p = M(t, q) q̇ + b(t, q)`,
    /// and the energy `H` is not conserved (the actuator does work). Methods that assume
    /// `p = M q̇` or a conserved `H` must use [`Mechanical::momentum`] or refuse. Default `false`.
    fn prescribed_motion(&self) -> bool {
        false
    }

    /// The scale of the implicit methods' Newton tolerance at the state `y` (their residuals are
    /// rounded to `c · scale`). Default `‖y‖∞` ([`sup_norm`]); a system whose state can be small
    /// while it moves (a gait started at rest at the origin, driven by its shape) returns the
    /// scale of what drives it too.
    fn tolerance_scale(&self, _t: f64, y: &[f64]) -> f64 {
        sup_norm(y)
    }
}

/// `‖y‖∞`.
pub fn sup_norm(y: &[f64]) -> f64 {
    y.iter().fold(0.0_f64, |m, v| m.max(v.abs()))
}

/// A momentum map quadratic in the state, `J(y) = Σ_k b_k y_{i_k} + Σ_l c_l y_{i_l} y_{j_l}`
/// (`i_l ≠ j_l`): the angular momentum `h = ε⁻¹ Σ p_Θ + x0 p_y − y0 p_x` and the linear momenta
/// of a ring are of this form. Its symmetry's generator is `X_J = S ∇J = (∂J/∂p, −∂J/∂q)`.
#[derive(Debug, Clone, PartialEq)]
pub struct MomentumMap {
    /// The name of the invariant (`"h"`, `"p_x"`, `"p_y"`).
    pub name: &'static str,
    /// Linear terms `(i, b)`: `b · y_i`.
    pub linear: Vec<(usize, f64)>,
    /// Bilinear terms `(i, j, c)`: `c · y_i · y_j`, `i ≠ j`.
    pub bilinear: Vec<(usize, usize, f64)>,
}

impl MomentumMap {
    /// `J(y)`.
    pub fn value(&self, y: &[f64]) -> f64 {
        let lin: f64 = self.linear.iter().map(|&(i, b)| b * y[i]).sum();
        let bil: f64 = self.bilinear.iter().map(|&(i, j, c)| c * y[i] * y[j]).sum();
        lin + bil
    }

    /// `∇J(y)` into `out` (length of `y`).
    pub fn gradient(&self, y: &[f64], out: &mut [f64]) {
        out.iter_mut().for_each(|v| *v = 0.0);
        for &(i, b) in &self.linear {
            out[i] += b;
        }
        for &(i, j, c) in &self.bilinear {
            out[i] += c * y[j];
            out[j] += c * y[i];
        }
    }
}
