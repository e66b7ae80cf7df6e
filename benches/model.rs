//! Cost of the model: one right-hand side, one mass-matrix assembly (n = 3, 8, 32), and a whole
//! fig. 5 run with RK45 (rtol = 1e-8, t = 100). Targets (issue 2): RHS for n = 3 under 1 µs;
//! the fig. 5 run under 50 ms.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use hydroring::added_mass::{AddedMass, FarField};
use hydroring::harness::{execute, RunSpec, Scenario};
use hydroring::integrators::MethodConfig;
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
        integrator: "rk45".into(),
        rtol: Some(1e-8),
        atol: Some(1e-10),
        ..MethodConfig::default()
    };
    let spec = RunSpec::new(sc, method, Variant::Coupled);
    let r = execute(&spec, None).unwrap();
    eprintln!(
        "fig05 rk45 rtol 1e-8: {} steps, {} RHS evaluations",
        r.summary.stats.steps, r.summary.stats.rhs_evals
    );
    let mut g = c.benchmark_group("run");
    g.sample_size(20);
    g.bench_function("fig05_rk45_rtol1e-8", |b| {
        b.iter(|| execute(black_box(&spec), None).unwrap())
    });
    g.finish();
}

criterion_group!(benches, rhs, mass, fig05);
criterion_main!(benches);
