//! The energy–momentum method (issue 23, `integrator = "energy-momentum"`,
//! src/integrators/energy_momentum.rs) against theory: E, h, p_x, p_y to the Newton tolerance
//! under both coupled added-mass models, on a free and a fixed ring; time symmetry of the
//! one-step map; order 2 against a tight reference (the order is also in tests/families.rs's
//! table); and the plain discrete gradient, whose momenta are not kept, as the control.

use hydroring::added_mass::{Model, Order};
use hydroring::harness::{execute, RunResult, RunSpec, Scenario};
use hydroring::integrators::energy_momentum::EnergyMomentum;
use hydroring::integrators::fixed_step::{FixedStepMethod, OneStep};
use hydroring::integrators::newton::NewtonOptions;
use hydroring::integrators::{Kind, MethodConfig};
use hydroring::model::{LockedMomentum, System, Variant};

mod common;
use common::{figure, slope};

fn method(kind: Kind, dt: f64) -> MethodConfig {
    MethodConfig {
        dt: Some(dt),
        ..MethodConfig::of_kind(kind)
    }
}

fn run(sc: &Scenario, m: MethodConfig, model: Model, t_end: f64) -> RunResult {
    let mut spec = RunSpec::new(sc.clone(), m, Variant::Coupled);
    spec.added_mass = model.build(Order::Auto);
    spec.t_end = t_end;
    spec.samples = 11;
    execute(&spec).unwrap_or_else(|e| panic!("{}: {e}", sc.name))
}

/// `(|ΔE|/E, |Δh|, |Δp_x|, |Δp_y|)`, the largest over every step (0 for a fixed ring's p).
fn drift(r: &RunResult) -> (f64, f64, f64, f64) {
    let inv = &r.summary.invariants;
    let d = &inv.max_abs_drift;
    (
        inv.max_rel_drift.energy,
        d.h,
        d.px.unwrap_or(0.0),
        d.py.unwrap_or(0.0),
    )
}

/// All four invariants to round-off (the Newton tolerance, `max(8, dof)·ε` relative per step)
/// on fig. 7 (free ring) and fig. 2 (fixed ring), far-field and multipole, t = 10 at dt = 0.02
/// (500 steps); the discrete gradient on the same runs keeps E but loses h and p far above
/// round-off.
#[test]
fn all_four_invariants_to_round_off_under_both_models() {
    for (fig, free) in [("fig07", true), ("fig02", false)] {
        let sc = figure(fig);
        for model in [Model::FarField, Model::Multipole] {
            let em = drift(&run(&sc, method(Kind::EnergyMomentum, 0.02), model, 10.0));
            let dg = drift(&run(&sc, method(Kind::DiscreteGradient, 0.02), model, 10.0));
            eprintln!("{fig} {}: energy-momentum {em:?}", model.name());
            eprintln!("{fig} {}: discrete-gradient {dg:?}", model.name());
            assert!(em.0 <= 1e-13, "E: {em:?}");
            assert!(em.1 <= 1e-12, "h: {em:?}");
            assert!(em.2 <= 1e-13 && em.3 <= 1e-13, "p: {em:?}");
            assert!(dg.0 <= 1e-13, "control E: {dg:?}");
            if free {
                assert!(dg.1 > 1e-8 && dg.2.max(dg.3) > 1e-8, "control: {dg:?}");
            }
        }
    }
}

/// Time symmetry: one step of `h` from `y0`, then one of `−h` from its end, returns to `y0` to
/// the Newton tolerance (fresh schemes, no extrapolated guesses), on fig. 7 under both models,
/// for steps 0.1 and 0.05. An order-2 non-symmetric map would miss by `O(h³)` ≈ 1e-3 … 1e-4.
#[test]
fn one_step_map_is_time_symmetric() {
    let sc = figure("fig07");
    for model in [Model::FarField, Model::Multipole] {
        let sys = System::new(sc.ring.clone(), model.build(Order::Auto));
        let init = sc
            .initial_for(Variant::Coupled, &model.build(Order::Auto))
            .unwrap();
        let y0 = init.state(&sys, &sys, LockedMomentum::Total).unwrap();
        for h in [0.1, 0.05] {
            let em = EnergyMomentum {
                dt: h,
                newton: NewtonOptions::default(),
            };
            let (mut y1, mut y2) = (vec![0.0; y0.len()], vec![0.0; y0.len()]);
            em.scheme(&sys)
                .advance(&sys, 0.0, h, true, &y0, &mut y1)
                .unwrap();
            em.scheme(&sys)
                .advance(&sys, h, -h, true, &y1, &mut y2)
                .unwrap();
            let back = y0
                .iter()
                .zip(&y2)
                .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
            let moved = y0
                .iter()
                .zip(&y1)
                .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
            eprintln!(
                "{} h = {h}: moved {moved:.2e}, back to y0 within {back:.2e}",
                model.name()
            );
            assert!(moved > 1e-3 && back <= 1e-13, "{back:e}");
        }
    }
}

/// Observed order 2 on fig. 7 (multipole, t = 5): final-state error against Gauss8 at
/// dt = 0.01 (its own error, against dt = 0.02, checked 1000× below), slope within ±0.2 of 2.
#[test]
fn observed_order_two_against_gauss8() {
    let sc = figure("fig07");
    let fin = |m| run(&sc, m, Model::Multipole, 5.0).output.final_state;
    let err = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()))
    };
    let yref = fin(method(Kind::Gauss8, 0.01));
    let ref_err = err(&yref, &fin(method(Kind::Gauss8, 0.02)));
    let dts = [0.04, 0.02, 0.01];
    let errs: Vec<f64> = dts
        .iter()
        .map(|&dt| err(&fin(method(Kind::EnergyMomentum, dt)), &yref))
        .collect();
    let p = slope(&dts, &errs);
    eprintln!("energy-momentum: errors {errs:?}, slope {p:.2}; reference error {ref_err:.1e}");
    assert!(errs.iter().all(|&e| e > 1e3 * ref_err));
    assert!((p - 2.0).abs() <= 0.2, "{p}");
}
