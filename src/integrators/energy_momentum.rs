//! An energy–momentum method: Gonzalez's midpoint discrete gradient made G-equivariant
//! (Gonzalez, J. Nonlinear Sci. 6, 1996, §4), so that it conserves the energy `E` **and** the
//! momentum maps of the system's symmetries — a ring's `h` and, free, `p_x`, `p_y`
//! (docs/model.md §5) — to the Newton tolerance. On the canonical state `y = (q, p)`,
//! `ẏ = S ∇H(y)`, `S = [[0, I], [−I, 0]]`:
//!
//! ```text
//! y1 = y0 + h S ∇̄H(y0, y1),     ∇̄H = ∇H(ȳ) + κ' PΔy,     κ' = [H(y1) − H(y0) − ∇H(ȳ)·Δy] / (PΔy · Δy)
//! ```
//!
//! with `ȳ = (y0 + y1)/2`, `Δy = y1 − y0` and `P` the orthogonal projector onto the complement
//! of the symmetry directions at the midpoint, `X_J(ȳ) = S ∇J(ȳ)` for every momentum map `J`
//! ([`crate::dynamics::MomentumMap`]). Why it conserves what it does:
//!
//! - **energy**: `∇̄H · Δy = H(y1) − H(y0)` by the choice of `κ'`, and `S` is skew, so
//!   `H(y1) − H(y0) = h ∇̄Hᵀ S ∇̄H = 0` (a discrete gradient, as for [`super::discrete_gradient`]);
//! - **momenta**: each `J` is quadratic, so `J(y1) − J(y0) = ∇J(ȳ) · Δy` exactly, and
//!   `∇J(ȳ)ᵀ S ∇̄H = −X_J(ȳ)·∇H(ȳ) − κ' X_J(ȳ)·PΔy`. The first term is `−{J, H}(ȳ) = 0` (`H` is
//!   invariant under the symmetry), the second vanishes because `PΔy ⊥ X_J(ȳ)`. Gonzalez's plain
//!   midpoint discrete gradient corrects along `Δy` itself, which has a component along the
//!   orbit: its `h`, `p_x`, `p_y` err by `O(dt²)`.
//!
//! The map depends on `(y0, y1)` only through `ȳ`, `Δy` and `H(y1) − H(y0)`, and swapping
//! `y0 ↔ y1` with `h → −h` leaves the equations unchanged: it is **symmetric**, hence of even
//! order; the correction is `O(|Δy|²)` (the numerator is the midpoint rule's `O(|Δy|³)` energy
//! defect), so the order is **2**. Where `Δy` lies along the orbit (a ring coasting rigidly),
//! `PΔy = 0` and the numerator vanishes too (`H` is constant along the orbit): `κ' = 0`.
//!
//! Ge & Marsden (1988): a fixed-step method that conserves the energy and the momenta of a
//! non-integrable system cannot also be symplectic (it would be its exact flow up to a time
//! reparametrisation), so this method gives up **symplecticity**: no modified Hamiltonian, and
//! the phase error grows like that of a non-symplectic order-2 method. The alternative, a
//! symmetric projection of the symplectic Gauss method onto the energy level along a direction
//! that keeps `h` and `p` (Hairer, BIT 40, 2000), would keep the base's order (4 for `gauss4`)
//! but needs, per step, the stage equations and the projection coupled in one larger solve (or
//! two to three base solves nested in a scalar one); the discrete gradient costs what
//! `discrete-gradient` costs (one evaluation of `f` and one of `H` per Newton iteration, the
//! same iteration matrix), which is why it is the one built here (docs/methods.md).
//!
//! A system that declares no momentum maps gets the plain discrete gradient (energy only).
//!
//! ## The locked ring and the conditioning of `κ'`
//!
//! Where the configuration space is the symmetry group itself (the locked ring, `(x0, y0, Θ)`),
//! a step lies almost along the orbit: `PΔy` keeps only `Δp_Θ` and the part of `ΔΘ` weighted by
//! `|p_xy|²` (`|PΔy| ~ h ε |p_xy|`), so the numerator of `κ'` must be computed to a rounding of
//! that size, not of `ε·H`, and the generators along coordinate axes must be removed exactly.
//! Three things make it so (docs/methods.md):
//!
//! - `ΔH` from [`Mechanical::energy_difference`] where the system has it: the locked ring
//!   computes it in its body frame, `½ (Π1 − Π0)ᵀ M(0)⁻¹ (Π1 + Π0)` (`model::locked_energy`),
//!   where two rounded energies would leave `ε·H` (fig. 5 far-field `total`: `|PΔy| ~ 1e-19`,
//!   `κ'` ~ 1e19, residual 0.27 at t = 9.21);
//! - `∇H(ȳ)·PΔy` in place of the equal `∇H(ȳ)·Δy`, and the linear maps (`p_x`, `p_y`, whose
//!   generators are `e_x0`, `e_y0`) first in the Gram–Schmidt ([`Orbit::new`]);
//! - a bound on `κ'`: at `p_xy → 0` the exact `κ' = D/|PΔy|²` grows like `1/|p_xy|` (the
//!   defect `D` of a rotating chord is `∝ |p_xy|`, `|PΔy|² ∝ |p_xy|²`), and the rounding of `f`
//!   in `PΔy` (`ε|Δy|`) is amplified by `κ'` into the step: at the report's "zero momentum"
//!   mappings (`|p_xy| ~ 2e-16`) `κ'/K` reached 1.7e9 and the residual stalled at 5e-10. The
//!   coefficient is `κ'/(1 + (κ'/K)²)` with `K = ‖ȳ‖∞/(|h| ‖Δy‖∞)`, the size at which the
//!   amplified rounding `|h| K ε ‖Δy‖` reaches the Newton tolerance `~ε ‖y0‖`. On every coupled
//!   run measured `|κ'|/K ≤ 4.7e-7`, so the bound changes `κ'` by a relative `≤ 2.2e-13` and the
//!   energy by that fraction of the `O(h³)` defect, below round-off; where it acts, the energy
//!   keeps `D·(κ'/K)²/(1 + (κ'/K)²) ≤ D` per step, which at `|p_xy| ≤ 1e-3` is far below
//!   round-off (measured: E, h, p to ≤ 2e-14 at every `|p_xy|` from 1e-3 down to 0). The
//!   momenta stay exact whatever `κ'` is: the correction is along `PΔy ⊥ X_J`.

