//! `hydroring report`: runs the whole matrix ([`matrix`]), judges every scenario's checks
//! ([`crate::harness::claims`]), redraws each scenario's declared panels
//! ([`crate::harness::plots`]), tabulates conservation and cost, runs the work–precision study
//! ([`workprec`]) and the long-time study ([`long_time`]), and writes `OUT/index.md`,
//! `OUT/index.html` (self-contained: every SVG inline), `OUT/report.json` (every number,
//! [`json`]) and `OUT/plots.json` (what every SVG holds); each SVG has the CSV of its plotted
//! series beside it.
//!
//! Settings ([`settings`]) come from a TOML file, by default `validation/report.toml`; without it
//! built-in defaults apply and the report says so. Output is deterministic apart from wall-clock
//! times, which are marked ([`document`]) and stored under keys containing `wall` in the JSON.

pub mod document;
pub mod gaits;
pub mod inputs;
pub mod json;
pub mod locomotion;
pub mod long_time;
pub mod matrix;
pub mod rings;
pub mod rings_panels;
pub mod sections;
pub mod settings;
pub mod workprec;

use crate::added_mass::AddedMass;
use crate::error::{Error, Result};
use crate::harness::cache::RunCache;
use crate::harness::claims::{self, Assessment, Verdict};
use crate::harness::execute::{cost_estimate, distinct_runs, run_tasks_cached, unique_tasks, Task};
use crate::harness::execute::{Outcome, Results};
use crate::harness::files::toml_files;
use crate::harness::method::load_method;
use crate::harness::plots::{panels, PlotSink};
use crate::harness::publish::Staging;
use crate::harness::run::progress::BatchProgress;
use crate::harness::scenario::Scenario;
use crate::integrators::{Method, MethodConfig};
use crate::model::LockedMomentum;
use settings::ReportSettings;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;
use workprec::PointResult;

/// What `hydroring report` was asked to do (directories and flags; [`generate`] builds the
/// [`Harness`] of them).
#[derive(Debug, Clone)]
pub struct ReportOptions {
    /// Directory of scenario files.
    pub scenarios_dir: PathBuf,
    /// Directory of method files.
    pub methods_dir: PathBuf,
    /// Output directory.
    pub out_dir: PathBuf,
    /// Settings file; `None` means `validation/report.toml` if it exists, else the defaults.
    pub settings: Option<PathBuf>,
    /// Short runs, coarse tolerances.
    pub quick: bool,
    /// Show the progress bar (only drawn when standard error is a terminal).
    pub progress: bool,
    /// Directory of the run cache ([`crate::harness::cache`]); `None`: every run is computed.
    pub cache: Option<PathBuf>,
    /// Directory of gait scenarios for the section "Swimming by shape change" ([`gaits`]);
    /// `None`, an absent or an empty directory: no section.
    pub gaits_dir: Option<PathBuf>,
    /// Directory of `[[rings]]` scenarios for the section "Several rings in one fluid"
    /// ([`rings`]); `None`, an absent or an empty directory: no section.
    pub rings_dir: Option<PathBuf>,
}

/// The inputs of the report, the gate and the comparison, as values; built by the methods of
/// [`crate::harness::library`] (defined here so the report and the gate read it without importing
/// the library layer above them).
#[derive(Debug, Clone, Default)]
pub struct Harness {
    /// The scenarios, in the order given.
    pub scenarios: Vec<Scenario>,
    /// Where the scenarios came from (the report's setup list).
    pub scenarios_source: Vec<String>,
    /// The methods (method files or methods of their own), in the order given; names unique.
    pub methods: Vec<Arc<dyn Method>>,
    /// Where the methods came from.
    pub methods_source: Vec<String>,
    /// The coupled added-mass models (empty: the built-in far field and multipole series).
    pub models: Vec<Arc<dyn AddedMass>>,
    /// Report settings and where they came from (`None`: `validation/report.toml` if it exists,
    /// else the defaults).
    pub settings: Option<(ReportSettings, String)>,
    /// `--quick`: short runs, coarse tolerances.
    pub quick: bool,
    /// Show the progress bar (only drawn when standard error is a terminal).
    pub progress: bool,
    /// Directory of the run cache of the report's runs ([`crate::harness::cache`]); `None`
    /// (the default): every run is computed.
    pub cache: Option<PathBuf>,
    /// The gait scenarios of the section "Swimming by shape change" ([`gaits`]).
    pub gait_scenarios: Vec<Scenario>,
    /// Where they came from.
    pub gaits_source: Vec<String>,
    /// The `[[rings]]` scenarios of the section "Several rings in one fluid" ([`rings`]).
    pub ring_scenarios: Vec<Scenario>,
    /// Where they came from.
    pub rings_source: Vec<String>,
}

