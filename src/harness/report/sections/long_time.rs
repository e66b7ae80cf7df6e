//! `## Long-time dynamics`: the verdicts over both windows, the Floquet predictions, every long
//! run (fit, saturation, cross-check, cost) and the charts of ⟨Γ1⟩ on linear and log axes; and
//! the "beyond the paper's window" note of the figure sections.

use super::{sci, wall};
use crate::harness::report::document::{Block, Cell, Doc, WALL_HEADER};
use crate::harness::report::long_time::{LongRun, Prediction};
use crate::harness::report::ReportData;
use crate::harness::scenario::Scenario;

/// The long-time verdicts of `sc` in its figure section (nothing if it is not studied).
pub fn figure_note(d: &mut Doc, c: &ReportData, sc: &Scenario) {
    let items: Vec<String> = c
        .long_time
        .verdicts
        .iter()
        .filter(|v| v.scenario == sc.name)
        .map(|v| v.text.clone())
        .collect();
    if !items.is_empty() {
        d.labelled(
            "Beyond the paper's window",
            "(long-time study, section Long-time dynamics):",
        );
        d.push(Block::List(items));
    }
}

fn prediction_row(p: &Prediction) -> Vec<Cell> {
    vec![
        p.scenario.clone().into(),
        p.added_mass.to_string().into(),
        p.period
            .map(|t| format!("{t:.10}"))
            .unwrap_or("—".into())
            .into(),
        sci(p.distance).into(),
        p.multiplier
            .map(|m| format!("{m:.7}"))
            .unwrap_or("—".into())
            .into(),
        p.rate
            .map(|r| format!("{r:.4e}"))
            .unwrap_or("—".into())
            .into(),
        p.doubling_time
            .map(|t| format!("{t:.0}"))
            .unwrap_or("—".into())
            .into(),
        wall(Some(p.wall_seconds)),
        p.error.clone().unwrap_or_default().into(),
    ]
}

fn run_row(r: &LongRun) -> Vec<Cell> {
    let s = r.series.as_ref();
    let fit = s.and_then(|s| s.fit);
    let last = s.and_then(|s| s.mean_gamma1.last().copied());
    let mut note: Vec<String> = r.note.iter().cloned().collect();
    if r.reused {
        note.push("computed once for an identical run (matrix or another scenario)".into());
    }
    note.extend(r.error.iter().map(|e| format!("failed: {e}")));
    vec![
        r.scenario.clone().into(),
        r.added_mass.to_string().into(),
        r.method.clone().into(),
        format!("{}", r.t_end).into(),
        sci(last).into(),
        fit.map(|f| {
            format!(
                "{:.4e} (R² {:.5}, t {}–{})",
                f.rate, f.r_squared, f.t_from, f.t_to
            )
        })
        .unwrap_or("—".into())
        .into(),
        s.and_then(|s| s.saturation)
            .map(|x| format!("{:.0} (⟨Γ1⟩ = {:.3})", x.t, x.level))
            .unwrap_or("—".into())
            .into(),
        sci(r.max_deviation_from_primary).into(),
        wall(s.map(|s| s.wall_seconds)),
        note.join("; ").into(),
    ]
}

/// `## Long-time dynamics`.
pub fn long_time_section(d: &mut Doc, c: &ReportData) {
    let lt = &c.long_time;
    if lt.runs.is_empty() && lt.predictions.is_empty() {
        return;
    }
    let s = &c.settings.long_time;
    d.heading(2, "long-time", "Long-time dynamics");
    d.para(format!(
        "The paper's time windows are shorter than the time scale of the instability of the mode-2 motion. \
         The scenarios {} are run to their `[run] long_t_end` ([long_time] of the settings: methods per \
         added-mass model, the first of each model is the primary run; coupled variant). ⟨Γ1⟩ is the mean of Γ1 \
         over windows of {} time units. Growth rate: the least-squares slope of ln|⟨Γ1⟩_(k+10) − ⟨Γ1⟩_k| \
         over the windows where it rises above ten times its first values and before it reaches a fifth of its \
         maximum (docs/stability.md). Saturation: the first 10-window interval after the fit over which ⟨Γ1⟩ \
         changes by less than a tenth of the largest change over any earlier one. Floquet prediction: the \
         periodic orbit found by shooting from the scenario's initial data, its largest nontrivial multiplier μ \
         and λ = ln|μ|/T. The long runs start first in the report's batch.",
        s.scenarios.join(", "),
        s.window
    ));
    d.labelled("Verdicts", "over both windows (primary run of each model):");
    d.push(Block::List(
        lt.verdicts.iter().map(|v| v.text.clone()).collect(),
    ));
    d.heading(3, "long-time-floquet", "Floquet predictions");
    let rows = lt.predictions.iter().map(prediction_row).collect();
    d.table(
        &[
            "scenario",
            "model",
            "period T",
            "distance",
            "|μ|max",
            "λ = ln|μ|/T",
            "doubling time",
            WALL_HEADER,
            "error",
        ],
        rows,
    );
    d.heading(3, "long-time-runs", "Long runs");
    let rows = lt.runs.iter().map(run_row).collect();
    d.table(
        &[
            "scenario",
            "model",
            "method",
            "t_end",
            "⟨Γ1⟩ last window",
            "fitted λ",
            "saturation t",
            "max |Δ⟨Γ1⟩| vs primary",
            WALL_HEADER,
            "note",
        ],
        rows,
    );
    for (sc, files) in &lt.files {
        d.heading(
            3,
            &format!("long-time-{sc}"),
            format!("{sc}: ⟨Γ1⟩ on linear and log axes"),
        );
        d.push(Block::Images(files.clone()));
    }
}
