//! Verdicts on the scenarios' claims. A claim is the scenario's list of checks
//! ([`checks::Check`], declared with the scenario); each check compares measures of the runs
//! ([`measures::Measure`]) with stated bounds, and the verdict is `reproduced` (every check
//! passes), `partly reproduced` (some do), `not reproduced` (none do) or `not testable` (a run it
//! needs failed, was capped or is missing). A scenario without checks is reported as "no rule",
//! never as reproduced. The text of every rule is generated from the checks that evaluate it.

pub mod measures;

use super::execute::{variant_label, Results};
use super::run::RunResult;
use super::scenario::checks::{num, Bound, Check, Condition, Selector};
use super::scenario::Scenario;
use crate::model::{LockedMomentum, Variant};
use serde::Serialize;
use std::cell::RefCell;
use std::collections::HashMap;
use std::rc::Rc;

/// Outcome of a claim.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    /// Every check passes.
    Reproduced,
    /// Some checks pass.
    PartlyReproduced,
    /// No check passes.
    NotReproduced,
    /// A run the claim needs failed, was capped or is missing.
    NotTestable,
    /// The scenario states no checks.
    NoRule,
}

impl Verdict {
    /// The word printed in the report.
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

/// One evaluated check.
#[derive(Debug, Clone, Serialize)]
pub struct CheckResult {
    /// What the caption asserts, in words (the check's `says`).
    pub claim: String,
    /// The measured value(s), e.g. `D(centre of mass, coupled) = 4.562`.
    pub value: String,
    /// The bound(s), e.g. `≥ 1`.
    pub rule: String,
    /// Whether every condition holds.
    pub pass: bool,
}

/// A named number a verdict rests on (compared between added-mass models in the report).
#[derive(Debug, Clone, Serialize)]
pub struct NamedValue {
    /// The measure's label.
    pub name: String,
    /// Its value.
    pub value: f64,
}

/// The verdict on one scenario for one method, coupled model and locked mapping.
#[derive(Debug, Clone, Serialize)]
pub struct Assessment {
    /// Scenario name.
    pub scenario: String,
    /// Method name.
    pub method: String,
    /// Coupled added-mass model's name.
    pub added_mass: String,
    /// The locked mapping, for claims that read the locked variant.
    pub locked: Option<LockedMomentum>,
    /// The verdict.
    pub verdict: Verdict,
    /// Every check, in the scenario's order (empty when not testable).
    pub checks: Vec<CheckResult>,
    /// The numbers the checks compared.
    pub metrics: Vec<NamedValue>,
    /// Why the claim could not be tested.
    pub error: Option<String>,
}

impl Assessment {
    /// `D(…) = 4.562 (≥ 1 ✓); … → partly reproduced`.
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

pub use crate::integrators::method::short_e;

/// A relative change in per cent with one decimal and a sign (`+14.2%`), `0.0%` when it rounds
/// to zero.
pub fn change_percent(rel: f64) -> String {
    let s = format!("{:+.1}%", 100.0 * rel);
    if s == "+0.0%" || s == "-0.0%" {
        "0.0%".into()
    } else {
        s
    }
}

type R<T> = std::result::Result<T, String>;
use measures::Split;

/// The runs a claim reads: one scenario under one method, coupled model and locked mapping.
pub struct ClaimRuns<'a> {
    /// The outcomes of the matrix.
    pub results: &'a Results<'a>,
    /// The scenario judged.
    pub scenario: &'a Scenario,
    /// The method.
    pub method: &'a str,
    /// The added-mass model's name.
    pub added_mass: &'a str,
    /// Locked mapping of the locked runs.
    pub mapping: LockedMomentum,
    /// Angular-momentum splits already computed, by run.
    splits: RefCell<HashMap<*const RunResult, Split>>,
}

impl<'a> ClaimRuns<'a> {
    /// The runs of `scenario` under `method`, `added_mass` and `mapping`.
    pub fn new(
        results: &'a Results<'a>,
        scenario: &'a Scenario,
        method: &'a str,
        added_mass: &'a str,
        mapping: LockedMomentum,
    ) -> ClaimRuns<'a> {
        ClaimRuns {
            results,
            scenario,
            method,
            added_mass,
            mapping,
            splits: RefCell::new(HashMap::new()),
        }
    }

    fn run(&self, scenario: Option<&str>, v: Variant) -> R<&'a RunResult> {
        let scenario = scenario.unwrap_or(&self.scenario.name);
        let label = variant_label(v, (v == Variant::Locked).then_some(self.mapping));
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