impl Harness {
    /// The coupled models run: the given ones, else the built-in far field and multipole.
    pub fn coupled_models(&self) -> Vec<Arc<dyn AddedMass>> {
        if self.models.is_empty() {
            matrix::coupled_models()
        } else {
            self.models.clone()
        }
    }
}

/// What was written, for the command line's closing message.
#[derive(Debug, Clone)]
pub struct ReportSummary {
    /// `OUT/index.md`.
    pub index: PathBuf,
    /// Runs in the matrix and the study.
    pub runs: usize,
    /// Distinct computations.
    pub distinct_runs: usize,
    /// Failed runs.
    pub failed_runs: usize,
    /// SVG files written.
    pub svgs: usize,
    /// Wall time of the whole report.
    pub wall_seconds: f64,
    /// `(scenario, model, mapping, verdict)` under the reference method.
    pub verdicts: Vec<(String, String, Option<LockedMomentum>, Verdict)>,
    /// Per coupled model: scenarios with a rule, and of them `[reproduced, partly, not
    /// reproduced, not testable]` by their best verdict over the locked mappings (what the
    /// report's summary and the README count).
    pub scenario_counts: Vec<(String, usize, [usize; 4])>,
}

impl ReportSummary {
    /// Per coupled model, the scenarios by best verdict under the reference method
    /// (`far-field: 9 reproduced, 1 partly, 0 not reproduced, 0 not testable of 10`): the
    /// command line's closing lines.
    pub fn lines(&self) -> Vec<String> {
        self.scenario_counts
            .iter()
            .map(|(m, judged, n)| {
                format!(
                    "{m}: {} reproduced, {} partly, {} not reproduced, {} not testable of {judged}",
                    n[0], n[1], n[2], n[3]
                )
            })
            .collect()
    }
}

/// Every scenario file of `dir`, by file name.
pub fn load_scenarios(dir: &Path) -> Result<Vec<Scenario>> {
    let one = |p: &PathBuf| {
        let sc = Scenario::load(p)?;
        sc.require_one_ring("the report")?;
        Ok(sc)
    };
    toml_files(dir)?.iter().map(one).collect()
}

/// Every scenario file of `dir`, by file name, each with `[[rings]]` (the section "Several
/// rings in one fluid").
pub fn load_ring_scenarios(dir: &Path) -> Result<Vec<Scenario>> {
    let one = |p: &PathBuf| {
        let sc = Scenario::load(p)?;
        if !sc.has_rings() {
            let reason =
                "a scenario of the rings directory needs [[rings]] (several rings in one fluid)";
            return Err(Error::input(p.display().to_string(), "rings", reason));
        }
        Ok(sc)
    };
    toml_files(dir)?.iter().map(one).collect()
}

/// Every method file of `dir`, by file name.
pub fn load_methods(dir: &Path) -> Result<Vec<MethodConfig>> {
    toml_files(dir)?.iter().map(|p| load_method(p)).collect()
}

