//! Cost of the model: one right-hand side (n = 3, 5, 8 on the fixed-size fast path, 32 on the
//! general one), one mass-matrix assembly, a whole fig. 5 run with RK45 (rtol = 1e-8, t = 100),
//! and whole fig. 5 runs of rk45, dop853 and verner98 at rtol 1e-6, 1e-8, 1e-10 (time and final
//! error). Targets (issue 8): RHS for n = 3 under 170 ns; the fig. 5 rk45 run under 9 ms.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use hydroring::added_mass::{AddedMass, FarField};
use hydroring::harness::{execute, RunSpec, Scenario};
use hydroring::integrators::{Kind, MethodConfig};
use hydroring::model::{Ring, RingKind, System, Variant};
use std::hint::black_box;
use std::sync::Arc;

/// Free ring of n unit cylinders with neighbours 2.5 radii apart, slightly deformed and moving.
fn ring(n: usize) -> (System, Vec<f64>) {
    let eps = 2.0 * (std::f64::consts::PI / n as f64).sin() / 2.5;
    let alpha = (0..n)
        .map(|i| 2.0 * std::f64::consts::PI * i as f64 / n as f64)
        .collect();
    let ring = Ring::new(eps, vec![1.0; n], alpha, vec![1.0; n], RingKind::Free).unwrap();
    let sys = System::new(ring, Arc::new(FarField) as Arc<dyn AddedMass>);
    let d = sys.dof();
    let q: Vec<f64> = (0..d).map(|k| 0.01 * (k as f64).sin()).collect();
    let qdot: Vec<f64> = (0..d).map(|k| 0.1 * (k as f64).cos()).collect();
    let p = sys.momentum(&q, &qdot).unwrap();
    (sys, [q, p].concat())
}

fn rhs(c: &mut Criterion) {
    // n ≤ 8 runs on the fixed-size fast path (issue 8 target: n = 3 under 170 ns), n = 32 on the
    // general one.
    let mut g = c.benchmark_group("rhs");
    for n in [3, 5, 8, 32] {
        let (sys, y) = ring(n);
        let mut dy = vec![0.0; y.len()];
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| sys.rhs(black_box(&y), &mut dy).unwrap())
        });
    }
    g.finish();
}

fn mass(c: &mut Criterion) {
    let mut g = c.benchmark_group("mass_matrix");
    for n in [3, 8, 32] {
        let (sys, y) = ring(n);
        let q = &y[..sys.dof()];
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| sys.mass_matrix(black_box(q)).unwrap())
        });
    }
    g.finish();
}

fn fig05(c: &mut Criterion) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/validation/figures/fig05.toml");
    let sc = Scenario::load(path).unwrap();
    let method = MethodConfig {
        name: "rk45".into(),
        integrator: Kind::Rk45,
        rtol: Some(1e-8),
        atol: Some(1e-10),
        ..MethodConfig::default()
    };
    let spec = RunSpec::new(sc, method, Variant::Coupled);
    let r = execute(&spec).unwrap();
    eprintln!(
        "fig05 rk45 rtol 1e-8: {} steps, {} RHS evaluations",
        r.summary.stats.steps, r.summary.stats.rhs_evals
    );
    let mut g = c.benchmark_group("run");
    g.sample_size(20);
    g.bench_function("fig05_rk45_rtol1e-8", |b| {
        b.iter(|| execute(black_box(&spec)).unwrap())
    });
    g.finish();
}

/// Whole fig. 5 runs (coupled, t = 100, atol = 1e-12) of the adaptive explicit methods at three
/// tolerances: time per run, and (printed once) the RHS evaluations and the final position
/// error against rk45 at rtol = 1e-13.
fn fig05_methods(c: &mut Criterion) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/validation/figures/fig05.toml");
    let sc = Scenario::load(path).unwrap();
    let method = |kind: &str, rtol: f64| MethodConfig {
        name: kind.into(),
        integrator: hydroring::integrators::Kind::parse(kind).unwrap(),
        rtol: Some(rtol),
        atol: Some(if rtol < 1e-12 { 1e-15 } else { 1e-12 }),
        ..MethodConfig::default()
    };
    let spec = |m| RunSpec::new(sc.clone(), m, Variant::Coupled);
    let reference = execute(&spec(method("rk45", 1e-13))).unwrap();
    let qref = &reference.summary.final_state.q;
    let mut g = c.benchmark_group("fig05_methods");
    g.sample_size(10);
    for kind in ["rk45", "dop853", "verner98"] {
        for rtol in [1e-6, 1e-8, 1e-10] {
            let s = spec(method(kind, rtol));
            let r = execute(&s).unwrap();
            let err = r.summary.final_state.q.iter().zip(qref);
            let err = err.fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            eprintln!(
                "fig05 {kind} rtol {rtol:e}: {} RHS evaluations, final position error {err:.2e}",
                r.summary.stats.rhs_evals
            );
            let id = BenchmarkId::new(kind, format!("{rtol:e}"));
            g.bench_with_input(id, &s, |b, s| b.iter(|| execute(black_box(s)).unwrap()));
        }
    }
    g.finish();
}

criterion_group!(benches, rhs, mass, fig05, fig05_methods);
criterion_main!(benches);