use super::discrete_gradient::DgScheme;
use super::fixed_step::{require_dt, FixedStepMethod, FixedStepper};
use super::newton::NewtonOptions;
use super::MethodConfig;
use crate::dynamics::{Invariants, Mechanical, MomentumMap};
use crate::error::{Error, Result};

/// Kind name in `methods/*.toml`.
pub const KIND: &str = "energy-momentum";

/// The energy–momentum method with a fixed step (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnergyMomentum {
    /// Step size (scaled time, units 1/ω_n); required, no default.
    pub dt: f64,
    /// Nonlinear solve (defaults: [`NewtonOptions::default`]).
    pub newton: NewtonOptions,
}

impl EnergyMomentum {
    /// From a method file: `dt` (an input error naming `dt` if missing) and the Newton options.
    pub fn from_config(cfg: &MethodConfig) -> Result<EnergyMomentum> {
        Ok(EnergyMomentum {
            dt: require_dt(&cfg.name, cfg.dt)?,
            newton: cfg.newton_options(),
        })
    }
}

impl FixedStepMethod for EnergyMomentum {
    type Scheme = DgScheme;

    fn dt(&self) -> f64 {
        self.dt
    }

    fn scheme(&self, sys: &dyn Mechanical) -> DgScheme {
        DgScheme::new(sys, self.newton, KIND, sys.momentum_maps())
    }

    /// Checks first that the system's momentum maps are its invariants `h`, `p_x`, `p_y` at `y0`.
    fn stepper(
        &self,
        sys: &dyn Mechanical,
        y0: &[f64],
        t_end: f64,
    ) -> Result<FixedStepper<DgScheme>> {
        let inv = sys.invariants(0.0, y0, None)?;
        for m in sys.momentum_maps() {
            check_map(&m, &inv, y0)?;
        }
        Ok(FixedStepper::new(self.scheme(sys), y0, self.dt, t_end))
    }
}