/// Everything the document and the JSON are written from.
pub struct ReportData<'a> {
    /// What was asked.
    pub inputs: &'a Harness,
    /// The settings.
    pub settings: ReportSettings,
    /// Where the settings came from.
    pub settings_source: String,
    /// Scenario files.
    pub scenarios: Vec<Scenario>,
    /// The methods (method files, or methods of their own).
    pub methods: Vec<Arc<dyn Method>>,
    /// Coupled added-mass models swept.
    pub models: Vec<Arc<dyn AddedMass>>,
    /// The reference method.
    pub reference: String,
    /// Every run of the matrix.
    pub outcomes: Vec<Outcome>,
    /// Every verdict (every method).
    pub assessments: Vec<Assessment>,
    /// `(scenario, model, files)` of the figure panels.
    pub panels: Vec<(String, String, Vec<String>)>,
    /// The conservation plots.
    pub conservation_files: Vec<String>,
    /// The work–precision points.
    pub wp: Vec<PointResult>,
    /// `(scenario, model, files)` of the work–precision charts.
    pub wp_files: Vec<(String, String, Vec<String>)>,
    /// Coasting against swimming, per free-ring scenario and model ([`locomotion`]).
    pub locomotion: Vec<locomotion::Locomotion>,
    /// Notes shown in the setup list.
    pub notes: Vec<String>,
    /// Distinct computations.
    pub distinct: usize,
    /// The long-time study.
    pub long_time: long_time::LongTimeResults,
    /// The gait study ([`gaits`]).
    pub gaits: gaits::GaitResults,
    /// The study of several rings in one fluid ([`rings`]).
    pub rings: rings::RingsResults,
}

impl ReportData<'_> {
    /// The names of the coupled models, in the report's order.
    pub fn model_names(&self) -> Vec<&str> {
        self.models.iter().map(|m| m.name()).collect()
    }

    /// Reference-method assessments of a scenario.
    pub fn headline(&self, scenario: &str) -> Vec<&Assessment> {
        self.assessments
            .iter()
            .filter(|a| a.scenario == scenario && a.method == self.reference)
            .collect()
    }
}

/// The reference method (the settings', else the first method file, with a note).
fn reference_method(
    settings: &ReportSettings,
    methods: &[Arc<dyn Method>],
    dir: &str,
    notes: &mut Vec<String>,
) -> String {
    let names: Vec<&str> = methods.iter().map(|m| m.name()).collect();
    for c in &settings.cap {
        for m in c.methods.iter().filter(|m| !names.contains(&m.as_str())) {
            notes.push(format!(
                "cap for method {m:?}: no such method file (cap unused)"
            ));
        }
    }
    if names.contains(&settings.reference_method.as_str()) {
        return settings.reference_method.clone();
    }
    notes.push(format!(
        "reference method {:?} has no method file in {}; using {:?}",
        settings.reference_method, dir, names[0]
    ));
    names[0].to_string()
}

/// Methods and models need distinct names (they key the runs), and there must be a method.
fn check_names(h: &Harness, models: &[Arc<dyn AddedMass>]) -> Result<()> {
    let dup = |names: Vec<&str>| {
        (0..names.len()).find_map(|i| names[..i].contains(&names[i]).then(|| names[i].to_string()))
    };
    if h.methods.is_empty() {
        return Err(Error::input("harness", "methods", "no method given"));
    }
    if let Some(n) = dup(h.methods.iter().map(|m| m.name()).collect()) {
        return Err(Error::input(
            "harness",
            "methods",
            format!("two methods named {n:?}"),
        ));
    }
    if let Some(n) = dup(models.iter().map(|m| m.name()).collect()) {
        return Err(Error::input(
            "harness",
            "models",
            format!("two models named {n:?}"),
        ));
    }
    Ok(())
}

/// Tell the progress bar the distinct tasks, grouped by scenario (work–precision points by
/// their scenario), with their estimated costs.
fn plan_progress(progress: &BatchProgress, tasks: &[Task]) {
    progress.plan(unique_tasks(tasks).map(|t| {
        let group = match t.label.strip_prefix("work–precision ") {
            Some(rest) => format!("work–precision {}", rest.split(' ').next().unwrap_or("")),
            None => t.label.split(" / ").next().unwrap_or("").to_string(),
        };
        (t.label.clone(), group, cost_estimate(&t.spec))
    }));
}

