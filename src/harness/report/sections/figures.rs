//! One section per paper figure (scenarios grouped by the number of their `figNN…` name): the
//! claim, the rule, the verdicts, the effect of the exact added mass, the checks in detail, the
//! verdict of every method, the runs that failed or were shortened, and the panels.

use super::mapping_label;
use crate::harness::claims::{change_percent, rule_text, Assessment, Verdict};
use crate::harness::execute::{variant_label, Outcome};
use crate::harness::report::document::{Block, Cell, Doc};
use crate::harness::report::locomotion::{self, Locomotion};
use crate::harness::report::ReportData;
use crate::harness::scenario::checks::num;
use crate::harness::scenario::Scenario;
use crate::model::LockedMomentum;

/// `("4", "a")` for `fig04a`; `(name, "")` for names that are not `figNN…`.
pub fn figure_of(name: &str) -> (String, String) {
    if let Some(rest) = name.strip_prefix("fig") {
        let digits: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
        if !digits.is_empty() {
            let n: u32 = digits.parse().unwrap_or(0);
            return (n.to_string(), rest[digits.len()..].to_string());
        }
    }
    (name.to_string(), String::new())
}

/// One `## Figure N` section per figure, holding its scenarios.
pub fn figure_sections(d: &mut Doc, c: &ReportData) {
    let mut figures: Vec<String> = Vec::new();
    for sc in &c.scenarios {
        let f = figure_of(&sc.name).0;
        if !figures.contains(&f) {
            figures.push(f);
        }
    }
    for f in &figures {
        let title = if f.chars().all(|ch| ch.is_ascii_digit()) {
            format!("Figure {f}")
        } else {
            format!("Scenario {f}")
        };
        d.heading(2, &format!("figure-{f}"), title);
        let mut mine: Vec<&Scenario> = c
            .scenarios
            .iter()
            .filter(|s| &figure_of(&s.name).0 == f)
            .collect();
        mine.sort_by_key(|s| s.zero_momentum); // the captioned data first, then the corrected
        for sc in mine {
            figure_section(d, c, sc);
        }
    }
}

fn figure_section(d: &mut Doc, c: &ReportData, sc: &Scenario) {
    d.heading(3, &sc.name, format!("{} — {}", sc.name, sc.title));
    d.labelled("Claim.", sc.claim.clone());
    initial_data_note(d, c, sc);
    if let Some(b) = &sc.base {
        d.para(format!(
            "Extends {} (`base`); runs with identical parameters are reused, not recomputed.",
            b.file_name()
                .map(|f| f.to_string_lossy().into_owned())
                .unwrap_or_default()
        ));
    }
    let Some(rule) = rule_text(sc) else {
        d.para(
            "No verdict rule is defined for this scenario: its claim is not tested automatically.",
        );
        panels_block(d, c, sc);
        return;
    };
    d.labelled("Rule.", rule);
    let head = c.headline(&sc.name);
    let items = head
        .iter()
        .map(|a| {
            let which = match a.locked {
                Some(m) => format!("{}, locked mapping {}", a.added_mass, m.name()),
                None => a.added_mass.to_string(),
            };
            format!("{which}: {}", a.sentence())
        })
        .collect();
    d.labelled("Verdict", format!("(reference method {}):", c.reference));
    d.push(Block::List(items));
    super::long_time::figure_note(d, c, sc);
    model_comparison(d, c, sc, &head);
    coasting_block(d, c, sc);
    checks_table(d, c, &head);
    verdict_by_method(d, c, sc);
    runs_block(d, c, sc);
    panels_block(d, c, sc);
}

/// Which initial data the verdicts are for: momentum-corrected (`zero_momentum`) or the
/// caption's, naming the scenario that reruns the other.
fn initial_data_note(d: &mut Doc, c: &ReportData, sc: &Scenario) {
    let same = |a: &std::path::Path, b: &std::path::Path| {
        std::fs::canonicalize(a)
            .ok()
            .is_some_and(|x| std::fs::canonicalize(b).ok() == Some(x))
    };
    if sc.zero_momentum {
        d.labelled(
            "Initial data: momentum-corrected.",
            "`[initial] zero_momentum = true`: the ring-centre velocity is solved for zero total linear \
             momentum (bodies + fluid) under each added-mass model, so |p(0)| = 0 to round-off; the verdicts \
             below are for the corrected data.",
        );
        return;
    }
    let corrected: Vec<&str> = c
        .scenarios
        .iter()
        .filter(|o| o.zero_momentum && o.base.as_deref().is_some_and(|b| same(b, &sc.path)))
        .map(|o| o.name.as_str())
        .collect();
    if !corrected.is_empty() {
        d.labelled(
            "Initial data: as captioned.",
            format!(
                "The verdicts below are for the caption's initial velocities as printed; {} reruns them \
                 momentum-corrected (`zero_momentum = true`).",
                corrected.join(", ")
            ),
        );
    }
}

