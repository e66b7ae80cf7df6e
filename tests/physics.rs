//! The model against theory: closed-form normal modes, conservation, the paper's convention
//! check, and the variants' qualitative claims that follow from symmetry.

mod common;

use common::{assert_mass_spd_along, figure, rk45, run};
use hydroring::model::{LockedMomentum, Variant};

/// Decoupled fixed ring, equal radii (docs/model.md §6): M = 2I, Γ̈_i + λ_i Γ_i = 0.
#[test]
fn decoupled_fixed_ring_matches_closed_form_normal_modes() {
    let dir = tempdir();
    // All three modes excited, displacement and velocity.
    let path = dir.join("modes.toml");
    std::fs::write(
        &path,
        r#"
[system]
n = 3
epsilon = 0.1
springs = 1
ring = "fixed"
[initial]
gamma = [0.3, 0.5, -0.2]
gamma_dot = [0.1, 10, 1.5]
[run]
t_end = 100
samples = 501
[compare]
variants = ["decoupled"]
"#,
    )
    .unwrap();
    let sc = hydroring::harness::Scenario::load(&path).unwrap();
    let r = run(
        &sc,
        rk45(1e-13, 1e-15),
        Variant::Decoupled,
        LockedMomentum::Total,
        "far-field",
    );
    let v = sc.ring.modes();
    let lam = sc.ring.mode_frequencies_squared();
    assert!((lam[1] - 1.5).abs() < 1e-15 && (lam[2] - 1.5).abs() < 1e-15);
    let g0 = [0.3, 0.5, -0.2];
    let gd0 = [0.1, 10.0, 1.5];
    let mut worst: f64 = 0.0;
    for s in &r.output.samples {
        let th = nalgebra::DVector::from_column_slice(&s.obs.q);
        let g = v.transpose() * th;
        for i in 0..3 {
            let exact = if lam[i] == 0.0 {
                g0[i] + gd0[i] * s.t
            } else {
                let w = lam[i].sqrt();
                g0[i] * (w * s.t).cos() + gd0[i] / w * (w * s.t).sin()
            };
            worst = worst.max((g[i] - exact).abs());
        }
    }
    println!("max |Γ − Γ_exact| over t ≤ 100: {worst:e}");
    assert!(worst < 1e-8, "decoupled normal modes: max error {worst:e}");
    assert_mass_spd_along(&r);
}

/// Coupled free ring (figs. 5 and 7), rtol = 1e-12: E, h, p conserved to 1e-9 over t = 100.
#[test]
fn coupled_free_ring_conserves_invariants_at_tight_tolerance() {
    for fig in ["fig05", "fig07"] {
        let sc = figure(fig);
        let r = run(
            &sc,
            rk45(1e-12, 1e-14),
            Variant::Coupled,
            LockedMomentum::Total,
            "far-field",
        );
        let s = &r.summary.invariants;
        let (de, dh) = (s.max_rel_drift.energy, s.max_abs_drift.h);
        let (dpx, dpy) = (s.max_abs_drift.px.unwrap(), s.max_abs_drift.py.unwrap());
        println!("{fig}: |ΔE|/E {de:e}, |Δh| {dh:e}, |Δpx| {dpx:e}, |Δpy| {dpy:e}");
        for (what, v) in [("E", de), ("h", dh), ("px", dpx), ("py", dpy)] {
            assert!(v < 1e-9, "{fig}: max drift of {what} = {v:e}");
        }
        assert_mass_spd_along(&r);
    }
}

/// docs/model.md §5 convention check: fig. 11's initial data give total momentum near zero.
#[test]
fn fig11_total_linear_momentum_is_near_zero() {
    let sc = figure("fig11");
    let model = hydroring::added_mass::by_name("far-field", Default::default()).unwrap();
    let sys = Variant::Coupled.system(&sc.ring, &model);
    let y = sc.initial.state(&sys, &sys, LockedMomentum::Total).unwrap();
    let d = sys.dof();
    let o = sys.observe(&y[..d], &y[d..]).unwrap();
    let p = o.total.px.unwrap().hypot(o.total.py.unwrap());
    // Fluid part = total − bodies; the fluid's impulse balances the bodies' (docs/model.md §5).
    let f = o.fluid();
    assert!((f.px.unwrap() + o.body.px.unwrap() - o.total.px.unwrap()).abs() < 1e-15);
    assert!(f.energy > 0.0, "fluid kinetic energy {}", f.energy);
    println!("fig11 |p| = {p:e}");
    assert!(p < 2e-3, "fig. 11 total momentum |p| = {p}");
}

/// Fig. 5's initial data: the decoupled ring does not translate and the locked ring under the
/// `bodies` mapping stays at rest (cylinders' momenta are zero; a locked ring with zero
/// momenta has zero velocity).
#[test]
fn fig05_decoupled_and_locked_rings_stay_in_place() {
    let sc = figure("fig05");
    let dec = run(
        &sc,
        rk45(1e-10, 1e-12),
        Variant::Decoupled,
        LockedMomentum::Total,
        "far-field",
    );
    let max_x0 = dec
        .output
        .samples
        .iter()
        .map(|s| s.obs.q[0].abs())
        .fold(0.0, f64::max);
    println!("decoupled max |x0| = {max_x0}");
    assert!(
        max_x0 < 0.2,
        "decoupled ring translates: max |x0| = {max_x0}"
    );
    assert_mass_spd_along(&dec);

    let lock = run(
        &sc,
        rk45(1e-10, 1e-12),
        Variant::Locked,
        LockedMomentum::Bodies,
        "far-field",
    );
    let q0 = &lock.output.samples[0].obs.q;
    let mut worst: f64 = 0.0;
    for s in &lock.output.samples {
        for (a, b) in s.obs.q.iter().zip(q0) {
            worst = worst.max((a - b).abs());
        }
        worst = worst.max(s.obs.qdot.iter().fold(0.0, |m, v| m.max(v.abs())));
    }
    println!("locked (bodies) max deviation from rest: {worst:e}");
    assert!(worst < 1e-12, "locked ring under `bodies` moves: {worst:e}");

    // The coupled ring, by contrast, does translate (the paper's claim; sanity of the sign).
    let cou = run(
        &sc,
        rk45(1e-10, 1e-12),
        Variant::Coupled,
        LockedMomentum::Total,
        "far-field",
    );
    let dx = cou.output.last.centre_of_mass[0] - cou.output.initial.centre_of_mass[0];
    println!("coupled net displacement of the centre of mass: {dx}");
    assert!(dx.abs() > 1.0, "coupled ring does not translate: {dx}");
    assert_mass_spd_along(&cou);
}

