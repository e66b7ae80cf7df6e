//! The explicit pairs `dop853` and `verner98` (src/integrators/explicit/): their coefficients
//! against the Runge–Kutta order conditions (Butcher's rooted trees), and their behaviour on
//! fig. 7 (coupled, far-field): observed orders, dense-output order, conserved momenta.

use hydroring::harness::{execute, RunResult, RunSpec, Scenario};
use hydroring::integrators::explicit::{dop853::DOP853, verner98::VERNER98, Dense, Rows, Tableau};
use hydroring::integrators::order_conditions::{trees, Tree};
use hydroring::integrators::MethodConfig;
use hydroring::model::Variant;
use std::path::PathBuf;

/// The rows of a built-in pair's `a` (static data).
fn rows(tab: &Tableau) -> &'static [&'static [f64]] {
    match tab.a {
        Rows::Static(a) => a,
        Rows::Owned(_) => panic!("{}: built-in pairs are static data", tab.name),
    }
}

/// Largest `|Σ w_i g(t)_i − target(t)|` over the trees of order ≤ p.
fn defect(
    tab: &Tableau,
    w: &[f64],
    trees: &[Tree],
    p: usize,
    target: impl Fn(&Tree) -> f64,
) -> f64 {
    trees
        .iter()
        .filter(|t| t.order() <= p)
        .map(|t| {
            let g = t.stage_weights(rows(tab));
            let phi: f64 = w.iter().zip(&g).map(|(x, y)| x * y).sum();
            (phi - target(t)).abs()
        })
        .fold(0.0, f64::max)
}

fn order_conditions(tab: &Tableau, p: usize, embedded: &[(&str, Vec<f64>, usize)]) {
    let ts = trees(p + 1);
    assert_eq!(
        ts.len(),
        [1, 2, 4, 8, 17, 37, 85, 200, 486, 1205][p],
        "tree count"
    );
    for (i, row) in rows(tab).iter().enumerate() {
        let s: f64 = row.iter().sum();
        assert!(
            (s - tab.c[i]).abs() <= 1e-14,
            "{}: c_{} ≠ Σ_j a_ij",
            tab.name,
            i + 1
        );
    }
    let exact = |t: &Tree| 1.0 / t.density();
    let ok = defect(tab, &tab.b, &ts, p, exact);
    let next = defect(tab, &tab.b, &ts, p + 1, exact);
    eprintln!(
        "{}: order {p} defect {ok:.1e}; with order {} trees {next:.1e}",
        tab.name,
        p + 1
    );
    assert!(
        ok <= 1e-13,
        "{}: order-{p} conditions violated by {ok:e}",
        tab.name
    );
    assert!(next >= 1e-6, "{}: unexpectedly of order > {p}", tab.name);
    for (what, w, q) in embedded {
        let ok = defect(tab, w, &ts, *q, exact);
        eprintln!("{}: {what} of order {q}, defect {ok:.1e}", tab.name);
        assert!(
            ok <= 1e-12,
            "{}: {what} violates the order-{q} conditions by {ok:e}",
            tab.name
        );
    }
}

fn minus(b: &[f64], e: &[f64]) -> Vec<f64> {
    b.iter()
        .zip(e.iter().chain(std::iter::repeat(&0.0)))
        .map(|(x, y)| x - y)
        .collect()
}

#[test]
fn dop853_satisfies_the_order_conditions() {
    let hydroring::integrators::explicit::ErrorEstimate::Dop853 { e3, e5 } = DOP853.error else {
        panic!("DOP853 has its own estimator")
    };
    let emb = [
        ("b − e5", minus(&DOP853.b, e5), 5),
        ("b − e3", minus(&DOP853.b, e3), 3),
    ];
    order_conditions(&DOP853, 8, &emb);
}

#[test]
fn verner98_and_its_interpolant_satisfy_the_order_conditions() {
    let hydroring::integrators::explicit::ErrorEstimate::Embedded(e) = VERNER98.error else {
        panic!("Verner's pair is embedded")
    };
    order_conditions(&VERNER98, 9, &[("b̂ = b − ẽ", minus(&VERNER98.b, &e), 8)]);
    // Interpolant: Σ b_i(θ) g(t)_i = θ^|t| / γ(t) for |t| ≤ 9.
    let Dense::Polynomial(r) = VERNER98.dense else {
        panic!("polynomial interpolant")
    };
    let ts = trees(9);
    for th in [0.3, 0.5, 0.85] {
        let w: Vec<f64> = r
            .iter()
            .map(|ri| ri.iter().rev().fold(0.0, |acc, c| (acc + c) * th))
            .collect();
        let d = defect(&VERNER98, &w, &ts, 9, |t| {
            th.powi(t.order() as i32) / t.density()
        });
        eprintln!("verner98 interpolant θ = {th}: order-9 defect {d:.1e}");
        assert!(d <= 1e-12, "interpolant at θ = {th}: defect {d:e}");
    }
}

fn fig07() -> Scenario {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("validation/figures/fig07.toml");
    Scenario::load(&p).unwrap()
}

fn method(kind: &str, rtol: f64, atol: f64, dt: Option<f64>) -> MethodConfig {
    MethodConfig {
        name: kind.into(),
        integrator: hydroring::integrators::Kind::parse(kind).unwrap(),
        rtol: Some(rtol),
        atol: Some(atol),
        dt,
        ..MethodConfig::default()
    }
}