/// Rows `(quantity, mapping, value under the first model, under the other, change)` and the
/// verdicts that change between the first coupled model and the others.
fn comparison_rows(
    c: &ReportData,
    sc: &Scenario,
    head: &[&Assessment],
) -> (Vec<Vec<Cell>>, Vec<String>) {
    let models = c.model_names();
    let base_model = models[0];
    let (mut rows, mut changes) = (Vec::new(), Vec::new());
    for a in head.iter().filter(|a| a.added_mass == base_model) {
        for &other in models.iter().skip(1) {
            let Some(b) = head
                .iter()
                .find(|x| x.added_mass == other && x.locked == a.locked)
            else {
                continue;
            };
            if a.verdict != b.verdict {
                changes.push(format!(
                    "{}{}: {} under {base_model}, {} under {other}",
                    sc.name,
                    a.locked
                        .map(|m| format!(" (locked {})", m.name()))
                        .unwrap_or_default(),
                    a.verdict.label(),
                    b.verdict.label()
                ));
            }
            for m in &a.metrics {
                let Some(mb) = b.metrics.iter().find(|x| x.name == m.name) else {
                    continue;
                };
                let rel = if m.value != 0.0 {
                    change_percent((mb.value - m.value) / m.value.abs())
                } else {
                    "—".into()
                };
                // A number that does not depend on the locked mapping is shown once.
                let (va, vb) = (num(m.value), num(mb.value));
                if let Some(r) = rows.iter_mut().find(|r: &&mut Vec<Cell>| {
                    r[0].text == m.name && r[2].text == va && r[3].text == vb
                }) {
                    r[1] = "any".into();
                    continue;
                }
                rows.push(vec![
                    m.name.clone().into(),
                    mapping_label(a.locked).into(),
                    va.into(),
                    vb.into(),
                    rel.into(),
                ]);
            }
        }
    }
    (rows, changes)
}

fn model_comparison(d: &mut Doc, c: &ReportData, sc: &Scenario, head: &[&Assessment]) {
    if c.models.len() < 2 {
        return;
    }
    let models = c.model_names();
    let base_model = models[0];
    let (rows, changes) = comparison_rows(c, sc, head);
    if rows.is_empty() {
        let missing: Vec<&str> = models
            .iter()
            .copied()
            .filter(|m| !head.iter().any(|a| a.added_mass == *m && a.error.is_none()))
            .collect();
        if !missing.is_empty() {
            d.para(format!(
                "No comparison between added-mass models: the verdict is not testable under {}.",
                missing.join(", ")
            ));
        }
        return;
    }
    let other = models[1..].join(", ");
    d.labelled(
        "Exact added mass.",
        if changes.is_empty() {
            format!(
                "The verdict is the same under {base_model} and {other}; the numbers it rests on:"
            )
        } else {
            format!(
                "The exact added mass changes the verdict: {}. The numbers:",
                changes.join("; ")
            )
        },
    );
    let h1 = base_model.to_string();
    d.table(&["quantity", "locked mapping", &h1, &other, "change"], rows);
}

/// The coasting and shape-driven displacements of `sc` and what they mean for its claim.
fn coasting_block(d: &mut Doc, c: &ReportData, sc: &Scenario) {
    let rows: Vec<&Locomotion> = c
        .locomotion
        .iter()
        .filter(|l| l.scenario == sc.name)
        .collect();
    let Some(text) = locomotion::interpretation(sc, &rows) else {
        return;
    };
    d.labelled("Coasting or swimming.", text);
    d.table(
        &LOCOMOTION_HEADER,
        rows.iter().map(|l| locomotion_row(l)).collect(),
    );
}

/// Columns of the coasting tables.
pub const LOCOMOTION_HEADER: [&str; 7] = [
    "scenario",
    "model",
    "|p(0)|",
    "coupled |X(t_end) − X(0)|",
    "locked (total), coasting",
    locomotion::LABEL,
    "share",
];

/// A row of [`LOCOMOTION_HEADER`].
pub fn locomotion_row(l: &Locomotion) -> Vec<Cell> {
    vec![
        l.scenario.clone().into(),
        l.added_mass.to_string().into(),
        num(l.initial_momentum).into(),
        num(l.coupled_displacement).into(),
        num(l.coasting_displacement).into(),
        num(l.shape_driven_displacement).into(),
        locomotion::percent(l.share()).into(),
    ]
}

fn checks_table(d: &mut Doc, c: &ReportData, head: &[&Assessment]) {
    let mut rows = Vec::new();
    for a in head {
        for ch in &a.checks {
            rows.push(vec![
                a.added_mass.to_string().into(),
                mapping_label(a.locked).into(),
                ch.claim.clone().into(),
                ch.value.clone().into(),
                ch.rule.clone().into(),
                Cell::verdict(if ch.pass { "pass" } else { "FAIL" }),
            ]);
        }
    }
    if !rows.is_empty() {
        d.labelled("Checks", format!("({}):", c.reference));
        d.table(
            &[
                "model",
                "locked mapping",
                "claim",
                "value",
                "threshold",
                "result",
            ],
            rows,
        );
    }
}