/// Locked `total` mapping reproduces the deformable run's total momenta exactly.
#[test]
fn locked_total_mapping_matches_momenta() {
    for fig in ["fig05", "fig07", "fig09", "fig11"] {
        let sc = figure(fig);
        let cou = run(
            &sc,
            rk45(1e-8, 1e-10),
            Variant::Coupled,
            LockedMomentum::Total,
            "far-field",
        );
        let mut spec =
            hydroring::harness::RunSpec::new(sc.clone(), rk45(1e-8, 1e-10), Variant::Locked);
        spec.t_end = 1.0;
        let lock = hydroring::harness::execute(&spec).unwrap();
        let (a, b) = (&cou.output.initial.total, &lock.output.initial.total);
        for (what, x, y) in [
            ("px", a.px.unwrap(), b.px.unwrap()),
            ("py", a.py.unwrap(), b.py.unwrap()),
            ("h", a.h, b.h),
        ] {
            assert!(
                (x - y).abs() < 1e-13 * (1.0 + x.abs()),
                "{fig} {what}: {x} vs {y}"
            );
        }
        // Locked: all Θ equal along the run, and the fixed configuration's spring energy is zero.
        for s in &lock.output.samples {
            let th = &s.obs.q[2..];
            assert!(th.iter().all(|t| (t - th[0]).abs() < 1e-14));
        }
    }
}

fn tempdir() -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!(
        "hydroring-test-{}-{}",
        std::process::id(),
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_nanos()
    ));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Smallest eigenvalue of the far-field Cartesian added-mass matrix of n equally spaced unit
/// cylinders on a ring of radius 1/ε.
fn far_field_lambda_min(n: usize, eps: f64) -> f64 {
    use hydroring::added_mass::{AddedMass, FarField};
    let c: Vec<[f64; 2]> = (0..n)
        .map(|i| {
            let a = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
            [a.cos() / eps, a.sin() / eps]
        })
        .collect();
    let mut m = nalgebra::DMatrix::zeros(0, 0);
    FarField.matrix(&c, &vec![1.0; n], &mut m).unwrap();
    m.symmetric_eigenvalues().min()
}

/// The far-field matrix losing positive definiteness stops a run with an error that says when
/// and where (docs/model.md §3), both at t = 0 and during a run.
#[test]
fn far_field_loss_of_positive_definiteness_is_reported() {
    let n = 8;
    let touch = (std::f64::consts::PI / n as f64).sin();
    // Bisection for the ε at which λ_min crosses zero (below touching for n = 8).
    let (mut lo, mut hi) = (0.05, touch * (1.0 - 1e-9));
    assert!(
        far_field_lambda_min(n, hi) < 0.0,
        "n = 8 should lose PD before touching"
    );
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if far_field_lambda_min(n, mid) > 0.0 {
            lo = mid
        } else {
            hi = mid
        }
    }
    println!("n = 8: far-field PD lost at ε = {lo:.6}, cylinders touch at ε = {touch:.6}");
    assert!(lo < touch);
    let dir = std::env::temp_dir().join(format!("hydroring-pd-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let write = |name: &str, eps: f64, theta_dot: &str| {
        let p = dir.join(name);
        std::fs::write(
            &p,
            format!(
                "[system]\nn = 8\nepsilon = {eps}\nsprings = 0.1\nring = \"fixed\"\n\
                 [initial]\ntheta_dot = {theta_dot}\n[run]\nt_end = 20\nsamples = 21\n"
            ),
        )
        .unwrap();
        p
    };
    let run = |p: &std::path::Path| {
        std::process::Command::new(common::bin())
            .arg("run")
            .arg(p)
            .arg("--out")
            .arg(dir.join("out"))
            .output()
            .unwrap()
    };
    // Not positive definite at t = 0.
    let p0 = write("pd0.toml", 0.5 * (lo + touch), "[0, 0, 0, 0, 0, 0, 0, 0]");
    let o = run(&p0);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("at t = 0.000000") && err.contains("not positive definite"),
        "{err}"
    );
    assert!(
        err.contains("centres ("),
        "configuration not reported: {err}"
    );
    // Positive definite at t = 0, lost during the run as pairs approach (alternating motion).
    let p1 = write("pd1.toml", lo * 0.995, "[1, -1, 1, -1, 1, -1, 1, -1]");
    let o = run(&p1);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("not positive definite") && err.contains("centres ("),
        "{err}"
    );
    let t: f64 = err
        .split("at t = ")
        .nth(1)
        .and_then(|s| s.split(':').next())
        .and_then(|s| s.trim().parse().ok())
        .expect("time in message");
    assert!(t > 0.0, "{err}");
    assert!(!dir.join("out/summary.json").exists());
    println!("{}", err.trim());
}
