//! Reversible variable steps (issue 23, `integrator = "adaptive"`,
//! src/integrators/adaptive.rs) against theory: the stepping is reversible (forward, flip the
//! momenta, forward again, flip: back at the start to the Newton tolerance), the energy error
//! does not drift on a long run, `h` and `p` stay at round-off, the observed order is the
//! base's against a tight reference, and the steps vary (`stats.dt_min < stats.dt_max`).

use hydroring::added_mass::{Model, Order};
use hydroring::harness::gate::metrics::energy_growth;
use hydroring::harness::{execute, RunResult, RunSpec, Scenario};
use hydroring::integrators::adaptive::Adaptive;
use hydroring::integrators::implicit_rk::{gauss, ImplicitRk};
use hydroring::integrators::{Kind, MethodConfig, Stepper};
use hydroring::model::{LockedMomentum, System, Variant};
use std::sync::Arc;

mod common;
use common::{figure, slope};

fn adaptive(base: Kind, tol: f64) -> MethodConfig {
    MethodConfig {
        base: Some(base),
        tol: Some(tol),
        ..MethodConfig::of_kind(Kind::Adaptive)
    }
}

fn run(sc: &Scenario, m: MethodConfig, model: Model, t_end: f64, samples: usize) -> RunResult {
    let mut spec = RunSpec::new(sc.clone(), m, Variant::Coupled);
    spec.added_mass = model.build(Order::Auto);
    spec.t_end = t_end;
    spec.samples = samples;
    execute(&spec).unwrap_or_else(|e| panic!("{}: {e}", sc.name))
}

fn err_inf(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()))
}

/// `ρ(q, p) = (q, −p)`.
fn flip(y: &mut [f64], dof: usize) {
    y[dof..2 * dof].iter_mut().for_each(|v| *v = -*v);
}

/// Reversibility on fig. 5 (variable steps) under both models:
/// 400 steps of adaptive Gauss4 (tol 1e-6), flip the momenta, 400 steps, flip: the state is back
/// at `y0` and the physical times of the two legs agree, to 1e-10 (a non-reversible variable
/// step would miss by its local errors, ~tol per step).
#[test]
fn forward_then_backward_returns_to_the_start() {
    let sc = figure("fig05");
    for model in [Model::FarField, Model::Multipole] {
        let am = model.build(Order::Auto);
        let sys = System::new(sc.ring.clone(), am.clone());
        let init = sc.initial_for(Variant::Coupled, &am).unwrap();
        let y0 = init.state(&sys, &sys, LockedMomentum::Total).unwrap();
        let cfg = adaptive(Kind::Gauss4, 1e-6);
        let base = ImplicitRk::from_config(
            &MethodConfig {
                dt: Some(1.0),
                ..cfg.clone()
            },
            gauss::tableau(2),
        )
        .unwrap();
        let method = Adaptive {
            base: Arc::new(base),
            order: 4,
            tol: 1e-6,
        };
        let leg = |y: &[f64]| {
            let mut s = method.stepper(&sys, y, 1e9);
            let (mut lo, mut hi) = (f64::INFINITY, 0.0_f64);
            for _ in 0..400 {
                let t0 = s.time();
                s.step(&sys).unwrap();
                lo = lo.min(s.time() - t0);
                hi = hi.max(s.time() - t0);
            }
            (s.state().to_vec(), s.time(), lo, hi)
        };
        let (mut y1, t1, lo, hi) = leg(&y0);
        flip(&mut y1, sys.dof());
        let (mut y2, t2, ..) = leg(&y1);
        flip(&mut y2, sys.dof());
        let back = err_inf(&y0, &y2);
        eprintln!(
            "{}: steps {lo:.2e} … {hi:.2e}, t = {t1:.4} forward, {t2:.4} back; |y − y0| = {back:.1e}",
            model.name()
        );
        assert!(hi > lo, "steps should vary: {lo:e} … {hi:e}");
        assert!(back <= 1e-10 && (t1 - t2).abs() <= 1e-10 * t1, "{back:e}");
    }
}

/// A long run: fig. 5, far-field, t = 1000 (adaptive Gauss4, tol 1e-6): the energy error of the
/// second half is no larger than 1.5× that of the first (no drift; linear drift gives 2), and
/// `h`, `p_x`, `p_y` stay at round-off (the transformed field keeps every first integral of the
/// ring, Gauss keeps the quadratic ones).
#[test]
fn no_energy_drift_and_momenta_at_round_off_over_t_1000() {
    let sc = figure("fig05");
    let r = run(
        &sc,
        adaptive(Kind::Gauss4, 1e-6),
        Model::FarField,
        1000.0,
        2001,
    );
    assert_no_drift_momenta_at_round_off("fig05 t = 1000", &r);
    let st = r.output.stats;
    assert!(st.dt_min.unwrap() < st.dt_max.unwrap());
}

