//! The `hydroring` command line (`docs/interface.md`). Exit status: 0 success, 1 a run that
//! failed, 2 bad input or usage.

use clap::{Args, Parser, Subcommand};
use hydroring::added_mass::{self, AddedMass, Model, Order};
use hydroring::console::{stderr, stdout};
use hydroring::error::{Error, Result};
use hydroring::harness::run::progress::RunProgress;
use hydroring::harness::{self, method::find_method, RunSpec, Scenario};
use hydroring::integrators::{composition::Scheme, Kind, MethodConfig, Observer};
use hydroring::model::{LockedMomentum, Variant};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

#[derive(Parser)]
#[command(
    name = "hydroring",
    version,
    about = "Hydrodynamically coupled oscillators (Tiron, Kanso & Newton, JFM 2011): runs, \
             added-mass matrices, validation report",
    long_about = "Simulates n circular cylinders on a ring joined by springs in an ideal fluid \
                  (scaled variables of the paper's §4: lengths in cylinder radii, masses in ρπa², \
                  time in 1/ω_n).\n\nExit status: 0 success, 1 a run that failed (collision, \
                  failed nonlinear solve, …), 2 bad input or usage."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Integrate one scenario and write DIR/trajectory.csv and DIR/summary.json.
    Run(Box<RunArgs>),
    /// Print the added-mass and mass matrices at the scenario's initial configuration.
    Mass(MassArgs),
    /// Added-mass matrix of an arbitrary array of cylinders (units ρπa², a = 1).
    AddedMass(AddedMassArgs),
    /// Run every scenario × method × added-mass model × variant and write the validation report
    /// (index.md, index.html, SVG panels, report.json). Failed runs are reported, not fatal.
    Report(ReportArgs),
    /// Run a parameter sweep (SWEEP.toml: base scenario, axes, measures) on all cores and write
    /// DIR/points.csv, DIR/summary.json and an SVG per measure; `sweep merge` joins shards.
    Sweep(SweepArgs),
    /// Run the gated subset, compare each metric with its threshold and baseline; exit 1 on any
    /// violation.
    Gate(GateArgs),
    /// Periodic orbit, Floquet multipliers and Lyapunov exponents of a scenario; optionally a
    /// Poincaré section (--section) and the long-time study of Γ1 (--long).
    Stability(Box<hydroring::harness::stability::StabilityArgs>),
}

#[derive(Args)]
struct ReportArgs {
    /// Directory of scenario files.
    #[arg(long, value_name = "DIR", default_value = "validation/figures")]
    scenarios: PathBuf,
    /// Directory of method files.
    #[arg(long, value_name = "DIR", default_value = "methods")]
    methods: PathBuf,
    /// Output directory [default: reports, or report-quick with --quick, so that a smoke run
    /// never overwrites the committed validation report].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Report settings (reference method, quick mode, caps, work-precision grids)
    /// [default: validation/report.toml if present, else built-in defaults].
    #[arg(long, value_name = "FILE")]
    settings: Option<PathBuf>,
    /// Short runs with coarse tolerances (checks the machinery, not the paper).
    #[arg(long)]
    quick: bool,
    /// Compute every run, neither reading nor writing the run cache.
    #[arg(long)]
    no_cache: bool,
    /// Run cache: a run whose inputs (scenario after `base`, method, model, order, variant,
    /// times) and binary are unchanged is read back from here instead of recomputed.
    #[arg(long, value_name = "DIR", default_value = harness::cache::DEFAULT_DIR)]
    cache_dir: PathBuf,
    /// Directory of gait scenarios for the section "Swimming by shape change" (both coupled
    /// models, the settings' [gaits] methods, a few cycles each); an absent or empty directory
    /// gives no section.
    #[arg(long, value_name = "DIR", default_value = "validation/gaits")]
    gaits: PathBuf,
    /// Directory of `[[rings]]` scenarios for the section "Several rings in one fluid" (both
    /// coupled models, the settings' [rings] methods, every variant the scenario lists); an
    /// absent or empty directory gives no section.
    #[arg(long, value_name = "DIR", default_value = "validation/rings")]
    rings: PathBuf,
}

