//! Several rings in one fluid (issue 22, docs/model.md §8), checked against independent
//! expectations: rings far apart each follow their own single-ring run (the plain `System`,
//! another code path); the order of `[[rings]]` is immaterial; a mirror-symmetric pair stays
//! mirror-symmetric; the symplectic Gauss methods keep the linear and angular momenta (quadratic
//! invariants) to round-off and the energy error converges at their order; the generalised force
//! is the finite-difference gradient of the Lagrangian; `h` is `Σ r_i × (GẊ)_i`; bad input is
//! exit 2 naming the file and key.

mod common;

use common::figure;
use hydroring::added_mass::{Model, Order};
use hydroring::dynamics::Mechanical;
use hydroring::harness::{execute, RunResult, RunSpec, Scenario};
use hydroring::integrators::{Kind, MethodConfig};
use hydroring::model::{Rings, Variant};
use std::path::Path;

const FIG07: &str = r#"
n = 3
epsilon = 0.5
alpha = [0, "19*pi/24", "29*pi/24"]
springs = [1, 30, 1]
ring = "free"
"#;
const FIG07_INITIAL: &str = r#"theta_dot = [1, "sec(5*pi/24)/2", "sec(5*pi/24)/2"]"#;
const FIG05_INITIAL: &str = r#"theta_dot = [0, 1, -1]
center_dot = ["(sin(19*pi/24) - sin(29*pi/24))/3", 0]"#;
const FIG02: &str = r#"
n = 3
epsilon = 0.1
springs = 1
ring = "fixed"
"#;
const FIG02_INITIAL: &str = "gamma_dot = [0, 10, 0]";

/// One `[[rings]]` entry.
fn entry(ring: &str, centre: [f64; 2], initial: &str) -> String {
    format!(
        "[[rings]]{ring}centre = [{:e}, {:e}]\n[rings.initial]\n{initial}\n\n",
        centre[0], centre[1]
    )
}

fn scenario(entries: &[String], model: &str, t_end: f64) -> Scenario {
    let text = format!(
        "{}[fluid]\nadded_mass = \"{model}\"\n[run]\nt_end = {t_end}\nsamples = 11\n",
        entries.concat()
    );
    let table: toml::Table = toml::from_str(&text).unwrap();
    Scenario::from_table(table, Path::new("rings-test.toml")).unwrap_or_else(|e| panic!("{e}"))
}

fn fixed_step(kind: Kind, dt: f64) -> MethodConfig {
    let mut m = MethodConfig::of_kind(kind);
    (m.rtol, m.atol, m.dt) = (None, None, Some(dt));
    m
}