/// Energy error of the second half at most 1.5× that of the first (no drift; linear drift gives
/// 2), `h` to 1e-12 and `p_x`, `p_y` to 1e-13.
fn assert_no_drift_momenta_at_round_off(label: &str, r: &RunResult) {
    let d = &r.summary.invariants.max_abs_drift;
    let st = r.output.stats;
    let growth = energy_growth(r);
    eprintln!(
        "{label}: steps {}, dt {:?} … {:?}, |ΔE|/E {:.1e}, growth {growth:.2}, |Δh| {:.1e}, |Δp| {:.1e} {:.1e}",
        st.steps,
        st.dt_min,
        st.dt_max,
        r.summary.invariants.max_rel_drift.energy,
        d.h,
        d.px.unwrap(),
        d.py.unwrap()
    );
    assert!(growth <= 1.5, "{growth}");
    assert!(d.h <= 1e-12 && d.px.unwrap() <= 1e-13 && d.py.unwrap() <= 1e-13);
}

/// The order is the base's: max position error over the samples of fig. 5 (far-field, t = 10)
/// against Gauss8 at dt = 0.005 (its own error against 0.01 checked 1000× below) falls as
/// `Δτ⁴ = tol` for Gauss4: slope in `tol` within 1 ± 0.1 (tol 1e-6 … 1e-8, Δτ 0.032 … 0.01;
/// at Δτ ≥ 0.04 the density changes by O(1) inside fig. 5's first step and its Newton iteration
/// diverges, docs/methods.md).
#[test]
fn observed_order_is_the_bases() {
    let sc = figure("fig05");
    let q = |m: MethodConfig| -> Vec<Vec<f64>> {
        let r = run(&sc, m, Model::FarField, 10.0, 101);
        r.output.samples.iter().map(|s| s.obs.q.clone()).collect()
    };
    let gauss8 = |dt| MethodConfig {
        dt: Some(dt),
        ..MethodConfig::of_kind(Kind::Gauss8)
    };
    let err = |a: &[Vec<f64>], b: &[Vec<f64>]| {
        a.iter()
            .zip(b)
            .fold(0.0_f64, |m, (x, y)| m.max(err_inf(x, y)))
    };
    let qref = q(gauss8(0.005));
    let ref_err = err(&qref, &q(gauss8(0.01)));
    let tols = [1e-6, 1e-7, 1e-8];
    let errs: Vec<f64> = tols
        .iter()
        .map(|&t| err(&q(adaptive(Kind::Gauss4, t)), &qref))
        .collect();
    let p = slope(&tols, &errs);
    eprintln!(
        "adaptive gauss4: errors {errs:?} at tol {tols:?}, slope {p:.2}; reference {ref_err:.1e}"
    );
    assert!(errs.iter().all(|&e| e > 1e3 * ref_err));
    assert!((p - 1.0).abs() <= 0.1, "{p}");
}

/// Bad method files are input errors naming the key: a non-symmetric or unknown-to-adaptive
/// base, `tol` ≤ 0, NaN or missing, and the keys the kind does not read.
#[test]
fn bad_adaptive_files_name_the_key() {
    let key = |m: MethodConfig| match m
        .check_applicable()
        .and_then(|_| m.integrator().map(|_| ()))
    {
        Err(hydroring::error::Error::Input { key, reason, .. }) => format!("{key}: {reason}"),
        Err(e) => panic!("not an input error: {e}"),
        Ok(()) => panic!("accepted"),
    };
    for (m, k) in [
        (adaptive(Kind::Radau5, 1e-6), "base"),
        (adaptive(Kind::Variational, 1e-6), "base"),
        (adaptive(Kind::Compose, 1e-6), "base"),
        (adaptive(Kind::Gauss4, 0.0), "tol"),
        (adaptive(Kind::Gauss4, -1e-6), "tol"),
        (adaptive(Kind::Gauss4, f64::NAN), "tol"),
        (
            MethodConfig {
                tol: None,
                ..adaptive(Kind::Gauss4, 1e-6)
            },
            "tol",
        ),
        (
            MethodConfig {
                base: None,
                ..adaptive(Kind::Gauss4, 1e-6)
            },
            "base",
        ),
        (
            MethodConfig {
                dt: Some(0.01),
                ..adaptive(Kind::Gauss4, 1e-6)
            },
            "dt",
        ),
        (
            MethodConfig {
                rtol: Some(1e-6),
                ..adaptive(Kind::Gauss4, 1e-6)
            },
            "rtol",
        ),
        (
            MethodConfig {
                tol: Some(1e-6),
                dt: Some(0.01),
                ..MethodConfig::of_kind(Kind::Gauss4)
            },
            "tol",
        ),
    ] {
        let got = key(m);
        eprintln!("{got}");
        assert!(got.starts_with(&format!("{k}:")), "{got}");
    }
}

/// The same properties under the multipole model (the exact added mass, ~1 ms a step): fig. 5,
/// t = 200, adaptive Gauss4 at tol 1e-6: energy error of the second half at most 1.5× that of
/// the first (no drift), `h`, `p_x`, `p_y` at round-off.
#[test]
fn multipole_no_energy_drift_and_momenta_at_round_off() {
    let sc = figure("fig05");
    let r = run(
        &sc,
        adaptive(Kind::Gauss4, 1e-6),
        Model::Multipole,
        200.0,
        401,
    );
    assert_no_drift_momenta_at_round_off("fig05 multipole t = 200", &r);
}
