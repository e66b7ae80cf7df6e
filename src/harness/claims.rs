//! Verdicts on the paper's captions (MODEL.md §7): each figure's claim is split into checks, each
//! check compares one number computed from the runs with a stated threshold, and the verdict is
//! `reproduced` (every check passes), `partly reproduced` (some do), `not reproduced` (none do) or
//! `not testable` (a run it needs failed or is missing).
//!
//! Every threshold is a named constant below and is printed with the check. Paths are smoothed
//! over windows of a tenth of the run ([`analysis::path_stats`]); "net displacement" `D` is the
//! distance between the mean centre-of-mass position over the first and over the last tenth.
//! Rules are chosen per scenario name ([`rule_for`]); a scenario without a rule is reported as
//! "no rule", never as reproduced.

use super::analysis::{self, Point};
use super::run::RunResult;
use super::scenario::Scenario;
use super::sweep::Results;
use crate::model::{LockedMomentum, Variant};
use serde::Serialize;
use std::f64::consts::FRAC_PI_2;

/// Net displacement `D` (units a, cylinder radii) at or above which a ring counts as locomoting.
pub const MOVES: f64 = 1.0;
/// Net displacement below which a ring counts as staying in place.
pub const STAYS: f64 = 0.5;
/// Turning angle (degrees) between the first and last thirds of a smoothed path at or above
/// which the path counts as curved.
pub const CURVED_DEG: f64 = 15.0;
/// Turning angle below which a path counts as straight.
pub const STRAIGHT_DEG: f64 = 5.0;
/// Net rotation `ε |ΔΘ̄|` (radians) at or above which a free ring counts as rotating.
pub const ROTATES_RAD: f64 = FRAC_PI_2;
/// Two paths differ when their largest distance at equal times is at least this fraction of the
/// coupled path's smoothed length.
pub const DIFFERS: f64 = 0.2;
/// Fixed ring: `|⟨Γ1⟩|` over the last tenth (units a) at or above which the ring has rotated.
pub const NET_ROTATION: f64 = 1e-3;
/// "Grows": `|⟨Γ1⟩_last tenth| ≥ GROWTH · |⟨Γ1⟩_[0.45, 0.55] t_end|` (a linear drift gives 1.9,
/// a bounded oscillation about 1).
pub const GROWTH: f64 = 1.5;
/// "Stays at zero": the decoupled `max |Γ1|` is at most this fraction of the coupled `|⟨Γ1⟩|`.
pub const ZERO_FRACTION: f64 = 1e-2;
/// "Bounded" (fig. 4b): the drift `⟨Γ1⟩_last − ⟨Γ1⟩_first` is at most this fraction of the
/// fig. 4a drift (same energy, model and method) ...
pub const BOUNDED_VS_UNBOUNDED: f64 = 0.1;
/// ... and at most this fraction of the range of Γ1 (the drift stays inside the oscillation).
pub const BOUNDED_VS_RANGE: f64 = 0.5;
/// Fig. 3 running-mean window T (the paper's T = 5.2).
pub const FIG3_WINDOW: f64 = 5.2;
/// Fig. 3: total `h` counts as conserved at zero when `max |h_Γ| ≤ H_ZERO · max |h_rot|`.
pub const H_ZERO: f64 = 1e-6;
/// Fig. 3: `h_rot` oscillates when half its range is at least this multiple of its mean.
pub const OSCILLATES: f64 = 10.0;
/// Fig. 3: the running mean `h̄_rot` has a net drift when it keeps the sign of its average for at
/// least this fraction of the time.
pub const NET_SIGN: f64 = 0.75;
/// Fig. 8: a total counts as conserved when its largest deviation over every step is at most
/// this times `max(1, |initial value|)` (relative for E).
pub const CONSERVED: f64 = 1e-6;
/// Fig. 8: a body-only part is exchanged with the fluid when its range is at least this times
/// the quantity's scale `max(|total|, max |body part|, 1e-12)`; coupled and decoupled body parts
/// differ when their largest difference is at least this times the scale.
pub const EXCHANGED: f64 = 1e-2;
/// Fig. 6: a drift is steady when the least-squares line explains this fraction of the variance.
pub const STEADY_R2: f64 = 0.9;
/// Fig. 10: the rigid-rotation mode "changes" when `max Γ1 − min Γ1 ≥` this (units a).
pub const GAMMA_CHANGES: f64 = 0.1;
/// Fig. 11 caption: total linear momentum near zero, `|p(0)| < 2e-3` (MODEL.md §5).
pub const P_NEAR_ZERO: f64 = 2e-3;

