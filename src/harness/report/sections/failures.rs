//! The failed runs of the matrix and of the work–precision study.

use crate::harness::report::document::{Block, Doc};
use crate::harness::report::ReportData;

/// `## Failed runs`.
pub fn failures_section(d: &mut Doc, c: &ReportData) {
    d.heading(2, "failures", "Failed runs");
    let mut items: Vec<String> = c
        .outcomes
        .iter()
        .filter(|o| o.reused_from.is_none())
        .filter_map(|o| {
            o.result
                .as_ref()
                .err()
                .map(|e| format!("{}: {e}", o.key.label()))
        })
        .collect();
    items.extend(c.wp.iter().filter_map(|p| {
        p.failure.as_ref().map(|f| {
            format!(
                "work–precision {} {} {}: {f}",
                p.scenario, p.added_mass, p.parameter
            )
        })
    }));
    if items.is_empty() {
        d.para("None: every run reached its t_end.");
    } else {
        d.para(format!(
            "{} runs failed; each is reported as a result (the verdicts that need it say \"not testable\").",
            items.len()
        ));
        d.push(Block::List(items));
    }
}
