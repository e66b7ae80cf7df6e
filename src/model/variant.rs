//! The variants compared in the paper (docs/model.md §6) and their initial states.
//!
//! - `coupled`: the ring with the chosen added-mass model;
//! - `decoupled`: self blocks only;
//! - `locked` (k → ∞): all Θ_i equal, `Θ = mean Θ_i(0)`, with the initial velocity chosen so that
//!   the momenta `(p_x, p_y, h)` match the deformable run: of fluid + bodies (`total`) or of the
//!   cylinders alone (`bodies`). Matching `Bᵀp` is the same as matching `(p_x, p_y, h)` because
//!   `h = ε⁻¹ Σ p_Θ + x0 p_y − y0 p_x` at the same centre.

use super::{Ring, System};
use crate::added_mass::{AddedMass, Decoupled};
use crate::error::Result;
use nalgebra::DVector;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Which version of the model to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Variant {
    /// The ring with the chosen added-mass model.
    Coupled,
    /// Self blocks of the added mass only (no hydrodynamic coupling).
    Decoupled,
    /// Rigid ring (k → ∞): all Θ_i equal.
    Locked,
}

impl Variant {
    /// Every variant.
    pub const ALL: [Variant; 3] = [Variant::Coupled, Variant::Decoupled, Variant::Locked];

    /// The name in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Variant::Coupled => "coupled",
            Variant::Decoupled => "decoupled",
            Variant::Locked => "locked",
        }
    }

    /// The variant named `s`.
    pub fn parse(s: &str) -> Option<Variant> {
        Variant::ALL.into_iter().find(|v| v.name() == s)
    }

    /// The system for this variant; `added_mass` is the coupled model (ignored by `decoupled`).
    pub fn system(self, ring: &Ring, added_mass: &Arc<dyn AddedMass>) -> System {
        match self {
            Variant::Coupled => System::new(ring.clone(), added_mass.clone()),
            Variant::Decoupled => System::new(ring.clone(), Arc::new(Decoupled)),
            Variant::Locked => System::locked(ring.clone(), added_mass.clone()),
        }
    }
}

/// How the locked ring's initial velocity is matched to the deformable one.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default, clap::ValueEnum,
)]
#[serde(rename_all = "lowercase")]
pub enum LockedMomentum {
    /// `p_x, p_y, h` of fluid + bodies match.
    #[default]
    Total,
    /// The cylinders' own `P_body, h_body` match.
    Bodies,
}

impl LockedMomentum {
    /// The name in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            LockedMomentum::Total => "total",
            LockedMomentum::Bodies => "bodies",
        }
    }

    /// The mapping named `s`.
    pub fn parse(s: &str) -> Option<LockedMomentum> {
        [LockedMomentum::Total, LockedMomentum::Bodies]
            .into_iter()
            .find(|v| v.name() == s)
    }
}

/// Initial configuration and velocity in the full coordinates of the deformable ring.
#[derive(Debug, Clone, PartialEq)]
pub struct InitialCondition {
    /// Full generalised coordinates.
    pub q: Vec<f64>,
    /// Their rates.
    pub qdot: Vec<f64>,
}

impl InitialCondition {
    /// The state `y0 = (q, p)` of `sys`. For a locked system, `deformable` is the coupled system
    /// whose momenta are matched (same ring and added-mass model).
    pub fn state(
        &self,
        sys: &System,
        deformable: &System,
        mapping: LockedMomentum,
    ) -> Result<Vec<f64>> {
        if !sys.is_locked() {
            let p = sys.momentum(&self.q, &self.qdot)?;
            return Ok([self.q.clone(), p].concat());
        }
        let q = sys.restrict(&self.q);
        let lock = locking_matrix(sys);
        let p = match mapping {
            LockedMomentum::Total => {
                let pf = deformable.momentum(&self.q, &self.qdot)?;
                (lock.transpose() * DVector::from_column_slice(&pf))
                    .as_slice()
                    .to_vec()
            }
            LockedMomentum::Bodies => {
                let mb = deformable.body_mass_matrix(&self.q);
                let target = lock.transpose() * (mb * DVector::from_column_slice(&self.qdot));
                let mb_lock = sys.body_mass_matrix(&q);
                let qdot = mb_lock
                    .cholesky()
                    .expect("body mass matrix is positive definite")
                    .solve(&target);
                sys.momentum(&q, qdot.as_slice())?
            }
        };
        Ok([q, p].concat())
    }
}

/// `B` with `Q = B q_r`, recovered from the system by expanding unit vectors.
fn locking_matrix(sys: &System) -> nalgebra::DMatrix<f64> {
    let (d, full) = (sys.dof(), sys.ring().dof());
    let mut b = nalgebra::DMatrix::zeros(full, d);
    for k in 0..d {
        let mut e = vec![0.0; d];
        e[k] = 1.0;
        b.set_column(k, &DVector::from_vec(sys.expand(&e)));
    }
    b
}
