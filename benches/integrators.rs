//! Cost of the geometric integrators (issue 3): one step of each method for fig. 7 (n = 3, free
//! ring, far-field) and for a free ring of n = 8 with small velocities, and a whole fig. 7 run
//! (t = 100, dt = 0.01) per method through the shared driver. Targets: the fig. 7 run under
//! 100 ms for implicit midpoint and the variational methods, under 200 ms for Gauss4.
//!
//! `driver-overhead` measures what the driver adds per accepted step independently of the method
//! (`System::check_configuration` + `System::observe`), to split the run time.

use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion};
use hydroring::added_mass::{self, Order};
use hydroring::harness::Scenario;
use hydroring::integrators::fixed_step::{FixedStepMethod, FixedStepper, OneStep};
use hydroring::integrators::implicit_rk::{gauss, ImplicitRk};
use hydroring::integrators::newton::NewtonOptions;
use hydroring::integrators::variational::{Rule, Variational};
use hydroring::integrators::{Kind, MethodConfig, RunConfig, Stepper};
use hydroring::model::{LockedMomentum, Ring, RingKind, System, Variant};
use std::hint::black_box;

const KINDS: [Kind; 4] = [
    Kind::ImplicitMidpoint,
    Kind::Variational,
    Kind::VariationalMidpoint,
    Kind::Gauss4,
];
const DT: f64 = 0.01;

fn fig07() -> (Scenario, System, Vec<f64>) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/validation/figures/fig07.toml");
    let sc = Scenario::load(path).unwrap();
    let model = added_mass::by_name("far-field", Order::Auto).unwrap();
    let sys = Variant::Coupled.system(&sc.ring, &model);
    let init = sc.initial_for(Variant::Coupled, &model).unwrap();
    let y0 = init.state(&sys, &sys, LockedMomentum::Total).unwrap();
    (sc, sys, y0)
}

/// Free ring of 8 unit cylinders (neighbours 3.06 radii apart, ε = 0.25), uneven springs,
/// small velocities.
fn ring8() -> (System, Vec<f64>) {
    let n = 8;
    let alpha = (0..n)
        .map(|i| 2.0 * std::f64::consts::PI * i as f64 / n as f64)
        .collect();
    let springs = (0..n).map(|i| 1.0 + (i % 3) as f64).collect();
    let ring = Ring::new(0.25, vec![1.0; n], alpha, springs, RingKind::Free).unwrap();
    let model = added_mass::by_name("far-field", Order::Auto).unwrap();
    let sys = Variant::Coupled.system(&ring, &model);
    let d = sys.dof();
    let q = vec![0.0; d];
    let qdot: Vec<f64> = (0..d).map(|k| 0.05 * (1.0 + k as f64).sin()).collect();
    let p = sys.momentum(&q, &qdot).unwrap();
    (sys, [q, p].concat())
}

/// Time `step()` from a stepper warmed up for 100 steps (so the predictor and the reused
/// iteration matrix are in their steady state); every iteration steps from the same state.
fn bench_step<S: OneStep + Clone>(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    kind: Kind,
    sys: &System,
    mut s: FixedStepper<S>,
) {
    for _ in 0..100 {
        s.step(sys).unwrap();
    }
    g.bench_function(BenchmarkId::from_parameter(kind), |b| {
        b.iter_batched(
            || s.clone(),
            |mut st| {
                st.step(sys).unwrap();
                st
            },
            BatchSize::SmallInput,
        )
    });
}

fn steps_for(c: &mut Criterion, label: &str, sys: &System, y0: &[f64]) {
    let mut g = c.benchmark_group(format!("step/{label}"));
    let opts = NewtonOptions::default();
    let t_end = 1e6;
    let gauss_rk = |s| ImplicitRk {
        tableau: std::sync::Arc::new(gauss::tableau(s).expect("Gauss tableau")),
        dt: DT,
        newton: opts,
    };
    let mid = gauss_rk(1);
    bench_step(&mut g, KINDS[0], sys, mid.stepper(sys, y0, t_end).unwrap());
    for (rule, kind) in [(Rule::Trapezoidal, KINDS[1]), (Rule::Midpoint, KINDS[2])] {
        let v = Variational {
            rule,
            dt: DT,
            newton: opts,
        };
        bench_step(&mut g, kind, sys, v.stepper(sys, y0, t_end).unwrap());
    }
    let gl = gauss_rk(2);
    bench_step(&mut g, KINDS[3], sys, gl.stepper(sys, y0, t_end).unwrap());
    g.finish();
}

fn steps(c: &mut Criterion) {
    let (_, sys, y0) = fig07();
    steps_for(c, "fig07", &sys, &y0);
    let (sys8, y8) = ring8();
    steps_for(c, "ring8", &sys8, &y8);
}

fn runs(c: &mut Criterion) {
    let (sc, sys, y0) = fig07();
    let mut g = c.benchmark_group("run/fig07");
    g.sample_size(10);
    for kind in KINDS {
        let m = MethodConfig {
            name: kind.name().into(),
            integrator: kind,
            dt: Some(DT),
            ..MethodConfig::default()
        };
        let integ = m.integrator().unwrap();
        let cfg = RunConfig::new(100.0, sc.samples);
        g.bench_function(BenchmarkId::from_parameter(kind), |b| {
            b.iter(|| integ.integrate(&sys, black_box(&y0), &cfg).unwrap())
        });
    }
    g.finish();
}

fn driver_overhead(c: &mut Criterion) {
    let (_, sys, y0) = fig07();
    let d = sys.dof();
    let (q, p) = y0.split_at(d);
    let mut g = c.benchmark_group("driver-overhead/fig07");
    g.bench_function("check_configuration", |b| {
        b.iter(|| sys.check_configuration(black_box(q)).unwrap())
    });
    g.bench_function("observe", |b| {
        b.iter(|| sys.observe(black_box(q), black_box(p)).unwrap())
    });
    let mut dy = vec![0.0; y0.len()];
    g.bench_function("rhs", |b| {
        b.iter(|| sys.rhs(black_box(&y0), &mut dy).unwrap())
    });
    g.bench_function("mass_matrix", |b| {
        b.iter(|| sys.mass_matrix(black_box(q)).unwrap())
    });
    let mut f = vec![0.0; d];
    g.bench_function("lagrangian_force", |b| {
        b.iter(|| {
            sys.lagrangian_force(black_box(q), black_box(p), &mut f)
                .unwrap()
        })
    });
    g.bench_function("momentum", |b| {
        b.iter(|| sys.momentum(black_box(q), black_box(p)).unwrap())
    });
    g.finish();
}

criterion_group!(benches, steps, runs, driver_overhead);
criterion_main!(benches);