/// `m(y0)` equals the invariant of the same name to round-off.
fn check_map(m: &MomentumMap, inv: &Invariants, y0: &[f64]) -> Result<()> {
    let expected = match m.name {
        "h" => Some(inv.h),
        "p_x" => inv.px,
        "p_y" => inv.py,
        _ => None,
    };
    let v = m.value(y0);
    let scale = 1.0 + y0.iter().fold(0.0_f64, |a, x| a.max(x.abs())).powi(2);
    match expected {
        Some(e) if (v - e).abs() <= 1e-12 * scale => Ok(()),
        e => Err(Error::Integrator {
            t: 0.0,
            method: KIND.into(),
            reason: format!(
                "the system's momentum map {} gives {v:e} at the initial state, its invariants {e:?}",
                m.name
            ),
        }),
    }
}

/// The symmetry directions of a set of momentum maps and the projection off them.
#[derive(Debug, Clone)]
pub struct Orbit {
    maps: Vec<MomentumMap>,
    /// Orthonormalised generators at the last midpoint.
    basis: Vec<Vec<f64>>,
    grad: Vec<f64>,
    /// `PΔy` of the last [`Orbit::complement`].
    u: Vec<f64>,
}

impl Orbit {
    /// The orbit directions of `maps` on states of length `m`. The maps linear in the state
    /// (`p_x`, `p_y`: constant generators along coordinate axes, `X = e_x0`, `e_y0`) are taken
    /// first, so that Gram–Schmidt removes those components of `Δy` exactly; orthogonalising
    /// them against `h`'s generator instead leaves rounding of size `ε|Δy|` in every component of
    /// `PΔy`, which swamps a `PΔy` that is itself that small (the locked ring translating).
    pub fn new(mut maps: Vec<MomentumMap>, m: usize) -> Orbit {
        maps.sort_by_key(|map| !map.bilinear.is_empty());
        Orbit {
            basis: Vec::with_capacity(maps.len()),
            maps,
            grad: vec![0.0; m],
            u: vec![0.0; m],
        }
    }

    /// Whether there are no maps (then the scheme is the plain discrete gradient).
    pub fn is_empty(&self) -> bool {
        self.maps.is_empty()
    }

    /// `PΔy`: `d` with its components along `X_J(ybar) = S ∇J(ybar)` removed (Gram–Schmidt;
    /// a generator dependent on the earlier ones to 1e-12 is skipped).
    pub fn complement(&mut self, dof: usize, ybar: &[f64], d: &[f64]) {
        let m = ybar.len();
        self.basis.clear();
        for map in &self.maps {
            map.gradient(ybar, &mut self.grad);
            // X = (∂J/∂p, −∂J/∂q).
            let mut x: Vec<f64> = (0..m)
                .map(|i| match i {
                    i if i < dof => self.grad[dof + i],
                    i if i < 2 * dof => -self.grad[i - dof],
                    _ => 0.0,
                })
                .collect();
            let n0 = norm(&x);
            for e in &self.basis {
                let c = dot(&x, e);
                x.iter_mut().zip(e).for_each(|(a, b)| *a -= c * b);
            }
            let n = norm(&x);
            if n > 1e-12 * n0 {
                x.iter_mut().for_each(|a| *a /= n);
                self.basis.push(x);
            }
        }
        self.u.copy_from_slice(d);
        for e in &self.basis {
            let c = dot(&self.u, e);
            self.u.iter_mut().zip(e).for_each(|(a, b)| *a -= c * b);
        }
    }

    /// `PΔy` of the last [`Orbit::complement`].
    pub fn projected(&self) -> &[f64] {
        &self.u
    }

    /// `κ' = defect / |PΔy|²` for the last [`Orbit::complement`] (`|PΔy|² = PΔy·Δy`, `P` an
    /// orthogonal projector), bounded smoothly by `bound = K`: `κ'/(1 + (κ'/K)²)` (module doc,
    /// "Conditioning"); 0 when `PΔy = 0`.
    pub fn coefficient(&self, defect: f64, bound: f64) -> f64 {
        let denom = dot(&self.u, &self.u);
        if denom > 0.0 {
            let kappa = defect / denom;
            let r = kappa / bound;
            if r.is_finite() {
                kappa / (1.0 + r * r)
            } else {
                0.0
            }
        } else {
            0.0
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}
