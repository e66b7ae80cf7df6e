//! The measures a check can compare, declared with the scenario (names, parameters, definitions;
//! evaluated by [`crate::harness::claims::measures::evaluate`]): numbers computed from the runs
//! of one scenario under one method, coupled added-mass model and locked mapping. Each is
//! documented by [`Measure::definition`] (printed in the report and in `docs/interface.md`).
//!
//! Conventions: window means `⟨·⟩` average the samples of a tenth of the run (`first`: `[0,
//! t_end/10]`, `mid`: `[0.45, 0.55] t_end`, `last`: `[0.9 t_end, t_end]`); paths are smoothed
//! over windows of a tenth of the run ([`crate::harness::analysis::path_stats`]). Units are the
//! scaled ones: lengths in cylinder radii `a`, time in `1/ω_n`, momenta in `ρπa³ω_n`.

use crate::model::{Invariants, Variant};
use serde::Serialize;

/// A number computed from one run (or two runs, for the `*_difference` measures).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
#[value(rename_all = "snake_case")]
pub enum Measure {
    /// Net displacement `D = |P_9 − P_0|` of the smoothed path of `point`.
    Displacement,
    /// `|turning angle|` (degrees) between the chords of the first and last thirds.
    Turning,
    /// Length of the smoothed path of `point`.
    PathLength,
    /// `|b · t_end|` of the least-squares line `x ≈ a + b t` of `point`.
    XDrift,
    /// `R²` of that line.
    XFitR2,
    /// Largest distance between the paths of `point` in this variant and in `against`.
    PathDifference,
    /// `|⟨Γ_mode⟩|` over the last tenth.
    GammaLast,
    /// `|⟨Γ_mode⟩_last| / |⟨Γ_mode⟩_mid|`.
    GammaGrowth,
    /// `|⟨Γ_mode⟩_last − ⟨Γ_mode⟩_first|`.
    GammaDrift,
    /// `max Γ_mode − min Γ_mode`.
    GammaRange,
    /// `max |Γ_mode|`.
    GammaMaxAbs,
    /// Net rotation `ε |⟨Θ̄⟩_last − ⟨Θ̄⟩_first|` (radians).
    NetRotation,
    /// `max |h_Γ|`, `h_Γ = ∂L/∂(dΓ1/dt)` (fixed ring).
    HGammaMaxAbs,
    /// `max |h_rot|`, `h_rot = (VᵀMV)₁₁ dΓ1/dt` (fixed ring).
    HRotMaxAbs,
    /// Half the range of `h_rot`.
    HRotHalfRange,
    /// `|⟨h_rot⟩|` over the whole run.
    HRotMeanAbs,
    /// Fraction of the time the running mean of `h_rot` over `window` has the sign of its average.
    HRotSignFraction,
    /// The average of the running mean of `h_rot` over `window` (signed).
    HRotRunningMean,
    /// Largest deviation of the total `quantity` over every step (relative to `|E(0)|` for `E`).
    TotalDeviation,
    /// `max(1, |total quantity(0)|)` (1 for `E`): the scale of its conservation bound.
    TotalScale,
    /// Range of the body-only part of `quantity` over its scale.
    BodyExchange,
    /// Largest difference of the body-only `quantity` between this variant and `against`, over
    /// the scale of this variant.
    BodyDifference,
    /// `|p(0)|` of fluid + bodies.
    P0,
    /// The total `quantity` at t = 0.
    InitialValue,
    /// `|X(kT) − X(0)|/k` of `point` over the whole cycles of a gait.
    DisplacementPerCycle,
    /// `ε (Θ̄(kT) − Θ̄(0))/k` of a gait (signed, radians).
    RotationPerCycle,
    /// `(W(kT) − W(0))/k` of a gait.
    WorkPerCycle,
    /// `(W⁺(kT) − W⁺(0))/k` of a gait.
    PositiveWorkPerCycle,
    /// `displacement_per_cycle / positive_work_per_cycle` of a gait.
    SwimmingEfficiency,
    /// `max |E − E0 − W| / max(max |W|, |E0|)` of a gait.
    EnergyBalanceError,
    /// `d(t_end) − d(0)` of the distance `d` between the centres of two rings (`[[rings]]`).
    CentreDistanceChange,
    /// Smallest gap between the cylinders of two rings over the samples.
    ClosestApproach,
    /// When the closest approach happens.
    ClosestApproachTime,
    /// `max_t (E_b(t) − E_b(0)) / E_a(0)`: energy received by ring `b` from ring `a`.
    EnergyTransfer,
    /// When the energy transfer reaches its maximum.
    EnergyTransferTime,
    /// Range of the unwrapped relative phase of the two rings' `Γ_mode` oscillations.
    RelativePhaseRange,
}