#[derive(Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
struct SweepArgs {
    #[command(subcommand)]
    merge: Option<SweepCommand>,
    /// Sweep file (TOML, see validation/sweeps/).
    #[arg(required = true)]
    sweep: Option<PathBuf>,
    /// Output directory [default: sweeps/SWEEP-STEM].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Run only shard K of N (points i with i mod N = K - 1), for job arrays.
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
}

#[derive(Subcommand)]
enum SweepCommand {
    /// Join the output directories of the shards of one sweep into one.
    Merge {
        /// Shard output directories (all N of them).
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output directory.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
    },
}

#[derive(Args)]
struct GateArgs {
    /// Gates file (thresholds and the gated runs).
    #[arg(long, value_name = "FILE", default_value = "validation/gates.toml")]
    gates: PathBuf,
    /// Baselines file [default: baselines.toml beside the gates file].
    #[arg(long, value_name = "FILE")]
    baselines: Option<PathBuf>,
    /// Directory of method files.
    #[arg(long, value_name = "DIR", default_value = "methods")]
    methods: PathBuf,
    /// Rewrite the baselines from the current code (never the thresholds).
    #[arg(long)]
    bless: bool,
}

#[derive(Args, Clone)]
struct ModelArgs {
    /// Added-mass model of the coupled and locked variants (default: the scenario's, else
    /// far-field).
    #[arg(long, value_name = "MODEL", value_enum)]
    added_mass: Option<Model>,
    /// Truncation order of series models: a positive integer or "auto".
    #[arg(long, value_name = "N|auto")]
    order: Option<String>,
}

#[derive(Args)]
struct RunArgs {
    /// Scenario file (TOML, see validation/figures/).
    scenario: PathBuf,
    /// Load DIR/NAME.toml from the methods directory; the flags below override its fields.
    #[arg(long, value_name = "NAME")]
    method: Option<String>,
    /// Directory of method files.
    #[arg(
        long,
        value_name = "DIR",
        default_value = "methods",
        alias = "methods-dir"
    )]
    methods: PathBuf,
    /// Integrator kind (default: the method file's, else rk45). Parameters of the method file
    /// that the new kind does not read are dropped.
    #[arg(long, value_name = "KIND", value_enum)]
    integrator: Option<Kind>,
    /// Relative tolerance (adaptive methods only; an error with a fixed-step method).
    #[arg(long, value_name = "X")]
    rtol: Option<f64>,
    /// Absolute tolerance (adaptive methods only; an error with a fixed-step method).
    #[arg(long, value_name = "X")]
    atol: Option<f64>,
    /// Step size (fixed-step methods; an optional fixed step of dop853 and verner98; an error
    /// with rk45).
    #[arg(long, value_name = "X")]
    dt: Option<f64>,
    /// Base method of --integrator compose (a symmetric kind, e.g. implicit-midpoint).
    #[arg(long, value_name = "KIND", value_enum)]
    base: Option<Kind>,
    /// Coefficient list of --integrator compose.
    #[arg(long, value_name = "NAME", value_enum)]
    scheme: Option<Scheme>,
    #[command(flatten)]
    model: ModelArgs,
    /// Which variant to run.
    #[arg(long, value_enum, default_value = "coupled")]
    variant: Variant,
    /// Locked initial velocity: match the momenta of fluid + bodies (total) or of the bodies.
    #[arg(long, value_enum, default_value = "total")]
    locked_momentum: LockedMomentum,
    /// Final time (overrides the scenario's run.t_end).
    #[arg(long, value_name = "T")]
    t_end: Option<f64>,
    /// Number of output samples, 0 and t_end included (overrides run.samples).
    #[arg(long, value_name = "N")]
    samples: Option<usize>,
    /// Work budget in accepted steps (overrides run.max_steps; default 10000000, 500000 under the multipole model).
    #[arg(long, value_name = "N")]
    max_steps: Option<usize>,
    /// Wall-clock limit of the run in seconds [default: 3600]; a run that reaches it stops
    /// with exit 1 naming t and writes nothing.
    #[arg(long, value_name = "S")]
    max_seconds: Option<f64>,
    /// Output directory [default: runs/SCENARIO-VARIANT].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Print summary.json on standard output (and nothing else there).
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct MassArgs {
    /// Scenario file (TOML).
    scenario: PathBuf,
    #[command(flatten)]
    model: ModelArgs,
    /// Print JSON {"centres", "added_mass", "mass"}.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct AddedMassArgs {
    /// Layout file: TOML `cylinders = [{x = .., y = .., r = ..}, …]` (r defaults to 1; numbers
    /// or expressions).
    #[arg(long, value_name = "FILE")]
    cylinders: PathBuf,
    /// Added-mass model [default: multipole, the exact series].
    #[arg(long, value_name = "MODEL", value_enum, default_value = "multipole")]
    added_mass: Model,
    /// Truncation order of series models: a positive integer or "auto".
    #[arg(long, value_name = "N|auto")]
    order: Option<String>,
    /// Print JSON {"added_mass": [[…]], "order": N}.
    #[arg(long)]
    json: bool,
}