fn run_with(sc: &Scenario, method: MethodConfig, model: &str) -> RunResult {
    let mut spec = RunSpec::new(sc.clone(), method, Variant::Coupled);
    spec.added_mass = Model::parse(model).unwrap().build(Order::Auto);
    execute(&spec).unwrap_or_else(|e| panic!("{}: {e}", sc.name))
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// A single ring's final `q` with its centre shifted by `c` (free ring: `x_O, y_O` absolute).
fn shifted(q: &[f64], c: [f64; 2]) -> Vec<f64> {
    let mut q = q.to_vec();
    q[0] += c[0];
    q[1] += c[1];
    q
}

#[test]
fn rings_far_apart_each_follow_their_single_ring_run() {
    // Fixed step (the same step sequence in both runs): the differences are the coupling,
    // 2a⁴/d² = 2e-12 at d = 10⁶, and round-off.
    let far = 1e6;
    for model in ["far-field", "multipole"] {
        let sc = scenario(
            &[
                entry(FIG07, [0.0, 0.0], FIG07_INITIAL),
                entry(FIG07, [far, 0.0], FIG05_INITIAL),
                entry(FIG02, [0.0, far], FIG02_INITIAL),
            ],
            model,
            5.0,
        );
        let method = fixed_step(Kind::Dop853, 0.01);
        let both = run_with(&sc, method.clone(), model);
        let rings = &both.summary.final_state.rings;
        for (k, (fig, c)) in [
            ("fig07", [0.0, 0.0]),
            ("fig05", [far, 0.0]),
            ("fig02", [0.0, far]),
        ]
        .into_iter()
        .enumerate()
        {
            let mut single = figure(fig);
            single.t_end = 5.0;
            let one = run_with(&single, method.clone(), model);
            let q1 = &one.summary.final_state.q;
            let expect = if fig == "fig02" {
                q1.clone()
            } else {
                shifted(q1, c)
            };
            let dq = max_diff(&rings[k].q, &expect);
            let dv = max_diff(&rings[k].qdot, &one.summary.final_state.qdot);
            eprintln!("{model} ring {k} ({fig}): |Δq| = {dq:e}, |Δq̇| = {dv:e}");
            // Positions 10⁶ carry round-off 1e6 · 2.2e-16 = 2.2e-10.
            assert!(
                dq < 1e-8 && dv < 1e-9,
                "{model} ring {k} ({fig}): |Δq| = {dq:e}, |Δq̇| = {dv:e}"
            );
        }
    }
}

#[test]
fn one_ring_written_as_rings_equals_the_plain_system() {
    let sc = scenario(&[entry(FIG07, [0.0, 0.0], FIG07_INITIAL)], "far-field", 5.0);
    let mut single = figure("fig07");
    single.t_end = 5.0;
    let method = fixed_step(Kind::Dop853, 0.01);
    let a = run_with(&sc, method.clone(), "far-field");
    let b = run_with(&single, method, "far-field");
    let d = max_diff(&a.summary.final_state.q, &b.summary.final_state.q);
    assert!(d < 1e-12, "|Δq| = {d:e}");
    let (ea, eb) = (a.output.initial.total, b.output.initial.total);
    assert!((ea.energy - eb.energy).abs() < 1e-14 && (ea.h - eb.h).abs() < 1e-13);
}

#[test]
fn the_order_of_the_rings_is_immaterial() {
    let (a, b) = (
        entry(FIG07, [0.0, -4.5], FIG07_INITIAL),
        entry(FIG07, [1.0, 4.5], FIG05_INITIAL),
    );
    let c = entry(FIG02, [0.0, 18.0], FIG02_INITIAL);
    for model in ["far-field", "multipole"] {
        let method = fixed_step(Kind::Dop853, 0.01);
        let ab = run_with(
            &scenario(&[a.clone(), b.clone(), c.clone()], model, 5.0),
            method.clone(),
            model,
        );
        let ba = run_with(
            &scenario(&[c.clone(), b.clone(), a.clone()], model, 5.0),
            method,
            model,
        );
        let (x, y) = (&ab.summary.final_state.rings, &ba.summary.final_state.rings);
        for (i, j) in [(0, 2), (1, 1), (2, 0)] {
            let d = max_diff(&x[i].q, &y[j].q).max(max_diff(&x[i].p, &y[j].p));
            assert!(d < 1e-11, "{model}: ring {i} vs {j}: {d:e}");
        }
        let de = (ab.output.last.total.energy - ba.output.last.total.energy).abs();
        assert!(de < 1e-12, "{model}: ΔE = {de:e}");
    }
}

#[test]
fn a_mirror_symmetric_pair_stays_mirror_symmetric() {
    // Mirror x → −x: the angle φ → π − φ, so α → π − α, Θ → −Θ, (x_O, y_O) → (−x_O, y_O).
    let mirrored = r#"
n = 3
epsilon = 0.5
alpha = ["pi", "pi - 19*pi/24", "pi - 29*pi/24"]
springs = [1, 30, 1]
ring = "free"
"#;
    let neg = r#"theta_dot = [0, -1, 1]
center_dot = ["-(sin(19*pi/24) - sin(29*pi/24))/3", 0]"#;
    let sc = scenario(
        &[
            entry(FIG07, [-4.0, 0.0], FIG05_INITIAL),
            entry(mirrored, [4.0, 0.0], neg),
        ],
        "far-field",
        20.0,
    );
    let r = run_with(&sc, common::rk45(1e-10, 1e-12), "far-field");
    let mut worst: f64 = 0.0;
    for s in &r.output.samples {
        let (a, b) = (&s.obs.rings[0], &s.obs.rings[1]);
        worst = worst
            .max((a.q[0] + b.q[0]).abs())
            .max((a.q[1] - b.q[1]).abs());
        for i in 2..5 {
            worst = worst.max((a.q[i] + b.q[i]).abs());
        }
    }
    let moved = r.output.last.rings[0].q[0] + 4.0;
    assert!(moved.abs() > 1e-2, "the rings move: Δx_O = {moved}");
    eprintln!("mirror defect {worst:e}, Δx_O = {moved}");
    assert!(worst < 1e-9, "largest mirror defect {worst:e}");
}

/// Two free fig. 7 rings in tandem (the second with fig. 5's initial data), far field, to `t_end`.
fn tandem_fig07_pair(t_end: f64) -> Scenario {
    scenario(
        &[
            entry(FIG07, [0.0, -4.5], FIG07_INITIAL),
            entry(FIG07, [1.0, 4.5], FIG05_INITIAL),
        ],
        "far-field",
        t_end,
    )
}

#[test]
fn gauss_methods_keep_the_totals() {
    let sc = tandem_fig07_pair(10.0);
    // p_x, p_y (linear) and h (quadratic in (q, p)) are kept exactly by the Gauss methods, up
    // to the Newton tolerance and round-off; the energy error falls at the method's order.
    for (kind, order) in [(Kind::Gauss2, 2), (Kind::Gauss4, 4)] {
        let e = |dt: f64| {
            let r = run_with(&sc, fixed_step(kind, dt), "far-field");
            let d = r.output.drift;
            assert!(
                d.h < 1e-10 && d.px.unwrap() < 1e-11 && d.py.unwrap() < 1e-11,
                "{kind:?} dt = {dt}: {d:?}"
            );
            d.energy_rel
        };
        let (coarse, fine) = (e(0.04), e(0.02));
        let ratio = coarse / fine;
        eprintln!("{kind:?}: energy error {coarse:e} -> {fine:e}, ratio {ratio}");
        let expect = 2f64.powi(order);
        assert!(
            ratio > 0.6 * expect && ratio < 1.6 * expect,
            "{kind:?}: energy error {coarse:e} → {fine:e}, ratio {ratio} (order {order}: {expect})"
        );
    }
}

/// The energy–momentum method on two free rings (the totals' momentum maps of `Rings`): E to the
/// Newton tolerance, h, p_x, p_y to round-off under both models, t = 2 at dt = 0.02, where the plain discrete gradient (the control)
/// keeps E but loses the momenta far above round-off; and the maps' values are the totals of
/// `invariants`, with `h` left out when a fixed ring is pinned away from the origin.
#[test]
fn energy_momentum_keeps_the_totals_of_two_rings() {
    let sc = tandem_fig07_pair(2.0);
    for model in ["far-field", "multipole"] {
        let drift = |kind| {
            let d = run_with(&sc, fixed_step(kind, 0.02), model).output.drift;
            (d.energy_rel, d.h, d.px.unwrap().max(d.py.unwrap()))
        };
        let (em, dg) = (drift(Kind::EnergyMomentum), drift(Kind::DiscreteGradient));
        eprintln!("{model}: energy-momentum {em:?}, discrete gradient {dg:?}");
        // The Newton tolerance, max(8, dof)·ε relative per step (dof = 10), over 100 steps.
        let tol = 100.0 * 10.0 * f64::EPSILON;
        assert!(
            em.0 <= tol && em.1 <= 1e-12 && em.2 <= 1e-13,
            "{model}: {em:?}"
        );
        assert!(dg.0 <= tol && dg.2 > 1e-9, "{model} control: {dg:?}");
    }
    let sys = system(&sc, "far-field");
    let (q, qd) = (&sc.initial.q, &sc.initial.qdot);
    let y = [q.clone(), sys.momentum(q, qd).unwrap()].concat();
    let inv = Mechanical::invariants(&sys, 0.0, &y, None).unwrap();
    let maps = Mechanical::momentum_maps(&sys);
    let value = |name| maps.iter().find(|m| m.name == name).unwrap().value(&y);
    for (name, total) in [
        ("h", inv.h),
        ("p_x", inv.px.unwrap()),
        ("p_y", inv.py.unwrap()),
    ] {
        assert!(
            (value(name) - total).abs() < 1e-14,
            "{name}: {} vs {total}",
            value(name)
        );
    }
    let pinned = scenario(
        &[
            entry(FIG07, [2.0, -3.6], FIG07_INITIAL),
            entry(FIG02, [-1.0, 16.0], FIG02_INITIAL),
        ],
        "far-field",
        1.0,
    );
    let names: Vec<_> = Mechanical::momentum_maps(&system(&pinned, "far-field"))
        .iter()
        .map(|m| m.name)
        .collect();
    assert!(names.is_empty(), "a ring pinned off the origin: {names:?}");
}

/// The system of a scenario under `model`.
fn system(sc: &Scenario, model: &str) -> Rings {
    hydroring::harness::scenario::rings::system_of(
        &sc.rings,
        Model::parse(model).unwrap().build(Order::Auto),
    )
}

#[test]
fn the_force_is_the_gradient_of_the_lagrangian() {
    let sc = scenario(
        &[
            entry(FIG07, [0.0, -3.6], FIG07_INITIAL),
            entry(FIG07, [1.0, 3.6], FIG05_INITIAL),
            entry(FIG02, [0.0, 16.0], FIG02_INITIAL),
        ],
        "far-field",
        1.0,
    );
    for model in ["far-field", "multipole"] {
        let sys = system(&sc, model);
        let (q, qd) = (&sc.initial.q, &sc.initial.qdot);
        let lag = |q: &[f64]| {
            let m = sys.mass_matrix(q).unwrap();
            let v = nalgebra::DVector::from_column_slice(qd);
            0.5 * v.dot(&(&m * &v)) - sys.potential(q)
        };
        let mut f = vec![0.0; q.len()];
        sys.lagrangian_force(q, qd, &mut f).unwrap();
        let h = 1e-5;
        for k in 0..q.len() {
            let (mut a, mut b) = (q.clone(), q.clone());
            a[k] += h;
            b[k] -= h;
            let fd = (lag(&a) - lag(&b)) / (2.0 * h);
            assert!(
                (f[k] - fd).abs() < 1e-8 * (1.0 + fd.abs()),
                "{model} k = {k}: {} vs {fd}",
                f[k]
            );
        }
        // The free rings feel the fluid: the centre forces are not zero.
        assert!(f[0].abs() + f[1].abs() > 1e-6, "{model}: {f:?}");
    }
}

#[test]
fn h_is_the_moment_of_the_impulses_about_the_origin() {
    let sc = scenario(
        &[
            entry(FIG07, [2.0, -3.6], FIG07_INITIAL),
            entry(FIG02, [-1.0, 16.0], FIG02_INITIAL),
        ],
        "far-field",
        1.0,
    );
    let sys = system(&sc, "far-field");
    let (q, qd) = (&sc.initial.q, &sc.initial.qdot);
    let p = sys.momentum(q, qd).unwrap();
    let obs = sys.observe(q, &p).unwrap();
    // Σ_i r_i × (G J q̇)_i from the Cartesian matrices alone.
    let c = sys.centres(q);
    let mut g = sys.added_mass_matrix(q).unwrap();
    for (i, a) in sys.radii().iter().enumerate() {
        g[(2 * i, 2 * i)] += a * a;
        g[(2 * i + 1, 2 * i + 1)] += a * a;
    }
    let n = c.len();
    let mut xdot = vec![0.0; 2 * n];
    let eps = 1e-7;
    for i in 0..2 * n {
        // Ẋ = dX/dt by a central difference of the centres along q̇.
        let (a, b): (Vec<f64>, Vec<f64>) = (
            q.iter().zip(qd).map(|(x, v)| x + eps * v).collect(),
            q.iter().zip(qd).map(|(x, v)| x - eps * v).collect(),
        );
        let (ca, cb) = (sys.centres(&a), sys.centres(&b));
        xdot[i] = (ca[i / 2][i % 2] - cb[i / 2][i % 2]) / (2.0 * eps);
    }
    let imp = &g * nalgebra::DVector::from_vec(xdot);
    let h: f64 = (0..n)
        .map(|i| c[i][0] * imp[2 * i + 1] - c[i][1] * imp[2 * i])
        .sum();
    assert!(
        (obs.total.h - h).abs() < 1e-7 * (1.0 + h.abs()),
        "{} vs {h}",
        obs.total.h
    );
    assert!(
        obs.total.px.is_none(),
        "a fixed ring: no linear momentum invariant"
    );
    let shares: f64 = obs.rings.iter().map(|r| r.energy).sum();
    assert!(
        (shares - obs.total.energy).abs() < 1e-13,
        "Σ E_r = {shares} vs E = {}",
        obs.total.energy
    );
}

fn load_err(text: &str) -> hydroring::Error {
    let dir = std::env::temp_dir().join(format!("hydroring-rings-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.toml");
    std::fs::write(&path, text).unwrap();
    Scenario::load(&path).expect_err("bad input")
}

#[test]
fn bad_rings_are_input_errors_naming_file_and_key() {
    let good = format!(
        "{}{}[run]\nt_end = 1\n",
        entry(FIG07, [0.0, -5.0], FIG07_INITIAL),
        entry(FIG07, [0.0, 5.0], FIG07_INITIAL)
    );
    let cases = [
        (good.replacen("\nn = 3\n", "\n", 1), "rings[1].n", "missing"),
        (
            good.replace("[0e0, 5e0]", "[0, 5, 1]"),
            "rings[2].centre",
            "expected 2 values",
        ),
        (
            format!("{good}[system]\nn = 3\n"),
            "system",
            "[[rings]] replaces",
        ),
        (
            "rings = []\n[run]\nt_end = 1\n".to_string(),
            "rings",
            "at least one ring",
        ),
        (
            good.replace("[0e0, 5e0]", "[5e-1, -1.5]"),
            "rings[2].centre",
            "ring 1 cylinder 2 and ring 2 cylinder 3 are in contact",
        ),
    ];
    for (text, key, says) in cases {
        let e = load_err(&text);
        let msg = e.to_string();
        assert_eq!(e.exit_code(), 2, "{msg}");
        assert!(
            msg.contains("bad.toml") && msg.contains(&format!("{key}: ")) && msg.contains(says),
            "{msg}"
        );
    }
}

#[test]
fn contact_during_a_run_stops_it_naming_the_rings() {
    let sc = scenario(
        &[
            entry(
                FIG07,
                [0.0, -5.0],
                &format!("{FIG07_INITIAL}\ncenter_dot = [0, 0.5]"),
            ),
            entry(
                FIG07,
                [0.0, 5.0],
                &format!("{FIG07_INITIAL}\ncenter_dot = [0, -0.5]"),
            ),
        ],
        "far-field",
        20.0,
    );
    let mut spec = RunSpec::new(sc, common::rk45(1e-10, 1e-12), Variant::Coupled);
    spec.added_mass = Model::FarField.build(Order::Auto);
    let e = execute(&spec).expect_err("the rings collide");
    let t = e.time().expect("a time");
    eprintln!("{e}");
    // Centres approach at 1 a per unit time from a gap of 10 − 2·3 = 4 between the outermost
    // reach of the rings (ring radius 2, cylinder radius 1): contact before t = 4 + a margin
    // for the rings' own motion, and not before their closest cylinders can meet.
    assert!(t > 1.0 && t < 8.0, "t = {t}");
    assert_eq!(e.exit_code(), 1);
    assert!(
        e.to_string().contains("ring 1 cylinder") && e.to_string().contains("ring 2 cylinder"),
        "{e}"
    );
}

#[test]
fn measures_of_two_linear_oscillators_far_apart() {
    use hydroring::harness::rings_measures as rm;
    // Decoupled fixed rings are linear (Γ̈ + λΓ = 0, docs/model.md §6): ring 1 starts at Γ2 = 0
    // moving (Γ2 = A sin ωt), ring 2 displaced at rest (Γ2 = B cos ωt, a quarter period ahead):
    // its upward crossings come T/4 earlier, a relative phase of −π/2 at every crossing.
    let far = 1e6;
    let sc = scenario(
        &[
            entry(FIG02, [0.0, 0.0], FIG02_INITIAL),
            entry(FIG02, [far, 0.0], "gamma = [0, 1, 0]"),
        ],
        "far-field",
        60.0,
    );
    let mut sc = sc;
    sc.samples = 6001;
    let mut spec = RunSpec::new(sc, common::rk45(1e-10, 1e-12), Variant::Decoupled);
    spec.added_mass = Model::FarField.build(Order::Auto);
    let r = execute(&spec).unwrap();
    let phases = rm::relative_phase(&r, 0, 1, 2).unwrap();
    assert!(phases.len() >= 5, "{phases:?}");
    for (t, ph) in &phases {
        let d = ph + std::f64::consts::FRAC_PI_2;
        assert!(d.abs() < 1e-3, "t = {t}: phase {ph}");
    }
    let dist = rm::centre_distance(&r, 0, 1).unwrap();
    assert!(dist.iter().all(|(_, d)| *d == far));
    // Nearest cylinders: ring 1's at angle 0, ring 2's at ±2π/3 (ring radius 10, radius 1):
    // gap √((10⁶ − 15)² + 75) − 2 ≈ 10⁶ − 17, moved a little by the oscillation.
    let (_, gap) = rm::closest_approach(&r, 0, 1).unwrap();
    assert!(gap > far - 30.0 && gap < far - 10.0, "gap {gap}");
    // No coupling (decoupled): nothing passes between the rings.
    let (_, gain) = rm::energy_transfer(&r, 0, 1).unwrap();
    assert!(gain.abs() < 1e-9, "gain {gain:e}");
    assert!(rm::relative_phase(&r, 0, 0, 2).is_err() && rm::energy_transfer(&r, 0, 5).is_err());
}
