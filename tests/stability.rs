//! Tests of the stability analysis against the theory (issue 15): closed-form multipliers of
//! the linear ring, symplectic pairing, shooting residuals, the Floquet rate of fig. 4b against
//! the rate measured in a long run, Lyapunov volume preservation, the Jacobian against the
//! exact blocks it contains, and Poincaré crossings of a harmonic motion.

mod common;

use hydroring::added_mass::{self, Decoupled};
use hydroring::harness::long_time::{self, LongTimeOptions};
use hydroring::model::{LockedMomentum, Ring, RingKind, System, Variant};
use hydroring::stability::jacobian::FdJacobian;
use hydroring::stability::lyapunov::{self, LyapunovOptions};
use hydroring::stability::poincare::{self, Section};
use hydroring::stability::{floquet, shooting, variational};
use nalgebra::{Complex, DMatrix, DVector};
use std::f64::consts::PI;
use std::process::Command;
use std::sync::Arc;

fn system_and_state(name: &str, model: &str) -> (System, Vec<f64>) {
    let sc = common::figure(name);
    let m = added_mass::by_name(model, sc.order).unwrap();
    let sys = Variant::Coupled.system(&sc.ring, &m);
    let init = sc.initial_for(Variant::Coupled, &m).unwrap();
    let y0 = init.state(&sys, &sys, LockedMomentum::Total).unwrap();
    (sys, y0)
}

/// Decoupled fixed ring of five equal cylinders, k = 1: linear, `Γ̈_j + λ_j Γ_j = 0` (docs/model.md §6).
fn linear_ring() -> System {
    let n = 5;
    let alpha = (0..n).map(|i| 2.0 * PI * i as f64 / n as f64).collect();
    let ring = Ring::new(0.1, vec![1.0; n], alpha, vec![1.0; n], RingKind::Fixed).unwrap();
    System::new(ring, Arc::new(Decoupled))
}

/// Mode 2 displaced by `a`, at rest.
fn mode2_at_rest(sys: &System, a: f64) -> Vec<f64> {
    let v = sys.ring().modes();
    let q: Vec<f64> = (0..5).map(|i| a * v[(i, 1)]).collect();
    [q, vec![0.0; 5]].concat()
}

