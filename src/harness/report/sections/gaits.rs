//! `## Swimming by shape change`: the gait study ([`crate::harness::report::gaits`]): the motion
//! per cycle against the geometric-phase prediction, the work and the conservation per run, the
//! comparison with the figures' coasting, and per gait scenario its claim, verdicts and panels.

use super::{sci, wall};
use crate::harness::claims::rule_text;
use crate::harness::report::document::{Block, Cell, Doc, WALL_HEADER};
use crate::harness::report::gaits::{CoastingComparison, GaitResults, GaitRow, Prediction};
use crate::harness::report::ReportData;

/// `1.2345678e-2` (the digits the prediction is compared at), or `—`.
fn long(x: Option<f64>) -> String {
    x.map(|v| format!("{v:.7e}")).unwrap_or_else(|| "—".into())
}

fn norm(x: Option<[f64; 2]>) -> Option<f64> {
    x.map(|v| v[0].hypot(v[1]))
}

fn prediction<'a>(g: &'a GaitResults, r: &GaitRow) -> Option<&'a Prediction> {
    g.predictions
        .iter()
        .find(|p| p.scenario == r.scenario && p.added_mass == r.added_mass)
}

fn motion_row(g: &GaitResults, r: &GaitRow) -> Vec<Cell> {
    let p = prediction(g, r);
    vec![
        r.scenario.clone().into(),
        r.added_mass.clone().into(),
        r.method.clone().into(),
        r.cycles.to_string().into(),
        long(r.rotation_per_cycle).into(),
        long(p.and_then(|p| p.rotation)).into(),
        sci(r.rotation_relative_difference).into(),
        long(norm(r.ring_step_per_cycle)).into(),
        long(norm(p.and_then(|p| p.ring_step))).into(),
        sci(r.ring_step_relative_difference).into(),
        sci(r.displacement_per_cycle).into(),
    ]
}

fn work_row(r: &GaitRow) -> Vec<Cell> {
    let drift = |k: usize| r.max_abs_drift.and_then(|d| d[k]);
    vec![
        r.scenario.clone().into(),
        r.added_mass.clone().into(),
        r.method.clone().into(),
        sci(r.work_per_cycle).into(),
        sci(r.positive_work_per_cycle).into(),
        sci(r.efficiency).into(),
        sci(r.energy_balance_error).into(),
        sci(drift(0)).into(),
        sci(drift(1)).into(),
        sci(drift(2)).into(),
        r.steps.map(|s| s.to_string()).unwrap_or("—".into()).into(),
        wall(r.wall_seconds),
        r.error.clone().unwrap_or_default().into(),
    ]
}

fn coasting_row(c: &CoastingComparison) -> Vec<Cell> {
    vec![
        c.figure.clone().into(),
        c.added_mass.clone().into(),
        format!("{}", c.t_end).into(),
        sci(Some(c.coasting_displacement)).into(),
        sci(Some(c.shape_driven_displacement)).into(),
        c.gait.clone().into(),
        sci(Some(c.gait_displacement_per_cycle)).into(),
        sci(Some(c.gait_displacement_over_t_end)).into(),
        format!("{:.0}", c.cycles_to_coasting).into(),
    ]
}