    fn split(&self, r: &RunResult) -> R<Split> {
        let key = r as *const RunResult;
        if let Some(s) = self.splits.borrow().get(&key) {
            return Ok(s.clone());
        }
        let s = Rc::new(super::analysis::angular_momentum_split(r).map_err(|e| e.to_string())?);
        self.splits.borrow_mut().insert(key, s.clone());
        Ok(s)
    }

    /// The value `sel` selects.
    pub fn value(&self, sel: &Selector) -> R<f64> {
        let r = self.run(sel.scenario.as_deref(), sel.variant)?;
        let other = match sel.args.against {
            Some(v) => Some(self.run(sel.scenario.as_deref(), v)?),
            None => None,
        };
        measures::evaluate(sel.measure, &sel.args, r, other, &|r| self.split(r))
    }
}

/// The value and (relative bound) reference value of a condition.
fn condition_values(c: &Condition, runs: &ClaimRuns) -> R<(f64, Option<f64>)> {
    let x = runs.value(&c.selector)?;
    let reference = match &c.bound {
        Bound::Relative(_, _, of) => Some(runs.value(of)?),
        Bound::Absolute(..) => None,
    };
    Ok((x, reference))
}

fn evaluate(
    check: &Check,
    runs: &ClaimRuns,
    mapping: Option<LockedMomentum>,
    metrics: &mut Vec<NamedValue>,
) -> R<CheckResult> {
    let (mut values, mut rules, mut pass) = (Vec::new(), Vec::new(), true);
    for c in &check.conditions {
        let (x, reference) = condition_values(c, runs)?;
        let label = c.selector.label(mapping);
        values.push(format!("{label} = {}", num(x)));
        let mut rule = c.threshold(mapping);
        let mut named = vec![(label, x)];
        if let (Some(y), Bound::Relative(_, _, of)) = (reference, &c.bound) {
            rule.push_str(&format!(" = {}", num(y)));
            named.push((of.label(mapping), y));
        }
        for (name, value) in named {
            if !metrics.iter().any(|m| m.name == name) {
                metrics.push(NamedValue { name, value });
            }
        }
        rules.push(rule);
        pass &= c.passes(x, reference);
    }
    for sel in &check.show {
        let (name, value) = (sel.label(mapping), runs.value(sel)?);
        values.push(format!("{name} = {}", num(value)));
        if !metrics.iter().any(|m| m.name == name) {
            metrics.push(NamedValue { name, value });
        }
    }
    Ok(CheckResult {
        claim: check.says.clone(),
        value: values.join(", "),
        rule: rules.join(", "),
        pass,
    })
}

/// Judge `runs.scenario`'s checks.
pub fn assess(runs: &ClaimRuns) -> Assessment {
    let sc = runs.scenario;
    let locked = sc
        .checks
        .iter()
        .any(Check::uses_locked)
        .then_some(runs.mapping);
    let mut metrics = Vec::new();
    let checks: R<Vec<CheckResult>> = sc
        .checks
        .iter()
        .map(|c| evaluate(c, runs, locked, &mut metrics))
        .collect();
    let (verdict, checks, metrics, error) = match checks {
        Err(e) => (Verdict::NotTestable, Vec::new(), Vec::new(), Some(e)),
        Ok(c) => {
            let pass = c.iter().filter(|c| c.pass).count();
            let v = if pass == c.len() {
                Verdict::Reproduced
            } else if pass == 0 {
                Verdict::NotReproduced
            } else {
                Verdict::PartlyReproduced
            };
            (v, c, metrics, None)
        }
    };
    Assessment {
        scenario: sc.name.clone(),
        method: runs.method.into(),
        added_mass: runs.added_mass.to_string(),
        locked,
        verdict,
        checks,
        metrics,
        error,
    }
}

/// The rule of a scenario in words (`None` without checks).
pub fn rule_text(sc: &Scenario) -> Option<String> {
    (!sc.checks.is_empty()).then(|| {
        sc.checks
            .iter()
            .map(Check::describe)
            .collect::<Vec<_>>()
            .join("; ")
    })
}

/// Every assessment of `scenario` for the given methods and coupled models: one per locked mapping
/// the scenario lists when a check reads the locked variant, else one.
pub fn assess_scenario(
    results: &Results,
    scenario: &Scenario,
    methods: &[String],
    models: &[&str],
) -> Vec<Assessment> {
    if scenario.checks.is_empty() {
        return Vec::new();
    }
    let mappings: Vec<LockedMomentum> = if scenario.checks.iter().any(Check::uses_locked) {
        scenario.locked_momentum.clone()
    } else {
        vec![LockedMomentum::Total]
    };
    let mut out = Vec::new();
    for model in models {
        for &mapping in &mappings {
            for method in methods {
                out.push(assess(&ClaimRuns::new(
                    results, scenario, method, model, mapping,
                )));
            }
        }
    }
    out
}
