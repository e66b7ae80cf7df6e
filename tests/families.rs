//! The integrator families of issue 10 measured against theory, one table over the registry:
//! tableau order conditions, composition coefficients, the observed convergence order on fig. 7,
//! symplecticity of the one-step maps (and its failure for Radau IIA and the discrete gradient),
//! and which invariants each method keeps.

mod common;

use common::{figure, run_until as run, slope, symplectic_defect};
use hydroring::harness::Scenario;
use hydroring::integrators::composition::Scheme;
use hydroring::integrators::implicit_rk::{gauss, lobatto, radau, tableau::Tableau};
use hydroring::integrators::{Kind, MethodConfig, RunConfig};
use hydroring::model::Variant;

/// What theory says about one method: label (kind, or `compose:scheme` over the implicit
/// midpoint rule), order on smooth problems, whether it is symplectic, and the steps of the
/// observed-order test (errors well above the reference, inside the asymptotic range).
type Theory = (&'static str, f64, bool, &'static [f64]);

/// One row per registered kind and composition scheme.
#[rustfmt::skip]
const THEORY: &[Theory] = &[
    ("implicit-midpoint", 2.0, true, &[0.02, 0.01, 0.005]),
    ("gauss2", 2.0, true, &[0.02, 0.01, 0.005]),
    ("gauss4", 4.0, true, &[0.1, 0.07, 0.05, 0.035]),
    ("gauss6", 6.0, true, &[0.2, 0.14, 0.1, 0.07]),
    ("gauss8", 8.0, true, &[0.4, 0.28, 0.2, 0.14]),
    ("radau3", 3.0, false, &[0.04, 0.02, 0.01, 0.005]),
    ("radau5", 5.0, false, &[0.2, 0.14, 0.1, 0.07]),
    ("lobatto3ab", 4.0, true, &[0.1, 0.07, 0.05, 0.035]),
    ("compose:triple-jump", 4.0, true, &[0.07, 0.05, 0.035, 0.025]),
    ("compose:suzuki5", 4.0, true, &[0.2, 0.14, 0.1, 0.07]),
    ("compose:kahan-li9", 6.0, true, &[0.14, 0.1, 0.07, 0.05]),
    ("discrete-gradient", 2.0, false, &[0.02, 0.01, 0.005]),
    ("energy-momentum", 2.0, false, &[0.02, 0.01, 0.005]),
    ("variational", 2.0, true, &[0.02, 0.01, 0.005]),
    ("variational-midpoint", 2.0, true, &[0.02, 0.01, 0.005]),
];

fn config(label: &str, dt: f64) -> MethodConfig {
    let (kind, scheme) = match label.split_once(':') {
        Some((k, s)) => (
            k,
            Some(Scheme::ALL.into_iter().find(|x| x.name() == s).unwrap()),
        ),
        None => (label, None),
    };
    MethodConfig {
        name: label.into(),
        integrator: Kind::parse(kind).unwrap(),
        dt: Some(dt),
        base: scheme.map(|_| Kind::ImplicitMidpoint),
        scheme,
        ..MethodConfig::default()
    }
}

/// Every registered fixed-step kind, and every composition scheme, has a row.
#[test]
fn theory_table_covers_the_registry() {
    // The explicit pairs have their own tests (tests/explicit_rk.rs), the tableau files theirs
    // (tests/tableau_files.rs).
    for kind in Kind::ALL
        .into_iter()
        .filter(|k| k.fixed_step() && *k != Kind::Compose && !k.tableau_file())
    {
        let kind = kind.name();
        assert!(THEORY.iter().any(|t| t.0 == kind), "{kind}: no row");
    }
    for s in Scheme::ALL {
        let label = format!("compose:{}", s.name());
        assert!(THEORY.iter().any(|t| t.0 == label), "{label}: no row");
    }
}

