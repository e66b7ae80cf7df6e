//! The geometric integrators (issue 3) measured against theory: conservation of the momenta
//! (exact for symplectic Runge–Kutta methods and, by the discrete Noether theorem, for the
//! variational ones), bounded energy error without drift, convergence order against a tighter
//! reference, symplecticity of the one-step map by finite differences, the closed-form
//! normal-mode solution of the linear decoupled fixed ring, and runs of every variant and
//! added-mass model.

use hydroring::added_mass::Model;
use hydroring::error::Error;
use hydroring::harness::method::load_method;
use hydroring::harness::{execute, RunResult, RunSpec, Scenario};
use hydroring::integrators::implicit_rk::{gauss, ImplicitRk};
use hydroring::integrators::newton::NewtonOptions;
use hydroring::integrators::variational::{Rule, Variational};
use hydroring::integrators::{Integrator, Kind, MethodConfig, RunConfig};
use hydroring::model::{System, Variant};
use std::path::PathBuf;

mod common;
use common::{slope, symplectic_defect, system};

const KINDS: [Kind; 4] = [
    Kind::ImplicitMidpoint,
    Kind::Variational,
    Kind::VariationalMidpoint,
    Kind::Gauss4,
];

fn figure(name: &str) -> Scenario {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("validation/figures")
        .join(format!("{name}.toml"));
    Scenario::load(&p).unwrap_or_else(|e| panic!("{e}"))
}

fn fixed(kind: Kind, dt: f64) -> MethodConfig {
    MethodConfig {
        name: kind.name().into(),
        integrator: kind,
        dt: Some(dt),
        ..MethodConfig::default()
    }
}

fn rk45(rtol: f64, atol: f64) -> MethodConfig {
    MethodConfig {
        name: "rk45".into(),
        integrator: Kind::Rk45,
        rtol: Some(rtol),
        atol: Some(atol),
        ..MethodConfig::default()
    }
}

fn run_with(
    sc: &Scenario,
    m: MethodConfig,
    variant: Variant,
    model: &str,
    t_end: f64,
    samples: usize,
) -> RunResult {
    let mut spec = RunSpec::new(sc.clone(), m.clone(), variant);
    spec.added_mass = Model::parse(model)
        .expect("registered model")
        .build(hydroring::added_mass::Order::Auto);
    spec.t_end = t_end;
    spec.samples = samples;
    execute(&spec)
        .unwrap_or_else(|e| panic!("{} {:?} {model} {}: {e}", sc.name, variant, m.integrator))
}

fn run(sc: &Scenario, m: MethodConfig, variant: Variant, t_end: f64, samples: usize) -> RunResult {
    run_with(sc, m, variant, "far-field", t_end, samples)
}

