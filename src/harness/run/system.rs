//! The mechanical system a run integrates and its initial state: the plain ring
//! ([`crate::model::System`], with its variants) for a scenario of one ring, several rings in
//! one fluid ([`crate::model::Rings`]) for a scenario with `[[rings]]`.

use super::RunSpec;
use crate::dynamics::Mechanical;
use crate::error::{Error, Result};
use crate::model::{System, Variant};

/// A system ready to integrate.
pub struct Built {
    /// The system.
    pub sys: Box<dyn Mechanical>,
    /// Its state at t = 0.
    pub y0: Vec<f64>,
    /// The truncation order the model uses at t = 0 (series models).
    pub order: Option<usize>,
}

/// The system of `spec` and its initial state (the model a fresh copy, [`RunSpec::fresh_model`]).
pub fn build(spec: &RunSpec) -> Result<Built> {
    let sc = &spec.scenario;
    if sc.has_rings() {
        return build_rings(spec);
    }
    let model = spec.fresh_model();
    let sys = spec.variant.system(&sc.ring, &model);
    let deformable = System::new(sc.ring.clone(), model.clone());
    let init = sc.initial_for(spec.variant, &model)?;
    let y0 = init
        .state(&sys, &deformable, spec.locked_momentum)
        .map_err(|e| e.at_time(0.0))?;
    let order = sys
        .added_mass()
        .order_used(&sc.ring.centres(&init.q), &sc.ring.radii);
    Ok(Built {
        sys: Box::new(sys),
        y0,
        order,
    })
}

/// Several rings: the coupled variant in the run's model, the decoupled one in self blocks only.
fn build_rings(spec: &RunSpec) -> Result<Built> {
    let sc = &spec.scenario;
    if spec.variant == Variant::Locked {
        return Err(Error::input(
            sc.path.display().to_string(),
            "variant",
            "the locked variant is not available for several rings",
        ));
    }
    let model = match spec.variant {
        Variant::Coupled => spec.fresh_model(),
        _ => spec.model_used(),
    };
    let sys = crate::harness::scenario::rings::system_of(&sc.rings, model);
    let init = &sc.initial;
    let p = sys
        .momentum(&init.q, &init.qdot)
        .map_err(|e| e.at_time(0.0))?;
    let order = sys
        .added_mass()
        .order_used(&sys.centres(&init.q), sys.radii());
    Ok(Built {
        y0: [init.q.clone(), p].concat(),
        sys: Box::new(sys),
        order,
    })
}

/// [`super::InitialMatrices`] of a `[[rings]]` scenario: the centres of every cylinder, ring by
/// ring, `M_add` of all of them and `M` of the whole system, at t = 0.
pub fn rings_matrices(
    sc: &crate::harness::Scenario,
    model: &std::sync::Arc<dyn crate::added_mass::AddedMass>,
) -> Result<super::InitialMatrices> {
    let sys = crate::harness::scenario::rings::system_of(&sc.rings, super::fresh(model));
    let q = &sc.initial.q;
    Ok(super::InitialMatrices {
        centres: sys.centres(q),
        added_mass: sys.added_mass_matrix(q)?,
        mass: sys.mass_matrix(q)?,
    })
}