/// Outcome of a claim.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    Reproduced,
    PartlyReproduced,
    NotReproduced,
    NotTestable,
    NoRule,
}

impl Verdict {
    pub fn label(self) -> &'static str {
        match self {
            Verdict::Reproduced => "reproduced",
            Verdict::PartlyReproduced => "partly reproduced",
            Verdict::NotReproduced => "NOT reproduced",
            Verdict::NotTestable => "not testable",
            Verdict::NoRule => "no rule",
        }
    }
}

/// One comparison of a number with its threshold.
#[derive(Debug, Clone, Serialize)]
pub struct Check {
    /// What the caption asserts, in words.
    pub claim: String,
    /// The quantity and its value(s), e.g. `D(coupled) = 4.562`.
    pub value: String,
    /// The threshold, e.g. `≥ 1`.
    pub rule: String,
    pub pass: bool,
}

/// A named number a verdict rests on (compared between added-mass models in the report).
#[derive(Debug, Clone, Serialize)]
pub struct Metric {
    pub name: String,
    pub value: f64,
}

/// The verdict on one figure for one method, coupled model and locked mapping.
#[derive(Debug, Clone, Serialize)]
pub struct Assessment {
    pub scenario: String,
    pub method: String,
    pub added_mass: String,
    /// The locked mapping, for rules that use the locked variant.
    pub locked: Option<LockedMomentum>,
    pub verdict: Verdict,
    pub checks: Vec<Check>,
    pub metrics: Vec<Metric>,
    /// Why the claim could not be tested.
    pub error: Option<String>,
}

impl Assessment {
    /// `net displacement: coupled 4.562 (≥ 1 ✓), … → partly reproduced`.
    pub fn sentence(&self) -> String {
        if let Some(e) = &self.error {
            return format!("not testable: {e}");
        }
        let parts: Vec<String> = self
            .checks
            .iter()
            .map(|c| {
                format!(
                    "{} ({} {})",
                    c.value,
                    c.rule,
                    if c.pass { "✓" } else { "✗" }
                )
            })
            .collect();
        format!("{} → {}", parts.join("; "), self.verdict.label())
    }
}

/// The test applied to a figure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rule {
    /// Fig. 2: coupled fixed ring acquires a growing net rotation Γ1, decoupled Γ1 stays zero.
    NetRotation,
    /// Fig. 3: total h stays zero, h_rot oscillates about a running mean of one sign.
    AngularMomentumSplit,
    /// Fig. 4a: Γ1 keeps growing over the long run.
    UnboundedRotation,
    /// Fig. 4b: Γ1 stays bounded compared with the scenario named here (fig. 4a).
    BoundedRotation { unbounded: &'static str },
    /// Fig. 5: coupled ring locomotes, decoupled and locked rings stay in place.
    Locomotion,
    /// Fig. 7: coupling is "advantageous to the net displacement": the coupled ring locomotes,
    /// the decoupled one does not, and the coupled ring gets farther than the rigid (locked) one.
    CouplingHelps,
    /// Fig. 6: x of the centre of mass and of the ring centre drift steadily (coupled), not
    /// (decoupled).
    SteadyDrift,
    /// Fig. 8: totals conserved, body parts exchanged with the fluid and unlike the decoupled ones.
    Exchange,
    /// Fig. 9: curved coupled path, different from the locked one; ring centre unlike decoupled.
    CurvedPath,
    /// Fig. 10: coupled path curved and Γ1 changes; locked path straight.
    CurvedAndRotating,
    /// Fig. 11: coupled ring rotates in place, locked ring translates; |p(0)| near zero.
    RotatesInPlace,
    /// Fig. 12: coupled ring translates, locked ring rotates in place.
    Translates,
}

/// The rule for a scenario name (the paper's figure), if there is one.
pub fn rule_for(name: &str) -> Option<Rule> {
    Some(match name {
        "fig02" => Rule::NetRotation,
        "fig03" => Rule::AngularMomentumSplit,
        "fig04a" => Rule::UnboundedRotation,
        "fig04b" => Rule::BoundedRotation {
            unbounded: "fig04a",
        },
        "fig05" => Rule::Locomotion,
        "fig07" => Rule::CouplingHelps,
        "fig06" => Rule::SteadyDrift,
        "fig08" => Rule::Exchange,
        "fig09" => Rule::CurvedPath,
        "fig10" => Rule::CurvedAndRotating,
        "fig11" => Rule::RotatesInPlace,
        "fig12" => Rule::Translates,
        _ => return None,
    })
}

