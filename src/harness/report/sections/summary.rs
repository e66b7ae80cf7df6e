//! The summary of verdicts (one row per scenario, one column per coupled model) and the rules:
//! each scenario's checks in words, generated from the checks that compute the verdicts, with
//! the definition of every measure they use.

use super::figures;
use crate::harness::claims::{rule_text, Assessment, Verdict};
use crate::harness::report::document::{Block, Cell, Doc};
use crate::harness::report::locomotion;
use crate::harness::report::ReportData;
use crate::harness::scenario::measures::Measure;

fn verdict_cell(list: &[&Assessment]) -> String {
    if list.is_empty() {
        return "—".into();
    }
    list.iter()
        .map(|a| match a.locked {
            Some(m) => format!("{} ({})", a.verdict.label(), m.name()),
            None => a.verdict.label().to_string(),
        })
        .collect::<Vec<_>>()
        .join("; ")
}

fn rank(v: Verdict) -> usize {
    match v {
        Verdict::Reproduced => 0,
        Verdict::PartlyReproduced => 1,
        Verdict::NotReproduced => 2,
        Verdict::NotTestable => 3,
        Verdict::NoRule => 4,
    }
}

/// Per coupled model: the number of scenarios with a rule and how many of them are reproduced,
/// partly reproduced, not reproduced, not testable (each scenario counted once, by its best
/// verdict over the locked mappings). The summary and the command line's last line both print
/// these.
pub fn scenario_counts(c: &ReportData) -> Vec<(String, usize, [usize; 4])> {
    c.model_names()
        .into_iter()
        .map(|m| {
            let mut n = [0usize; 5];
            for sc in &c.scenarios {
                let best = c
                    .headline(&sc.name)
                    .iter()
                    .filter(|a| a.added_mass == m)
                    .map(|a| rank(a.verdict))
                    .min();
                if let Some(b) = best {
                    n[b] += 1;
                }
            }
            (m.to_string(), n[..4].iter().sum(), [n[0], n[1], n[2], n[3]])
        })
        .collect()
}

/// The counts of [`scenario_counts`] in words.
fn counts(c: &ReportData) -> Vec<String> {
    let mut items = Vec::new();
    for (m, judged, n) in scenario_counts(c) {
        items.push(format!(
            "{m}: of {judged} scenarios with a rule, {} reproduced, {} partly reproduced, {} not reproduced, {} not testable (best verdict over the locked mappings)",
            n[0], n[1], n[2], n[3]
        ));
    }
    items
}

/// `## Summary of verdicts`.
pub fn summary_section(d: &mut Doc, c: &ReportData) {
    d.heading(2, "summary", "Summary of verdicts");
    d.para(format!(
        "Reference method {}. Where a rule reads the locked variant, the verdict is given for each locked \
         initial-velocity mapping (docs/model.md: `total` matches the momenta of fluid + bodies, `bodies` those of \
         the cylinders alone).",
        c.reference
    ));
    let mut header: Vec<String> = vec!["scenario".into(), "claim".into()];
    header.extend(c.model_names().iter().map(|m| m.to_string()));
    let mut rows = Vec::new();
    for sc in &c.scenarios {
        let h = c.headline(&sc.name);
        let mut row: Vec<Cell> = vec![sc.name.clone().into(), sc.claim.clone().into()];
        for m in c.model_names() {
            let list: Vec<&Assessment> = h.iter().copied().filter(|a| a.added_mass == m).collect();
            row.push(Cell::verdict(if sc.checks.is_empty() {
                "no rule".to_string()
            } else {
                verdict_cell(&list)
            }));
        }
        rows.push(row);
    }
    let hdr: Vec<&str> = header.iter().map(|s| s.as_str()).collect();
    d.table(&hdr, rows);
    d.push(Block::List(counts(c)));
}

/// `## Verdict rules and thresholds`: every scenario's checks and the measures they use.
pub fn rules_section(d: &mut Doc, c: &ReportData) {
    d.heading(2, "rules", "Verdict rules and thresholds");
    d.para(
        "A claim is the scenario file's list of checks (`[[check]]`); each compares measures of the runs with \
         stated bounds, and the text below is generated from those checks. Verdict: reproduced = every check \
         passes, partly reproduced = some do, NOT reproduced = none do, not testable = a run it needs failed. \
         Window means ⟨·⟩ average the samples of a tenth of the run (first, [0.45, 0.55] t_end, last).",
    );
    let items: Vec<String> = c
        .scenarios
        .iter()
        .filter_map(|sc| rule_text(sc).map(|r| format!("{}: {r}", sc.name)))
        .collect();
    d.push(Block::List(items));
    let mut used: Vec<Measure> = Vec::new();
    for sc in &c.scenarios {
        for ch in &sc.checks {
            for cond in &ch.conditions {
                for m in [Some(cond.selector.measure), cond.reference_measure()]
                    .into_iter()
                    .flatten()
                {
                    if !used.contains(&m) {
                        used.push(m);
                    }
                }
            }
        }
    }
    used.sort_by_key(|m| Measure::all().iter().position(|x| x == m));
    if !used.is_empty() {
        d.labelled("Measures", "used by these checks:");
        d.push(Block::List(
            used.iter()
                .map(|m| format!("{}: {}", m.name(), m.definition()))
                .collect(),
        ));
    }
}

/// `## Coasting and swimming`: the shape-driven displacement of every free ring beside the
/// coasting of the rigid ring with the same momentum.
pub fn locomotion_section(d: &mut Doc, c: &ReportData) {
    if c.locomotion.is_empty() {
        return;
    }
    d.heading(2, "coasting", "Coasting and swimming");
    d.para(format!(
        "A free ring whose initial velocities give bodies + fluid a net momentum moves even when rigid. \
         The locked ring under the `total` mapping starts from the same positions with the same total momentum, \
         so it shows the coasting alone; the {} |X_com,coupled(t_end) − X_com,locked(t_end)| is what the \
         shape changes add (units a, reference method {}; `share` = {} / coupled displacement, — where the coupled ring stays within 0.5 of its start). \
         Each figure's section says what this means for its claim.",
        locomotion::LABEL,
        c.reference,
        locomotion::LABEL
    ));
    d.table(
        &figures::LOCOMOTION_HEADER,
        c.locomotion.iter().map(figures::locomotion_row).collect(),
    );
}