/// Which runs a measure can read: one ring's (a `[system]` scenario), several rings'
/// (`[[rings]]`), or either (the totals of bodies + fluid).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scope {
    /// A scenario of one ring.
    OneRing,
    /// A scenario with `[[rings]]`.
    Rings,
    /// Either.
    Totals,
}

/// A parameter a measure reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Param {
    /// `point = "com" | "ring"` (default `com`).
    Point,
    /// `mode = k`, 1-based (default 1).
    Mode,
    /// `window = T` (required).
    Window,
    /// `quantity = "E" | "h" | "px" | "py"` (required).
    Quantity,
    /// `against = VARIANT` (required).
    Against,
    /// `rings = [a, b]`, 1-based, distinct (default `[1, 2]`; `[[rings]]` scenarios).
    Rings,
}

impl Param {
    /// The key in a scenario file.
    pub fn key(self) -> &'static str {
        match self {
            Param::Point => "point",
            Param::Mode => "mode",
            Param::Window => "window",
            Param::Quantity => "quantity",
            Param::Against => "against",
            Param::Rings => "rings",
        }
    }
}

/// An invariant with a body-only part (see `docs/model.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize, clap::ValueEnum)]
pub enum Quantity {
    /// Energy `E`.
    #[serde(rename = "E")]
    #[value(name = "E")]
    Energy,
    /// Angular momentum `h`.
    #[serde(rename = "h")]
    #[value(name = "h")]
    H,
    /// Linear momentum `p_x` (free ring).
    #[serde(rename = "px")]
    #[value(name = "px")]
    Px,
    /// Linear momentum `p_y` (free ring).
    #[serde(rename = "py")]
    #[value(name = "py")]
    Py,
}

impl Quantity {
    /// `E`, `h`, `p_x`, `p_y`.
    pub fn symbol(self) -> &'static str {
        match self {
            Quantity::Energy => "E",
            Quantity::H => "h",
            Quantity::Px => "p_x",
            Quantity::Py => "p_y",
        }
    }

    /// The value in `inv` (`None` when the ring has no such component).
    pub fn of(self, inv: &Invariants) -> Option<f64> {
        match self {
            Quantity::Energy => Some(inv.energy),
            Quantity::H => Some(inv.h),
            Quantity::Px => inv.px,
            Quantity::Py => inv.py,
        }
    }
}