fn err_inf(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

fn max_abs(a: &[f64]) -> f64 {
    a.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// p_x, p_y to round-off by every method; h to 1e-12 relative over 10⁴ steps (fig. 7, dt = 0.01,
/// t = 100), coupled and locked. Theory: p_x, p_y are linear and h quadratic in (q, p), so
/// symplectic Runge–Kutta methods conserve them exactly; the discrete Lagrangians are invariant
/// under translations and rotations (discrete Noether). (No explicit control here: because
/// `ṗ_x = ṗ_y = 0` holds exactly, any Runge–Kutta method keeps p_x, p_y fixed, and then h is a
/// *linear* invariant, which every Runge–Kutta method — RK45 included, measured 1.8e-15 at
/// rtol = 1e-6 — conserves too.)
#[test]
fn momenta_conserved_to_round_off() {
    let sc = figure("fig07");
    for variant in [Variant::Coupled, Variant::Locked] {
        for kind in KINDS {
            let r = run(&sc, fixed(kind, 0.01), variant, 100.0, 11);
            let s = &r.summary;
            assert_eq!(s.stats.steps, 10_000);
            let init = &s.invariants.initial;
            let drift = &s.invariants.max_abs_drift;
            // Round-off of the observed momenta (p = M M⁻¹ p in `observe`): 32 ε |p|.
            let p_scale = max_abs(&r.output.initial.p).max(1.0);
            let bound = 32.0 * f64::EPSILON * p_scale;
            let (dpx, dpy) = (drift.px.unwrap(), drift.py.unwrap());
            let dh = drift.h / init.h.abs();
            eprintln!(
                "{:?} {kind}: max |Δpx| = {dpx:.2e}, |Δpy| = {dpy:.2e} (bound {bound:.1e}), \
                 max |Δh|/|h0| = {dh:.2e} (h0 = {:.4})",
                variant, init.h
            );
            assert!(
                dpx <= bound && dpy <= bound,
                "{kind}: p drift {dpx:e} {dpy:e}"
            );
            assert!(dh <= 1e-12, "{kind} {variant:?}: relative h drift {dh:e}");
        }
    }
}

/// Maximum relative energy error over the first and second half of the samples (the sample
/// grids of fig. 4a and fig. 7 fall on step times at dt = 0.01, so these are step states).
fn energy_halves(r: &RunResult) -> (f64, f64) {
    let e0 = r.output.initial.total.energy;
    let t_half = 0.5 * r.spec.t_end;
    let (mut first, mut second) = (0.0_f64, 0.0_f64);
    for s in &r.output.samples {
        let e = ((s.obs.total.energy - e0) / e0).abs();
        if s.t <= t_half {
            first = first.max(e);
        } else {
            second = second.max(e);
        }
    }
    (first, second)
}

/// Bounded energy error without drift: fig. 4a (fixed ring, t = 2500, 2.5·10⁵ steps) and fig. 7
/// (t = 100) at dt = 0.01: second-half maximum ≤ 1.5 × first-half maximum and below 1e-4 / 1e-3;
/// RK45 at rtol = 1e-6 drifts (second half > first half).
#[test]
fn energy_error_bounded_without_drift() {
    for (fig, t_end, cap) in [("fig04a", 2500.0, 1e-4), ("fig07", 100.0, 1e-3)] {
        let sc = figure(fig);
        assert!(sc.t_end == t_end);
        for kind in KINDS {
            let r = run(&sc, fixed(kind, 0.01), Variant::Coupled, t_end, sc.samples);
            let (a, b) = energy_halves(&r);
            eprintln!(
                "{fig} {kind}: max |ΔE|/E0 first half {a:.3e}, second half {b:.3e} (ratio {:.3}), \
                 {:.2} s",
                b / a,
                r.summary.stats.wall_seconds
            );
            assert!(
                b <= 1.5 * a,
                "{fig} {kind}: energy error grows: {a:e} -> {b:e}"
            );
            assert!(a.max(b) < cap, "{fig} {kind}: energy error {:e}", a.max(b));
        }
        let r = run(&sc, rk45(1e-6, 1e-8), Variant::Coupled, t_end, sc.samples);
        let (a, b) = energy_halves(&r);
        eprintln!("{fig} rk45 rtol 1e-6: first half {a:.3e}, second half {b:.3e}");
        assert!(
            b > a,
            "control: RK45 energy error should grow ({a:e} -> {b:e})"
        );
    }
}

/// Convergence order on fig. 7 (coupled, far-field) at t_end = 10, kept short for speed (at
/// t = 100 the same step sizes give error ratios 3.7–4.0 per halving for the second-order
/// methods, 3.7–4.2 per factor √2 for Gauss4; not asserted), against RK45 at rtol = 1e-13,
/// atol = 1e-15 (whose own error, judged against rtol = 1e-12, is ~1e-11, far below the
/// smallest error here, 2e-7). Max-norm error of the final state (q, p).
/// Expected: 2 ± 0.15 (midpoint, variational, variational-midpoint), 4 ± 0.3 (Gauss4).
#[test]
fn convergence_order() {
    let sc = figure("fig07");
    let t_end = 10.0;
    let reference = run(&sc, rk45(1e-13, 1e-15), Variant::Coupled, t_end, 2);
    let check = run(&sc, rk45(1e-12, 1e-14), Variant::Coupled, t_end, 2);
    let yref = &reference.output.final_state;
    let ref_err = err_inf(yref, &check.output.final_state);
    eprintln!("reference: |rk45(1e-12) − rk45(1e-13)| = {ref_err:.2e}");
    for kind in KINDS {
        let (dts, order, tol): (&[f64], f64, f64) = if kind == Kind::Gauss4 {
            (&[0.1, 0.07, 0.05, 0.035, 0.025], 4.0, 0.3)
        } else {
            (&[0.02, 0.01, 0.005, 0.0025], 2.0, 0.15)
        };
        let errs: Vec<f64> = dts
            .iter()
            .map(|&dt| {
                let r = run(&sc, fixed(kind, dt), Variant::Coupled, t_end, 2);
                err_inf(&r.output.final_state, yref)
            })
            .collect();
        let p = slope(dts, &errs);
        let shown: Vec<String> = errs.iter().map(|e| format!("{e:.3e}")).collect();
        eprintln!("{kind}: dt {dts:?} errors {shown:?} slope {p:.3}");
        assert!(
            errs.iter().all(|&e| e > 1e3 * ref_err),
            "{kind}: errors must sit above the reference's own error"
        );
        assert!(
            (p - order).abs() <= tol,
            "{kind}: order {p} (expected {order})"
        );
    }
}

/// Symplecticity: `Jᵀ Ω J = Ω` to 1e-8 for the one-step maps (q0, p0) ↦ (q1, p1) of all four
/// methods, at h = 0.1 (ω_max h ≈ 0.5), on fig. 7 coupled (at t = 0 and at t = 3), fig. 7
/// locked and fig. 2 coupled (fixed ring). Control: explicit Euler, `y + h f(y)`, is not
/// symplectic and must show a defect above 1e-5 (measured 1e-4 to 0.2) with the same machinery.
#[test]
fn one_step_maps_are_symplectic() {
    let h = 0.1;
    let fig07 = figure("fig07");
    let (sys7, y7) = system(&fig07, Variant::Coupled);
    let later = run(&fig07, rk45(1e-12, 1e-14), Variant::Coupled, 3.0, 2)
        .output
        .final_state;
    let (sys7l, y7l) = system(&fig07, Variant::Locked);
    let fig02 = figure("fig02");
    let (sys2, y2) = system(&fig02, Variant::Coupled);
    let cases: [(&str, &System, Vec<f64>); 4] = [
        ("fig07 t=0", &sys7, y7.clone()),
        ("fig07 t=3", &sys7, later),
        ("fig07 locked", &sys7l, y7l),
        ("fig02", &sys2, y2),
    ];
    for (label, sys, y0) in &cases {
        for kind in KINDS {
            let integ = fixed(kind, h).integrator().unwrap();
            let map = |y: &[f64]| -> Vec<f64> {
                let cfg = RunConfig::new(h, 2);
                integ.integrate(*sys, y, &cfg).unwrap().final_state
            };
            let defect = symplectic_defect(&map, y0);
            eprintln!("{label} {kind}: max |JᵀΩJ − Ω| = {defect:.2e}");
            assert!(defect <= 1e-8, "{label} {kind}: defect {defect:e}");
        }
        let euler = |y: &[f64]| -> Vec<f64> {
            let mut f = vec![0.0; y.len()];
            sys.rhs(y, &mut f).unwrap();
            y.iter().zip(&f).map(|(a, b)| a + h * b).collect()
        };
        let defect = symplectic_defect(&euler, y0);
        eprintln!("{label} explicit Euler (control): {defect:.2e}");
        assert!(defect > 1e-5, "control: explicit Euler defect {defect:e}");
    }
}

/// The decoupled fixed ring of fig. 2 (n = 3, k = 1, M = 2I) is linear: with the normal modes of
/// docs/model.md §6 (`Γ1 = ΣΘ/√3`, `Γ2 = (2Θ1 − Θ2 − Θ3)/√6`, `Γ3 = (Θ2 − Θ3)/√2`) and
/// `ω_i² = λ_i = k(1 − cos(2π(i−1)/n))`, `Γ_i = Γ_i(0) cos ω_i t + Γ̇_i(0)/ω_i sin ω_i t`.
/// Each method maps a harmonic oscillator to a rotation by `θ(hω)` per step, so its error has a
/// known leading form (`δω = θ/h − ω`):
///
/// - implicit midpoint (both forms): `tan(θ/2) = hω/2`, `δω = −h²ω³/12`, amplitude exact;
/// - trapezoidal variational = Störmer–Verlet: `cos θ = 1 − (hω)²/2`, `δω = +h²ω³/24`, and the
///   velocity amplitude is `h/sin θ ≈ (1 + (hω)²/8)/ω`;
/// - Gauss4: `R(z)` the (2,2) Padé approximant of `eᶻ`, `δω = −h⁴ω⁵/720`, amplitude exact;
///
/// so `e(t) ≈ δω t Γ̇(t)/ω + a Γ̇(0)/ω sin ωt` (`a = (hω)²/8` for Verlet, else 0). Measured over
/// t = 400 at dt = 0.01 (4·10⁴ steps): agreement with the prediction to 3 % of its size, and the
/// unexcited modes stay at round-off.
#[test]
fn decoupled_fixed_ring_matches_normal_modes() {
    let sc = figure("fig02");
    let k = sc.ring.springs[0];
    assert!(sc.ring.springs.iter().all(|&s| s == k) && sc.ring.n == 3);
    let (s3, s6, s2) = (3f64.sqrt(), 6f64.sqrt(), 2f64.sqrt());
    let modes = |th: &[f64]| -> [f64; 3] {
        [
            (th[0] + th[1] + th[2]) / s3,
            (2.0 * th[0] - th[1] - th[2]) / s6,
            (th[1] - th[2]) / s2,
        ]
    };
    let lam = [0.0, 1.5 * k, 1.5 * k];
    let dt = 0.01;
    for kind in KINDS {
        let r = run(
            &sc,
            fixed(kind, dt),
            Variant::Decoupled,
            sc.t_end,
            sc.samples,
        );
        let o0 = &r.output.samples[0].obs;
        let (g0, gd0) = (modes(&o0.q), modes(&o0.qdot));
        let mut worst_rel: f64 = 0.0;
        let scale = max_abs(&g0).max(max_abs(&gd0));
        for i in 0..3 {
            // Modes set to zero in the scenario come out at ~1e-16 from Γ → Θ → Γ.
            let excited = g0[i].abs().max(gd0[i].abs()) > 1e-12 * scale;
            let (mut dev, mut size, mut err_max) = (0.0_f64, 0.0_f64, 0.0_f64);
            for s in &r.output.samples {
                let t = s.t;
                let g = modes(&s.obs.q)[i];
                let (exact, pred) = if lam[i] == 0.0 {
                    (g0[i] + gd0[i] * t, 0.0)
                } else {
                    let w = lam[i].sqrt();
                    let (sn, cs) = (w * t).sin_cos();
                    let exact = g0[i] * cs + gd0[i] / w * sn;
                    let rate = -g0[i] * w * sn + gd0[i] * cs;
                    let hw = dt * w;
                    let (dw, amp) = match kind {
                        Kind::Variational => (dt * dt * w.powi(3) / 24.0, hw * hw / 8.0),
                        Kind::Gauss4 => (-dt.powi(4) * w.powi(5) / 720.0, 0.0),
                        _ => (-dt * dt * w.powi(3) / 12.0, 0.0),
                    };
                    (exact, dw * t * rate / w + amp * gd0[i] / w * sn)
                };
                let e = g - exact;
                err_max = err_max.max(e.abs());
                dev = dev.max((e - pred).abs());
                size = size.max(pred.abs());
            }
            if excited && lam[i] > 0.0 {
                eprintln!(
                    "{kind} Γ{}: max error {err_max:.3e}, predicted {size:.3e}, \
                     |measured − predicted| {dev:.2e}",
                    i + 1
                );
                worst_rel = worst_rel.max(dev / size);
            } else {
                eprintln!(
                    "{kind} Γ{} (not excited): max |Γ| error {err_max:.2e}",
                    i + 1
                );
                assert!(err_max <= 1e-9, "{kind}: mode {} error {err_max:e}", i + 1);
            }
        }
        assert!(
            worst_rel <= 0.03,
            "{kind}: error differs from theory by {worst_rel:.3}"
        );
    }
}

/// Every method runs every variant with every registered added-mass model, on a free (fig. 7)
/// and a fixed (fig. 2) ring, for 100 steps; the free ring's p_x, p_y stay at round-off.
#[test]
fn every_variant_and_added_mass_model_runs() {
    for fig in ["fig07", "fig02"] {
        let sc = figure(fig);
        for model in Model::ALL.map(Model::name) {
            for variant in Variant::ALL {
                for kind in KINDS {
                    let r = run_with(&sc, fixed(kind, 0.01), variant, model, 1.0, 11);
                    let s = &r.summary;
                    assert_eq!(s.stats.steps, 100, "{fig} {model} {variant:?} {kind}");
                    assert!(r.output.final_state.iter().all(|v| v.is_finite()));
                    if let (Some(px), Some(py)) =
                        (s.invariants.max_abs_drift.px, s.invariants.max_abs_drift.py)
                    {
                        let bound = 32.0 * f64::EPSILON * max_abs(&r.output.initial.p).max(1.0);
                        assert!(
                            px <= bound && py <= bound,
                            "{fig} {model} {variant:?} {kind}"
                        );
                    }
                    eprintln!(
                        "{fig} {model} {:?} {kind}: ok, |ΔE|/E0 = {:.2e}, {} Newton iterations",
                        variant, s.invariants.max_rel_drift.energy, s.stats.newton_iterations
                    );
                }
            }
        }
    }
}

/// The midpoint discrete Lagrangian gives the implicit midpoint rule on (q, p) for any regular
/// Lagrangian (Marsden & West 2001, §2.6.2): the two implementations (unknown v, dof equations;
/// unknown (q, p)-midpoint, 2·dof equations) agree to round-off, while the trapezoidal rule is a
/// different method (differs at O(h²)).
#[test]
fn variational_midpoint_is_implicit_midpoint() {
    let sc = figure("fig07");
    let fin = |kind: Kind| {
        run(&sc, fixed(kind, 0.01), Variant::Coupled, 10.0, 2)
            .output
            .final_state
    };
    let (a, b, c) = (
        fin(Kind::ImplicitMidpoint),
        fin(Kind::VariationalMidpoint),
        fin(Kind::Variational),
    );
    let same = err_inf(&a, &b);
    let other = err_inf(&a, &c);
    eprintln!(
        "|midpoint − variational-midpoint| = {same:.2e}, |midpoint − trapezoid| = {other:.2e}"
    );
    assert!(same <= 1e-11, "{same:e}");
    assert!(other > 1e-6, "{other:e}");
}

/// The last step is shortened to land exactly on t_end (dt = 0.03, t_end = 1: 33 steps of 0.03
/// and one of 0.01), and the dense output between steps (cubic Hermite) is as accurate as theory
/// allows: at an off-node time its error is at most the nodal errors plus the Hermite remainder
/// `h⁴/384 · max|q⁗|` (with `q⁗` from fourth differences of a tight reference), times 1.3.
#[test]
fn last_step_lands_on_t_end_and_dense_output() {
    let sc = figure("fig07");
    let (dt, t_end) = (0.03f64, 1.0);
    // Reference on a grid of spacing 0.005 (includes the sample times 0.01 k).
    let reference = run(&sc, rk45(1e-13, 1e-15), Variant::Coupled, t_end, 201);
    let q_ref = |k: usize| &reference.output.samples[k].obs.q;
    let d = q_ref(0).len();
    let step = 0.005f64;
    let mut m4 = 0.0_f64;
    for k in 0..=196 {
        for i in 0..d {
            let c = [1.0, -4.0, 6.0, -4.0, 1.0];
            let v: f64 = (0..5).map(|j| c[j] * q_ref(k + j)[i]).sum();
            m4 = m4.max((v / step.powi(4)).abs());
        }
    }
    let hermite = dt.powi(4) / 384.0 * m4;
    for kind in KINDS {
        let r = run(&sc, fixed(kind, dt), Variant::Coupled, t_end, 101);
        assert_eq!(r.summary.stats.steps, 34, "{kind}");
        let last = r.output.samples.last().unwrap();
        assert_eq!(last.t, t_end);
        // The 33 full steps again, with samples on the nodes 0.03 j (j ≤ 33).
        let nodes = run(&sc, fixed(kind, dt), Variant::Coupled, 0.99, 34);
        let mut nodal = err_inf(&last.obs.q, &reference.output.samples[200].obs.q);
        for s in &nodes.output.samples {
            let kref = (s.t / step).round() as usize;
            assert!((kref as f64 * step - s.t).abs() < 1e-12);
            nodal = nodal.max(err_inf(&s.obs.q, q_ref(kref)));
        }
        let mut between = 0.0_f64;
        for s in &r.output.samples {
            let kref = (s.t / step).round() as usize;
            between = between.max(err_inf(&s.obs.q, q_ref(kref)));
        }
        let bound = 1.3 * (nodal + hermite);
        eprintln!(
            "{kind}: nodal error {nodal:.2e}, Hermite remainder {hermite:.2e}, \
             error on the sample grid {between:.2e} (bound {bound:.2e})"
        );
        assert!(
            between <= bound,
            "{kind}: dense output error {between:e} > {bound:e}"
        );
    }
}

/// `dt` is required by the fixed-step kinds (an input error naming `dt`), must be > 0, and the
/// four method files load.
#[test]
fn dt_is_required_and_method_files_load() {
    for kind in KINDS {
        let mut m = fixed(kind, 0.01);
        m.dt = None;
        match m.integrator() {
            Err(Error::Input { key, .. }) => assert_eq!(key, "dt", "{kind}"),
            Err(e) => panic!("{kind}: wrong error {e}"),
            Ok(_) => panic!("{kind}: accepted a missing dt"),
        }
        m.dt = Some(-0.01);
        assert!(matches!(m.integrator(), Err(Error::Input { key, .. }) if key == "dt"));
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("methods")
            .join(format!("{kind}.toml"));
        let f = load_method(&path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!((f.integrator, f.dt), (kind, Some(0.01)));
    }
}

/// The `s`-stage Gauss method named `name`, dt = 0.01.
fn gauss_rk(s: usize, name: &'static str, newton: NewtonOptions) -> ImplicitRk {
    let tableau = gauss::tableau(s).expect("Gauss tableau");
    ImplicitRk {
        tableau: std::sync::Arc::new(hydroring::integrators::implicit_rk::tableau::Tableau {
            name: name.into(),
            ..tableau
        }),
        dt: 0.01,
        newton,
    }
}

/// A nonlinear solve that cannot reach its tolerance within the iteration cap fails with
/// `Error::Newton` carrying the time, the iterations, the residual and the tolerance.
#[test]
fn failed_newton_solve_reports_numbers() {
    let sc = figure("fig07");
    let (sys, y0) = system(&sc, Variant::Coupled);
    let newton = NewtonOptions {
        tolerance: Some(1e-300),
        max_iterations: 2,
        stall_factor: 1.0,
        ..NewtonOptions::default()
    };
    let methods: [(&str, Box<dyn Integrator>); 4] = [
        (
            "implicit-midpoint",
            Box::new(gauss_rk(1, "implicit-midpoint", newton)),
        ),
        (
            "variational",
            Box::new(Variational {
                rule: Rule::Trapezoidal,
                dt: 0.01,
                newton,
            }),
        ),
        (
            "variational-midpoint",
            Box::new(Variational {
                rule: Rule::Midpoint,
                dt: 0.01,
                newton,
            }),
        ),
        ("gauss4", Box::new(gauss_rk(2, "gauss4", newton))),
    ];
    let cfg = RunConfig::new(1.0, 2);
    for (kind, m) in methods {
        match m.integrate(&sys, &y0, &cfg) {
            Err(Error::Newton {
                t,
                method,
                iterations,
                residual,
                tolerance,
            }) => {
                eprintln!("{kind}: t = {t}, {iterations} iterations, residual {residual:e}");
                assert_eq!((t, method.as_str()), (0.0, kind));
                // 2 = the cap with a fresh matrix; 4 = a per-step matrix rebuilt once at the
                // best iterate after the first failure (the variational schemes).
                assert!(iterations == 2 || iterations == 4, "{kind}: {iterations}");
                assert!(residual > tolerance);
            }
            Err(e) => panic!("{kind}: wrong error {e}"),
            Ok(_) => panic!("{kind}: an unreachable tolerance was reported as converged"),
        }
    }
}
