//! The outputs of several rings in one fluid (docs/interface.md): `final.rings` of
//! `summary.json` ([`RingFinal`]) and `trajectory.csv`: `t`, every ring's
//! coordinates (`ring1.x_O`, `ring1.y_O`, `ring1.theta1`, …, fixed rings without `x_O`, `y_O`),
//! their rates (`…_dot`), the totals `E`, `h`, `px`, `py` (`px`, `py` only when every ring is
//! free) and their body-only parts (`E_body`, …), the centre of mass of all cylinders `com_x`,
//! `com_y`, then per ring its share of the energy `ringR.E`, its bodies' `ringR.E_body`,
//! `ringR.h_body` (about the origin) and its centre of mass `ringR.com_x`, `ringR.com_y`.

use crate::harness::scenario::rings::RingSetup;
use crate::model::{Invariants, Observation, RingKind, RingObservation};
use serde::Serialize;

/// One ring's state at `t_end` (`final.rings[k]` of `summary.json`).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct RingFinal {
    /// The ring's coordinates in the single-ring layout (free: `x_O, y_O` absolute, then `Θ`;
    /// fixed: `Θ`).
    pub q: Vec<f64>,
    /// Their rates.
    pub qdot: Vec<f64>,
    /// Their conjugate momenta.
    pub p: Vec<f64>,
    /// Centre of mass of the ring's cylinders.
    pub centre_of_mass: [f64; 2],
    /// The ring's centre.
    pub ring_centre: [f64; 2],
    /// The ring's share of the energy, `½ q̇_r·p_r + U_r`.
    pub energy: f64,
    /// Its bodies' parts (`E` kinetic + springs, `h` about the origin, `px`, `py`).
    pub body: Invariants,
}

impl From<&RingObservation> for RingFinal {
    fn from(o: &RingObservation) -> RingFinal {
        RingFinal {
            q: o.q.clone(),
            qdot: o.qdot.clone(),
            p: o.p.clone(),
            centre_of_mass: o.centre_of_mass,
            ring_centre: o.ring_centre,
            energy: o.energy,
            body: o.body,
        }
    }
}

/// Column names for the rings of a `[[rings]]` scenario.
pub fn columns(rings: &[RingSetup]) -> Vec<String> {
    let mut q: Vec<String> = Vec::new();
    for (r, s) in rings.iter().enumerate() {
        if s.ring.kind == RingKind::Free {
            q.push(format!("ring{}.x_O", r + 1));
            q.push(format!("ring{}.y_O", r + 1));
        }
        q.extend((1..=s.ring.n).map(|i| format!("ring{}.theta{i}", r + 1)));
    }
    let free = rings.iter().all(|s| s.ring.kind == RingKind::Free);
    let mut cols = vec!["t".to_string()];
    cols.extend(q.iter().cloned());
    cols.extend(q.iter().map(|c| format!("{c}_dot")));
    for pre in ["", "_body"] {
        cols.extend([format!("E{pre}"), format!("h{pre}")]);
        if free {
            cols.extend([format!("px{pre}"), format!("py{pre}")]);
        }
    }
    cols.extend(["com_x", "com_y"].map(String::from));
    for r in 1..=rings.len() {
        for c in ["E", "E_body", "h_body", "com_x", "com_y"] {
            cols.push(format!("ring{r}.{c}"));
        }
    }
    cols
}

/// The values of one row, in the order of [`columns`].
pub fn row(t: f64, o: &Observation) -> Vec<f64> {
    let inv = |i: &Invariants| [i.energy, i.h].into_iter().chain(i.px).chain(i.py);
    let mut v: Vec<f64> = std::iter::once(t)
        .chain(o.q.iter().copied())
        .chain(o.qdot.iter().copied())
        .chain(inv(&o.total))
        .chain(inv(&o.body))
        .chain(o.centre_of_mass)
        .collect();
    for r in &o.rings {
        v.extend([r.energy, r.body.energy, r.body.h]);
        v.extend(r.centre_of_mass);
    }
    v
}
