//! `[gait]` of a scenario file (docs/interface.md, docs/model.md §9): the ring's shape
//! prescribed in normal-mode coordinates,
//!
//! ```toml
//! [gait]
//! gamma = ["0.2*sin(t)", "0.2*cos(t)"]   # Γ2(t) … Γn(t), expressions of t
//! period = "2*pi"
//! ```
//!
//! The shape of `[initial]` (`theta` or `gamma`), where given, must agree with the gait at
//! t = 0, and so must the shape rates where velocities are given; without velocities the free
//! coordinates start with zero total linear and angular momentum (bodies + fluid). Errors name
//! `gait.…`; `energy_from`, `zero_momentum` with velocities, and the locked variant are refused.

use super::file::{RawGait, RawInitial};
use super::values::{FileValues, Num};
use crate::error::{Error, Result};
use crate::model::{Gait, InitialCondition, Ring, Variant};

/// A scenario's gait and how its initial state is set.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioGait {
    /// The validated gait.
    pub gait: Gait,
    /// Whether `[initial]` gives velocities: then the free coordinates start with those rates,
    /// else with zero total momentum.
    pub rates_given: bool,
    /// The free coordinates at t = 0, `s = (x0, y0, Γ1)` or `(Γ1)`, from `[initial]` as given
    /// (before the gait's shape is added, so that absent values are exactly zero).
    pub free: Vec<f64>,
}

/// Relative tolerance of the agreement of `[initial]` with the gait at t = 0.
const AGREE: f64 = 1e-9;

/// The expression text of one `gamma` entry (a number is a constant shape).
fn expression(x: &Num) -> String {
    match x {
        Num::Int(i) => format!("{i}"),
        Num::Float(f) => format!("{f:?}"),
        Num::Expr(s) => s.clone(),
    }
}

/// Parse and validate `[gait]`, and put its shape at t = 0 into `initial` (where `[initial]`
/// gives no shape) or check that they agree.
pub(super) fn gait_of(
    v: &FileValues,
    raw: &RawGait,
    ini: &RawInitial,
    ring: &Ring,
    initial: &mut InitialCondition,
    variants: &[Variant],
) -> Result<ScenarioGait> {
    let gamma = raw
        .gamma
        .as_ref()
        .ok_or_else(|| v.err("gait.gamma", "missing"))?;
    let period = v.required("gait.period", &raw.period)?;
    let gait =
        Gait::new(ring.n, gamma.iter().map(expression).collect(), period).map_err(|e| match e {
            Error::Input { key, reason, .. } => v.err(&format!("gait.{key}"), reason),
            e => e,
        })?;
    if ini.energy_from.is_some() {
        return Err(v.err("gait", "a gait cannot be combined with initial.energy_from"));
    }
    let rates_given =
        ini.theta_dot.is_some() || ini.gamma_dot.is_some() || ini.center_dot.is_some();
    if ini.zero_momentum == Some(true) && rates_given {
        return Err(v.err(
            "initial.zero_momentum",
            "with a gait, zero momentum is the default when no velocities are given",
        ));
    }
    if variants.contains(&Variant::Locked) {
        return Err(v.err("compare.variants", "a ring with a gait cannot be locked"));
    }
    let shape = gait
        .shape(0.0)
        .map_err(|e| v.err("gait.gamma", e.to_string()))?;
    let shape_given = ini.theta.is_some() || ini.gamma.is_some();
    let (o, modes) = (ring.offset(), ring.modes());
    let mut free = initial.q[..o].to_vec();
    free.push((0..ring.n).map(|i| modes[(i, 0)] * initial.q[o + i]).sum());
    agree(v, ring, &mut initial.q, &shape.g, shape_given, "shape")?;
    agree(v, ring, &mut initial.qdot, &shape.gd, rates_given, "rate")?;
    ring.check_overlap(&initial.q)
        .map_err(|e| v.err("gait.gamma", format!("at t = 0: {e}")))?;
    Ok(ScenarioGait {
        gait,
        rates_given,
        free,
    })
}

/// The shape components `V_sᵀ Θ` of `q` (or `q̇`) must equal `target` when `given`; else they
/// are set to it (`Θ += V_s target`, the rigid part kept).
fn agree(
    v: &FileValues,
    ring: &Ring,
    q: &mut [f64],
    target: &[f64],
    given: bool,
    what: &str,
) -> Result<()> {
    let (n, o) = (ring.n, ring.offset());
    let modes = ring.modes();
    for (k, &g) in target.iter().enumerate() {
        let col = modes.column(k + 1);
        let have: f64 = (0..n).map(|i| col[i] * q[o + i]).sum();
        if given {
            if (have - g).abs() > AGREE * (1.0 + g.abs()) {
                return Err(v.err(
                    "gait.gamma",
                    format!(
                        "the gait's {what} of Γ{} at t = 0 is {g} but [initial] gives {have}",
                        k + 2
                    ),
                ));
            }
        } else {
            for i in 0..n {
                q[o + i] += col[i] * (g - have);
            }
        }
    }
    Ok(())
}