impl Rule {
    /// Whether the rule reads the locked variant (then it is evaluated per locked mapping).
    pub fn uses_locked(self) -> bool {
        matches!(
            self,
            Rule::Locomotion
                | Rule::CouplingHelps
                | Rule::CurvedPath
                | Rule::CurvedAndRotating
                | Rule::RotatesInPlace
                | Rule::Translates
        )
    }

    /// The rule in words with its thresholds (printed in the report).
    pub fn describe(self) -> String {
        match self {
            Rule::NetRotation => format!(
                "coupled |⟨Γ1⟩| over the last tenth ≥ {NET_ROTATION:e}; it grows: |⟨Γ1⟩_last tenth| ≥ {GROWTH} |⟨Γ1⟩ over [0.45, 0.55] t_end|; decoupled max |Γ1| ≤ {ZERO_FRACTION:e} × coupled |⟨Γ1⟩|"
            ),
            Rule::AngularMomentumSplit => format!(
                "coupled run, h_Γ = ∂L/∂Γ̇1, h_rot = (VᵀMV)₁₁Γ̇1, h̄_rot its forward running mean over T = {FIG3_WINDOW}: max |h_Γ| ≤ {H_ZERO:e} max |h_rot|; half the range of h_rot ≥ {OSCILLATES} |⟨h_rot⟩|; h̄_rot has the sign of its average ≥ {NET_SIGN} of the time"
            ),
            Rule::UnboundedRotation => format!(
                "coupled |⟨Γ1⟩_last tenth| ≥ {NET_ROTATION:e} and ≥ {GROWTH} |⟨Γ1⟩ over [0.45, 0.55] t_end|; decoupled max |Γ1| ≤ {ZERO_FRACTION:e} × coupled"
            ),
            Rule::BoundedRotation { unbounded } => format!(
                "drift δ = ⟨Γ1⟩_last tenth − ⟨Γ1⟩_first tenth: |δ| ≤ {BOUNDED_VS_UNBOUNDED} |δ({unbounded})| (same E(0), model, method) and |δ| ≤ {BOUNDED_VS_RANGE} (max Γ1 − min Γ1); E(0) equal to {unbounded}'s within 1e-9"
            ),
            Rule::Locomotion => format!(
                "net displacement D of the centre of mass (first vs last tenth): coupled D ≥ {MOVES}; decoupled D < {STAYS}; locked D < {STAYS}"
            ),
            Rule::CouplingHelps => format!(
                "net displacement D of the centre of mass (first vs last tenth): coupled D ≥ {MOVES}; decoupled D < {STAYS}; coupled D > locked D"
            ),
            Rule::SteadyDrift => format!(
                "least-squares line x ≈ a + b t: drift b·t_end of the coupled centre of mass and ring centre ≥ {MOVES} in magnitude with R² ≥ {STEADY_R2}; decoupled |b·t_end| < {STAYS}"
            ),
            Rule::Exchange => format!(
                "coupled totals E, h, p_x, p_y conserved: max deviation over every step ≤ {CONSERVED:e} × max(1, |value|) (E relative); each body part's range ≥ {EXCHANGED:e} × scale; coupled and decoupled body parts differ by ≥ {EXCHANGED:e} × scale (scale = max(|total|, max |body|))"
            ),
            Rule::CurvedPath => format!(
                "coupled centre-of-mass path curved: D ≥ {STAYS} and turning ≥ {CURVED_DEG}°; it differs from the locked path: max distance at equal t ≥ {DIFFERS} × its smoothed length; coupled ring-centre path differs from the decoupled one by the same measure"
            ),
            Rule::CurvedAndRotating => format!(
                "coupled centre-of-mass path curved: D ≥ {STAYS} and turning ≥ {CURVED_DEG}°; coupled Γ1 = √n Θ̄ changes: max − min ≥ {GAMMA_CHANGES}; locked path straight: D ≥ {STAYS} and turning < {STRAIGHT_DEG}°"
            ),
            Rule::RotatesInPlace => format!(
                "coupled: net rotation ε|ΔΘ̄| ≥ π/2 rad and D < {STAYS}; locked: D ≥ {MOVES}; |p(0)| (fluid + bodies) < {P_NEAR_ZERO:e}"
            ),
            Rule::Translates => format!(
                "coupled D ≥ {MOVES}; locked D < {STAYS} and net rotation ε|ΔΘ̄| ≥ π/2 rad"
            ),
        }
    }
}