fn verdict_by_method(d: &mut Doc, c: &ReportData, sc: &Scenario) {
    let mine: Vec<&Assessment> = c
        .assessments
        .iter()
        .filter(|a| a.scenario == sc.name)
        .collect();
    let mut cols = Vec::new();
    for a in &mine {
        if !cols.contains(&(a.added_mass.as_str(), a.locked)) {
            cols.push((a.added_mass.as_str(), a.locked));
        }
    }
    let mut header = vec!["method".to_string()];
    header.extend(cols.iter().map(|(m, l)| match l {
        Some(l) => format!("{m}, locked {}", l.name()),
        None => m.to_string(),
    }));
    let find = |model: &str, l: Option<LockedMomentum>, method: &str| {
        mine.iter()
            .find(|a| a.added_mass == model && a.locked == l && a.method == method)
    };
    let (mut rows, mut disagree, mut untestable) =
        (Vec::new(), Vec::<String>::new(), Vec::<String>::new());
    for m in &c.methods {
        let mut row: Vec<Cell> = vec![m.name().to_string().into()];
        for &(model, l) in &cols {
            let a = find(model, l, m.name());
            if let (Some(a), Some(r)) = (a, find(model, l, &c.reference)) {
                let who = format!("{} ({model})", m.name());
                if a.verdict == Verdict::NotTestable {
                    if !untestable.contains(&who) {
                        untestable.push(who);
                    }
                } else if a.verdict != r.verdict && !disagree.contains(&who) {
                    disagree.push(who);
                }
            }
            row.push(Cell::verdict(a.map(|a| a.verdict.label()).unwrap_or("—")));
        }
        rows.push(row);
    }
    let mut text = if disagree.is_empty() {
        "Every method whose runs could be judged gives the reference method's verdict.".to_string()
    } else {
        format!(
            "Differs from the reference method for: {}.",
            disagree.join(", ")
        )
    };
    if !untestable.is_empty() {
        text.push_str(&format!(
            " Not testable (a run capped by the budget or failed): {}.",
            untestable.join(", ")
        ));
    }
    d.labelled("Verdict by method.", text);
    let hdr: Vec<&str> = header.iter().map(|s| s.as_str()).collect();
    d.table(&hdr, rows);
}

/// Failed and shortened runs of `sc`, and the runs it reuses from other scenarios.
fn run_notes(c: &ReportData, sc: &Scenario) -> Vec<String> {
    let mine: Vec<&Outcome> = c
        .outcomes
        .iter()
        .filter(|o| o.key.scenario == sc.name)
        .collect();
    let mut items = Vec::new();
    let mut grouped: Vec<(String, Vec<String>)> = Vec::new();
    for o in &mine {
        if let Err(e) = &o.result {
            items.push(format!("{} FAILED: {e}", o.key.label()));
        }
        if let Some(n) = o.note.as_deref().filter(|n| *n != "quick") {
            let who = format!(
                "{} / {} / {}",
                o.key.method,
                o.key.added_mass,
                variant_label(o.key.variant, o.key.locked)
            );
            match grouped.iter_mut().find(|g| g.0 == n) {
                Some(g) => g.1.push(who),
                None => grouped.push((n.to_string(), vec![who])),
            }
        }
    }
    for (n, who) in grouped {
        items.push(format!("{} runs {n}: {}", who.len(), who.join(", ")));
    }
    let reused: Vec<&&Outcome> = mine
        .iter()
        .filter(|o| {
            o.reused_from
                .as_ref()
                .is_some_and(|k| k.scenario != sc.name)
        })
        .collect();
    if !reused.is_empty() {
        let mut from: Vec<String> = reused
            .iter()
            .filter_map(|o| o.reused_from.as_ref().map(|k| k.scenario.clone()))
            .collect();
        from.dedup();
        items.push(format!(
            "{} of its {} runs reuse the runs of {} (identical parameters)",
            reused.len(),
            mine.len(),
            from.join(", ")
        ));
    }
    items
}

fn runs_block(d: &mut Doc, c: &ReportData, sc: &Scenario) {
    let items = run_notes(c, sc);
    if !items.is_empty() {
        d.labelled("Runs.", "");
        d.push(Block::List(items));
    }
}

fn panels_block(d: &mut Doc, c: &ReportData, sc: &Scenario) {
    for (name, model, files) in &c.panels {
        if name == &sc.name && !files.is_empty() {
            d.labelled("Panels", format!("({model}, {}):", c.reference));
            d.push(Block::Images(files.clone()));
        }
    }
}
