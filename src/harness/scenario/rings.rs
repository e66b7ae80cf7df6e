//! Scenario files with several rings in one fluid (`[[rings]]`, docs/interface.md): each entry
//! has the keys of a ring's `[system]` (`n`, `epsilon`, `radii`, `alpha`, `springs`, `ring`),
//! its centre at t = 0 (`centre`, units a; a fixed ring is pinned there) and its
//! `[rings.initial]` (`theta`, `theta_dot`, `center_dot`, or `gamma`, `gamma_dot` for a fixed
//! ring); `[fluid]` holds the added-mass model all rings share (`added_mass`, `order`).
//!
//! `[[rings]]` replaces `[system]` and `[initial]` (giving both is an error, as is an empty
//! list); cylinders in contact at t = 0, within a ring or across two, are an error naming both
//! rings and cylinders. Keys in errors are `rings[k].n`, `rings[k].initial.theta`, … (k 1-based).
//! `[[check]]` takes the measures of several rings (`centre_distance_change`, `closest_approach`,
//! `energy_transfer`, `relative_phase_range`, …, with `rings = [a, b]`) and those of the totals
//! (`total_deviation`, …); a measure of one ring is an error naming `check[k].measure`.

use super::checks::{parse_checks, Place};
use super::file::{RawRing, RawScenario, RawSystem};
use super::values::FileValues;
use super::{check_scenario_name, initial_of, model_of, ring_of, run_of, Scenario, MAX_CYLINDERS};
use crate::added_mass::Decoupled;
use crate::error::{Error, Result};
use crate::model::{InitialCondition, LockedMomentum, Ring, RingKind, Rings, Variant};
use std::path::Path;
use std::sync::Arc;

/// One ring of a `[[rings]]` scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct RingSetup {
    /// The ring.
    pub ring: Ring,
    /// Its centre at t = 0 (a fixed ring's pin), units a.
    pub centre: [f64; 2],
    /// Its initial state in its own coordinates (free: `x_O, y_O` absolute, then `Θ`).
    pub initial: InitialCondition,
}

/// The ring and initial state of entry `k` (0-based) of `[[rings]]`.
fn ring_setup(v: &FileValues, raw: &RawRing, k: usize) -> Result<RingSetup> {
    let pre = format!("rings[{}]", k + 1);
    let sys = RawSystem {
        n: raw.n.clone(),
        epsilon: raw.epsilon.clone(),
        radii: raw.radii.clone(),
        alpha: raw.alpha.clone(),
        springs: raw.springs.clone(),
        ring: raw.ring.clone(),
        added_mass: None,
        order: None,
    };
    let ring = ring_of(v, &sys, &pre)?;
    let c = v.opt_list(&format!("{pre}.centre"), &raw.centre, 2)?;
    let centre = [c[0], c[1]];
    let ini = raw.initial.clone().unwrap_or_default();
    let ipre = format!("{pre}.initial");
    if ini.center.is_some() {
        let reason = format!("the ring's centre at t = 0 is {pre}.centre");
        return Err(v.err(&format!("{ipre}.center"), reason));
    }
    if ini.energy_from.is_some() || ini.zero_momentum.is_some() {
        let key = match ini.energy_from {
            Some(_) => "energy_from",
            None => "zero_momentum",
        };
        let reason = "not available for several rings in one fluid";
        return Err(v.err(&format!("{ipre}.{key}"), reason));
    }
    let mut initial = initial_of(v, &ini, &ring, &ipre)?;
    if ring.kind == RingKind::Free {
        initial.q[0] = centre[0];
        initial.q[1] = centre[1];
    }
    Ok(RingSetup {
        ring,
        centre,
        initial,
    })
}