/// `Σ b_i c_i^(k−1) − 1/k` for `k ≤ p` and `Σ_j a_ij c_j^(k−1) − c_i^k/k` for `k ≤ q`, worst case.
fn order_residuals(t: &Tableau, p: usize, q: usize) -> (f64, f64) {
    let s = t.s;
    let b = (1..=p)
        .map(|k| {
            let sum: f64 = (0..s).map(|i| t.b[i] * t.c[i].powi(k as i32 - 1)).sum();
            (sum - 1.0 / k as f64).abs()
        })
        .fold(0.0, f64::max);
    let mut c: f64 = 0.0;
    for k in 1..=q {
        for i in 0..s {
            let sum: f64 = (0..s).map(|j| t.a(i, j) * t.c[j].powi(k as i32 - 1)).sum();
            c = c.max((sum - t.c[i].powi(k as i32) / k as f64).abs());
        }
    }
    (b, c)
}

/// Order conditions to 1e-15: Gauss `B(2s)`, `C(s)`; Radau IIA `B(2s − 1)`, `C(s)`, stiffly
/// accurate; Lobatto IIIA `B(4)`, `C(3)`. Symplecticity `b_i a_ij + b_j ā_ji = b_i b_j` to 1e-15
/// for Gauss and Lobatto IIIA–IIIB, violated for Radau. Spot checks (to 1e-15) against the closed forms:
/// Gauss4 `a_12 = 1/4 − √3/6`, Radau5 `b_1 = (16 − √6)/36`, Lobatto `a_21 = 5/24`, `ā_12 = −1/6`.
#[test]
fn tableaux_satisfy_order_conditions() {
    let mut cases = vec![];
    for s in 1..=4 {
        cases.push((gauss::tableau(s).unwrap(), 2 * s, s, true));
    }
    cases.push((radau::radau3().unwrap(), 3, 2, false));
    cases.push((radau::radau5().unwrap(), 5, 3, false));
    cases.push((lobatto::tableau().unwrap(), 4, 3, true));
    for (t, p, q, symplectic) in &cases {
        let (rb, rc) = order_residuals(t, *p, *q);
        let defect = t.symplecticity_defect();
        eprintln!(
            "{}: B({p}) {rb:.1e}, C({q}) {rc:.1e}, symplecticity {defect:.1e}",
            t.name
        );
        assert!(rb <= 1e-15 && rc <= 1e-15, "{}", t.name);
        assert_eq!(
            *symplectic,
            defect <= 1e-15,
            "{}: defect {defect:e}",
            t.name
        );
    }
    // B(p + 1) fails: the order is exactly p.
    for (t, p, _, _) in &cases {
        assert!(order_residuals(t, p + 1, 0).0 > 1e-6, "{}", t.name);
    }
    let g4 = gauss::tableau(2).unwrap();
    assert!((g4.a(0, 1) - (0.25 - 3f64.sqrt() / 6.0)).abs() <= 1e-15);
    let r5 = radau::radau5().unwrap();
    assert!((r5.b[0] - (16.0 - 6f64.sqrt()) / 36.0).abs() <= 1e-15);
    for j in 0..3 {
        assert!((r5.a(2, j) - r5.b[j]).abs() <= 1e-15, "stiffly accurate");
    }
    let l = lobatto::tableau().unwrap();
    assert!((l.a(1, 0) - 5.0 / 24.0).abs() <= 1e-15 && (l.a_bar(0, 1) + 1.0 / 6.0).abs() <= 1e-15);
    assert!((0..3).all(|i| l.a(0, i) == 0.0 && l.a_bar(i, 2).abs() <= 1e-15));
}

/// Composition coefficients: symmetric, `Σγ = 1`, `Σγ³ = 0` (order 4), and `Σγ⁵ = 0` for
/// Kahan–Li (a necessary condition of order 6), to 1e-14 relative to `Σ|γ|³`, `Σ|γ|⁵`.
#[test]
fn composition_coefficients_satisfy_order_conditions() {
    for s in Scheme::ALL {
        let g = s.coefficients();
        let n = g.len();
        assert!(
            (0..n).all(|k| g[k] == g[n - 1 - k]),
            "{}: symmetric",
            s.name()
        );
        let power = |e: i32| {
            let sum: f64 = g.iter().map(|x| x.powi(e)).sum();
            let size: f64 = g.iter().map(|x| x.abs().powi(e)).sum();
            sum.abs() / size
        };
        let sum: f64 = g.iter().sum();
        eprintln!(
            "{}: Σγ − 1 = {:.1e}, Σγ³ {:.1e}, Σγ⁵ {:.1e}",
            s.name(),
            sum - 1.0,
            power(3),
            power(5)
        );
        assert!((sum - 1.0).abs() <= 1e-15, "{}", s.name());
        assert!(power(3) <= 1e-14, "{}", s.name());
        assert_eq!(power(5) <= 1e-14, s.order() >= 6, "{}", s.name());
    }
}