fn intro(d: &mut Doc, g: &GaitResults) {
    d.para(format!(
        "A ring that starts with zero total momentum (bodies + fluid) and changes its shape by a prescribed \
         periodic gait Γ2(t) … Γn(t) moves only through the shape change (docs/model.md §9): the motion per \
         cycle is a geometric phase, zero for a reciprocal stroke (the scallop theorem in potential flow) and, \
         for a small loop, the curvature K of the mechanical connection A = −I⁻¹J times the loop's signed area \
         S (Δs = K·S, computed from the mass matrix by central differences). Every scenario of {} is run \
         for {} whole cycles of its gait under each coupled added-mass model, coupled variant, with the methods \
         {} (`[gaits]` of the settings; by default rk45, adaptive Runge–Kutta at rtol 1e-10, the report's reference; h and the energy balance to its \
         tolerance, and gauss4, symplectic Gauss collocation, order 4 at dt = 0.01: p_x, p_y and h to \
         round-off, and E − E0 = W to ~1e-11, below the claims' 1e-6, which the order-2 rules at dt = 0.01 \
         do not reach: the two kinds of conservation the gate checks with a gait). The prediction is the \
         leading order in the amplitude a: the rotation's next term is O(a²) relative (the loops are \
         symmetric about their mean shape), the ring-centre step's O(a) (19 % at a = 0.2, 5 % at a = 0.05; \
         tests/gaits.rs checks the limit a → 0 to 1 %). Work: the actuators' net work per cycle \
         (W(kT) − W(0))/k, zero for a periodic gait from rest in an ideal fluid, and W⁺ per cycle, what they \
         put in (W⁺ = ∫ max(P, 0) dt); efficiency = |ΔX_com| per cycle / W⁺ per cycle (a per ρπa⁴ω_n²). \
         Energy balance: max |E − E0 − W| / max(max |W|, |E0|) over every step. A relative difference is \
         shown where the prediction is a motion (above 1e-8): a reciprocal stroke has zero area, and its \
         measured motion is round-off.",
        g.source.join(", "),
        g.cycles,
        g.methods.join(", ")
    ));
    d.push(Block::Wall("Gait study".into(), g.wall_seconds_total));
    d.push(Block::Wall(
        "Gait study: sum of its distinct runs' times (one thread each)".into(),
        g.wall_seconds_runs,
    ));
}

fn coasting(d: &mut Doc, g: &GaitResults) {
    if g.coasting.is_empty() {
        return;
    }
    d.heading(
        3,
        "gaits-coasting",
        "Swimming against the figures' coasting",
    );
    d.para(format!(
        "The figures' free rings start with momentum and mostly coast (section Coasting and swimming). \
         Against that, the gaits that move (first method, {}): how far they carry the ring in the figure's \
         time window, (|ΔX_com| per cycle) × t_end / T, and how many cycles they need to cover the \
         figure's coasting displacement (units a).",
        g.methods.first().cloned().unwrap_or_default()
    ));
    d.table(
        &[
            "figure",
            "model",
            "t_end",
            "coasting",
            "shape-driven",
            "gait",
            "|ΔX_com| / cycle",
            "gait over t_end",
            "cycles to coasting",
        ],
        g.coasting.iter().map(coasting_row).collect(),
    );
}

fn scenario_blocks(d: &mut Doc, g: &GaitResults) {
    for sc in &g.scenarios {
        let id = sc.name.replace('/', "-");
        d.heading(3, &id, format!("{} — {}", sc.name, sc.title));
        d.labelled("Claim.", sc.claim.clone());
        if let Some(rule) = rule_text(sc) {
            d.labelled("Rule.", rule);
            let items = g
                .assessments
                .iter()
                .filter(|a| a.scenario == sc.name)
                .map(|a| format!("{}, {}: {}", a.added_mass, a.method, a.sentence()))
                .collect();
            d.labelled("Verdicts", "(every model and method):");
            d.push(Block::List(items));
        }
        let files: Vec<String> = g
            .panels
            .iter()
            .filter(|(s, _, _)| s == &sc.name)
            .flat_map(|(_, _, f)| f.iter().cloned())
            .collect();
        if !files.is_empty() {
            d.push(Block::Images(files));
        }
    }
}

/// `## Swimming by shape change` (nothing without gait scenarios).
pub fn gaits_section(d: &mut Doc, c: &ReportData) {
    let g = &c.gaits;
    if g.scenarios.is_empty() {
        return;
    }
    d.heading(2, "gaits", "Swimming by shape change");
    intro(d, g);
    d.heading(
        3,
        "gaits-motion",
        "Motion per cycle against the geometric phase",
    );
    d.table(
        &[
            "scenario",
            "model",
            "method",
            "cycles",
            "rotation / cycle (rad)",
            "predicted",
            "rel. diff.",
            "|ring step| / cycle",
            "predicted",
            "rel. diff.",
            "|ΔX_com| / cycle",
        ],
        g.runs.iter().map(|r| motion_row(g, r)).collect(),
    );
    d.heading(3, "gaits-work", "Work, energy balance and conservation");
    d.table(
        &[
            "scenario",
            "model",
            "method",
            "work / cycle",
            "W⁺ / cycle",
            "efficiency",
            "energy balance",
            "max |Δh|",
            "max |Δp_x|",
            "max |Δp_y|",
            "steps",
            WALL_HEADER,
            "error",
        ],
        g.runs.iter().map(work_row).collect(),
    );
    coasting(d, g);
    scenario_blocks(d, g);
}
