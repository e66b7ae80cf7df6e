//! `hydroring stability SCENARIO`: periodic orbit, Floquet multipliers and Lyapunov exponents
//! of the scenario's motion; optionally a Poincaré section (`--section`) and the long-time
//! study (`--long`). JSON on standard output with `--json` (fields `period`, `residual`,
//! `multipliers` as `[re, im]`, `growth_rates`, `max_growth_rate`, `lyapunov`, …).

use super::limits::{check_max_seconds, TimeLimit, DEFAULT_MAX_SECONDS};
use super::long_time::{self, LongTimeOptions};
use super::method::find_method;
use super::publish::Staging;
use super::Scenario;
use crate::added_mass::{self, AddedMass, Model, Order};
use crate::error::{Error, Result};
use crate::model::{LockedMomentum, System, Variant};
use crate::stability::lyapunov::{self, LyapunovOptions};
use crate::stability::poincare::{self, Direction, Section};
use crate::stability::{floquet, shooting, Tolerances};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// Command-line arguments of `hydroring stability`.
#[derive(clap::Args, Debug)]
pub struct StabilityArgs {
    /// Scenario file (TOML).
    pub scenario: PathBuf,
    /// Which variant to analyse.
    #[arg(long, value_enum, default_value = "coupled")]
    pub variant: Variant,
    /// Added-mass model (default: the scenario's).
    #[arg(long, value_enum)]
    pub added_mass: Option<Model>,
    /// Truncation order of series models: a positive integer or "auto".
    #[arg(long, value_name = "N|auto")]
    pub order: Option<String>,
    /// Locked initial velocity mapping.
    #[arg(long, value_enum, default_value = "total")]
    pub locked_momentum: LockedMomentum,
    /// Length of the Lyapunov run [default: the scenario's t_end, at most 1000]; 0 skips it.
    #[arg(long, value_name = "T")]
    pub lyapunov_t: Option<f64>,
    /// Poincaré section condition (expression, zero on the section), e.g. "gamma2_dot".
    #[arg(long, value_name = "EXPR")]
    pub section: Option<String>,
    /// Keep only crossings where this expression is > 0, e.g. "gamma2".
    #[arg(long, value_name = "EXPR")]
    pub section_where: Option<String>,
    /// Crossing direction of the condition.
    #[arg(long, value_enum, default_value = "down")]
    pub section_direction: Direction,
    /// Length of the section run [default: the scenario's t_end].
    #[arg(long, value_name = "T")]
    pub section_t: Option<f64>,
    /// Long-time study: window means of Γ1 to long_t_end with each of --long-methods.
    #[arg(long)]
    pub long: bool,
    /// Horizon of the long-time study [default: the scenario's long_t_end, else 30000].
    #[arg(long, value_name = "T")]
    pub long_t_end: Option<f64>,
    /// Methods of the long-time study (comma-separated names in --methods).
    #[arg(long, default_value = "rk45-tight,gauss4")]
    pub long_methods: String,
    /// Window of the long-time means.
    #[arg(long, default_value_t = 50.0)]
    pub window: f64,
    /// Work budget of every integration, in steps [default: the scenario's run.max_steps, else
    /// the added-mass model's]; the Lyapunov run counts its steps over all its intervals.
    #[arg(long, value_name = "N")]
    pub max_steps: Option<usize>,
    /// Wall-clock limit of the whole command in seconds (every integration: shooting,
    /// monodromy, Lyapunov, section, long study) [default: 3600]; reaching it stops with exit 1
    /// naming t and writes nothing.
    #[arg(long, value_name = "S")]
    pub max_seconds: Option<f64>,
    /// Directory of method files.
    #[arg(
        long,
        value_name = "DIR",
        default_value = "methods",
        alias = "methods-dir"
    )]
    pub methods: PathBuf,
    /// Output directory of section.csv and long_time.* [default: runs/SCENARIO-stability].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print the result as JSON on standard output.
    #[arg(long)]
    pub json: bool,
}

fn usage(key: &str, reason: impl Into<String>) -> Error {
    Error::input("command line", key, reason)
}

/// Longest `--lyapunov-t` and `--section-t` (scaled time); the work budget bounds their cost.
pub const MAX_HORIZON: f64 = 1e7;
/// Longest long-time study (`--long-t-end`): its run keeps 2 samples per unit time, at most
/// [`crate::harness::scenario::MAX_SAMPLES`].
pub const MAX_LONG_T_END: f64 = 5e5;
/// Shortest `--window`: two samples of the long run (0.5 apart) per window at least.
pub const MIN_WINDOW: f64 = 1.0;

