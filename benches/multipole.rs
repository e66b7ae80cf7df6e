//! Cost of the multipole added-mass model (`src/added_mass/multipole.rs`) on rings of equal unit
//! cylinders with neighbours at d = 2.5: `matrix_and_derivatives` (assemble, one LU, 2n solves,
//! derivative contraction), `matrix` alone and `kinetic_gradient` alone, each on a fresh
//! configuration (the per-instance cache is defeated by perturbing the centres between calls), and
//! `kinetic_gradient` right after `matrix` at the same centres (the cached path the right-hand
//! side takes). `multipole/whole_run`: whole fig. 7 runs to t = 100 (RK45 at rtol 1e-10, Gauss4
//! at dt 0.01) with the default model, which reuses factorisations between nearby
//! configurations (the amortised cost along a trajectory).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use hydroring::added_mass::{AddedMass, Multipole, Order};
use nalgebra::DMatrix;
use std::hint::black_box;

/// `n` unit cylinders equally spaced on the ring whose neighbours are at distance `d`.
fn ring(n: usize, d: f64) -> Vec<[f64; 2]> {
    let r = d / (2.0 * (std::f64::consts::PI / n as f64).sin());
    (0..n)
        .map(|i| {
            let t = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
            [r * t.cos(), r * t.sin()]
        })
        .collect()
}

/// Cases of the brief: (n, order).
const CASES: &[(usize, usize)] = &[(3, 8), (3, 16), (3, 32), (8, 12), (32, 12)];

fn bench(c: &mut Criterion) {
    for (what, group_name) in [
        (0, "multipole/matrix_and_derivatives"),
        (1, "multipole/matrix"),
        (2, "multipole/kinetic_gradient"),
        (3, "multipole/kinetic_gradient_after_matrix"),
    ] {
        let mut group = c.benchmark_group(group_name);
        for &(n, order) in CASES {
            if n == 32 {
                group.sample_size(10);
            }
            let model = Multipole::new(Order::Fixed(order));
            let base = ring(n, 2.5);
            let radii = vec![1.0; n];
            let v: Vec<f64> = (0..2 * n).map(|i| (0.3 * i as f64).sin()).collect();
            let mut m = DMatrix::zeros(0, 0);
            let mut dm = Vec::new();
            let mut g = vec![0.0; 2 * n];
            let mut step = 0u64;
            let id = BenchmarkId::new(format!("n{n}"), format!("N{order}"));
            group.bench_function(id, |b| {
                b.iter(|| {
                    // A new configuration every call: no cache hits.
                    step += 1;
                    let mut centres = base.clone();
                    centres[0][0] += 1e-9 * (step % 1000) as f64;
                    match what {
                        0 => model
                            .matrix_and_derivatives(&centres, &radii, &mut m, &mut dm)
                            .unwrap(),
                        1 => model.matrix(&centres, &radii, &mut m).unwrap(),
                        2 => model
                            .kinetic_gradient(&centres, &radii, &v, &mut g)
                            .unwrap(),
                        _ => {
                            model.matrix(&centres, &radii, &mut m).unwrap();
                            model
                                .kinetic_gradient(&centres, &radii, &v, &mut g)
                                .unwrap();
                        }
                    }
                    black_box((&m, &dm, &g));
                })
            });
        }
        group.finish();
    }
}

/// Whole fig. 7 runs (coupled, multipole, auto order) with the repository's method files.
fn whole_run(c: &mut Criterion) {
    use hydroring::harness::{load_method, Scenario};
    use hydroring::integrators::RunConfig;
    use hydroring::model::Variant;
    use std::sync::Arc;
    let root = env!("CARGO_MANIFEST_DIR");
    let sc = Scenario::load(format!("{root}/validation/figures/fig07.toml")).unwrap();
    let mut group = c.benchmark_group("multipole/whole_run");
    group.sample_size(10);
    for method in ["rk45", "gauss4"] {
        let m = load_method(std::path::Path::new(&format!(
            "{root}/methods/{method}.toml"
        )))
        .unwrap();
        let integrator = m.integrator().unwrap();
        group.bench_function(BenchmarkId::new("fig07", method), |b| {
            b.iter(|| {
                let model: Arc<dyn AddedMass> = Arc::new(Multipole::default());
                let sys = Variant::Coupled.system(&sc.ring, &model);
                let init = sc.initial_for(Variant::Coupled, &model).unwrap();
                let y0 = init.state(&sys, &sys, Default::default()).unwrap();
                let cfg = RunConfig::new(sc.t_end, sc.samples);
                black_box(integrator.integrate(&sys, &y0, &cfg).unwrap().final_state)
            })
        });
    }
    group.finish();
}

/// The report's most expensive run class (issue 25): the fixed ring to t = 2500 under the
/// multipole series with the implicit and variational methods, 7–80 s per method over its 27
/// runs. Benchmarked on the first 1 % of fig. 4a (t = 25, same step, same samples per unit
/// time), so a regression in the Newton iterations, the factorisations or the series shows.
fn fixed_ring_implicit(c: &mut Criterion) {
    use hydroring::harness::{load_method, Scenario};
    use hydroring::integrators::RunConfig;
    use hydroring::model::Variant;
    use std::sync::Arc;
    let root = env!("CARGO_MANIFEST_DIR");
    let sc = Scenario::load(format!("{root}/validation/figures/fig04a.toml")).unwrap();
    let t_end = 25.0;
    let samples = ((sc.samples - 1) as f64 * t_end / sc.t_end).round() as usize + 1;
    let mut group = c.benchmark_group("multipole/fixed_ring_t25");
    group.sample_size(10);
    let methods = [
        "variational",
        "variational-midpoint",
        "gauss4",
        "discrete-gradient",
        "radau3",
        "implicit-midpoint",
    ];
    for method in methods {
        let m = load_method(std::path::Path::new(&format!(
            "{root}/methods/{method}.toml"
        )))
        .unwrap();
        let integrator = m.integrator().unwrap();
        group.bench_function(BenchmarkId::new("fig04a", method), |b| {
            b.iter(|| {
                let model: Arc<dyn AddedMass> = Arc::new(Multipole::default());
                let sys = Variant::Coupled.system(&sc.ring, &model);
                let init = sc.initial_for(Variant::Coupled, &model).unwrap();
                let y0 = init.state(&sys, &sys, Default::default()).unwrap();
                let cfg = RunConfig::new(t_end, samples);
                black_box(integrator.integrate(&sys, &y0, &cfg).unwrap().final_state)
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench, whole_run, fixed_ring_implicit);
criterion_main!(benches);
