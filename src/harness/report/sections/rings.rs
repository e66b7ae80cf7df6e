//! `## Several rings in one fluid`: the study of [`crate::harness::report::rings`]: per scenario
//! its claim, the rings measures under each model (the comparison method, and their spread over
//! every far-field method), where the models part, the verdicts of its checks per method and
//! model; then the conservation of the totals in every run.

use super::{sci, wall};
use crate::harness::claims::rule_text;
use crate::harness::report::document::{Block, Cell, Doc, WALL_HEADER};
use crate::harness::report::rings::{
    ModelComparison, RingsResults, RingsRow, CONSERVED, PART_ENERGY, PART_PATH, PHASE_MODE,
};
use crate::harness::report::ReportData;
use crate::harness::scenario::checks::num;
use crate::harness::scenario::Scenario;

fn opt(x: Option<f64>) -> String {
    x.map(num).unwrap_or_else(|| "—".into())
}

fn timed(x: Option<crate::harness::report::rings::Timed>) -> String {
    x.map(|x| format!("{} (t = {})", num(x.value), num(x.t)))
        .unwrap_or_else(|| "—".into())
}

fn conserved(r: &RingsRow) -> Cell {
    Cell::verdict(match r.conserved {
        Some(true) => "pass",
        Some(false) => "FAIL",
        None => "—",
    })
}

fn measures_row(r: &RingsRow) -> Vec<Cell> {
    let d = r.centre_distance;
    let phase = r
        .relative_phase
        .map(|p| format!("{} → {} ({})", num(p[0]), num(p[1]), num(p[2])))
        .unwrap_or_else(|| "—".into());
    vec![
        r.added_mass.clone().into(),
        r.method.clone().into(),
        r.variant.clone().into(),
        opt(d.map(|d| d[0])).into(),
        opt(d.map(|d| d[1])).into(),
        timed(r.closest_approach).into(),
        timed(r.energy_transfer).into(),
        phase.into(),
        match &r.error {
            Some(e) => format!("FAILED: {e}").into(),
            None => conserved(r),
        },
    ]
}

/// `min … max` of `f` over the rows (`—` without values).
fn spread(rows: &[&RingsRow], f: impl Fn(&RingsRow) -> Option<f64>) -> String {
    let v: Vec<f64> = rows.iter().filter_map(|r| f(r)).collect();
    if v.is_empty() {
        return "—".into();
    }
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    format!("{} … {}", num(lo), num(hi))
}

/// The spread of the measures over every method of the first model (coupled variant).
fn spread_row(g: &RingsResults, sc: &Scenario) -> Option<Vec<Cell>> {
    let (model, methods) = g.methods.first()?;
    let rows: Vec<&RingsRow> = g
        .runs
        .iter()
        .filter(|r| r.scenario == sc.name && &r.added_mass == model && r.variant == "coupled")
        .collect();
    if rows.len() < 2 {
        return None;
    }
    let failed = rows.iter().filter(|r| r.error.is_some()).count();
    Some(vec![
        model.clone().into(),
        format!("all {} methods", methods.len()).into(),
        "coupled".into(),
        spread(&rows, |r| r.centre_distance.map(|d| d[0])).into(),
        spread(&rows, |r| r.centre_distance.map(|d| d[1])).into(),
        spread(&rows, |r| r.closest_approach.map(|c| c.value)).into(),
        spread(&rows, |r| r.energy_transfer.map(|c| c.value)).into(),
        spread(&rows, |r| r.relative_phase.map(|p| p[2])).into(),
        format!(
            "{} of {} pass{}",
            rows.iter().filter(|r| r.conserved == Some(true)).count(),
            rows.len(),
            if failed > 0 {
                format!(", {failed} failed")
            } else {
                String::new()
            }
        )
        .into(),
    ])
}