fn usage(key: &str, reason: impl Into<String>) -> Error {
    Error::input("command line", key, reason)
}

fn parse_order(s: &Option<String>) -> Result<Option<Order>> {
    match s.as_deref() {
        None => Ok(None),
        Some("auto") => Ok(Some(Order::Auto)),
        Some(v) => match v.parse::<usize>() {
            Ok(n) if (1..=added_mass::multipole::MAX_ORDER).contains(&n) => {
                Ok(Some(Order::Fixed(n)))
            }
            _ => Err(usage(
                "--order",
                format!(
                    "expected an integer in 1..={} or \"auto\", got {v:?}",
                    added_mass::multipole::MAX_ORDER
                ),
            )),
        },
    }
}

/// The added-mass model of the flags (default the scenario's), at the truncation order of the
/// flags (default the scenario's).
fn model_of(sc: &Scenario, m: &ModelArgs) -> Result<Arc<dyn AddedMass>> {
    let model = m.added_mass.unwrap_or(sc.added_mass);
    Ok(model.build(parse_order(&m.order)?.unwrap_or(sc.order)))
}

/// The method of `run`: the method file (or the default rk45), then the flags. A flag the
/// kind does not read is a usage error.
fn method_of(a: &RunArgs) -> Result<MethodConfig> {
    let mut m = match (&a.method, a.integrator) {
        (Some(name), _) => find_method(&a.methods, name)?,
        (None, Some(kind)) => MethodConfig::of_kind(kind),
        (None, None) => MethodConfig::default(),
    };
    if let Some(k) = a.integrator.filter(|k| *k != m.integrator) {
        let file = std::mem::replace(&mut m, MethodConfig::of_kind(k));
        m.name = file.name;
        if k.fixed_step() == file.integrator.fixed_step() {
            (m.rtol, m.atol, m.dt) = (file.rtol, file.atol, file.dt);
        }
        if k.implicit() && file.integrator.implicit() {
            (m.newton_tolerance, m.newton_max_iterations) =
                (file.newton_tolerance, file.newton_max_iterations);
        }
    }
    m.rtol = a.rtol.or(m.rtol);
    m.atol = a.atol.or(m.atol);
    m.dt = a.dt.or(m.dt);
    m.base = a.base.or(m.base);
    m.scheme = a.scheme.or(m.scheme);
    let flag = |e: Error| match e {
        Error::Input { key, reason, .. } => usage(&format!("--{key}"), reason),
        e => e,
    };
    m.check_applicable().map_err(flag)?;
    m.integrator().map_err(flag)?;
    Ok(m)
}

fn run_spec(a: &RunArgs) -> Result<RunSpec> {
    let sc = Scenario::load(&a.scenario)?;
    let method = method_of(a)?;
    let model = model_of(&sc, &a.model)?;
    let mut spec = RunSpec::new(sc, method, a.variant);
    spec.added_mass = model;
    spec.locked_momentum = a.locked_momentum;
    if let Some(t) = a.t_end {
        if !(t.is_finite() && t > 0.0) {
            return Err(usage("--t-end", format!("must be finite and > 0, got {t}")));
        }
        spec.t_end = t;
    }
    if let Some(s) = a.samples {
        let max = harness::scenario::MAX_SAMPLES;
        if !(2..=max).contains(&s) {
            return Err(usage("--samples", format!("need 2 to {max}, got {s}")));
        }
        spec.samples = s;
    }
    if let Some(m) = a.max_steps {
        if m == 0 {
            return Err(usage("--max-steps", "must be at least 1"));
        }
        spec.max_steps = Some(m);
    }
    if let Some(s) = a.max_seconds {
        let s = harness::limits::check_max_seconds("command line", "--max-seconds", s)?;
        spec.max_seconds = Some(s);
    }
    Ok(spec)
}