fn err_inf(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

/// Observed order on fig. 7 (coupled, far-field, t_end = 10): max-norm error of the final state
/// against Gauss8 at dt = 0.01, whose own error (against dt = 0.02) is checked to be 1000x below
/// every error used. Slopes within ±0.3 of the theory table.
#[test]
fn observed_order_on_fig07() {
    let sc = figure("fig07");
    let t_end = 10.0;
    let final_state = |m: MethodConfig| run(&sc, m, Variant::Coupled, t_end, 2).output.final_state;
    let yref = final_state(config("gauss8", 0.01));
    let ref_err = err_inf(&yref, &final_state(config("gauss8", 0.02)));
    eprintln!("reference: |gauss8(0.02) − gauss8(0.01)| = {ref_err:.2e}");
    let mut failures = vec![];
    for &(label, order, _, dts) in THEORY {
        let errs: Vec<f64> = dts
            .iter()
            .map(|&dt| err_inf(&final_state(config(label, dt)), &yref))
            .collect();
        let p = slope(dts, &errs);
        let shown: Vec<String> = errs.iter().map(|e| format!("{e:.2e}")).collect();
        eprintln!(
            "{}: dt {:?} errors {shown:?} slope {p:.2} (theory {})",
            label, dts, order
        );
        if !errs.iter().all(|&e| e > 1e3 * ref_err) || (p - order).abs() > 0.3 {
            failures.push(label);
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}

/// Symplecticity of the one-step maps at h = 0.1 on fig. 7 coupled: `max |JᵀΩJ − Ω| ≤ 1e-8` for
/// the symplectic rows of the table; above 1e-6 for Radau IIA and the discrete gradient.
#[test]
fn symplecticity_where_theory_says() {
    let h = 0.1;
    let sc = figure("fig07");
    let (sys, y0) = common::system(&sc, Variant::Coupled);
    for &(label, _, symplectic, _) in THEORY {
        let integ = config(label, h).integrator().unwrap();
        let cfg = RunConfig::new(h, 2);
        let map = |y: &[f64]| integ.integrate(&sys, y, &cfg).unwrap().final_state;
        let defect = symplectic_defect(&map, &y0);
        eprintln!("{}: max |JᵀΩJ − Ω| = {defect:.2e}", label);
        if symplectic {
            assert!(defect <= 1e-8, "{}: {defect:e}", label);
        } else {
            assert!(defect > 1e-6, "{}: {defect:e}", label);
        }
    }
}

/// Invariants on fig. 7 (coupled, t = 20, the method files' steps): every Runge–Kutta method
/// (Radau included) keeps `p_x, p_y` (linear) and — because `ṗ_x = ṗ_y = 0` holds exactly — `h`
/// to round-off. The discrete gradient keeps the energy to the Newton tolerance (≤ 1e-12
/// relative at the default round-off tolerance, ~tol for a looser one) but not `p_x, p_y` or `h` (its correction has a component along `x0, y0`): their
/// errors are far above round-off, and shrink as `dt²`.
#[test]
fn invariants_where_theory_says() {
    let sc: Scenario = figure("fig07");
    let drift = |m: MethodConfig| {
        let r = run(&sc, m, Variant::Coupled, 20.0, 201);
        let s = &r.summary.invariants.max_abs_drift;
        let e_rel = r.summary.invariants.max_rel_drift.energy;
        (e_rel, s.h, s.px.unwrap(), s.py.unwrap())
    };
    for &(label, _, _, dts) in THEORY.iter().filter(|t| t.0 != "discrete-gradient") {
        let (_, h, px, py) = drift(config(label, dts[dts.len() - 1]));
        eprintln!("{}: |Δh| {h:.1e}, |Δp_x| {px:.1e}, |Δp_y| {py:.1e}", label);
        assert!(h <= 1e-12 && px <= 1e-13 && py <= 1e-13, "{}", label);
    }
    let (e1, h1, px1, py1) = drift(config("discrete-gradient", 0.02));
    let (e2, h2, px2, py2) = drift(config("discrete-gradient", 0.01));
    eprintln!(
        "discrete-gradient dt 0.02: |ΔE|/E {e1:.1e}, |Δh| {h1:.1e}, |Δp| {px1:.1e} {py1:.1e}"
    );
    eprintln!(
        "discrete-gradient dt 0.01: |ΔE|/E {e2:.1e}, |Δh| {h2:.1e}, |Δp| {px2:.1e} {py2:.1e}"
    );
    assert!(e1 <= 1e-12 && e2 <= 1e-12);
    // The energy error is the solver's: with a residual tolerance `tol` (relative to ‖y0‖) it
    // follows `tol` (measured 9.6 tol at 1e-8, 3.0 tol at 1e-10), not the step.
    for tol in [1e-8, 1e-10] {
        let m = MethodConfig {
            newton_tolerance: Some(tol),
            ..config("discrete-gradient", 0.01)
        };
        let (e, ..) = drift(m);
        eprintln!("discrete-gradient newton_tolerance {tol:e}: |ΔE|/E {e:.1e}");
        assert!(e >= 1e-2 * tol && e <= 1e2 * tol, "{tol:e}: {e:e}");
    }
    for (a, b) in [(h1, h2), (px1, px2), (py1, py2)] {
        assert!(b > 1e-10, "not round-off");
        assert!(
            (a / b).log2() > 1.7 && (a / b).log2() < 2.3,
            "O(dt²): ratio {}",
            a / b
        );
    }
}

/// Observed order of the dense output between the steps on fig. 7 (coupled, t_end = 2, samples
/// every 0.01, steps that do not divide that spacing): max-norm position error on the sample
/// grid against Gauss8 at dt = 0.01 (samples on its step ends), whose own error (against
/// dt = 0.02) is checked to be 1000x below every error used. Theory
/// (`implicit_rk::dense`): `min(2s, s + 2)`, 5 for Gauss6 and 6 for Gauss8, ±0.3.
#[test]
fn dense_output_order_between_steps_on_fig07() {
    let sc = figure("fig07");
    let (t_end, samples) = (2.0, 201);
    let grid = |label: &str, dt: f64| run(&sc, config(label, dt), Variant::Coupled, t_end, samples);
    let reference = grid("gauss8", 0.01);
    let err = |r: &hydroring::harness::RunResult| {
        r.output
            .samples
            .iter()
            .zip(&reference.output.samples)
            .fold(0.0_f64, |m, (a, b)| m.max(err_inf(&a.obs.q, &b.obs.q)))
    };
    let ref_err = err(&grid("gauss8", 0.02));
    eprintln!("reference: |gauss8(0.02) − gauss8(0.01)| on the grid = {ref_err:.2e}");
    let cases: [(&str, f64, &[f64]); 2] = [
        ("gauss6", 5.0, &[0.105, 0.075, 0.053, 0.0375]),
        ("gauss8", 6.0, &[0.33, 0.23, 0.165, 0.115]),
    ];
    let mut failures = vec![];
    for (label, order, dts) in cases {
        let errs: Vec<f64> = dts.iter().map(|&dt| err(&grid(label, dt))).collect();
        let p = slope(dts, &errs);
        let shown: Vec<String> = errs.iter().map(|e| format!("{e:.2e}")).collect();
        eprintln!("{label}: dt {dts:?} errors {shown:?} slope {p:.2} (theory {order})");
        if !errs.iter().all(|&e| e > 1e3 * ref_err) || (p - order).abs() > 0.3 {
            failures.push(label);
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}
