//! Work–precision: accuracy at t_end against a tight reference versus cost, per scenario and
//! model, with the table of every point and the charts.

use super::{sci, wall};
use crate::harness::claims::short_e;
use crate::harness::report::document::{Block, Cell, Doc, WALL_HEADER};
use crate::harness::report::workprec::{PointResult, Role};
use crate::harness::report::ReportData;
use crate::integrators::{Method, StepControl};
use std::sync::Arc;

fn count(x: Option<usize>) -> Cell {
    x.map(|x| x.to_string()).unwrap_or("—".into()).into()
}

/// One row of the table of a study: series, parameter, cost, errors, failure.
fn point_row(p: &PointResult) -> Vec<Cell> {
    let series = match &p.role {
        Role::Reference => "reference".to_string(),
        Role::ReferenceCheck => "reference check".to_string(),
        Role::Curve(l) => l.clone(),
    };
    vec![
        series.into(),
        p.parameter.clone().into(),
        count(p.steps),
        count(p.rhs_evals),
        count(p.newton_iterations),
        wall(p.wall_seconds),
        sci(p.error).into(),
        sci(p.energy_error).into(),
        p.failure
            .clone()
            .map(|f| format!("FAILED: {f}"))
            .unwrap_or_default()
            .into(),
    ]
}

/// `## Work–precision`.
pub fn workprec_section(d: &mut Doc, c: &ReportData) {
    d.heading(2, "work-precision", "Work–precision");
    let s = &c.settings.work_precision;
    d.para(format!(
        "Coupled variant. Error = ‖q(t_end) − q_ref(t_end)‖∞ over the full coordinates (units a) against a \
         reference run ({}, rtol {}, atol {}); energy error = max |E − E₀|/E₀ over every step. Adaptive \
         methods: rtol swept over {} with atol = {:e} × rtol; fixed-step methods: their dt times {}. Wall \
         times are measured while other runs share the machine.",
        s.reference.integrator,
        s.reference.rtol.map(short_e).unwrap_or_default(),
        s.reference.atol.map(short_e).unwrap_or_default(),
        if c.inputs.quick { &s.quick.rtol } else { &s.rtol }
            .iter()
            .map(|x| short_e(*x))
            .collect::<Vec<_>>()
            .join(", "),
        s.atol_per_rtol,
        if c.inputs.quick { &s.quick.dt_factors } else { &s.dt_factors }
            .iter()
            .map(|x| x.to_string())
            .collect::<Vec<_>>()
            .join(", "),
    ));
    let uncounted: Vec<String> = {
        let mut v: Vec<String> =
            c.wp.iter()
                .filter(|p| p.rhs_evals == Some(0))
                .map(|p| p.method.family())
                .collect();
        v.dedup();
        v
    };
    if !uncounted.is_empty() {
        d.para(format!(
            "Methods that report no RHS evaluations ({}) appear on the wall-time charts only.",
            uncounted.join(", ")
        ));
    }
    let fixed = |m: &&Arc<dyn Method>| matches!(m.control(), StepControl::Fixed { .. });
    if !c.methods.iter().any(|m| fixed(&m)) {
        d.para("No method file sets `dt`: there is no fixed-step method to sweep yet.");
    }
    for (sc, model, files) in &c.wp_files {
        d.heading(3, &format!("wp-{sc}-{model}"), format!("{sc}, {model}"));
        let mine: Vec<&PointResult> =
            c.wp.iter()
                .filter(|p| p.scenario == *sc && p.added_mass == *model)
                .collect();
        if let Some(chk) = mine.iter().find(|p| p.role == Role::ReferenceCheck) {
            d.para(format!(
                "Reference accuracy: the run at ten times the reference tolerances differs from it by {} at t_end; \
                 errors near or below this are not resolved.",
                sci(chk.error)
            ));
        }
        let rows = mine.iter().map(|p| point_row(p)).collect();
        d.table(
            &[
                "series",
                "parameter",
                "steps",
                "RHS evals",
                "Newton its",
                WALL_HEADER,
                "error at t_end",
                "max |ΔE|/E₀",
                "note",
            ],
            rows,
        );
        d.push(Block::Images(files.clone()));
    }
}