fn cmd_run(a: &RunArgs) -> Result<()> {
    let spec = run_spec(a)?;
    let out = a.out.clone().unwrap_or_else(|| {
        Path::new("runs").join(format!("{}-{}", spec.scenario.name, spec.variant.name()))
    });
    let mut pb = RunProgress::delayed(format!("{} {}", spec.scenario.name, spec.variant.name()));
    let observers: Vec<&mut dyn Observer> = pb.iter_mut().map(|p| p as &mut dyn Observer).collect();
    let result = harness::execute_observed(&spec, observers);
    if let Some(pb) = &pb {
        pb.finish();
    }
    let result = result?;
    harness::run::write_outputs(&out, &result)?;
    if a.json {
        stdout(
            &(serde_json::to_string_pretty(&harness::run::summary_json(&result.summary))
                .expect("summary serialises")
                + "\n"),
        )?;
    } else {
        let s = &result.summary;
        stderr(&format!(
            "{}: {} / {} / {} to t = {}: {} steps, {} RHS, max |ΔE|/E0 = {:.3e}, max |Δh| = {:.3e} -> {}",
            s.scenario,
            s.variant.name(),
            s.added_mass,
            result.spec.method.name(),
            s.t_end,
            s.stats.steps,
            s.stats.rhs_evals,
            s.invariants.max_rel_drift.energy,
            s.invariants.max_abs_drift.h,
            out.display()
        ));
    }
    Ok(())
}