fn measures_table(d: &mut Doc, g: &RingsResults, sc: &Scenario) {
    let method = g
        .comparisons
        .first()
        .map(|c| c.method.clone())
        .or_else(|| g.methods.first().and_then(|(_, l)| l.first().cloned()));
    let mut rows: Vec<Vec<Cell>> = g
        .runs
        .iter()
        .filter(|r| r.scenario == sc.name && Some(&r.method) == method.as_ref())
        .map(measures_row)
        .collect();
    rows.extend(spread_row(g, sc));
    d.table(
        &[
            "model",
            "method",
            "variant",
            "d(0)",
            "d(t_end)",
            "closest gap (t)",
            "ΔE_2 / E_1(0) (t)",
            &format!("Γ{PHASE_MODE} phase first → last (range)"),
            "totals conserved",
        ],
        rows,
    );
}

fn comparison_sentence(c: &ModelComparison) -> String {
    let [a, b] = &c.models;
    if let Some(e) = &c.error {
        return format!("{a} against {b} ({}): no comparison: {e}", c.method);
    }
    let part = |t: Option<f64>| match t {
        Some(t) => format!("part at t = {}", num(t)),
        None => "never part".into(),
    };
    let diff = c.differences.unwrap_or([None; 3]);
    format!(
        "{a} against {b} ({}): the ring centres differ by up to {} a (paths {} beyond {PART_PATH} a); \
         the rings' energy shares E_r/E(0) differ by up to {} ({} beyond {PART_ENERGY}); {b} − {a}: \
         closest gap {}, d(t_end) {}, energy transfer {}.",
        c.method,
        opt(c.max_path_separation),
        part(c.paths_part_at),
        opt(c.max_share_difference),
        part(c.shares_part_at),
        opt(diff[0]),
        opt(diff[1]),
        opt(diff[2]),
    )
}

fn verdicts(d: &mut Doc, g: &RingsResults, sc: &Scenario) {
    let Some(rule) = rule_text(sc) else {
        d.labelled("Rule.", "none (no checks)");
        return;
    };
    d.labelled("Rule.", rule);
    let models: Vec<&str> = g.methods.iter().map(|(m, _)| m.as_str()).collect();
    let mut methods: Vec<&str> = Vec::new();
    for (_, l) in &g.methods {
        for m in l {
            if !methods.contains(&m.as_str()) {
                methods.push(m);
            }
        }
    }
    let mut header = vec!["method"];
    header.extend(models.iter().copied());
    let rows = methods
        .iter()
        .map(|&m| {
            let mut row: Vec<Cell> = vec![m.into()];
            for &model in &models {
                let a = g
                    .assessments
                    .iter()
                    .find(|a| a.scenario == sc.name && a.method == m && a.added_mass == model);
                row.push(Cell::verdict(a.map_or("not run", |a| a.verdict.label())));
            }
            row
        })
        .collect();
    d.table(&header, rows);
    let method = g.comparisons.first().map(|c| c.method.as_str());
    let items: Vec<String> = g
        .assessments
        .iter()
        .filter(|a| a.scenario == sc.name && Some(a.method.as_str()) == method)
        .map(|a| format!("{}, {}: {}", a.added_mass, a.method, a.sentence()))
        .collect();
    if !items.is_empty() {
        d.labelled("Checks", "(comparison method, every model):");
        d.push(Block::List(items));
    }
}

fn scenario_blocks(d: &mut Doc, g: &RingsResults) {
    for sc in &g.scenarios {
        let id = sc.name.replace('/', "-");
        d.heading(3, &id, format!("{} — {}", sc.name, sc.title));
        d.labelled("Claim.", sc.claim.clone());
        measures_table(d, g, sc);
        for c in g.comparisons.iter().filter(|c| c.scenario == sc.name) {
            d.labelled("Models.", comparison_sentence(c));
        }
        verdicts(d, g, sc);
        let files: Vec<String> = g
            .panels
            .iter()
            .filter(|(s, _)| s == &sc.name)
            .flat_map(|(_, f)| f.iter().cloned())
            .collect();
        if !files.is_empty() {
            d.push(Block::Images(files));
        }
    }
}

