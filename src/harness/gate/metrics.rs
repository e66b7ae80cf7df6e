//! The gated metrics: one typed key per metric (the `max` and `track` keys of `gates.toml`), and
//! its value on a finished run.
//!
//! - `energy_rel`: `max |E − E₀|/|E₀|` over every step;
//! - `energy_growth`: `max |E − E₀|` over the samples of the second half of the run divided by its
//!   maximum over the first half: about 1 when the energy error stays bounded (symplectic
//!   methods), about 2 when it drifts linearly (RK45);
//! - `h`, `px`, `py`: `max |Δh|`, `max |Δp_x|`, `max |Δp_y|` over every step (p only for a free ring);
//! - `p0`: `|p(0)|` of fluid + bodies (fig. 11's convention check);
//! - `closed_form`: `max_k max_i |Γ_i(t_k) − Γ_i^exact(t_k)|` for the decoupled fixed ring with equal
//!   radii and uniform springs (`Γ̈_i + λ_i Γ_i = 0`, docs/model.md);
//! - `energy_balance`: a gait's `max |E − E0 − W| / max(max |W|, |E0|)` over every step
//!   (docs/model.md §8; undefined without a gait);
//! - `steps`, `rhs_evals`, `newton_iterations`: cost.

use crate::harness::analysis;
use crate::harness::run::RunResult;
use serde::{Deserialize, Serialize};

/// A gated metric.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    Serialize,
    Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "snake_case")]
#[value(rename_all = "snake_case")]
pub enum Metric {
    /// `max |E − E₀|/|E₀|` over every step.
    EnergyRel,
    /// Second-half over first-half energy error.
    EnergyGrowth,
    /// `max |Δh|`.
    H,
    /// `max |Δp_x|`.
    Px,
    /// `max |Δp_y|`.
    Py,
    /// `|p(0)|`.
    P0,
    /// Error against the closed form of the decoupled fixed ring.
    ClosedForm,
    /// A gait's energy balance `max |E − E0 − W| / scale`.
    EnergyBalance,
    /// Accepted steps.
    Steps,
    /// Right-hand side evaluations.
    RhsEvals,
    /// Newton iterations.
    NewtonIterations,
}

impl Metric {
    /// Every metric, in table order.
    pub const ALL: [Metric; 11] = [
        Metric::EnergyRel,
        Metric::EnergyGrowth,
        Metric::H,
        Metric::Px,
        Metric::Py,
        Metric::P0,
        Metric::ClosedForm,
        Metric::EnergyBalance,
        Metric::Steps,
        Metric::RhsEvals,
        Metric::NewtonIterations,
    ];

    /// The key in `gates.toml` and `baselines.toml`.
    pub fn name(self) -> &'static str {
        match self {
            Metric::EnergyRel => "energy_rel",
            Metric::EnergyGrowth => "energy_growth",
            Metric::H => "h",
            Metric::Px => "px",
            Metric::Py => "py",
            Metric::P0 => "p0",
            Metric::ClosedForm => "closed_form",
            Metric::EnergyBalance => "energy_balance",
            Metric::Steps => "steps",
            Metric::RhsEvals => "rhs_evals",
            Metric::NewtonIterations => "newton_iterations",
        }
    }

    /// Cost metrics are compared with `cost_factor` (no theory, only regression).
    pub fn is_cost(self) -> bool {
        matches!(
            self,
            Metric::Steps | Metric::RhsEvals | Metric::NewtonIterations
        )
    }

    /// Whether the metric needs a free ring (linear momentum).
    pub fn needs_free_ring(self) -> bool {
        matches!(self, Metric::Px | Metric::Py | Metric::P0)
    }

    /// The value for a finished run (`None` when undefined for it).
    pub fn value(self, r: &RunResult) -> Option<f64> {
        let s = &r.summary;
        let inv = &s.invariants;
        Some(match self {
            Metric::EnergyRel => inv.max_rel_drift.energy,
            Metric::EnergyGrowth => energy_growth(r),
            Metric::H => inv.max_abs_drift.h,
            Metric::Px => inv.max_abs_drift.px?,
            Metric::Py => inv.max_abs_drift.py?,
            Metric::P0 => {
                let p = &r.output.initial.total;
                p.px?.hypot(p.py?)
            }
            Metric::ClosedForm => closed_form_error(r),
            Metric::EnergyBalance => s.gait.as_ref()?.energy_balance_error,
            Metric::Steps => s.stats.steps as f64,
            Metric::RhsEvals => s.stats.rhs_evals as f64,
            Metric::NewtonIterations => s.stats.newton_iterations as f64,
        })
    }
}

impl std::fmt::Display for Metric {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// `max_k max_i |Γ_i(t_k) − Γ_i^exact(t_k)|` for a decoupled fixed ring.
pub fn closed_form_error(r: &RunResult) -> f64 {
    let ring = &r.spec.scenario.ring;
    let lam = ring.mode_frequencies_squared();
    let g = analysis::gamma(r);
    let gd = analysis::gamma_dot(r);
    let t = analysis::times(r);
    let mut err: f64 = 0.0;
    for i in 0..ring.n {
        let (g0, v0) = (g[i][0], gd[i][0]);
        let w = lam[i].sqrt();
        for (k, tk) in t.iter().enumerate() {
            let exact = if w > 0.0 {
                g0 * (w * tk).cos() + v0 / w * (w * tk).sin()
            } else {
                g0 + v0 * tk
            };
            err = err.max((g[i][k] - exact).abs());
        }
    }
    err
}

/// `max_{t > T/2} |E − E₀| / max_{t ≤ T/2} |E − E₀|` over the samples.
pub fn energy_growth(r: &RunResult) -> f64 {
    let e0 = r.output.initial.total.energy;
    let half = 0.5 * r.spec.t_end;
    let (mut a, mut b) = (0.0f64, 0.0f64);
    for s in &r.output.samples {
        let d = (s.obs.total.energy - e0).abs();
        if s.t <= half {
            a = a.max(d);
        } else {
            b = b.max(d);
        }
    }
    b / a.max(f64::MIN_POSITIVE)
}