/// Check that `v` (of the flag `key`) is finite, in `(0, max]` (or 0 if `zero_ok`).
fn bounded(key: &str, v: Option<f64>, zero_ok: bool, max: f64) -> Result<()> {
    match v {
        Some(x) if !(x.is_finite() && (x > 0.0 || (zero_ok && x == 0.0)) && x <= max) => {
            Err(usage(
                key,
                format!("must be finite, > 0 and at most {max:e}, got {}", shown(x)),
            ))
        }
        _ => Ok(()),
    }
}

/// `x` in plain form between 1e-4 and 1e15, else in scientific form.
fn shown(x: f64) -> String {
    if x == 0.0 || (1e-4..1e15).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// Check every horizon and window before anything is run or allocated; the long study's
/// horizon and window against each other (`MIN_WINDOW ≤ window ≤ long_t_end`).
fn check_options(a: &StabilityArgs, sc: &Scenario) -> Result<()> {
    bounded("--lyapunov-t", a.lyapunov_t, true, MAX_HORIZON)?;
    bounded("--section-t", a.section_t, false, MAX_HORIZON)?;
    bounded("--long-t-end", a.long_t_end, false, MAX_LONG_T_END)?;
    bounded("--window", Some(a.window), false, MAX_LONG_T_END)?;
    if a.max_steps == Some(0) {
        return Err(usage("--max-steps", "must be at least 1"));
    }
    if let Some(s) = a.max_seconds {
        check_max_seconds("command line", "--max-seconds", s)?;
    }
    if a.section.is_some() && a.section_t.is_none() {
        bounded("run.t_end", Some(sc.t_end), false, MAX_HORIZON)?;
    }
    if a.long {
        let t = a.long_t_end.or(sc.long_t_end).unwrap_or(30000.0);
        let key = if a.long_t_end.is_some() {
            "--long-t-end"
        } else {
            "run.long_t_end"
        };
        bounded(key, Some(t), false, MAX_LONG_T_END)?;
        if !(MIN_WINDOW..=t).contains(&a.window) {
            return Err(usage(
                "--window",
                format!(
                    "must be in [{MIN_WINDOW}, {t}] (the long study's horizon), got {}",
                    shown(a.window)
                ),
            ));
        }
    }
    Ok(())
}

/// The work budget of every integration: `--max-steps`, else the scenario's, else the model's.
fn budget(a: &StabilityArgs, sc: &Scenario, model: &Arc<dyn AddedMass>) -> usize {
    a.max_steps
        .or(sc.max_steps)
        .unwrap_or_else(|| model.default_max_steps())
}

/// The stability integrations' step cap error (`more than N steps`) as the work-budget error,
/// which names `t` and the budget.
fn as_budget(e: Error, max_steps: usize, t_end: f64) -> Error {
    match e {
        Error::Integrator { t, reason, .. } if reason == format!("more than {max_steps} steps") => {
            Error::Budget {
                t,
                max_steps,
                t_end,
            }
        }
        e => e,
    }
}

fn order_of(s: &Option<String>, default: Order) -> Result<Order> {
    match s.as_deref() {
        None => Ok(default),
        Some("auto") => Ok(Order::Auto),
        Some(v) => match v.parse::<usize>() {
            Ok(n) if (1..=added_mass::multipole::MAX_ORDER).contains(&n) => Ok(Order::Fixed(n)),
            _ => Err(usage(
                "--order",
                format!("expected a positive integer or \"auto\", got {v:?}"),
            )),
        },
    }
}

/// The system of `variant` with (a fresh copy of) the added-mass model `model`, and the
/// scenario's initial state in its coordinates (shared with the report's Floquet predictions).
pub fn scenario_system(
    sc: &Scenario,
    variant: Variant,
    model: &Arc<dyn AddedMass>,
    mapping: LockedMomentum,
) -> Result<(System, Vec<f64>)> {
    let model = crate::harness::run::fresh(model);
    let sys = variant.system(&sc.ring, &model);
    let deformable = System::new(sc.ring.clone(), model.clone());
    let y0 = sc
        .initial_for(variant, &model)?
        .state(&sys, &deformable, mapping)
        .map_err(|e| e.at_time(0.0))?;
    Ok((sys, y0))
}

/// The system and its initial state for the arguments.
fn setup(a: &StabilityArgs, sc: &Scenario) -> Result<(System, Vec<f64>, Arc<dyn AddedMass>)> {
    let name = a.added_mass.unwrap_or(sc.added_mass);
    let model = name.build(order_of(&a.order, sc.order)?);
    let (sys, y0) = scenario_system(sc, a.variant, &model, a.locked_momentum)?;
    Ok((sys, y0, model))
}

fn complex_list(v: &[nalgebra::Complex<f64>]) -> Value {
    json!(v.iter().map(|m| [m.re, m.im]).collect::<Vec<_>>())
}

/// Orbit and Floquet fields (or the error of the shooting).
fn orbit_json(sys: &System, y0: &[f64], tol: Tolerances) -> (Value, Option<f64>, Option<Error>) {
    let mut opts = shooting::ShootingOptions::default();
    (opts.tol.max_steps, opts.tol.time_limit) = (tol.max_steps, tol.time_limit);
    let clock = Instant::now();
    let r = shooting::find(sys, y0, &opts).and_then(|o| {
        let t_orbit = clock.elapsed().as_secs_f64();
        let f = floquet::analyse(sys, &o, &opts.jacobian, &opts.tol)?;
        Ok((o, f, t_orbit))
    });
    let (o, f, t_orbit) = match r {
        Ok(x) => x,
        Err(e) => return (json!({ "orbit_error": e.to_string() }), None, Some(e)),
    };
    let v = json!({
        "formulation": o.formulation,
        "period": o.period,
        "residual": o.residual,
        "equations_residual": o.equations_residual,
        "newton_history": o.history,
        "distance": o.distance,
        "shift": o.shift,
        "orbit_initial_state": o.y0,
        "multipliers": complex_list(&f.multipliers),
        "growth_rates": f.growth_rates,
        "nontrivial_multipliers": f.nontrivial.as_deref().map(complex_list),
        "max_growth_rate": f.max_growth_rate,
        "symplectic_defect": f.symplectic_defect,
        "reciprocal_defect": f.reciprocal_defect,
        "nontrivial_reciprocal_defect": f.nontrivial_reciprocal_defect,
        "unit_deviations": f.unit_deviations,
        "jacobian_check": f.jacobian_check,
        "seconds_orbit": t_orbit,
        "seconds_orbit_and_monodromy": clock.elapsed().as_secs_f64(),
    });
    (v, Some(f.max_growth_rate), None)
}

fn section_json(
    a: &StabilityArgs,
    sc: &Scenario,
    sys: &System,
    y0: &[f64],
    limits: Tolerances,
    out: Option<&(Staging, PathBuf)>,
) -> Result<Value> {
    let (Some(cond), Some((staging, dir))) = (&a.section, out) else {
        return Ok(Value::Null);
    };
    let direction = a.section_direction;
    let section = Section {
        condition: cond.clone(),
        direction,
        restrict: a.section_where.clone(),
    };
    let t = a.section_t.unwrap_or(sc.t_end);
    let tol = Tolerances {
        rtol: 1e-10,
        atol: 1e-10,
        ..limits
    };
    let det = poincare::section_run(sys, y0, t, section, &tol)
        .map_err(|e| as_budget(e, limits.max_steps, t))?;
    staging.write("section.csv", det.csv().as_bytes(), true)?;
    let file = dir.join("section.csv");
    Ok(json!({ "file": file.display().to_string(), "crossings": det.crossings.len(), "t_end": t }))
}

fn long_json(
    a: &StabilityArgs,
    sc: &Scenario,
    model: &Arc<dyn AddedMass>,
    rate: Option<f64>,
    limit: TimeLimit,
    out: Option<&(Staging, PathBuf)>,
) -> Result<Value> {
    let (true, Some((staging, dir))) = (a.long, out) else {
        return Ok(Value::Null);
    };
    let opts = LongTimeOptions {
        t_end: a.long_t_end.or(sc.long_t_end).unwrap_or(30000.0),
        window: a.window,
        samples_per_unit: 2.0,
        time_limit: Some(limit),
    };
    let mut runs = Vec::new();
    for name in a
        .long_methods
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
    {
        let m = find_method(&a.methods, name)?;
        let mut sc = sc.clone();
        sc.max_steps = a.max_steps.or(sc.max_steps);
        runs.push(long_time::study(&sc, Arc::new(m), model, &opts)?);
    }
    long_time::write(staging, sc, &runs, rate)?;
    Ok(json!({
        "dir": dir.display().to_string(),
        "t_end": opts.t_end,
        "window": opts.window,
        "floquet_rate": rate,
        "fits": runs.iter().map(|r| json!({ "method": r.method, "fit": r.fit, "saturation": r.saturation, "wall_seconds": r.wall_seconds })).collect::<Vec<_>>(),
    }))
}

/// The files `stability` writes into its output directory (an earlier run's may be replaced).
const OUTPUT_FILES: [&str; 5] = [
    "section.csv",
    "long_time.csv",
    "long_time.svg",
    "long_time_log.svg",
    "long_time.json",
];

/// Run the command; the JSON (or a summary) is printed. A failed shooting is reported and
/// returned as the error after everything else has been computed, except a stop at the time
/// limit, which ends the command at once (exit 1, nothing printed or written).
pub fn run(a: &StabilityArgs) -> Result<()> {
    let limit = TimeLimit::from_now(a.max_seconds.unwrap_or(DEFAULT_MAX_SECONDS));
    bounded("--lyapunov-t", a.lyapunov_t, true, MAX_HORIZON)?;
    let sc = Scenario::load(&a.scenario)?;
    sc.require_one_ring("stability")?;
    check_options(a, &sc)?;
    let (sys, y0, model) = setup(a, &sc)?;
    let limits = Tolerances {
        max_steps: budget(a, &sc, &model),
        time_limit: Some(limit),
        ..Tolerances::default()
    };
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| Path::new("runs").join(format!("{}-stability", sc.name)));
    let (mut v, rate, orbit_err) = orbit_json(&sys, &y0, limits);
    if let Some(e @ Error::Stopped { .. }) = orbit_err {
        return Err(e);
    }
    let lt = a.lyapunov_t.unwrap_or(sc.t_end.min(1000.0));
    if lt > 0.0 {
        let clock = Instant::now();
        let mut opts = LyapunovOptions::new(lt);
        (opts.tol.max_steps, opts.tol.time_limit) = (limits.max_steps, limits.time_limit);
        let l = lyapunov::exponents(&sys, &y0, &opts)?;
        v["lyapunov"] = json!(l.exponents);
        v["lyapunov_std_errors"] = json!(l.std_errors);
        v["lyapunov_sum"] = json!(l.sum);
        v["lyapunov_sum_std_error"] = json!(l.sum_std_error);
        v["lyapunov_t"] = json!(l.t_end);
        v["seconds_lyapunov"] = json!(clock.elapsed().as_secs_f64());
    }
    // The files of a section and a long-time study are published together, or neither.
    let files = if a.section.is_some() || a.long {
        Some((Staging::new(&out)?, out))
    } else {
        None
    };
    v["section"] = section_json(a, &sc, &sys, &y0, limits, files.as_ref())?;
    v["long_time"] = long_json(a, &sc, &model, rate, limit, files.as_ref())?;
    if let Some((staging, _)) = files {
        staging.publish(&|p| {
            p.file_name()
                .is_some_and(|n| OUTPUT_FILES.iter().any(|f| n == *f))
        })?;
    }
    v["scenario"] = json!(sc.name);
    v["variant"] = json!(a.variant);
    v["added_mass"] = json!(sys.added_mass().name());
    if a.json {
        crate::console::stdout(&(serde_json::to_string_pretty(&v).expect("serialises") + "\n"))?;
    } else {
        crate::console::stdout(&summary_text(&v))?;
    }
    orbit_err.map_or(Ok(()), Err)
}