/// What a rule reads: runs of one scenario under one method, coupled model and locked mapping.
pub struct Ctx<'a> {
    pub results: &'a Results<'a>,
    pub scenario: &'a Scenario,
    pub method: &'a str,
    pub added_mass: &'a str,
    pub mapping: LockedMomentum,
}

type R<T> = std::result::Result<T, String>;

impl Ctx<'_> {
    fn run_of(&self, scenario: &str, v: Variant) -> R<&RunResult> {
        let label = super::sweep::variant_label(v, (v == Variant::Locked).then_some(self.mapping));
        match self
            .results
            .get(scenario, self.method, self.added_mass, v, self.mapping)
        {
            None => Err(format!("no {label} run of {scenario}")),
            Some(o) if o.capped.is_some() => Err(format!(
                "the {label} run of {scenario} was capped at t = {} of {} (report budget)",
                o.spec.t_end, o.spec.scenario.t_end
            )),
            Some(o) => match &o.result {
                Ok(r) => Ok(r),
                Err(e) => Err(format!("the {label} run of {scenario} failed: {e}")),
            },
        }
    }

    fn run(&self, v: Variant) -> R<&RunResult> {
        self.run_of(&self.scenario.name, v)
    }
}

struct Builder {
    checks: Vec<Check>,
    metrics: Vec<Metric>,
}

impl Builder {
    fn check(&mut self, claim: &str, value: String, rule: String, pass: bool) {
        self.checks.push(Check {
            claim: claim.into(),
            value,
            rule,
            pass,
        });
    }

    fn metric(&mut self, name: &str, value: f64) {
        self.metrics.push(Metric {
            name: name.into(),
            value,
        });
    }
}

/// Format a number for a verdict line: 4 significant digits, exponent when small or large.
pub fn num(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else if !x.is_finite() {
        format!("{x}")
    } else if x.abs() >= 1e-3 && x.abs() < 1e5 {
        let digits = (3 - x.abs().log10().floor() as i32).max(0) as usize;
        format!("{x:.digits$}")
    } else {
        format!("{x:.3e}")
    }
}

/// Evaluate `rule` in `cx`.
pub fn assess(rule: Rule, cx: &Ctx) -> Assessment {
    let mut b = Builder {
        checks: Vec::new(),
        metrics: Vec::new(),
    };
    let r = evaluate(rule, cx, &mut b);
    let (verdict, error) = match r {
        Err(e) => (Verdict::NotTestable, Some(e)),
        Ok(()) => {
            let pass = b.checks.iter().filter(|c| c.pass).count();
            let v = if pass == b.checks.len() {
                Verdict::Reproduced
            } else if pass == 0 {
                Verdict::NotReproduced
            } else {
                Verdict::PartlyReproduced
            };
            (v, None)
        }
    };
    Assessment {
        scenario: cx.scenario.name.clone(),
        method: cx.method.into(),
        added_mass: cx.added_mass.into(),
        locked: rule.uses_locked().then_some(cx.mapping),
        verdict,
        checks: if error.is_some() {
            Vec::new()
        } else {
            b.checks
        },
        metrics: if error.is_some() {
            Vec::new()
        } else {
            b.metrics
        },
        error,
    }
}

fn gamma1(r: &RunResult) -> (Vec<f64>, Vec<f64>) {
    (
        analysis::times(r),
        analysis::gamma(r).into_iter().next().unwrap_or_default(),
    )
}

/// `(⟨Γ1⟩ last tenth, ⟨Γ1⟩ over [0.45, 0.55], ⟨Γ1⟩ first tenth)`.
fn gamma1_windows(r: &RunResult) -> (f64, f64, f64) {
    let (t, g) = gamma1(r);
    let te = r.spec.t_end;
    (
        analysis::window_mean(&t, &g, 0.9 * te, te),
        analysis::window_mean(&t, &g, 0.45 * te, 0.55 * te),
        analysis::window_mean(&t, &g, 0.0, 0.1 * te),
    )
}

fn com_stats(r: &RunResult, p: Point) -> analysis::PathStats {
    analysis::path_stats(&analysis::times(r), &analysis::path(r, p))
}

/// Net rotation `ε (⟨Θ̄⟩_last tenth − ⟨Θ̄⟩_first tenth)` in radians.
pub fn net_rotation(r: &RunResult) -> f64 {
    let t = analysis::times(r);
    let th = analysis::mean_theta(r);
    let te = r.spec.t_end;
    r.spec.scenario.ring.epsilon
        * (analysis::window_mean(&t, &th, 0.9 * te, te)
            - analysis::window_mean(&t, &th, 0.0, 0.1 * te))
}

