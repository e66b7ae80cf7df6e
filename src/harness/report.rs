//! `hydroring report`: runs the whole matrix ([`super::sweep`]), judges every caption
//! ([`super::claims`]), redraws the paper's panels ([`super::plots`]), tabulates conservation and
//! cost, runs the work–precision study ([`super::workprec`]) and writes `OUT/index.md`,
//! `OUT/index.html` (self-contained, SVGs beside it), `OUT/report.json` (every number) and
//! `OUT/plots.json` (what every SVG holds).
//!
//! Settings (reference method, quick mode, budget caps, work–precision grids) come from a TOML
//! file, by default `validation/report.toml`; without it built-in defaults apply and the report
//! says so. Output is deterministic apart from wall-clock times, which are marked
//! ([`super::document`]) and stored under keys containing `wall` in the JSON.

use super::claims::{self, num, Assessment, Verdict};
use super::document::{Block, Cell, Doc, WALL_HEADER};
use super::method::load_method;
use super::plots::{self, PlotSink};
use super::run::write_atomic;
use super::scenario::Scenario;
use super::sweep::{self, Cap, Outcome, Progress, QuickSettings, Results};
use super::workprec::{self, PointResult, Role, WorkPrecisionSettings};
use crate::error::{Error, Result};
use crate::integrators::MethodConfig;
use crate::model::LockedMomentum;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The settings file (`validation/report.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReportSettings {
    /// Method whose runs give the headline verdicts and the figure panels (default `rk45`).
    #[serde(default = "ReportSettings::default_reference")]
    pub reference_method: String,
    /// `--quick`.
    #[serde(default)]
    pub quick: QuickSettings,
    /// Budget caps for slow combinations.
    #[serde(default)]
    pub cap: Vec<Cap>,
    /// Scenarios whose coupled runs get |ΔE|/E₀ and |Δh| against time per method.
    #[serde(default = "ReportSettings::default_conservation")]
    pub conservation_plots: Vec<String>,
    #[serde(default)]
    pub work_precision: WorkPrecisionSettings,
}

impl ReportSettings {
    fn default_reference() -> String {
        "rk45".into()
    }
    fn default_conservation() -> Vec<String> {
        vec!["fig04a".into(), "fig07".into()]
    }

    /// Read a settings file (unknown keys are errors naming the file).
    pub fn load(path: &Path) -> Result<ReportSettings> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| Error::Io {
            path: file.clone(),
            reason: e.to_string(),
        })?;
        let s: ReportSettings = toml::from_str(&text)
            .map_err(|e| Error::input(&file, "toml", e.to_string().trim_end().to_string()))?;
        for (k, c) in s.cap.iter().enumerate() {
            if let Some(st) = &c.step {
                if st != "fixed" && st != "adaptive" {
                    return Err(Error::input(
                        &file,
                        format!("cap[{}].step", k + 1),
                        format!("expected \"fixed\" or \"adaptive\", got {st:?}"),
                    ));
                }
            }
            if !(c.t_end.is_finite() && c.t_end > 0.0) {
                return Err(Error::input(
                    &file,
                    format!("cap[{}].t_end", k + 1),
                    "must be > 0",
                ));
            }
        }
        if !(s.quick.t_end.is_finite() && s.quick.t_end > 0.0) {
            return Err(Error::input(&file, "quick.t_end", "must be > 0"));
        }
        Ok(s)
    }
}

impl Default for ReportSettings {
    fn default() -> Self {
        ReportSettings {
            reference_method: Self::default_reference(),
            quick: QuickSettings::default(),
            cap: Vec::new(),
            conservation_plots: Self::default_conservation(),
            work_precision: WorkPrecisionSettings::default(),
        }
    }
}

/// What `hydroring report` was asked to do.
#[derive(Debug, Clone)]
pub struct ReportOptions {
    pub scenarios_dir: PathBuf,
    pub methods_dir: PathBuf,
    pub out_dir: PathBuf,
    /// Settings file; `None` means `validation/report.toml` if it exists, else the defaults.
    pub settings: Option<PathBuf>,
    pub quick: bool,
    /// Show the progress bar (only drawn when standard error is a terminal).
    pub progress: bool,
}

/// What was written, for the command line's closing message.
#[derive(Debug, Clone)]
pub struct ReportSummary {
    pub index: PathBuf,
    pub runs: usize,
    pub distinct_runs: usize,
    pub failed_runs: usize,
    pub svgs: usize,
    pub wall_seconds: f64,
    /// `(scenario, model, mapping, verdict)` under the reference method.
    pub verdicts: Vec<(String, String, Option<LockedMomentum>, Verdict)>,
}

fn io_err(path: &Path, e: std::io::Error) -> Error {
    Error::Io {
        path: path.display().to_string(),
        reason: e.to_string(),
    }
}

fn toml_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| io_err(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    v.sort();
    if v.is_empty() {
        return Err(Error::input(
            dir.display().to_string(),
            "directory",
            "holds no .toml files",
        ));
    }
    Ok(v)
}

/// Every scenario file of `dir`, by file name.
pub fn load_scenarios(dir: &Path) -> Result<Vec<Scenario>> {
    toml_files(dir)?.iter().map(Scenario::load).collect()
}

/// Every method file of `dir`, by file name.
pub fn load_methods(dir: &Path) -> Result<Vec<MethodConfig>> {
    toml_files(dir)?.iter().map(|p| load_method(p)).collect()
}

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

fn sci(x: Option<f64>) -> String {
    match x {
        Some(v) => format!("{v:.2e}"),
        None => "—".into(),
    }
}

fn wall(x: f64) -> Cell {
    Cell {
        text: format!("{x:.3}"),
        wall: true,
    }
}

fn mapping_label(m: Option<LockedMomentum>) -> String {
    m.map(|m| m.name().to_string())
        .unwrap_or_else(|| "—".into())
}

#[derive(Serialize)]
struct JsonRun<'a> {
    scenario: &'a str,
    method: &'a str,
    added_mass: &'a str,
    variant: &'a str,
    locked_momentum: Option<&'static str>,
    t_end: f64,
    samples: usize,
    note: Option<&'a str>,
    reused_from: Option<String>,
    summary: Option<&'a super::run::Summary>,
    error: Option<&'a str>,
}

#[derive(Serialize)]
struct JsonReport<'a> {
    quick: bool,
    settings: &'a ReportSettings,
    settings_source: &'a str,
    methods: &'a [MethodConfig],
    added_mass_models: &'a [String],
    runs: Vec<JsonRun<'a>>,
    assessments: &'a [Assessment],
    work_precision: &'a [PointResult],
    notes: &'a [String],
    wall_seconds_total: f64,
}

/// Remove the SVGs a previous report listed in `plots.json` (so no stale chart survives).
fn remove_previous(out: &Path) {
    let Ok(text) = std::fs::read_to_string(out.join("plots.json")) else {
        return;
    };
    let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else {
        return;
    };
    for w in v.as_array().into_iter().flatten() {
        if let Some(f) = w.get("file").and_then(|f| f.as_str()) {
            if f.ends_with(".svg") && !f.contains("..") {
                let _ = std::fs::remove_file(out.join(f));
            }
        }
    }
}

/// Run everything and write the report.
pub fn generate(opts: &ReportOptions) -> Result<ReportSummary> {
    let wall0 = Instant::now();
    let (settings, source) = match &opts.settings {
        Some(p) => (ReportSettings::load(p)?, p.display().to_string()),
        None => {
            let p = Path::new("validation/report.toml");
            if p.exists() {
                (ReportSettings::load(p)?, p.display().to_string())
            } else {
                (ReportSettings::default(), "built-in defaults".to_string())
            }
        }
    };
    let scenarios = load_scenarios(&opts.scenarios_dir)?;
    let methods = load_methods(&opts.methods_dir)?;
    let models = sweep::coupled_models();
    let mut notes: Vec<String> = Vec::new();
    let method_names: Vec<String> = methods.iter().map(|m| m.name.clone()).collect();
    let reference = if method_names.contains(&settings.reference_method) {
        settings.reference_method.clone()
    } else {
        notes.push(format!(
            "reference method {:?} has no method file in {}; using {:?}",
            settings.reference_method,
            opts.methods_dir.display(),
            method_names[0]
        ));
        method_names[0].clone()
    };
    for c in &settings.cap {
        for m in &c.methods {
            if !method_names.contains(m) {
                notes.push(format!(
                    "cap for method {m:?}: no such method file (cap unused)"
                ));
            }
        }
    }
    let quick = opts.quick.then_some(&settings.quick);
    let jobs = sweep::plan(&scenarios, &methods, &models, &settings.cap, quick);
    let wp_points = workprec::plan(
        &scenarios,
        &methods,
        &settings.work_precision,
        quick.map(|q| q.t_end),
        &mut notes,
    );
    let mut tasks: Vec<sweep::Task> = jobs
        .iter()
        .map(|j| sweep::Task {
            label: j.key.label(),
            spec: j.spec.clone(),
        })
        .collect();
    tasks.extend(workprec::tasks(&wp_points));
    let distinct = sweep::distinct_runs(&tasks);
    let progress = Progress::new(distinct as u64, opts.progress);
    let mut results = sweep::run_tasks(&tasks, &progress);
    progress.finish();
    let wp_results = results.split_off(jobs.len());
    let outcomes = sweep::outcomes(&jobs, results);
    let wp = workprec::collect(&wp_points, &wp_results);
    let lookup = Results::new(&outcomes);

    let out = &opts.out_dir;
    std::fs::create_dir_all(out).map_err(|e| io_err(out, e))?;
    remove_previous(out);
    let mut sink = PlotSink::new(out);

    // Verdicts for every method; panels with the reference method.
    let mut assessments: Vec<Assessment> = Vec::new();
    let mut panels: Vec<(String, String, Vec<String>)> = Vec::new();
    for sc in &scenarios {
        assessments.extend(claims::assess_scenario(&lookup, sc, &method_names, &models));
        for model in &models {
            let files = plots::figure_panels(&mut sink, &lookup, sc, &reference, model)?;
            panels.push((sc.name.clone(), model.clone(), files));
        }
    }
    let mut conservation_files: Vec<String> = Vec::new();
    for name in &settings.conservation_plots {
        let Some(sc) = scenarios.iter().find(|s| &s.name == name) else {
            notes.push(format!("conservation plots: no scenario named {name:?}"));
            continue;
        };
        for model in &models {
            conservation_files.extend(plots::conservation_panels(
                &mut sink,
                &lookup,
                sc,
                &method_names,
                model,
            )?);
        }
    }
    let wp_files = workprec::charts(&mut sink, &wp)?;

    let ctx = DocCtx {
        opts,
        settings: &settings,
        settings_source: &source,
        scenarios: &scenarios,
        methods: &methods,
        models: &models,
        reference: &reference,
        outcomes: &outcomes,
        assessments: &assessments,
        panels: &panels,
        conservation_files: &conservation_files,
        wp: &wp,
        wp_files: &wp_files,
        notes: &notes,
        distinct,
    };
    let wall_total = wall0.elapsed().as_secs_f64();
    let doc = build_doc(&ctx, wall_total);
    let md = doc.to_markdown();
    let html = doc.to_html("hydroring validation report");
    write_atomic(&out.join("index.md"), md.as_bytes())?;
    write_atomic(&out.join("index.html"), html.as_bytes())?;
    let json = JsonReport {
        quick: opts.quick,
        settings: &settings,
        settings_source: &source,
        methods: &methods,
        added_mass_models: &models,
        runs: outcomes
            .iter()
            .map(|o| JsonRun {
                scenario: &o.key.scenario,
                method: &o.key.method,
                added_mass: &o.key.added_mass,
                variant: o.key.variant.name(),
                locked_momentum: o.key.locked.map(|m| m.name()),
                t_end: o.spec.t_end,
                samples: o.spec.samples,
                note: o.note.as_deref(),
                reused_from: o.reused_from.as_ref().map(|k| k.label()),
                summary: o.result.as_ref().ok().map(|r| &r.summary),
                error: o.result.as_ref().err().map(|e| e.as_str()),
            })
            .collect(),
        assessments: &assessments,
        work_precision: &wp,
        notes: &notes,
        wall_seconds_total: wall_total,
    };
    write_atomic(
        &out.join("report.json"),
        (serde_json::to_string_pretty(&json).expect("report serialises") + "\n").as_bytes(),
    )?;
    write_atomic(
        &out.join("plots.json"),
        (serde_json::to_string_pretty(&sink.written).expect("serialises") + "\n").as_bytes(),
    )?;
    let verdicts = assessments
        .iter()
        .filter(|a| a.method == reference)
        .map(|a| {
            (
                a.scenario.clone(),
                a.added_mass.clone(),
                a.locked,
                a.verdict,
            )
        })
        .collect();
    Ok(ReportSummary {
        index: out.join("index.md"),
        runs: outcomes.len() + wp.len(),
        distinct_runs: distinct,
        failed_runs: outcomes.iter().filter(|o| o.result.is_err()).count()
            + wp.iter().filter(|p| p.failure.is_some()).count(),
        svgs: sink.written.len(),
        wall_seconds: wall0.elapsed().as_secs_f64(),
        verdicts,
    })
}

struct DocCtx<'a> {
    opts: &'a ReportOptions,
    settings: &'a ReportSettings,
    settings_source: &'a str,
    scenarios: &'a [Scenario],
    methods: &'a [MethodConfig],
    models: &'a [String],
    reference: &'a str,
    outcomes: &'a [Outcome],
    assessments: &'a [Assessment],
    panels: &'a [(String, String, Vec<String>)],
    conservation_files: &'a [String],
    wp: &'a [PointResult],
    wp_files: &'a [(String, String, Vec<String>)],
    notes: &'a [String],
    distinct: usize,
}

impl DocCtx<'_> {
    /// Reference-method assessments of a scenario.
    fn headline(&self, scenario: &str) -> Vec<&Assessment> {
        self.assessments
            .iter()
            .filter(|a| a.scenario == scenario && a.method == self.reference)
            .collect()
    }
}

fn method_desc(m: &MethodConfig) -> String {
    let mut p = vec![format!("integrator {}", m.integrator)];
    if let Some(r) = m.rtol {
        p.push(format!("rtol {r:e}"));
    }
    if let Some(a) = m.atol {
        p.push(format!("atol {a:e}"));
    }
    if let Some(d) = m.dt {
        p.push(format!("dt {d}"));
    }
    format!("{}: {}", m.name, p.join(", "))
}

fn build_doc(c: &DocCtx, wall_total: f64) -> Doc {
    let mut d = Doc::default();
    d.heading(1, "top", "hydroring validation report");
    d.para(
        "Tiron, Kanso & Newton, \"Hydrodynamically coupled oscillators\", J. Fluid Mech. (2011): every \
         figure's caption tested against runs of this code, in the scaled variables of MODEL.md (lengths \
         in cylinder radii a, masses in ρπa², time in 1/ω_n). Generated by `hydroring report`; every \
         verdict below is computed from the numbers shown by the rules stated with it.",
    );
    if c.opts.quick {
        d.labelled(
            "QUICK MODE.",
            format!(
                "Every run stops at t = {} and adaptive tolerances are coarsened to rtol ≥ {:e}, atol ≥ {:e}: \
                 the verdicts below are computed the same way but on runs too short for the captions' claims; \
                 they check the machinery, not the paper.",
                c.settings.quick.t_end, c.settings.quick.rtol_min, c.settings.quick.atol_min
            ),
        );
    }
    let mut setup = vec![
        format!("scenarios: {} files from {}", c.scenarios.len(), c.opts.scenarios_dir.display()),
        format!(
            "methods ({}): {}",
            c.opts.methods_dir.display(),
            c.methods.iter().map(method_desc).collect::<Vec<_>>().join("; ")
        ),
        format!(
            "coupled added-mass models: {} (the decoupled model is the `decoupled` variant, run once per scenario × method)",
            c.models.join(", ")
        ),
        format!(
            "verdicts and panels use the reference method {}; the verdicts of every other method are tabulated per figure",
            c.reference
        ),
        format!("settings: {}", c.settings_source),
        format!(
            "{} runs in the matrix, {} distinct computations (scenarios with `base` and identical parameters reuse their base's runs; decoupled runs are shared across models), on {} threads",
            c.outcomes.len() + c.wp.len(),
            c.distinct,
            rayon::current_num_threads()
        ),
    ];
    for cap in &c.settings.cap {
        setup.push(format!(
            "budget cap (first matching cap applies; verdicts that need a capped run are \"not testable\"): {}",
            cap.describe()
        ));
    }
    if c.settings.cap.is_empty() {
        setup.push("budget caps: none (every run goes to its scenario's t_end)".into());
    }
    setup.extend(c.notes.iter().cloned());
    d.push(Block::List(setup));
    d.push(Block::Wall("Report".into(), wall_total));

    summary_section(&mut d, c);
    rules_section(&mut d, c);
    // One section per paper figure.
    let mut figures: Vec<String> = Vec::new();
    for sc in c.scenarios {
        let f = figure_of(&sc.name).0;
        if !figures.contains(&f) {
            figures.push(f);
        }
    }
    for f in &figures {
        let members: Vec<&Scenario> = c
            .scenarios
            .iter()
            .filter(|s| &figure_of(&s.name).0 == f)
            .collect();
        let title = if f.chars().all(|ch| ch.is_ascii_digit()) {
            format!("Figure {f}")
        } else {
            format!("Scenario {f}")
        };
        d.heading(2, &format!("figure-{f}"), title);
        for sc in members {
            figure_section(&mut d, c, sc);
        }
    }
    conservation_section(&mut d, c);
    workprec_section(&mut d, c);
    failures_section(&mut d, c);
    d
}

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

fn summary_section(d: &mut Doc, c: &DocCtx) {
    d.heading(2, "summary", "Summary of verdicts");
    d.para(format!(
        "Reference method {}. Where a rule reads the locked variant, the verdict is given for each locked \
         initial-velocity mapping (MODEL.md §6: `total` matches the momenta of fluid + bodies, `bodies` those of \
         the cylinders alone).",
        c.reference
    ));
    let mut header: Vec<String> = vec!["scenario".into(), "claim".into()];
    header.extend(c.models.iter().cloned());
    let mut rows = Vec::new();
    for sc in c.scenarios {
        let h = c.headline(&sc.name);
        let mut row: Vec<Cell> = vec![sc.name.clone().into(), sc.claim.clone().into()];
        for m in c.models {
            let list: Vec<&Assessment> = h.iter().copied().filter(|a| &a.added_mass == m).collect();
            row.push(if claims::rule_for(&sc.name).is_none() {
                "no rule".into()
            } else {
                verdict_cell(&list).into()
            });
        }
        rows.push(row);
    }
    let hdr: Vec<&str> = header.iter().map(|s| s.as_str()).collect();
    d.table(&hdr, rows);
    // Counts per model: each figure counted once, by its best verdict over the locked mappings.
    let rank = |v: Verdict| match v {
        Verdict::Reproduced => 0,
        Verdict::PartlyReproduced => 1,
        Verdict::NotReproduced => 2,
        Verdict::NotTestable => 3,
        Verdict::NoRule => 4,
    };
    let mut items = Vec::new();
    for m in c.models {
        let mut n = [0usize; 5];
        let mut judged = 0;
        for sc in c.scenarios {
            let best = c
                .headline(&sc.name)
                .iter()
                .filter(|a| &a.added_mass == m)
                .map(|a| rank(a.verdict))
                .min();
            if let Some(b) = best {
                n[b] += 1;
                judged += 1;
            }
        }
        items.push(format!(
            "{m}: of {judged} scenarios with a rule, {} reproduced, {} partly reproduced, {} not reproduced, {} not testable (best verdict over the locked mappings)",
            n[0], n[1], n[2], n[3]
        ));
    }
    d.push(Block::List(items));
}

fn rules_section(d: &mut Doc, _c: &DocCtx) {
    d.heading(2, "rules", "Verdict rules and thresholds");
    d.para(
        "A claim is split into checks; each compares one number from the runs with a fixed threshold \
         (constants in src/harness/claims.rs). Verdict: reproduced = every check passes, partly reproduced = \
         some do, NOT reproduced = none do, not testable = a run it needs failed. Paths are smoothed over \
         windows of a tenth of the run; the net displacement D is the distance between the mean centre of \
         mass over the first and over the last tenth; the turning angle is the angle between the chords of \
         the first and the last third of the smoothed path; window means ⟨·⟩ average the samples of a tenth \
         of the run.",
    );
    let mut items = Vec::new();
    let names = [
        "fig02", "fig03", "fig04a", "fig04b", "fig05", "fig06", "fig07", "fig08", "fig09", "fig10",
        "fig11", "fig12",
    ];
    for n in names {
        if let Some(r) = claims::rule_for(n) {
            items.push(format!("{n}: {}", r.describe()));
        }
    }
    d.push(Block::List(items));
}

fn figure_section(d: &mut Doc, c: &DocCtx, sc: &Scenario) {
    d.heading(3, &sc.name, format!("{} — {}", sc.name, sc.title));
    d.labelled("Claim.", sc.claim.clone());
    if let Some(b) = &sc.base {
        d.para(format!(
            "Extends {} (`base`); runs with identical parameters are reused, not recomputed.",
            b.file_name()
                .map(|f| f.to_string_lossy().into_owned())
                .unwrap_or_default()
        ));
    }
    let Some(rule) = claims::rule_for(&sc.name) else {
        d.para(
            "No verdict rule is defined for this scenario: its claim is not tested automatically.",
        );
        figure_panels_block(d, c, sc);
        return;
    };
    d.labelled("Rule.", rule.describe());
    let head = c.headline(&sc.name);
    let mut items = Vec::new();
    for a in &head {
        let which = match a.locked {
            Some(m) => format!("{}, locked mapping {}", a.added_mass, m.name()),
            None => a.added_mass.clone(),
        };
        items.push(format!("{which}: {}", a.sentence()));
    }
    d.labelled("Verdict", format!("(reference method {}):", c.reference));
    d.push(Block::List(items));

    // Effect of the exact added mass.
    if c.models.len() > 1 {
        let base_model = &c.models[0];
        let mut rows = Vec::new();
        let mut changes = Vec::new();
        for a in head.iter().filter(|a| &a.added_mass == base_model) {
            for other in c.models.iter().skip(1) {
                let Some(b) = head
                    .iter()
                    .find(|x| &x.added_mass == other && x.locked == a.locked)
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
                    if let Some(mb) = b.metrics.iter().find(|x| x.name == m.name) {
                        let rel = if m.value != 0.0 {
                            format!("{:+.1}%", 100.0 * (mb.value - m.value) / m.value.abs())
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
        }
        if !rows.is_empty() {
            let other = c.models[1..].join(", ");
            d.labelled(
                "Exact added mass.",
                if changes.is_empty() {
                    format!("The verdict is the same under {base_model} and {other}; the numbers it rests on:")
                } else {
                    format!("The exact added mass changes the verdict: {}. The numbers:", changes.join("; "))
                },
            );
            let h1 = base_model.to_string();
            let h2 = other.clone();
            d.table(&["quantity", "locked mapping", &h1, &h2, "change"], rows);
        } else {
            let missing: Vec<&str> = c
                .models
                .iter()
                .filter(|m| {
                    !head
                        .iter()
                        .any(|a| &a.added_mass == *m && a.error.is_none())
                })
                .map(|s| s.as_str())
                .collect();
            if !missing.is_empty() {
                d.para(format!(
                    "No comparison between added-mass models: the verdict is not testable under {}.",
                    missing.join(", ")
                ));
            }
        }
    }

    // Checks in detail.
    let mut rows = Vec::new();
    for a in &head {
        for ch in &a.checks {
            rows.push(vec![
                a.added_mass.clone().into(),
                mapping_label(a.locked).into(),
                ch.claim.clone().into(),
                ch.value.clone().into(),
                ch.rule.clone().into(),
                (if ch.pass { "pass" } else { "FAIL" }).into(),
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

    // Verdict by method.
    let mut cols: Vec<(String, Option<LockedMomentum>)> = Vec::new();
    for a in c.assessments.iter().filter(|a| a.scenario == sc.name) {
        let k = (a.added_mass.clone(), a.locked);
        if !cols.contains(&k) {
            cols.push(k);
        }
    }
    let mut header = vec!["method".to_string()];
    header.extend(cols.iter().map(|(m, l)| match l {
        Some(l) => format!("{m}, locked {}", l.name()),
        None => m.clone(),
    }));
    let mut rows = Vec::new();
    let mut disagree: Vec<String> = Vec::new();
    let mut untestable: Vec<String> = Vec::new();
    for m in c.methods {
        let mut row: Vec<Cell> = vec![m.name.clone().into()];
        for (model, l) in &cols {
            let a = c.assessments.iter().find(|a| {
                a.scenario == sc.name
                    && &a.added_mass == model
                    && a.locked == *l
                    && a.method == m.name
            });
            let r = c.assessments.iter().find(|a| {
                a.scenario == sc.name
                    && &a.added_mass == model
                    && a.locked == *l
                    && a.method == c.reference
            });
            if let (Some(a), Some(r)) = (a, r) {
                let who = format!("{} ({model})", m.name);
                if a.verdict == Verdict::NotTestable {
                    if !untestable.contains(&who) {
                        untestable.push(who);
                    }
                } else if a.verdict != r.verdict && !disagree.contains(&who) {
                    disagree.push(who);
                }
            }
            row.push(a.map(|a| a.verdict.label()).unwrap_or("—").into());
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

    // Runs that failed or were shortened.
    let mut items = Vec::new();
    let mut grouped: Vec<(String, Vec<String>)> = Vec::new();
    for o in c.outcomes.iter().filter(|o| o.key.scenario == sc.name) {
        if let Err(e) = &o.result {
            items.push(format!("{} FAILED: {e}", o.key.label()));
        }
        if let Some(n) = o.note.as_deref().filter(|n| *n != "quick") {
            let who = format!(
                "{} / {} / {}",
                o.key.method,
                o.key.added_mass,
                sweep::variant_label(o.key.variant, o.key.locked)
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
    let reused: Vec<&Outcome> = c
        .outcomes
        .iter()
        .filter(|o| {
            o.key.scenario == sc.name
                && o.reused_from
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
            c.outcomes
                .iter()
                .filter(|o| o.key.scenario == sc.name)
                .count(),
            from.join(", ")
        ));
    }
    if !items.is_empty() {
        d.labelled("Runs.", "");
        d.push(Block::List(items));
    }
    figure_panels_block(d, c, sc);
}

fn figure_panels_block(d: &mut Doc, c: &DocCtx, sc: &Scenario) {
    for (name, model, files) in c.panels {
        if name == &sc.name && !files.is_empty() {
            d.labelled("Panels", format!("({model}, {}):", c.reference));
            d.push(Block::Images(files.clone()));
        }
    }
}

fn conservation_section(d: &mut Doc, c: &DocCtx) {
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
            sweep::variant_label(o.key.variant, o.key.locked).into(),
            o.key.added_mass.clone().into(),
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
                    wall(s.stats.wall_seconds),
                    o.note.clone().unwrap_or_default().into(),
                ]);
            }
            Err(e) => {
                row.extend(["—", "—", "—", "—", "—", "—", "—"].map(Cell::from));
                row.push(Cell {
                    text: "—".into(),
                    wall: true,
                });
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

fn workprec_section(d: &mut Doc, c: &DocCtx) {
    d.heading(2, "work-precision", "Work–precision");
    let s = &c.settings.work_precision;
    d.para(format!(
        "Coupled variant. Error = ‖q(t_end) − q_ref(t_end)‖∞ over the full coordinates (units a) against a \
         reference run ({}, rtol {}, atol {}); energy error = max |E − E₀|/E₀ over every step. Adaptive \
         methods: rtol swept over {} with atol = {:e} × rtol; fixed-step methods: their dt times {}. Wall \
         times are measured while other runs share the machine.",
        s.reference.integrator,
        s.reference.rtol.map(|x| format!("{x:e}")).unwrap_or_default(),
        s.reference.atol.map(|x| format!("{x:e}")).unwrap_or_default(),
        if c.opts.quick { &s.quick.rtol } else { &s.rtol }
            .iter()
            .map(|x| format!("{x:e}"))
            .collect::<Vec<_>>()
            .join(", "),
        s.atol_per_rtol,
        if c.opts.quick { &s.quick.dt_factors } else { &s.dt_factors }
            .iter()
            .map(|x| x.to_string())
            .collect::<Vec<_>>()
            .join(", "),
    ));
    let uncounted: Vec<String> = {
        let mut v: Vec<String> =
            c.wp.iter()
                .filter(|p| p.rhs_evals == Some(0))
                .map(|p| p.method.integrator.clone())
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
    if !c.methods.iter().any(|m| m.dt.is_some()) {
        d.para("No method file sets `dt`: there is no fixed-step method to sweep yet.");
    }
    for (sc, model, files) in c.wp_files {
        d.heading(3, &format!("wp-{sc}-{model}"), format!("{sc}, {model}"));
        let mine: Vec<&PointResult> =
            c.wp.iter()
                .filter(|p| &p.scenario == sc && &p.added_mass == model)
                .collect();
        if let Some(chk) = mine.iter().find(|p| p.role == Role::ReferenceCheck) {
            d.para(format!(
                "Reference accuracy: the run at ten times the reference tolerances differs from it by {} at t_end; \
                 errors near or below this are not resolved.",
                sci(chk.error)
            ));
        }
        let rows = mine
            .iter()
            .map(|p| {
                vec![
                    match &p.role {
                        Role::Reference => "reference".to_string(),
                        Role::ReferenceCheck => "reference check".to_string(),
                        Role::Curve(l) => l.clone(),
                    }
                    .into(),
                    p.parameter.clone().into(),
                    p.steps.map(|x| x.to_string()).unwrap_or("—".into()).into(),
                    p.rhs_evals
                        .map(|x| x.to_string())
                        .unwrap_or("—".into())
                        .into(),
                    p.newton_iterations
                        .map(|x| x.to_string())
                        .unwrap_or("—".into())
                        .into(),
                    match p.wall_seconds {
                        Some(w) => wall(w),
                        None => Cell {
                            text: "—".into(),
                            wall: true,
                        },
                    },
                    sci(p.error).into(),
                    sci(p.energy_error).into(),
                    p.failure
                        .clone()
                        .map(|f| format!("FAILED: {f}"))
                        .unwrap_or_default()
                        .into(),
                ]
            })
            .collect();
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

fn failures_section(d: &mut Doc, c: &DocCtx) {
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