fn drift_row(r: &RingsRow) -> Vec<Cell> {
    let drift = |k: usize| r.drift.and_then(|d| d[k]);
    vec![
        r.scenario.clone().into(),
        r.variant.clone().into(),
        r.added_mass.clone().into(),
        r.method.clone().into(),
        num(r.t_end).into(),
        sci(drift(0)).into(),
        match r.h_invariant {
            true => sci(drift(1)),
            false => format!("{} (not an invariant)", sci(drift(1))),
        }
        .into(),
        sci(drift(2)).into(),
        sci(drift(3)).into(),
        conserved(r),
        r.steps.map(|s| s.to_string()).unwrap_or("—".into()).into(),
        wall(r.wall_seconds),
        r.error.clone().unwrap_or_default().into(),
    ]
}

fn intro(d: &mut Doc, g: &RingsResults) {
    let methods: Vec<String> = g
        .methods
        .iter()
        .map(|(m, l)| format!("{m}: {} ({})", l.len(), l.join(", ")))
        .collect();
    d.para(format!(
        "Several rings share one ideal fluid (docs/model.md §8): the far field couples every pair of \
         cylinders of every ring, the multipole series treats the whole array. Every scenario of {} runs \
         under each coupled model, every variant it lists (the decoupled variant has no hydrodynamic \
         coupling at all, each cylinder its own added mass: the rings neither swim nor feel each other), with the methods of `[rings]` in the settings: \
         {}. By default every method runs under the far field and rk45 alone under the multipole \
         series: on validation/rings the far-field runs cost 11 s of CPU for all 20 method files, the \
         five multipole rk45 runs 50 s (4.6 to 16.4 s each), so every method under the multipole series \
         would cost about 24 min (docs/model.md §8). Measures of rings 1 and 2: d = distance between their centres; closest gap = smallest \
         |r_i − r_j| − a_i − a_j between their cylinders over the samples; ΔE_2 / E_1(0) = the largest \
         gain of ring 2's share of the energy (½ q̇_2·p_2 + U_2, the shares sum to E) over ring 1's \
         initial share; the relative phase of their Γ{PHASE_MODE} oscillations at ring 1's upward zero \
         crossings (radians, unwrapped; its range is 0 for locked phases). Totals conserved: max \
         |ΔE|/E0 ≤ {CONSERVED:e} and max |Δh|, |Δp_x|, |Δp_y| ≤ {CONSERVED:e} × max(1, |initial \
         value|) over every step (fig. 8's checks), each where it is an invariant: p_x, p_y when every \
         ring is free, h about the origin when no ring is pinned elsewhere than the origin (two pinned \
         rings exert a torque about the origin through their pins: h is not conserved, and its drift is \
         shown but not judged). The models part where a ring centre differs by \
         more than {PART_PATH} a or a ring's energy share E_r/E(0) by more than {PART_ENERGY} \
         (each model's own E(0); comparison method, coupled variant).",
        g.source.join(", "),
        methods.join("; ")
    ));
    d.push(Block::Wall("Rings study".into(), g.wall_seconds_total));
    d.push(Block::Wall(
        "Rings study: sum of its distinct runs' times (one thread each)".into(),
        g.wall_seconds_runs,
    ));
}

/// `## Several rings in one fluid` (nothing without rings scenarios).
pub fn rings_section(d: &mut Doc, c: &ReportData) {
    let g = &c.rings;
    if g.scenarios.is_empty() {
        return;
    }
    d.heading(2, "rings", "Several rings in one fluid");
    intro(d, g);
    scenario_blocks(d, g);
    d.heading(3, "rings-conservation", "Conservation of the totals");
    d.table(
        &[
            "scenario",
            "variant",
            "added mass",
            "method",
            "t_end",
            "max |ΔE|/E₀",
            "max |Δh|",
            "max |Δp_x|",
            "max |Δp_y|",
            "conserved",
            "steps",
            WALL_HEADER,
            "error",
        ],
        g.runs.iter().filter(|r| !r.reused).map(drift_row).collect(),
    );
}