fn curved(s: &analysis::PathStats) -> bool {
    s.displacement >= STAYS && s.turning_deg.is_some_and(|a| a.abs() >= CURVED_DEG)
}

fn turning(s: &analysis::PathStats) -> String {
    s.turning_deg
        .map(|a| format!("{a:.1}°"))
        .unwrap_or_else(|| "undefined".into())
}

fn evaluate(rule: Rule, cx: &Ctx, b: &mut Builder) -> R<()> {
    use Variant::*;
    match rule {
        Rule::NetRotation | Rule::UnboundedRotation => {
            let c = cx.run(Coupled)?;
            let d = cx.run(Decoupled)?;
            let (last, mid, _) = gamma1_windows(c);
            let dmax = analysis::max_abs(&gamma1(d).1);
            b.metric("coupled ⟨Γ1⟩ last tenth", last);
            b.metric("decoupled max |Γ1|", dmax);
            b.check(
                "the coupled ring rotates",
                format!("|⟨Γ1⟩_last| = {}", num(last.abs())),
                format!("≥ {NET_ROTATION:e}"),
                last.abs() >= NET_ROTATION,
            );
            let ratio = last.abs() / mid.abs().max(1e-300);
            b.metric("growth ratio", ratio);
            b.check(
                "the rotation keeps growing",
                format!(
                    "|⟨Γ1⟩_last| / |⟨Γ1⟩_mid| = {} / {} = {}",
                    num(last.abs()),
                    num(mid.abs()),
                    num(ratio)
                ),
                format!("≥ {GROWTH}"),
                ratio >= GROWTH,
            );
            b.check(
                "the decoupled ring's Γ1 stays at zero",
                format!("decoupled max |Γ1| = {}", num(dmax)),
                format!("≤ {ZERO_FRACTION:e} × {}", num(last.abs())),
                dmax <= ZERO_FRACTION * last.abs(),
            );
        }
        Rule::AngularMomentumSplit => {
            let c = cx.run(Coupled)?;
            let t = analysis::times(c);
            let (hg, hr) = analysis::angular_momentum_split(c).map_err(|e| e.to_string())?;
            let hmax = analysis::max_abs(&hg);
            let rmax = analysis::max_abs(&hr);
            b.metric("max |h_Γ|", hmax);
            b.metric("max |h_rot|", rmax);
            b.check(
                "total angular momentum stays zero",
                format!("max |h_Γ| = {}", num(hmax)),
                format!("≤ {H_ZERO:e} × max |h_rot| = {}", num(H_ZERO * rmax)),
                hmax <= H_ZERO * rmax,
            );
            let mean = hr.iter().sum::<f64>() / hr.len().max(1) as f64;
            let half_range = 0.5 * analysis::range(&hr);
            b.metric("⟨h_rot⟩", mean);
            b.metric("half range of h_rot", half_range);
            b.check(
                "h_rot oscillates",
                format!(
                    "half range {} vs |⟨h_rot⟩| = {}",
                    num(half_range),
                    num(mean.abs())
                ),
                format!("≥ {OSCILLATES} ×"),
                half_range >= OSCILLATES * mean.abs(),
            );
            let rm = analysis::running_mean(&t, &hr, FIG3_WINDOW);
            let avg = rm.iter().map(|p| p.1).sum::<f64>() / rm.len().max(1) as f64;
            let same =
                rm.iter().filter(|p| p.1 * avg > 0.0).count() as f64 / rm.len().max(1) as f64;
            b.metric("⟨h̄_rot⟩", avg);
            b.metric("fraction of time h̄_rot has the sign of its average", same);
            b.check(
                "its running mean has a net (non-zero) drift",
                format!(
                    "h̄_rot has the sign of ⟨h̄_rot⟩ = {} for a fraction {} of t",
                    num(avg),
                    num(same)
                ),
                format!("≥ {NET_SIGN}"),
                same >= NET_SIGN && avg != 0.0,
            );
        }
        Rule::BoundedRotation { unbounded } => {
            let c = cx.run(Coupled)?;
            let u = cx.run_of(unbounded, Coupled)?;
            let (last, _, first) = gamma1_windows(c);
            let (ulast, _, ufirst) = gamma1_windows(u);
            let (drift, udrift) = (last - first, ulast - ufirst);
            let rng = analysis::range(&gamma1(c).1);
            b.metric("drift of Γ1", drift);
            b.metric(&format!("drift of Γ1 in {unbounded}"), udrift);
            b.metric("range of Γ1", rng);
            b.check(
                &format!("the rotation stays small compared with {unbounded}"),
                format!(
                    "|δ| = {} vs |δ({unbounded})| = {}",
                    num(drift.abs()),
                    num(udrift.abs())
                ),
                format!("≤ {BOUNDED_VS_UNBOUNDED} ×"),
                drift.abs() <= BOUNDED_VS_UNBOUNDED * udrift.abs(),
            );
            b.check(
                "Γ1 oscillates without net drift",
                format!("|δ| = {} vs range {}", num(drift.abs()), num(rng)),
                format!("≤ {BOUNDED_VS_RANGE} ×"),
                drift.abs() <= BOUNDED_VS_RANGE * rng,
            );
            let (e, eu) = (
                c.summary.invariants.initial.energy,
                u.summary.invariants.initial.energy,
            );
            b.check(
                &format!("started with the energy of {unbounded}"),
                format!("E(0) = {} vs {}", num(e), num(eu)),
                "equal within 1e-9 relative".into(),
                (e - eu).abs() <= 1e-9 * eu.abs(),
            );
        }
        Rule::Locomotion | Rule::CouplingHelps => {
            let dc = com_stats(cx.run(Coupled)?, Point::CentreOfMass).displacement;
            let dd = com_stats(cx.run(Decoupled)?, Point::CentreOfMass).displacement;
            let dl = com_stats(cx.run(Locked)?, Point::CentreOfMass).displacement;
            b.metric("D coupled", dc);
            b.metric("D decoupled", dd);
            b.metric("D locked", dl);
            b.check(
                "the coupled ring locomotes",
                format!("D(coupled) = {}", num(dc)),
                format!("≥ {MOVES}"),
                dc >= MOVES,
            );
            b.check(
                "the decoupled ring stays in place",
                format!("D(decoupled) = {}", num(dd)),
                format!("< {STAYS}"),
                dd < STAYS,
            );
            if rule == Rule::Locomotion {
                b.check(
                    "the locked ring stays in place",
                    format!("D(locked, {}) = {}", cx.mapping.name(), num(dl)),
                    format!("< {STAYS}"),
                    dl < STAYS,
                );
            } else {
                b.check(
                    "coupling beats the rigid body",
                    format!(
                        "D(coupled) = {} vs D(locked, {}) = {}",
                        num(dc),
                        cx.mapping.name(),
                        num(dl)
                    ),
                    "coupled > locked".into(),
                    dc > dl,
                );
            }
        }
        Rule::SteadyDrift => {
            let c = cx.run(Coupled)?;
            let d = cx.run(Decoupled)?;
            for p in [Point::CentreOfMass, Point::RingCentre] {
                let (t, x) = xs(c, p);
                let (slope, _, r2) = analysis::linear_fit(&t, &x);
                let drift = slope * c.spec.t_end;
                b.metric(&format!("coupled x drift ({})", p.label()), drift);
                b.check(
                    &format!("the coupled {} drifts steadily in x", p.label()),
                    format!("b·t_end = {}, R² = {}", num(drift), num(r2)),
                    format!("|b·t_end| ≥ {MOVES}, R² ≥ {STEADY_R2}"),
                    drift.abs() >= MOVES && r2 >= STEADY_R2,
                );
            }
            for p in [Point::CentreOfMass, Point::RingCentre] {
                let (t, x) = xs(d, p);
                let drift = analysis::linear_fit(&t, &x).0 * d.spec.t_end;
                b.metric(&format!("decoupled x drift ({})", p.label()), drift);
                b.check(
                    &format!("the decoupled {} does not drift", p.label()),
                    format!("b·t_end = {}", num(drift)),
                    format!("|·| < {STAYS}"),
                    drift.abs() < STAYS,
                );
            }
        }
        Rule::Exchange => {
            let c = cx.run(Coupled)?;
            let d = cx.run(Decoupled)?;
            let inv = &c.summary.invariants;
            let quantities: [(&str, InvariantOf); 4] = [
                ("E", |i| Some(i.energy)),
                ("h", |i| Some(i.h)),
                ("p_x", |i| i.px),
                ("p_y", |i| i.py),
            ];
            let drifts = [
                Some(inv.max_rel_drift.energy),
                Some(inv.max_abs_drift.h),
                inv.max_abs_drift.px,
                inv.max_abs_drift.py,
            ];
            for ((name, get), drift) in quantities.iter().zip(drifts) {
                let (Some(tot0), Some(drift)) = (get(&c.output.initial.total), drift) else {
                    continue;
                };
                let scale = if *name == "E" {
                    1.0
                } else {
                    tot0.abs().max(1.0)
                };
                b.metric(&format!("max deviation of total {name}"), drift);
                b.check(
                    &format!("total {name} is conserved"),
                    format!(
                        "max |Δ{name}|{} = {}",
                        if *name == "E" { "/E₀" } else { "" },
                        num(drift)
                    ),
                    format!("≤ {}", num(CONSERVED * scale)),
                    drift <= CONSERVED * scale,
                );
            }
            for (name, get) in quantities.iter() {
                let body: Vec<f64> = c
                    .output
                    .samples
                    .iter()
                    .filter_map(|s| get(&s.obs.body))
                    .collect();
                let Some(tot0) = get(&c.output.initial.total) else {
                    continue;
                };
                let scale = tot0.abs().max(analysis::max_abs(&body)).max(1e-12);
                let rng = analysis::range(&body);
                b.metric(&format!("range of body {name} / scale"), rng / scale);
                b.check(
                    &format!("body-only {name} is exchanged with the fluid"),
                    format!("range of body {name} {} (scale {})", num(rng), num(scale)),
                    format!("≥ {EXCHANGED:e} × scale"),
                    rng >= EXCHANGED * scale,
                );
                let bd: Vec<f64> = d
                    .output
                    .samples
                    .iter()
                    .filter_map(|s| get(&s.obs.body))
                    .collect();
                let diff = body
                    .iter()
                    .zip(&bd)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                b.check(
                    &format!("the decoupled body {name} differs"),
                    format!("max |body {name}: coupled − decoupled| = {}", num(diff)),
                    format!("≥ {EXCHANGED:e} × scale"),
                    diff >= EXCHANGED * scale,
                );
            }
        }
        Rule::CurvedPath => {
            let c = cx.run(Coupled)?;
            let l = cx.run(Locked)?;
            let d = cx.run(Decoupled)?;
            let sc = com_stats(c, Point::CentreOfMass);
            let sl = com_stats(l, Point::CentreOfMass);
            b.metric("D coupled", sc.displacement);
            b.metric("turning coupled (deg)", sc.turning_deg.unwrap_or(0.0));
            b.metric("D locked", sl.displacement);
            b.metric("turning locked (deg)", sl.turning_deg.unwrap_or(0.0));
            b.check(
                "the coupled centre of mass follows a curved path",
                format!("D = {}, turning {}", num(sc.displacement), turning(&sc)),
                format!("D ≥ {STAYS}, |turning| ≥ {CURVED_DEG}°"),
                curved(&sc),
            );
            let diff = analysis::path_difference(
                &analysis::path(c, Point::CentreOfMass),
                &analysis::path(l, Point::CentreOfMass),
            );
            b.metric("max |com coupled − com locked|", diff);
            b.check(
                "unlike the locked ring",
                format!(
                    "max distance {} vs smoothed length {} (locked: D = {}, turning {})",
                    num(diff),
                    num(sc.length),
                    num(sl.displacement),
                    turning(&sl)
                ),
                format!("≥ {DIFFERS} × length"),
                diff >= DIFFERS * sc.length,
            );
            let rc = com_stats(c, Point::RingCentre);
            let diff = analysis::path_difference(
                &analysis::path(c, Point::RingCentre),
                &analysis::path(d, Point::RingCentre),
            );
            b.metric("max |ring coupled − ring decoupled|", diff);
            b.check(
                "the decoupled ring centre's path differs",
                format!(
                    "max distance {} vs smoothed length {}",
                    num(diff),
                    num(rc.length)
                ),
                format!("≥ {DIFFERS} × length"),
                diff >= DIFFERS * rc.length,
            );
        }
        Rule::CurvedAndRotating => {
            let c = cx.run(Coupled)?;
            let l = cx.run(Locked)?;
            let sc = com_stats(c, Point::CentreOfMass);
            let sl = com_stats(l, Point::CentreOfMass);
            b.metric("D coupled", sc.displacement);
            b.metric("turning coupled (deg)", sc.turning_deg.unwrap_or(0.0));
            b.metric("turning locked (deg)", sl.turning_deg.unwrap_or(0.0));
            b.check(
                "the coupled ring moves along a curved path",
                format!("D = {}, turning {}", num(sc.displacement), turning(&sc)),
                format!("D ≥ {STAYS}, |turning| ≥ {CURVED_DEG}°"),
                curved(&sc),
            );
            let n = c.spec.scenario.ring.n as f64;
            let g1: Vec<f64> = analysis::mean_theta(c)
                .iter()
                .map(|x| x * n.sqrt())
                .collect();
            let rg = analysis::range(&g1);
            b.metric("range of Γ1 coupled", rg);
            b.check(
                "the coupled ring rotates (Γ1 changes)",
                format!("max Γ1 − min Γ1 = {}", num(rg)),
                format!("≥ {GAMMA_CHANGES}"),
                rg >= GAMMA_CHANGES,
            );
            b.check(
                "the locked ring translates along a straight line",
                format!(
                    "D(locked, {}) = {}, turning {}",
                    cx.mapping.name(),
                    num(sl.displacement),
                    turning(&sl)
                ),
                format!("D ≥ {STAYS}, |turning| < {STRAIGHT_DEG}°"),
                sl.displacement >= STAYS && sl.turning_deg.is_some_and(|a| a.abs() < STRAIGHT_DEG),
            );
        }
        Rule::RotatesInPlace => {
            let c = cx.run(Coupled)?;
            let l = cx.run(Locked)?;
            let rot = net_rotation(c);
            let dc = com_stats(c, Point::CentreOfMass).displacement;
            let dl = com_stats(l, Point::CentreOfMass).displacement;
            b.metric("net rotation coupled (rad)", rot);
            b.metric("D coupled", dc);
            b.metric("D locked", dl);
            b.check(
                "the coupled ring rotates",
                format!("ε|ΔΘ̄| = {} rad", num(rot.abs())),
                "≥ π/2".into(),
                rot.abs() >= ROTATES_RAD,
            );
            b.check(
                "in place",
                format!("D(coupled) = {}", num(dc)),
                format!("< {STAYS}"),
                dc < STAYS,
            );
            b.check(
                "the locked ring translates",
                format!("D(locked, {}) = {}", cx.mapping.name(), num(dl)),
                format!("≥ {MOVES}"),
                dl >= MOVES,
            );
            let p0 = &c.output.initial.total;
            let p = p0.px.unwrap_or(0.0).hypot(p0.py.unwrap_or(0.0));
            b.metric("|p(0)|", p);
            b.check(
                "total linear momentum near zero (caption)",
                format!("|p(0)| = {}", num(p)),
                format!("< {P_NEAR_ZERO:e}"),
                p < P_NEAR_ZERO,
            );
        }
        Rule::Translates => {
            let c = cx.run(Coupled)?;
            let l = cx.run(Locked)?;
            let dc = com_stats(c, Point::CentreOfMass).displacement;
            let dl = com_stats(l, Point::CentreOfMass).displacement;
            let rl = net_rotation(l);
            b.metric("D coupled", dc);
            b.metric("D locked", dl);
            b.metric("net rotation locked (rad)", rl);
            let p0 = &c.output.initial.total;
            b.metric("p_y(0)", p0.py.unwrap_or(0.0));
            b.check(
                "the coupled ring translates",
                format!("D(coupled) = {}", num(dc)),
                format!("≥ {MOVES}"),
                dc >= MOVES,
            );
            b.check(
                "the locked ring stays in place",
                format!("D(locked, {}) = {}", cx.mapping.name(), num(dl)),
                format!("< {STAYS}"),
                dl < STAYS,
            );
            b.check(
                "and rotates",
                format!("ε|ΔΘ̄|(locked) = {} rad", num(rl.abs())),
                "≥ π/2".into(),
                rl.abs() >= ROTATES_RAD,
            );
        }
    }
    Ok(())
}

/// Picks one invariant (`None` when the ring has no such component).
type InvariantOf = fn(&crate::model::Invariants) -> Option<f64>;

fn xs(r: &RunResult, p: Point) -> (Vec<f64>, Vec<f64>) {
    (
        analysis::times(r),
        analysis::path(r, p).iter().map(|v| v[0]).collect(),
    )
}

/// Every assessment of `scenario` for the given methods and coupled models: one per locked mapping
/// the scenario lists when the rule reads the locked variant, else one.
pub fn assess_scenario(
    results: &Results,
    scenario: &Scenario,
    methods: &[String],
    models: &[String],
) -> Vec<Assessment> {
    let Some(rule) = rule_for(&scenario.name) else {
        return Vec::new();
    };
    let mappings: Vec<LockedMomentum> =
        if rule.uses_locked() && scenario.variants.contains(&Variant::Locked) {
            scenario.locked_momentum.clone()
        } else {
            vec![LockedMomentum::Total]
        };
    let mut out = Vec::new();
    for model in models {
        for &mapping in &mappings {
            for method in methods {
                out.push(assess(
                    rule,
                    &Ctx {
                        results,
                        scenario,
                        method,
                        added_mass: model,
                        mapping,
                    },
                ));
            }
        }
    }
    out
}