/// Every `[[rings]]` entry, with the limits on the list and no contact at t = 0.
fn ring_setups(v: &FileValues, raw: &RawScenario) -> Result<Vec<RingSetup>> {
    let replaced = "[[rings]] replaces [system] and [initial]: give one or the other";
    if raw.system.is_some() {
        return Err(v.err("system", replaced));
    }
    if raw.initial.is_some() {
        return Err(v.err("initial", replaced));
    }
    let list = raw.rings.as_deref().unwrap_or_default();
    if list.is_empty() {
        return Err(v.err("rings", "needs at least one ring"));
    }
    let total: usize = list.len();
    if total > MAX_CYLINDERS / 2 {
        let reason = format!("at most {} rings, got {total}", MAX_CYLINDERS / 2);
        return Err(v.err("rings", reason));
    }
    let setups = (0..list.len())
        .map(|k| ring_setup(v, &list[k], k))
        .collect::<Result<Vec<_>>>()?;
    let n: usize = setups.iter().map(|s| s.ring.n).sum();
    if n > MAX_CYLINDERS {
        let reason = format!("at most {MAX_CYLINDERS} cylinders in all (Limits), got {n}");
        return Err(v.err("rings", reason));
    }
    let sys = system_of(&setups, Arc::new(Decoupled));
    let q = concat(&setups).q;
    sys.check_contact(&sys.centres(&q)).map_err(|e| match e {
        Error::Contact { ring_j, .. } => {
            v.err(&format!("rings[{ring_j}].centre"), format!("at t = 0: {e}"))
        }
        e => e,
    })?;
    Ok(setups)
}

/// The rings' initial states concatenated (the coordinates of [`Rings`]).
pub fn concat(setups: &[RingSetup]) -> InitialCondition {
    InitialCondition {
        q: setups.iter().flat_map(|s| s.initial.q.clone()).collect(),
        qdot: setups.iter().flat_map(|s| s.initial.qdot.clone()).collect(),
    }
}

/// The system of the rings in one fluid of model `added_mass`.
pub fn system_of(setups: &[RingSetup], added_mass: Arc<dyn crate::added_mass::AddedMass>) -> Rings {
    let parts = setups.iter().map(|s| (s.ring.clone(), s.centre)).collect();
    Rings::new(parts, added_mass)
}

impl Scenario {
    /// Validate a file with `[[rings]]` (the module docs).
    pub(super) fn validate_rings(
        raw: RawScenario,
        path: &Path,
        v: &FileValues,
    ) -> Result<Scenario> {
        let rings = ring_setups(v, &raw)?;
        let fluid = raw.fluid.clone().unwrap_or_default();
        let (added_mass, order) = model_of(v, &fluid.added_mass, &fluid.order, "fluid")?;
        let (t_end, samples, max_steps, long_t_end) = run_of(v, &raw)?;
        if long_t_end.is_some() {
            return Err(v.err("run.long_t_end", "no long-time study of several rings"));
        }
        let cmp = raw.compare.clone().unwrap_or_default();
        let variants = cmp.variants.unwrap_or_else(|| vec![Variant::Coupled]);
        if variants.contains(&Variant::Locked) || cmp.locked_momentum.is_some() {
            let reason = "the locked variant is not available for several rings";
            return Err(v.err("compare.variants", reason));
        }
        let unsupported = "not available for several rings yet";
        let place = Place {
            file: v.file,
            variants: &variants,
            n: rings[0].ring.n,
            rings: rings.len(),
        };
        let checks = parse_checks(&place, raw.check.as_deref())?;
        if raw.panels.is_some() {
            return Err(v.err("panels", unsupported));
        }
        if raw.gait.is_some() {
            return Err(v.err("gait", unsupported));
        }
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let name = raw.name.unwrap_or(stem);
        check_scenario_name(v, &name)?;
        Ok(Scenario {
            name,
            title: raw.title.unwrap_or_default(),
            claim: raw.claim.unwrap_or_default(),
            path: path.to_path_buf(),
            base: raw
                .base
                .map(|b| path.parent().unwrap_or(Path::new(".")).join(b)),
            ring: rings[0].ring.clone(),
            added_mass,
            order,
            initial: concat(&rings),
            energy_from: None,
            zero_momentum: false,
            t_end,
            samples,
            max_steps,
            long_t_end,
            variants,
            locked_momentum: vec![LockedMomentum::Total],
            checks,
            panels: Vec::new(),
            rings,
            gait: None,
        })
    }

    /// Whether this scenario has `[[rings]]` (several rings in one fluid).
    pub fn has_rings(&self) -> bool {
        !self.rings.is_empty()
    }

    /// An error unless this is a scenario of one ring (`[system]`): what `what` (a command, a
    /// study) cannot do yet with several rings.
    pub fn require_one_ring(&self, what: &str) -> Result<()> {
        match self.has_rings() {
            false => Ok(()),
            true => Err(Error::input(
                self.path.display().to_string(),
                "rings",
                format!("{what} does not handle several rings ([[rings]]) yet"),
            )),
        }
    }
}