#[test]
fn linear_ring_multipliers_on_the_unit_circle_at_closed_form_frequencies() {
    let sys = linear_ring();
    let lam = sys.ring().mode_frequencies_squared();
    let (wa, wb) = (lam[1].sqrt(), lam[3].sqrt());
    let opts = shooting::ShootingOptions::default();
    let orbit = shooting::find(&sys, &mode2_at_rest(&sys, 2.0), &opts).unwrap();
    assert!(
        (orbit.period - 2.0 * PI / wa).abs() < 1e-10,
        "T = {} vs {}",
        orbit.period,
        2.0 * PI / wa
    );
    let f = floquet::analyse(&sys, &orbit, &opts.jacobian, &opts.tol).unwrap();
    // Quotient: the rest of the ω_a pair (μ = 1, diagonalisable) and the ω_b modes twice.
    let th = 2.0 * PI * wb / wa;
    let mut expected = vec![Complex::new(1.0, 0.0); 2];
    for _ in 0..2 {
        expected.push(Complex::from_polar(1.0, th));
        expected.push(Complex::from_polar(1.0, -th));
    }
    let got = f.nontrivial.clone().unwrap();
    assert_eq!(got.len(), expected.len());
    for e in &expected {
        let d = got
            .iter()
            .map(|g| (g - e).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(d < 1e-10, "expected {e}, nearest at {d:e}; got {got:?}");
    }
    for g in &got {
        assert!((g.norm() - 1.0).abs() < 1e-10, "{g} off the unit circle");
    }
    assert!(f.max_growth_rate.abs() < 1e-10);
}

#[test]
fn fig04b_orbit_pairs_multipliers_and_meets_the_residual() {
    let (sys, y0) = system_and_state("fig04b", "far-field");
    let opts = shooting::ShootingOptions::default();
    let orbit = shooting::find(&sys, &y0, &opts).unwrap();
    assert_eq!(orbit.formulation, shooting::Formulation::Brake);
    assert!(orbit.residual < 1e-10, "residual {:e}", orbit.residual);
    let f = floquet::analyse(&sys, &orbit, &opts.jacobian, &opts.tol).unwrap();
    assert!(f.reciprocal_defect < 1e-8, "{:e}", f.reciprocal_defect);
    assert!(f.nontrivial_reciprocal_defect.unwrap() < 1e-8);
    assert!(f.symplectic_defect < 1e-8, "{:e}", f.symplectic_defect);
    // Four trivial multipliers (period/energy, rotation/h): Jordan blocks, so ~√ε accurate.
    assert!(
        f.unit_deviations.iter().all(|d| *d < 1e-5),
        "{:?}",
        f.unit_deviations
    );
    assert!(f.jacobian_check.converged, "{:?}", f.jacobian_check);
    // One real unstable pair: the instability the paper's window hides.
    let nt = f.nontrivial.unwrap();
    assert_eq!(nt.len(), 2);
    assert!(nt[0].im == 0.0 && nt[0].re > 1.0, "{nt:?}");
}

#[test]
fn fig02_orbit_by_the_general_formulation_is_fig04b_brake_orbit() {
    // Fig. 4b starts at rest with fig. 2's energy; both lie near one periodic orbit, found
    // here from two starting points by the two formulations.
    let (sys, y0) = system_and_state("fig02", "far-field");
    let opts = shooting::ShootingOptions::default();
    let general = shooting::find(&sys, &y0, &opts).unwrap();
    assert_eq!(general.formulation, shooting::Formulation::General);
    assert!(general.residual < 1e-10, "residual {:e}", general.residual);
    let (sys_b, yb) = system_and_state("fig04b", "far-field");
    let brake = shooting::find(&sys_b, &yb, &opts).unwrap();
    assert!(
        (general.period - brake.period).abs() < 1e-9,
        "{} vs {}",
        general.period,
        brake.period
    );
}

#[test]
fn floquet_rate_of_fig04b_matches_the_long_run_within_10_percent() {
    let sc = common::figure("fig04b");
    let (sys, y0) = system_and_state("fig04b", "far-field");
    let opts = shooting::ShootingOptions::default();
    let orbit = shooting::find(&sys, &y0, &opts).unwrap();
    let rate = floquet::analyse(&sys, &orbit, &opts.jacobian, &opts.tol)
        .unwrap()
        .max_growth_rate;
    let lt = LongTimeOptions {
        t_end: 12000.0,
        window: 50.0,
        samples_per_unit: 2.0,
        time_limit: None,
    };
    let s = long_time::study(
        &sc,
        std::sync::Arc::new(common::rk45(1e-12, 1e-14)),
        &hydroring::added_mass::Model::FarField.build(hydroring::added_mass::Order::Auto),
        &lt,
    )
    .unwrap();
    let fit = s.fit.expect("an exponential regime");
    eprintln!(
        "Floquet {rate:.4e}, fitted {:.4e} (R² {:.4}, t {}..{})",
        fit.rate, fit.r_squared, fit.t_from, fit.t_to
    );
    assert!(
        (fit.rate - rate).abs() < 0.1 * rate,
        "Floquet {rate:e} vs fitted {:e}",
        fit.rate
    );
}

#[test]
fn lyapunov_exponents_sum_to_zero_within_their_statistical_error() {
    let (sys, y0) = system_and_state("fig04b", "far-field");
    let l = lyapunov::exponents(&sys, &y0, &LyapunovOptions::new(300.0)).unwrap();
    let err = l.std_errors.iter().copied().fold(f64::INFINITY, f64::min);
    eprintln!(
        "exponents {:?} ± {:?}, sum {:e}",
        l.exponents, l.std_errors, l.sum
    );
    assert!(
        l.sum.abs() < err,
        "sum {:e}, smallest statistical error {err:e}",
        l.sum
    );
    assert!(l.sum.abs() < 1e-8, "sum {:e}", l.sum);
}

#[test]
fn jacobian_is_exact_on_the_linear_ring_and_matches_the_exact_blocks() {
    let sys = linear_ring();
    let y: Vec<f64> = (0..10).map(|i| 0.3 * (i as f64) - 1.0).collect();
    let j = FdJacobian::default().matrix(&sys, &y).unwrap();
    let mut exact = DMatrix::zeros(10, 10);
    for i in 0..5 {
        exact[(i, 5 + i)] = 0.5;
        exact[(5 + i, i)] = -2.0;
        exact[(5 + i, (i + 1) % 5)] = 1.0;
        exact[(5 + i, (i + 4) % 5)] = 1.0;
    }
    assert!((&j - &exact).amax() < 1e-10, "{:e}", (&j - &exact).amax());
    // Coupled ring in motion: ∂q̇/∂p = M⁻¹ and ∂q̇/∂q_k = −M⁻¹ (∂M/∂q_k) q̇ are exact.
    let (sys, y0) = system_and_state("fig04b", "multipole");
    let y = variational::orbit(&sys, &y0, 1.3, &Default::default()).unwrap();
    let jac = FdJacobian::default();
    let j = jac.matrix(&sys, &y).unwrap();
    let m = sys.mass_matrix(&y[..3]).unwrap();
    let minv = m.clone().try_inverse().unwrap();
    let qdot = &minv * DVector::from_column_slice(&y[3..]);
    let dm = sys.mass_matrix_derivatives(&y[..3]).unwrap();
    for k in 0..3 {
        let col = -(&minv * (&dm[k] * &qdot));
        for i in 0..3 {
            assert!(
                (j[(i, k)] - col[i]).abs() < 1e-9,
                "dq̇/dq {i},{k}: {} vs {}",
                j[(i, k)],
                col[i]
            );
            assert!((j[(i, 3 + k)] - minv[(i, k)]).abs() < 1e-10);
        }
    }
    let c = jac.check(&sys, &y).unwrap();
    assert!(
        c.converged && (3.5..4.5).contains(&c.central_ratio),
        "{c:?}"
    );
    assert!(c.error_estimate < 1e-9, "{c:?}");
}

#[test]
fn poincare_crossings_of_a_harmonic_mode() {
    // Γ2 = a cos(ω t): Γ̇2 = 0 with Γ2 > 0 at t = 2πk/ω, where Γ2 = a.
    let sys = linear_ring();
    let lam = sys.ring().mode_frequencies_squared();
    let w = lam[1].sqrt();
    let tol = hydroring::stability::Tolerances::default();
    let det = poincare::section_run(
        &sys,
        &mode2_at_rest(&sys, 2.0),
        100.0,
        Section::gamma2_maxima(),
        &tol,
    )
    .unwrap();
    let names = det.names();
    let (it, ig) = (0, names.iter().position(|n| n == "gamma2").unwrap());
    let expected = (100.0 * w / (2.0 * PI)).floor() as usize;
    assert_eq!(det.crossings.len(), expected);
    for (k, c) in det.crossings.iter().enumerate() {
        let t = 2.0 * PI * (k + 1) as f64 / w;
        assert!(
            (c.values[it] - t).abs() < 1e-9,
            "crossing {k}: t = {} vs {t}",
            c.values[it]
        );
        assert!((c.values[ig] - 2.0).abs() < 1e-9);
    }
    assert!(det.csv().lines().count() == expected + 1);
}

#[test]
fn cli_stability_json_and_bad_input() {
    let fig = common::figure("fig04b").path;
    let out = std::env::temp_dir().join(format!("hydroring-stability-{}", std::process::id()));
    let o = Command::new(common::bin())
        .args([
            "stability",
            fig.to_str().unwrap(),
            "--json",
            "--lyapunov-t",
            "20",
        ])
        .args([
            "--section",
            "gamma2_dot",
            "--section-where",
            "gamma2",
            "--section-t",
            "50",
        ])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for k in [
        "period",
        "residual",
        "multipliers",
        "growth_rates",
        "max_growth_rate",
        "lyapunov",
    ] {
        assert!(!v[k].is_null(), "missing {k}");
    }
    assert_eq!(v["multipliers"].as_array().unwrap().len(), 6);
    let csv = std::fs::read_to_string(out.join("section.csv")).unwrap();
    assert!(csv.starts_with("t,theta1"));
    let _ = std::fs::remove_dir_all(&out);
    let bad = Command::new(common::bin())
        .args([
            "stability",
            fig.to_str().unwrap(),
            "--section",
            "gamma9_dot",
            "--lyapunov-t",
            "0",
        ])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--section"));
}

#[test]
fn long_t_end_must_exceed_t_end() {
    let dir = std::env::temp_dir().join(format!("hydroring-long-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("bad.toml");
    std::fs::write(&p, "[system]\nn = 3\nepsilon = 0.1\nsprings = 1\nring = \"fixed\"\n[run]\nt_end = 100\nlong_t_end = 50\n").unwrap();
    let e = hydroring::harness::Scenario::load(&p)
        .unwrap_err()
        .to_string();
    assert!(e.contains("run.long_t_end"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