/// Run the matrix and the work–precision, long-time, gait and rings studies of the inputs.
fn run_everything(opts: &Harness) -> Result<ReportData<'_>> {
    let (settings, settings_source) = match &opts.settings {
        Some(s) => s.clone(),
        None => ReportSettings::resolve(None)?,
    };
    inputs::check_names(&opts.scenarios)?;
    let scenarios = opts.scenarios.clone();
    let methods = opts.methods.clone();
    let models = opts.coupled_models();
    check_names(opts, &models)?;
    let mut notes: Vec<String> = Vec::new();
    let sources = opts.methods_source.join(", ");
    let reference = reference_method(&settings, &methods, &sources, &mut notes);
    let quick = opts.quick.then_some(&settings.quick);
    let jobs = matrix::plan(&scenarios, &methods, &models, &settings.cap, quick);
    let wp_points = workprec::plan(
        &scenarios,
        &methods,
        &models,
        &settings.work_precision,
        quick.map(|q| q.t_end),
        &mut notes,
    );
    let lt = &settings.long_time;
    let long_jobs = long_time::plan(&scenarios, &methods, &models, lt, quick, &mut notes);
    let mut tasks: Vec<Task> = jobs
        .iter()
        .map(|j| Task {
            label: j.key.label(),
            spec: j.spec.clone(),
        })
        .collect();
    tasks.extend(workprec::tasks(&wp_points));
    let long_from = tasks.len();
    tasks.extend(long_time::tasks(&long_jobs));
    let distinct = distinct_runs(&tasks);
    let progress = BatchProgress::new(distinct as u64, opts.progress);
    plan_progress(&progress, &tasks);
    let cache = opts.cache.as_ref().and_then(RunCache::open);
    let (mut results, predictions) = rayon::join(
        || run_tasks_cached(&tasks, long_from..tasks.len(), &progress, cache.as_ref()),
        || long_time::predictions(&scenarios, &models, lt, opts.quick),
    );
    progress.finish();
    let long_results = results.split_off(long_from);
    let wp_results = results.split_off(jobs.len());
    let wp = workprec::collect(&wp_points, &wp_results);
    let long_time = long_time::LongTimeResults {
        runs: long_time::collect(&long_jobs, &long_results, lt.window),
        predictions,
        ..Default::default()
    };
    let gaits = gaits::run(opts, &settings.gaits, quick, &methods, &models, &mut notes);
    let rings = rings::run(opts, &settings.rings, quick, &methods, &models, &mut notes);
    Ok(ReportData {
        inputs: opts,
        settings,
        settings_source,
        outcomes: matrix::outcomes(&jobs, results),
        scenarios,
        methods,
        models,
        reference,
        assessments: Vec::new(),
        panels: Vec::new(),
        conservation_files: Vec::new(),
        wp,
        wp_files: Vec::new(),
        locomotion: Vec::new(),
        notes,
        distinct,
        long_time,
        gaits,
        rings,
    })
}

/// Judge every scenario (every method) and draw its panels (reference method).
fn judge_and_draw(d: &mut ReportData, sink: &mut PlotSink) -> Result<()> {
    let lookup = Results::new(&d.outcomes);
    let names: Vec<String> = d.methods.iter().map(|m| m.name().to_string()).collect();
    let models: Vec<String> = d.model_names().into_iter().map(String::from).collect();
    let models: Vec<&str> = models.iter().map(String::as_str).collect();
    for sc in &d.scenarios {
        d.assessments
            .extend(claims::assess_scenario(&lookup, sc, &names, &models));
        d.locomotion
            .extend(locomotion::compute(&lookup, sc, &d.reference, &models));
        for &model in &models {
            let files = panels::figure_panels(sink, &lookup, sc, &d.reference, model)?;
            d.panels.push((sc.name.clone(), model.to_string(), files));
        }
    }
    for name in &d.settings.conservation_plots {
        let Some(sc) = d.scenarios.iter().find(|s| &s.name == name) else {
            d.notes
                .push(format!("conservation plots: no scenario named {name:?}"));
            continue;
        };
        for &model in &models {
            d.conservation_files.extend(panels::conservation_panels(
                sink, &lookup, sc, &names, model,
            )?);
        }
    }
    d.wp_files = workprec::charts(sink, &d.wp)?;
    d.long_time.verdicts = long_time::verdicts(
        &d.long_time,
        &d.scenarios,
        &d.assessments,
        &d.reference,
        &models,
    );
    long_time::draw(sink, &mut d.long_time, &d.scenarios)?;
    gaits::judge_and_draw(&mut d.gaits, sink, &d.locomotion)?;
    rings::judge_and_draw(&mut d.rings, sink, &d.reference)?;
    Ok(())
}