fn summary_text(v: &Value) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let g = |k: &str| v.get(k).cloned().unwrap_or(Value::Null);
    let _ = writeln!(
        s,
        "{} ({}, {}):",
        g("scenario"),
        g("variant"),
        g("added_mass")
    );
    if let Some(e) = v.get("orbit_error") {
        let _ = writeln!(s, "  no periodic orbit: {e}");
    } else {
        let _ = writeln!(
            s,
            "  {} orbit: period {}, residual {}, distance from the initial data {}",
            g("formulation"),
            g("period"),
            g("residual"),
            g("distance")
        );
        let _ = writeln!(s, "  multipliers {}", g("multipliers"));
        let _ = writeln!(
            s,
            "  nontrivial {}, max growth rate {}",
            g("nontrivial_multipliers"),
            g("max_growth_rate")
        );
        let _ = writeln!(
            s,
            "  symplectic defect {}, reciprocal defect {}, |mu - 1| of the trivial ones {}",
            g("symplectic_defect"),
            g("reciprocal_defect"),
            g("unit_deviations")
        );
    }
    if v.get("lyapunov").is_some() {
        let _ = writeln!(
            s,
            "  Lyapunov exponents (t = {}): {} (sum {} +- {})",
            g("lyapunov_t"),
            g("lyapunov"),
            g("lyapunov_sum"),
            g("lyapunov_sum_std_error")
        );
    }
    for k in ["section", "long_time"] {
        if !g(k).is_null() {
            let _ = writeln!(s, "  {k}: {}", g(k));
        }
    }
    s
}