impl Measure {
    /// Every measure, in documentation order.
    pub fn all() -> &'static [Measure] {
        <Measure as clap::ValueEnum>::value_variants()
    }

    /// The name used in scenario files.
    pub fn name(self) -> String {
        clap::ValueEnum::to_possible_value(&self)
            .map(|v| v.get_name().to_string())
            .unwrap_or_default()
    }

    /// Parse a scenario file's `measure = "…"`.
    pub fn parse(s: &str) -> Option<Measure> {
        Measure::all().iter().copied().find(|m| m.name() == s)
    }

    /// The parameters this measure reads.
    pub fn params(self) -> &'static [Param] {
        use Measure::*;
        match self {
            Displacement | Turning | PathLength | XDrift | XFitR2 | DisplacementPerCycle
            | SwimmingEfficiency => &[Param::Point],
            PathDifference => &[Param::Point, Param::Against],
            GammaLast | GammaGrowth | GammaDrift | GammaRange | GammaMaxAbs => &[Param::Mode],
            HRotSignFraction | HRotRunningMean => &[Param::Window],
            TotalDeviation | TotalScale | BodyExchange | InitialValue => &[Param::Quantity],
            BodyDifference => &[Param::Quantity, Param::Against],
            CentreDistanceChange | ClosestApproach | ClosestApproachTime | EnergyTransfer
            | EnergyTransferTime => &[Param::Rings],
            RelativePhaseRange => &[Param::Rings, Param::Mode],
            _ => &[],
        }
    }

    /// The runs this measure reads ([`Scope`]).
    pub fn scope(self) -> Scope {
        use Measure::*;
        match self {
            CentreDistanceChange | ClosestApproach | ClosestApproachTime | EnergyTransfer
            | EnergyTransferTime | RelativePhaseRange => Scope::Rings,
            TotalDeviation | TotalScale | InitialValue | P0 => Scope::Totals,
            _ => Scope::OneRing,
        }
    }

    /// The definition, with units (the report's glossary).
    pub fn definition(self) -> &'static str {
        use Measure::*;
        match self {
            Displacement => "net displacement D = |P_9 − P_0| of the path of `point` smoothed over tenths of the run (P_0: mean over the first tenth, P_9: over the last; units a)",
            Turning => "|angle| in degrees between the chords P_0→P_3 and P_6→P_9 of the smoothed path (undefined, failing every bound, when a chord is shorter than 1e-9)",
            PathLength => "length Σ|P_{k+1} − P_k| of the smoothed path (units a)",
            XDrift => "|b · t_end| of the least-squares line x ≈ a + b t of `point` (units a)",
            XFitR2 => "R² of the least-squares line x ≈ a + b t of `point`",
            PathDifference => "largest distance between the paths of `point` at equal times in this variant and in `against` (units a)",
            GammaLast => "|⟨Γ_mode⟩| over the last tenth, Γ = VᵀΘ the normal-mode projection (units a)",
            GammaGrowth => "|⟨Γ_mode⟩_last tenth| / |⟨Γ_mode⟩ over [0.45, 0.55] t_end| (a linear drift gives 1.9, a bounded oscillation about 1)",
            GammaDrift => "|⟨Γ_mode⟩_last tenth − ⟨Γ_mode⟩_first tenth| (units a)",
            GammaRange => "max Γ_mode − min Γ_mode over the samples (units a)",
            GammaMaxAbs => "max |Γ_mode| over the samples (units a)",
            NetRotation => "net rotation ε |⟨Θ̄⟩_last tenth − ⟨Θ̄⟩_first tenth| of the mean arc coordinate Θ̄ = ΣΘ_i/n (radians)",
            HGammaMaxAbs => "max |h_Γ| with h_Γ = ∂L/∂(dΓ1/dt) = (Vᵀp_Θ)₁ (fixed ring; units ρπa³ω_n)",
            HRotMaxAbs => "max |h_rot| with h_rot = (VᵀMV)₁₁ dΓ1/dt (fixed ring; units ρπa³ω_n)",
            HRotHalfRange => "half of max h_rot − min h_rot",
            HRotMeanAbs => "|mean of h_rot over the samples|",
            HRotSignFraction => "fraction of the time the forward running mean h̄_rot(t) = (1/T)∫_t^{t+T} h_rot over T = `window` has the sign of its average (0 when the average is 0)",
            HRotRunningMean => "average over t of the forward running mean h̄_rot(t) over T = `window` (signed; units ρπa³ω_n)",
            TotalDeviation => "largest deviation of the total (fluid + bodies) `quantity` from its initial value over every accepted step (divided by |E(0)| for E)",
            TotalScale => "max(1, |total `quantity` at t = 0|), and 1 for E: the scale of a conservation bound",
            BodyExchange => "range of the body-only part of `quantity` over the samples divided by its scale max(|total(0)|, max |body part|, 1e-12)",
            BodyDifference => "largest difference of the body-only `quantity` between this variant and `against` at equal times, divided by this variant's scale",
            P0 => "|p(0)| of fluid + bodies (units ρπa³ω_n)",
            InitialValue => "the total (fluid + bodies) `quantity` at t = 0",
            DisplacementPerCycle => "|X(kT) − X(0)| / k of `point` over the k = ⌊t_end/T⌋ whole cycles of the gait (units a; docs/model.md §9)",
            RotationPerCycle => "change of the ring's mean angle per cycle of the gait, ε (Θ̄(kT) − Θ̄(0)) / k (signed, radians)",
            WorkPerCycle => "net work of the actuators per cycle of the gait, (W(kT) − W(0)) / k (units ρπa⁴ω_n²; zero for a periodic gait from rest in an ideal fluid)",
            PositiveWorkPerCycle => "work the actuators put in per cycle, (W⁺(kT) − W⁺(0)) / k with W⁺ = ∫ max(P, 0) dt (units ρπa⁴ω_n²)",
            SwimmingEfficiency => "displacement of `point` per cycle over the work put in per cycle (units a per ρπa⁴ω_n²)",
            EnergyBalanceError => "max |E − E0 − W| / max(max |W|, |E0|) over every accepted step of a gait run",
            CentreDistanceChange => "d(t_end) − d(0) of the distance d = |r_O,a − r_O,b| between the centres of rings `rings = [a, b]` (signed, units a; [[rings]] scenarios)",
            ClosestApproach => "smallest gap |r_i − r_j| − a_i − a_j over the samples between a cylinder i of ring a and a cylinder j of ring b (0 at contact; units a)",
            ClosestApproachTime => "the first sample time of the closest approach of rings a and b (units 1/ω_n)",
            EnergyTransfer => "max over the samples of (E_b(t) − E_b(0)) / E_a(0), E_r = ½ q̇_r·p_r + U_r the ring's share of the total energy (the shares sum to E): the energy ring b receives from ring a through the fluid",
            EnergyTransferTime => "the first sample time at which the energy transfer from ring a to ring b is largest (units 1/ω_n)",
            RelativePhaseRange => "max − min over the upward zero crossings of ring a's Γ_mode of the relative phase 2π (t_b − t_a)/T of ring b's nearest crossing (T: ring a's mean period), unwrapped (radians; 0 for phases locked at any offset; undefined with fewer than two crossings)",
        }
    }

    /// Short symbol for labels and verdict lines.
    pub fn symbol(self, mode: usize, quantity: Option<Quantity>) -> String {
        use Measure::*;
        let q = quantity.map(Quantity::symbol).unwrap_or("?");
        match self {
            Displacement => "D".into(),
            Turning => "|turning| (°)".into(),
            PathLength => "smoothed length".into(),
            XDrift => "|b·t_end| of x".into(),
            XFitR2 => "R² of x".into(),
            PathDifference => "max path distance".into(),
            GammaLast => format!("|⟨Γ{mode}⟩_last|"),
            GammaGrowth => format!("|⟨Γ{mode}⟩_last| / |⟨Γ{mode}⟩_mid|"),
            GammaDrift => format!("|⟨Γ{mode}⟩_last − ⟨Γ{mode}⟩_first|"),
            GammaRange => format!("max Γ{mode} − min Γ{mode}"),
            GammaMaxAbs => format!("max |Γ{mode}|"),
            NetRotation => "ε|ΔΘ̄| (rad)".into(),
            HGammaMaxAbs => "max |h_Γ|".into(),
            HRotMaxAbs => "max |h_rot|".into(),
            HRotHalfRange => "half range of h_rot".into(),
            HRotMeanAbs => "|⟨h_rot⟩|".into(),
            HRotSignFraction => "fraction of t with sign h̄_rot = sign ⟨h̄_rot⟩".into(),
            HRotRunningMean => "⟨h̄_rot⟩".into(),
            TotalDeviation if quantity == Some(Quantity::Energy) => "max |ΔE|/E₀".into(),
            TotalDeviation => format!("max |Δ{q}|"),
            TotalScale => format!("scale of {q}"),
            BodyExchange => format!("range of body {q} / scale"),
            BodyDifference => format!("max |Δ body {q}| / scale"),
            P0 => "|p(0)|".into(),
            InitialValue => format!("{q}(0)"),
            DisplacementPerCycle => "|ΔX| / cycle".into(),
            RotationPerCycle => "Δθ / cycle (rad)".into(),
            WorkPerCycle => "W / cycle".into(),
            PositiveWorkPerCycle => "W⁺ / cycle".into(),
            SwimmingEfficiency => "|ΔX| / W⁺".into(),
            EnergyBalanceError => "max |E − E₀ − W| / scale".into(),
            CentreDistanceChange => "Δd".into(),
            ClosestApproach => "closest gap".into(),
            ClosestApproachTime => "t of closest gap".into(),
            EnergyTransfer => "max ΔE_b / E_a(0)".into(),
            EnergyTransferTime => "t of max ΔE_b".into(),
            RelativePhaseRange => format!("range of the Γ{mode} phase (rad)"),
        }
    }
}