/// Whether `p`, an entry of an earlier report's directory that this report does not write
/// again, is a chart directory of that report (only SVGs and their CSVs below it), which publishing may drop.
fn stale_chart_dir(p: &Path) -> bool {
    fn only_svgs(p: &Path, depth: usize) -> bool {
        let Ok(rd) = std::fs::read_dir(p) else {
            return false;
        };
        rd.flatten().all(|e| match e.file_type() {
            Ok(t) if t.is_dir() => depth < 4 && only_svgs(&e.path(), depth + 1),
            Ok(t) if t.is_file() => e
                .path()
                .extension()
                .is_some_and(|x| x == "svg" || x == "csv"),
            _ => false,
        })
    }
    p.is_dir() && only_svgs(p, 0)
}

/// Run everything and write the report: the [`Harness`] of the directories and flags.
pub fn generate(opts: &ReportOptions) -> Result<ReportSummary> {
    Harness::new()
        .settings_file(opts.settings.as_deref())?
        .scenarios(&opts.scenarios_dir)?
        .methods(&opts.methods_dir)?
        .builtin_models()
        .quick(opts.quick)
        .progress(opts.progress)
        .cache(opts.cache.clone())
        .gaits(opts.gaits_dir.as_deref())?
        .rings(opts.rings_dir.as_deref())?
        .report(&opts.out_dir)
}

/// Run everything of `inputs` and write the report into `out` ([`Harness::report`]).
pub fn generate_from(inputs: &Harness, out: &Path) -> Result<ReportSummary> {
    let wall0 = Instant::now();
    let mut data = run_everything(inputs)?;
    // Everything is written into a staging directory beside `out`, then published at once.
    let staging = Staging::new(out)?;
    let dir = staging.path().to_path_buf();
    let mut sink = PlotSink::staged(&dir);
    judge_and_draw(&mut data, &mut sink)?;
    let wall_total = wall0.elapsed().as_secs_f64();
    let doc = sections::build(&data, wall_total);
    staging.write("index.md", doc.to_markdown().as_bytes(), false)?;
    staging.write(
        "index.html",
        doc.to_html("hydroring validation report", &sink.svgs)
            .as_bytes(),
        false,
    )?;
    json::write(&dir.join("report.json"), &data, wall_total)?;
    let plots =
        serde_json::to_string_pretty(&sink.written).map_err(|e| Error::io(out, e.into()))?;
    staging.write("plots.json", (plots + "\n").as_bytes(), true)?;
    staging.publish(&stale_chart_dir)?;
    let d = &data;
    Ok(ReportSummary {
        index: out.join("index.md"),
        runs: d.outcomes.len() + d.wp.len() + d.long_time.runs.len(),
        distinct_runs: d.distinct,
        failed_runs: d.outcomes.iter().filter(|o| o.result.is_err()).count()
            + d.wp.iter().filter(|p| p.failure.is_some()).count()
            + d.long_time
                .runs
                .iter()
                .filter(|r| r.error.is_some())
                .count(),
        svgs: sink.written.len(),
        wall_seconds: wall0.elapsed().as_secs_f64(),
        scenario_counts: sections::summary::scenario_counts(d),
        verdicts: d
            .assessments
            .iter()
            .filter(|a| a.method == d.reference)
            .map(|a| {
                (
                    a.scenario.clone(),
                    a.added_mass.clone(),
                    a.locked,
                    a.verdict,
                )
            })
            .collect(),
    })
}
