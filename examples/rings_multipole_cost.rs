//! Cost per right-hand side and reuse of the multipole series along runs of 1–4 fig. 7 rings
//! in one fluid (docs/added_mass.md §4d, issue 22 item 5): R free rings of fig. 7, centres
//! `spacing` a apart on the y axis, a method file's integrator (default methods/rk45.toml) to
//! `t_end`, one `Multipole` instance per run whose counters (`ReuseStats`) are printed; the single
//! ring also on its own `System`.
//!
//! `cargo run --release --example rings_multipole_cost -- [T_END] [SPACING] [METHOD] [R]`
//! (defaults 10, 10, rk45; `R` = 0 the single-ring `System` only, 1–4 that many rings only,
//! absent: all, one after the other).

use hydroring::added_mass::{AddedMass, Multipole, Order};
use hydroring::harness::{load_method, Scenario};
use hydroring::integrators::{Integrator, RunConfig};
use hydroring::model::{Ring, Rings, Variant};
use std::sync::Arc;
use std::time::Instant;

/// One table row: the run's work and the instance's reuse counters.
fn row(label: &str, n: usize, rhs: usize, wall: f64, mp: &Multipole) {
    let s = mp.stats();
    println!(
        "| {label} | {n} | {rhs} | {wall:.3} | {:.1} | {} | {} ({:.2} %) | {:.2} |",
        1e6 * wall / rhs as f64,
        s.velocity_solves,
        s.factorisations,
        100.0 * s.factorisations as f64 / (s.solves + s.velocity_solves).max(1) as f64,
        s.velocity_iterations as f64 / s.velocity_solves.max(1) as f64
    );
}

/// One fig. 7 ring on the single-ring `System`.
fn single(sc: &Scenario, integrator: &dyn Integrator, cfg: &RunConfig) -> hydroring::Result<()> {
    let mp = Arc::new(Multipole::new(Order::Auto));
    let model: Arc<dyn AddedMass> = mp.clone();
    let sys = Variant::Coupled.system(&sc.ring, &model);
    let init = sc.initial_for(Variant::Coupled, &model)?;
    let y0 = init.state(&sys, &sys, Default::default())?;
    let w = Instant::now();
    let out = integrator.integrate(&sys, &y0, cfg)?;
    row(
        "fig. 7, System",
        3,
        out.stats.rhs_evals,
        w.elapsed().as_secs_f64(),
        &mp,
    );
    Ok(())
}

/// `r` fig. 7 rings `spacing` apart on `Rings`.
fn several(
    sc: &Scenario,
    r: usize,
    spacing: f64,
    integrator: &dyn Integrator,
    cfg: &RunConfig,
) -> hydroring::Result<()> {
    let mp = Arc::new(Multipole::new(Order::Auto));
    let rings: Vec<(Ring, [f64; 2])> = (0..r)
        .map(|k| (sc.ring.clone(), [0.0, spacing * k as f64]))
        .collect();
    let sys = Rings::new(rings, mp.clone());
    let (mut q, mut qdot) = (Vec::new(), Vec::new());
    for k in 0..r {
        let mut qk = sc.initial.q.clone();
        qk[1] += spacing * k as f64;
        q.extend(qk);
        qdot.extend(sc.initial.qdot.clone());
    }
    let p = sys.momentum(&q, &qdot)?;
    let y0 = [q, p].concat();
    let w = Instant::now();
    let out = integrator.integrate(&sys, &y0, cfg)?;
    let label = format!("{r} × fig. 7, Rings");
    row(
        &label,
        3 * r,
        out.stats.rhs_evals,
        w.elapsed().as_secs_f64(),
        &mp,
    );
    Ok(())
}

fn main() -> hydroring::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let arg = |i: usize, d: f64| args.get(i).and_then(|s| s.parse().ok()).unwrap_or(d);
    let (t_end, spacing) = (arg(1, 10.0), arg(2, 10.0));
    let method = args.get(3).cloned().unwrap_or_else(|| "rk45".into());
    let only: Option<usize> = args.get(4).and_then(|s| s.parse().ok());
    let root = env!("CARGO_MANIFEST_DIR");
    let sc = Scenario::load(format!("{root}/validation/figures/fig07.toml"))?;
    let m = load_method(std::path::Path::new(&format!(
        "{root}/methods/{method}.toml"
    )))?;
    let integrator = m.integrator()?;
    let cfg = RunConfig::new(t_end, 11);
    println!("| system | cylinders | RHS | wall s | µs per RHS | velocity solves | fresh factorisations | iterations per velocity solve |");
    println!("|---|---|---|---|---|---|---|---|");
    if only.is_none_or(|o| o == 0) {
        single(&sc, integrator.as_ref(), &cfg)?;
    }
    for r in (1..=4).filter(|&r| only.is_none_or(|o| o == r)) {
        several(&sc, r, spacing, integrator.as_ref(), &cfg)?;
    }
    Ok(())
}