/// Everything a measure may read besides its runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeasureArgs {
    /// Path measures.
    pub point: PathPoint,
    /// Γ measures (1-based).
    pub mode: usize,
    /// `h_rot_sign_fraction`.
    pub window: Option<f64>,
    /// Invariant measures.
    pub quantity: Option<Quantity>,
    /// Second variant of the `*_difference` measures.
    pub against: Option<Variant>,
    /// The two rings of the `[[rings]]` measures, 0-based (`rings = [1, 2]` in files).
    pub rings: [usize; 2],
}

/// Which point of the ring a path follows (`"com"` or `"ring"` in scenario files).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize)]
pub enum PathPoint {
    /// Centre of mass of the cylinders.
    #[serde(rename = "com")]
    CentreOfMass,
    /// Geometric ring centre `r0`.
    #[serde(rename = "ring")]
    RingCentre,
}

impl PathPoint {
    /// `centre of mass`, `ring centre`.
    pub fn label(self) -> &'static str {
        match self {
            PathPoint::CentreOfMass => "centre of mass",
            PathPoint::RingCentre => "ring centre",
        }
    }

    /// `com`, `ring` (file names and scenario files).
    pub fn slug(self) -> &'static str {
        match self {
            PathPoint::CentreOfMass => "com",
            PathPoint::RingCentre => "ring",
        }
    }
}