fn matrix_json(m: &nalgebra::DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

fn cmd_mass(a: &MassArgs) -> Result<()> {
    let sc = Scenario::load(&a.scenario)?;
    let model = model_of(&sc, &a.model)?;
    let harness::run::InitialMatrices {
        centres,
        added_mass: madd,
        mass: m,
    } = harness::run::initial_matrices(&sc, &model)?;
    if a.json {
        let v = serde_json::json!({
            "centres": centres,
            "added_mass": matrix_json(&madd),
            "mass": matrix_json(&m),
        });
        stdout(&(serde_json::to_string_pretty(&v).expect("serialises") + "\n"))
    } else {
        let mut t = format!("{} ({} model), centres:\n", sc.name, model.name());
        for (i, c) in centres.iter().enumerate() {
            t += &format!("  {}: ({:.6}, {:.6})\n", i + 1, c[0], c[1]);
        }
        t += &format!("added mass (2n x 2n, units rho*pi*a^2):{madd:.6}\n");
        t += &format!("mass matrix (dof x dof):{m:.6}\n");
        stdout(&t)
    }
}

fn cmd_added_mass(a: &AddedMassArgs) -> Result<()> {
    let layout = harness::layout::Layout::load(&a.cylinders)?;
    let order = parse_order(&a.order)?.unwrap_or_default();
    let model = a.added_mass.build(order);
    let mut m = nalgebra::DMatrix::zeros(0, 0);
    model.matrix(&layout.centres, &layout.radii, &mut m)?;
    let used = model.order_used(&layout.centres, &layout.radii);
    if a.json {
        let v = serde_json::json!({ "added_mass": matrix_json(&m), "order": used });
        stdout(&(serde_json::to_string_pretty(&v).expect("serialises") + "\n"))
    } else {
        stdout(&format!(
            "{} cylinders, model {}{}; added mass (2n x 2n, units rho*pi*a^2):{m:.10}\n",
            layout.radii.len(),
            model.name(),
            used.map(|n| format!(", order {n}")).unwrap_or_default()
        ))
    }
}

fn cmd_report(a: &ReportArgs) -> Result<()> {
    let s = harness::report::generate(&harness::report::ReportOptions {
        scenarios_dir: a.scenarios.clone(),
        methods_dir: a.methods.clone(),
        out_dir: a
            .out
            .clone()
            .unwrap_or_else(|| PathBuf::from(if a.quick { "report-quick" } else { "reports" })),
        settings: a.settings.clone(),
        quick: a.quick,
        progress: true,
        cache: (!a.no_cache).then(|| a.cache_dir.clone()),
        gaits_dir: Some(a.gaits.clone()),
        rings_dir: Some(a.rings.clone()),
    })?;
    let counts = s.lines();
    stderr(&format!(
        "report: {} ({} runs, {} distinct, {} failed; {} SVGs) in {:.1} s; scenarios by best verdict \
         (reference method): {}",
        s.index.display(),
        s.runs,
        s.distinct_runs,
        s.failed_runs,
        s.svgs,
        s.wall_seconds,
        counts.join("; ")
    ));
    Ok(())
}

/// Returns the number of violations.
fn cmd_gate(a: &GateArgs) -> Result<usize> {
    let o = harness::gate::run(&harness::gate::GateOptions {
        gates: a.gates.clone(),
        baselines: a.baselines.clone(),
        methods_dir: a.methods.clone(),
        bless: a.bless,
        progress: true,
    })?;
    let mut t = harness::gate::table(&o.rows);
    for (id, th) in &o.theory {
        if !th.is_empty() {
            t += &format!("{id}: {th}\n");
        }
    }
    for n in &o.notes {
        t += &format!("note: {n}\n");
    }
    t += &format!(
        "gate: {} metrics, {} violations{}\n",
        o.rows.len(),
        o.violations,
        if a.bless { " (baselines blessed)" } else { "" }
    );
    stdout(&t)?;
    Ok(o.violations)
}

fn cmd_sweep(a: &SweepArgs) -> Result<()> {
    use harness::parameter_sweep as ps;
    let (summary, out) = match (&a.merge, &a.sweep) {
        (Some(SweepCommand::Merge { dirs, out }), _) => (ps::merge::merge(dirs, out)?, out.clone()),
        (None, Some(file)) => {
            let shard = a
                .shard
                .as_deref()
                .map(|s| ps::Shard::parse(s, "command line", "--shard"))
                .transpose()?;
            let sweep = ps::Sweep::load(file)?;
            let stem = file.file_stem().unwrap_or_default().to_string_lossy();
            let out = a
                .out
                .clone()
                .unwrap_or_else(|| Path::new("sweeps").join(stem.as_ref()));
            (sweep.run_into(&out, shard, true)?, out)
        }
        (None, None) => return Err(usage("SWEEP", "missing sweep file")),
    };
    let failed = summary.rows - summary.status.get("ok").copied().unwrap_or(0);
    stderr(&format!(
        "sweep {}: {} points ({} failed), {:.1} s of runs, {} SVGs -> {}",
        summary.description.title,
        summary.rows,
        failed,
        summary.wall_seconds,
        summary.svgs.len(),
        out.display()
    ));
    Ok(())
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            // clap prints help and errors itself; do it without panicking on a closed pipe.
            let code = e.exit_code();
            let text = e.render().to_string();
            if e.use_stderr() {
                stderr(text.trim_end());
            } else if let Err(e) = stdout(&text) {
                stderr(&format!("error: {e}"));
                return ExitCode::from(1);
            }
            return ExitCode::from(code as u8);
        }
    };
    hydroring::harness::publish::install_signal_cleanup();
    let r = match &cli.command {
        Command::Run(a) => cmd_run(a),
        Command::Mass(a) => cmd_mass(a),
        Command::AddedMass(a) => cmd_added_mass(a),
        Command::Report(a) => cmd_report(a),
        Command::Sweep(a) => cmd_sweep(a),
        Command::Stability(a) => hydroring::harness::stability::run(a),
        Command::Gate(a) => match cmd_gate(a) {
            Ok(0) => Ok(()),
            Ok(_) => return ExitCode::from(1),
            Err(e) => Err(e),
        },
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            stderr(&format!("error: {e}"));
            ExitCode::from(e.exit_code() as u8)
        }
    }
}
