//! Conservation and cost: every distinct run's largest invariant deviations and its work, and
//! the drift-against-time plots.

use super::{sci, wall};
use crate::harness::execute::variant_label;
use crate::harness::report::document::{Block, Cell, Doc, WALL_HEADER};
use crate::harness::report::ReportData;
use crate::harness::scenario::checks::num;

/// `## Conservation and cost`.
pub fn conservation_section(d: &mut Doc, c: &ReportData) {
    d.heading(2, "conservation", "Conservation and cost");
    d.para(
        "Every run: largest deviation from the initial value over every accepted step (not only the \
         samples) of the energy (relative), the angular momentum h and the linear momenta p_x, p_y (free \
         ring), with the work done. Runs reused by another scenario are listed once, under all the \
         scenarios that use them. Linear momentum is a linear invariant, so any Runge–Kutta method keeps it \
         to round-off; h is quadratic (conserved by symplectic Runge–Kutta and variational methods); E is \
         conserved by none exactly.",
    );
    let mut rows = Vec::new();
    for (i, o) in c.outcomes.iter().enumerate() {
        if o.reused_from.is_some() {
            continue;
        }
        let mut names = vec![o.key.scenario.clone()];
        for p in &c.outcomes[i + 1..] {
            if p.reused_from.as_ref() == Some(&o.key) && !names.contains(&p.key.scenario) {
                names.push(p.key.scenario.clone());
            }
        }
        let mut row: Vec<Cell> = vec![
            names.join(", ").into(),
            variant_label(o.key.variant, o.key.locked).into(),
            o.key.added_mass.to_string().into(),
            o.key.method.clone().into(),
            num(o.spec.t_end).into(),
        ];
        match &o.result {
            Ok(r) => {
                let s = &r.summary;
                let inv = &s.invariants;
                row.extend([
                    sci(Some(inv.max_rel_drift.energy)).into(),
                    sci(Some(inv.max_abs_drift.h)).into(),
                    sci(inv.max_abs_drift.px).into(),
                    sci(inv.max_abs_drift.py).into(),
                    s.stats.steps.to_string().into(),
                    s.stats.rhs_evals.to_string().into(),
                    s.stats.newton_iterations.to_string().into(),
                    wall(Some(s.stats.wall_seconds)),
                    o.note.clone().unwrap_or_default().into(),
                ]);
            }
            Err(e) => {
                row.extend(["—", "—", "—", "—", "—", "—", "—"].map(Cell::from));
                row.push(wall(None));
                row.push(format!("FAILED: {e}").into());
            }
        }
        rows.push(row);
    }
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
            "steps",
            "RHS evals",
            "Newton its",
            WALL_HEADER,
            "note",
        ],
        rows,
    );
    if !c.conservation_files.is_empty() {
        d.labelled(
            "Drift against time",
            "(coupled runs, one line per method, at the output samples; exact zeros drawn at 1e-17):",
        );
        d.push(Block::Images(c.conservation_files.to_vec()));
    }
}