fn run(m: MethodConfig, t_end: f64, samples: usize) -> RunResult {
    let mut spec = RunSpec::new(fig07(), m, Variant::Coupled);
    spec.t_end = t_end;
    spec.samples = samples;
    execute(&spec).unwrap()
}

/// `[1.23e-4, …]` for messages.
struct Sci<'a>(&'a [f64]);

impl std::fmt::LowerExp for Sci<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v: Vec<String> = self.0.iter().map(|x| format!("{x:.2e}")).collect();
        write!(f, "[{}]", v.join(", "))
    }
}

fn err_inf(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

fn slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (lx, ly): (Vec<f64>, Vec<f64>) = x.iter().zip(y).map(|(a, b)| (a.ln(), b.ln())).unzip();
    let (mx, my) = (lx.iter().sum::<f64>() / n, ly.iter().sum::<f64>() / n);
    let sxy: f64 = lx.iter().zip(&ly).map(|(a, b)| (a - mx) * (b - my)).sum();
    sxy / lx.iter().map(|a| (a - mx).powi(2)).sum::<f64>()
}

/// Max-norm error of the final state and of the interpolated output samples (times between
/// steps: t = 0.1 k, dt ∤ 0.1) of fixed-step runs against a reference run.
fn errors(kind: &str, dts: &[f64], reference: &RunResult) -> (Vec<f64>, Vec<f64>) {
    let yref = &reference.output.final_state;
    dts.iter()
        .map(|&dt| {
            let r = run(method(kind, 1.0, 1.0, Some(dt)), 100.0, 1001);
            let dense = r
                .output
                .samples
                .iter()
                .zip(&reference.output.samples)
                .map(|(a, b)| err_inf(&a.obs.q, &b.obs.q).max(err_inf(&a.obs.p, &b.obs.p)))
                .fold(0.0, f64::max);
            (err_inf(&r.output.final_state, yref), dense)
        })
        .unzip()
}

/// Global order with fixed steps on fig. 7 at t = 100 against RK45 (diffsol, independent code)
/// at rtol = 1e-13, whose own error is ≈ 2e-11 (against verner98 at rtol = 1e-15).
/// DOP853: expected 8 ± 0.5 at the steps (measured 7.97 over dt = 0.2 … 0.07, errors 3e-6 …
/// 7e-10) and at the interpolated samples (an order-7 dense output keeps the global order 8).
/// verner98: its global error is pre-asymptotic over every step range resolvable in double
/// precision on fig. 7 (slopes 8.2–8.6 for dt = 0.14 … 0.1, 10–14 above; below dt = 0.1 the
/// error meets the ≈ 3e-11 disagreement of tight references), so its order 9 and its
/// interpolant's are asserted exactly by the order conditions above, and here only the observed
/// slope is bounded, 8 … 10. Not a reference-accuracy limit: on shorter horizons, against
/// Gauss8 at dt = 0.0025 (which agrees with verner98 at dt = 0.005 to 2e-14 at t = 2, 8e-14 at
/// t = 5, 2e-13 at t = 10), the slopes between dt = 0.25 and 0.08 are 10–12 (t = 2), 9.7–12
/// (t = 5), 9.8–10.7 (t = 10), falling towards 9 only where the errors reach ≈ 1e-13: the
/// pair's principal error coefficients are small by design (Verner's optimisation), so the
/// next terms dominate at every step whose error double precision resolves.
#[test]
fn observed_orders_on_fig07() {
    let reference = run(method("rk45", 1e-13, 1e-15, None), 100.0, 1001);
    let dts = [0.2, 0.14, 0.1, 0.07];
    let (step, dense) = errors("dop853", &dts, &reference);
    let (ps, pd) = (slope(&dts, &step), slope(&dts, &dense));
    eprintln!(
        "dop853 dt {dts:?}: final {:e} slope {ps:.2}; samples {:e} slope {pd:.2}",
        Sci(&step),
        Sci(&dense)
    );
    assert!(
        step.iter().chain(&dense).all(|&e| e > 1e-10),
        "errors above the reference's"
    );
    assert!((ps - 8.0).abs() <= 0.5, "dop853 global order {ps}");
    assert!(
        (pd - 8.0).abs() <= 0.5,
        "dop853 dense-output global order {pd}"
    );
    let dts = [0.14, 0.12, 0.1];
    let (step, _) = errors("verner98", &dts, &reference);
    let p = slope(&dts, &step);
    eprintln!("verner98 dt {dts:?}: final {:e} slope {p:.2}", Sci(&step));
    assert!(
        step.iter().all(|&e| e > 1e-10),
        "errors above the reference's"
    );
    assert!((8.0..=10.0).contains(&p), "verner98 observed order {p}");
}
/// p_x, p_y and h are linear invariants of Hamilton's equations here (ṗ_x = ṗ_y = 0 exactly), so
/// any Runge–Kutta method keeps them to round-off; the energy drifts within the tolerance.
#[test]
fn momenta_conserved_and_energy_within_tolerance() {
    for kind in ["dop853", "verner98"] {
        let r = run(method(kind, 1e-10, 1e-12, None), 100.0, 101);
        let d = &r.output.drift;
        eprintln!("{kind}: drift {d:?}, {} steps", r.summary.stats.steps);
        assert!(
            d.px.unwrap() <= 1e-14 && d.py.unwrap() <= 1e-14,
            "{kind}: {d:?}"
        );
        assert!(d.h <= 1e-12, "{kind}: h drift {}", d.h);
        assert!(
            d.energy_rel <= 1e-7,
            "{kind}: energy drift {}",
            d.energy_rel
        );
    }
}
