//! Coasting against swimming: for every free ring with a coupled and a locked (`total` mapping)
//! run, how far the coupled ring's centre of mass ends from its start, how far the rigid ring
//! started from the same positions with the same total momentum coasts, and the
//! shape-driven displacement between the two ([`analysis::shape_driven_displacement`], the
//! measure the sweeps record), under every coupled added-mass model; with a paragraph that says
//! what the numbers mean for the figure's claim.

use crate::harness::analysis;
use crate::harness::execute::Results;
use crate::harness::scenario::checks::num;
use crate::harness::scenario::Scenario;
use crate::model::{LockedMomentum, RingKind, Variant};
use serde::Serialize;

/// Exactly the label the report uses for [`analysis::shape_driven_displacement`].
pub const LABEL: &str = "shape-driven displacement";

/// Below this share of the coupled displacement the motion is called coasting.
const COASTING_SHARE: f64 = 0.1;
/// A coupled displacement below this (units a, the checks' "stays in place" bound) is not
/// locomotion.
const STAYS: f64 = 0.5;
/// Above this share it is called mostly shape-driven.
const SWIMMING_SHARE: f64 = 0.5;

/// The numbers of one scenario under one coupled model (units a).
#[derive(Debug, Clone, Serialize)]
pub struct Locomotion {
    /// Scenario name.
    pub scenario: String,
    /// Coupled added-mass model's name.
    pub added_mass: String,
    /// Final time of the runs.
    pub t_end: f64,
    /// `|X_com,coupled(t_end) − X_com,coupled(0)|`.
    pub coupled_displacement: f64,
    /// `|X_com,locked(t_end) − X_com,locked(0)|` of the locked (`total`) ring: pure coasting.
    pub coasting_displacement: f64,
    /// `|X_com,coupled(t_end) − X_com,locked(t_end)|`.
    pub shape_driven_displacement: f64,
    /// Total linear momentum `|p(0)|` of the coupled run (bodies + fluid).
    pub initial_momentum: f64,
}

/// The [`Locomotion`] of `sc` under each model (reference method), when it is a free ring with
/// coupled and locked (`total`) runs that finished.
pub fn compute(results: &Results, sc: &Scenario, method: &str, models: &[&str]) -> Vec<Locomotion> {
    let needs = sc.variants.contains(&Variant::Coupled)
        && sc.variants.contains(&Variant::Locked)
        && sc.locked_momentum.contains(&LockedMomentum::Total)
        && sc.ring.kind == RingKind::Free;
    if !needs {
        return Vec::new();
    }
    let run = |model: &str, v| {
        results
            .get(&sc.name, method, model, v, LockedMomentum::Total)
            .and_then(|o| o.result.as_ref().ok())
    };
    models
        .iter()
        .filter_map(|&model| {
            let c = run(model, Variant::Coupled)?;
            let l = run(model, Variant::Locked)?;
            let p = &c.output.initial.total;
            Some(Locomotion {
                scenario: sc.name.clone(),
                added_mass: model.to_string(),
                t_end: c.spec.t_end,
                coupled_displacement: analysis::end_to_end_displacement(c),
                coasting_displacement: analysis::end_to_end_displacement(l),
                shape_driven_displacement: analysis::shape_driven_displacement(c, l),
                initial_momentum: p.px.unwrap_or(0.0).hypot(p.py.unwrap_or(0.0)),
            })
        })
        .collect()
}

impl Locomotion {
    /// The shape-driven share of the coupled displacement (NaN when the coupled ring stays
    /// within the checks' "in place" bound of its start: no locomotion to split).
    pub fn share(&self) -> f64 {
        if self.coupled_displacement >= STAYS {
            self.shape_driven_displacement / self.coupled_displacement
        } else {
            f64::NAN
        }
    }

    /// One clause: the three numbers and what they mean (no final full stop).
    pub fn sentence(&self) -> String {
        let share = self.share();
        let numbers = format!(
            "under {}, to t = {}, the coupled centre of mass ends {} from its start; the locked (`total`) \
             ring, started from the same positions with the same total momentum (|p(0)| = {}), coasts {}; \
             the {LABEL} is {} ({} of the coupled displacement)",
            self.added_mass,
            self.t_end,
            num(self.coupled_displacement),
            num(self.initial_momentum),
            num(self.coasting_displacement),
            num(self.shape_driven_displacement),
            if share.is_nan() {
                String::new()
            } else {
                format!(" ({} of the coupled displacement)", percent(share))
            }
        );
        let meaning = if share.is_nan() {
            format!(
                "the coupled ring stays within {STAYS} of its start, so there is no locomotion to split \
                 (the differences come from rotation of a ring whose centre of mass is off its centre)"
            )
        } else if share < COASTING_SHARE {
            "the displacement is coasting on the impulse the initial velocities give bodies + fluid; \
             the shape changes add little"
                .to_string()
        } else if share > SWIMMING_SHARE {
            "the displacement is mostly driven by the shape changes".to_string()
        } else {
            "coasting and the shape changes both contribute".to_string()
        };
        format!("{numbers}: {meaning}")
    }
}

/// `12.00 %`, `0.3000 %`, `—` (NaN).
pub fn percent(x: f64) -> String {
    if x.is_nan() {
        "—".into()
    } else {
        format!("{} %", num(100.0 * x))
    }
}

/// The interpretation paragraph of a figure: what the paper claims, what the runs show, and
/// which part rests on coasting.
pub fn interpretation(sc: &Scenario, rows: &[&Locomotion]) -> Option<String> {
    if rows.is_empty() {
        return None;
    }
    let shown: Vec<String> = rows.iter().map(|l| l.sentence()).collect();
    let coasting = rows.iter().any(|l| l.share() < COASTING_SHARE);
    let moving = rows.iter().any(|l| !l.share().is_nan());
    let rests = if coasting {
        " A ring said to stay in place (decoupled, or locked under the `bodies` mapping) starts without \
         the fluid's share of the momentum, so the contrast the caption draws with it rests on coasting, \
         not on swimming; the net locomotion due to the shape changes is the shape-driven displacement."
    } else if moving {
        " The displacement does not rest on coasting: the rigid ring with the same momentum ends far from \
         the coupled one."
    } else {
        ""
    };
    Some(format!(
        "The paper claims: {} The runs show, {}.{rests}",
        sc.claim,
        shown.join("; ")
    ))
}
