//! Derivatives against central finite differences on seeded random configurations
//! (n = 2…6, unequal radii, fixed and free rings, deformable and locked).

mod common;

use common::{random_ring, rng};
use hydroring::added_mass::{AddedMass, Decoupled, FarField};
use hydroring::model::{RingKind, System};
use nalgebra::DMatrix;
use rand::Rng;
use std::sync::Arc;

const H: f64 = 1e-6;

fn rel_err(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).amax() / b.amax().max(a.amax()).max(1e-300)
}

#[test]
fn mass_matrix_derivatives_match_finite_differences() {
    let mut r = rng(20261213);
    let mut worst: f64 = 0.0;
    for n in 2..=6 {
        for kind in [RingKind::Free, RingKind::Fixed] {
            for trial in 0..3 {
                let (ring, q) = random_ring(&mut r, n, kind);
                for locked in [false, true] {
                    let model: Arc<dyn AddedMass> = Arc::new(FarField);
                    let sys = if locked {
                        System::locked(ring.clone(), model)
                    } else {
                        System::new(ring.clone(), model)
                    };
                    let q = sys.restrict(&q);
                    let dm = sys.mass_matrix_derivatives(&q).unwrap();
                    assert_eq!(dm.len(), sys.dof());
                    for k in 0..sys.dof() {
                        let (mut qp, mut qm) = (q.clone(), q.clone());
                        qp[k] += H;
                        qm[k] -= H;
                        let fd = (sys.mass_matrix(&qp).unwrap() - sys.mass_matrix(&qm).unwrap())
                            / (2.0 * H);
                        let scale = sys.mass_matrix(&q).unwrap().amax();
                        let err = (&dm[k] - &fd).amax() / scale;
                        worst = worst.max(err);
                        assert!(
                            err < 1e-8,
                            "n={n} {kind:?} locked={locked} trial={trial} k={k}: |dM - FD| / |M| = {err:e}"
                        );
                    }
                }
            }
        }
    }
    println!("worst relative FD mismatch of dM/dq: {worst:e}");
}

#[test]
fn far_field_derivatives_and_kinetic_gradient_match_finite_differences() {
    let mut r = rng(7);
    for n in 2..=6 {
        let (ring, q) = random_ring(&mut r, n, RingKind::Free);
        let c = ring.centres(&q);
        let (mut m, mut dm) = (DMatrix::zeros(0, 0), Vec::new());
        FarField
            .matrix_and_derivatives(&c, &ring.radii, &mut m, &mut dm)
            .unwrap();
        let v: Vec<f64> = (0..2 * n).map(|_| r.random_range(-1.0..1.0)).collect();
        let mut g = vec![0.0; 2 * n];
        FarField
            .kinetic_gradient(&c, &ring.radii, &v, &mut g)
            .unwrap();
        let vv = nalgebra::DVector::from_column_slice(&v);
        for cidx in 0..2 * n {
            let (mut cp, mut cm) = (c.clone(), c.clone());
            cp[cidx / 2][cidx % 2] += H;
            cm[cidx / 2][cidx % 2] -= H;
            let (mut mp, mut mm) = (DMatrix::zeros(0, 0), DMatrix::zeros(0, 0));
            FarField.matrix(&cp, &ring.radii, &mut mp).unwrap();
            FarField.matrix(&cm, &ring.radii, &mut mm).unwrap();
            let fd = (mp - mm) / (2.0 * H);
            let e = (&dm[cidx] - &fd).amax();
            assert!(e < 1e-8, "n={n} coordinate {cidx}: |dM_add - FD| = {e:e}");
            let quad = 0.5 * vv.dot(&(&dm[cidx] * &vv));
            assert!(
                (g[cidx] - quad).abs() < 1e-13 * (1.0 + quad.abs()),
                "kinetic gradient {cidx}: {} vs {quad}",
                g[cidx]
            );
        }
        assert!(rel_err(&m, &m.transpose()) < 1e-15, "M_add symmetric");
    }
}

#[test]
fn lagrangian_force_matches_finite_differences_of_l() {
    let mut r = rng(99);
    for n in 2..=6 {
        for kind in [RingKind::Free, RingKind::Fixed] {
            let (ring, q) = random_ring(&mut r, n, kind);
            for model in [
                Arc::new(FarField) as Arc<dyn AddedMass>,
                Arc::new(Decoupled),
            ] {
                for locked in [false, true] {
                    let sys = if locked {
                        System::locked(ring.clone(), model.clone())
                    } else {
                        System::new(ring.clone(), model.clone())
                    };
                    let q = sys.restrict(&q);
                    let qdot: Vec<f64> =
                        (0..sys.dof()).map(|_| r.random_range(-1.0..1.0)).collect();
                    let mut f = vec![0.0; sys.dof()];
                    sys.lagrangian_force(&q, &qdot, &mut f).unwrap();
                    for k in 0..sys.dof() {
                        let (mut qp, mut qm) = (q.clone(), q.clone());
                        qp[k] += H;
                        qm[k] -= H;
                        let fd = (sys.lagrangian(&qp, &qdot).unwrap()
                            - sys.lagrangian(&qm, &qdot).unwrap())
                            / (2.0 * H);
                        assert!(
                            (f[k] - fd).abs() < 1e-7 * (1.0 + fd.abs()),
                            "n={n} {kind:?} {} locked={locked} k={k}: dL/dq {} vs FD {fd}",
                            model.name(),
                            f[k]
                        );
                    }
                    // Hamilton's equations: q̇ = M⁻¹p and ṗ = ∂L/∂q at that q̇.
                    let p = sys.momentum(&q, &qdot).unwrap();
                    let y = [q.clone(), p].concat();
                    let mut dy = vec![0.0; y.len()];
                    sys.rhs(&y, &mut dy).unwrap();
                    let d = sys.dof();
                    for k in 0..d {
                        assert!((dy[k] - qdot[k]).abs() < 1e-12 * (1.0 + qdot[k].abs()));
                        assert!((dy[d + k] - f[k]).abs() < 1e-12 * (1.0 + f[k].abs()));
                    }
                }
            }
        }
    }
}

#[test]
fn fixed_ring_mass_matrix_matches_paper_formula() {
    // docs/model.md §3: on the ring the fixed-ring mass matrix is 2a_i² on the diagonal and
    // −ε² a_i² a_j² / (1 − cos(φ_i − φ_j)) off it.
    let mut r = rng(3);
    for n in 2..=6 {
        let (ring, q) = random_ring(&mut r, n, RingKind::Fixed);
        let sys = System::new(ring.clone(), Arc::new(FarField));
        let m = sys.mass_matrix(&q).unwrap();
        for i in 0..n {
            for j in 0..n {
                let (ai, aj) = (ring.radii[i], ring.radii[j]);
                let expect = if i == j {
                    2.0 * ai * ai
                } else {
                    let phi = |k: usize| ring.alpha[k] + ring.epsilon * q[k];
                    -ring.epsilon.powi(2) * ai * ai * aj * aj / (1.0 - (phi(i) - phi(j)).cos())
                };
                assert!(
                    (m[(i, j)] - expect).abs() < 1e-14 * (1.0 + expect.abs()),
                    "n={n} ({i},{j}): {} vs {expect}",
                    m[(i, j)]
                );
            }
        }
    }
}

#[test]
fn jacobian_matches_finite_differences_and_velocities() {
    let mut r = rng(11);
    for n in 2..=6 {
        for kind in [RingKind::Free, RingKind::Fixed] {
            let (ring, q) = random_ring(&mut r, n, kind);
            let jac = ring.jacobian(&q);
            for k in 0..ring.dof() {
                let (mut qp, mut qm) = (q.clone(), q.clone());
                qp[k] += H;
                qm[k] -= H;
                let (cp, cm) = (ring.centres(&qp), ring.centres(&qm));
                for i in 0..n {
                    for a in 0..2 {
                        let fd = (cp[i][a] - cm[i][a]) / (2.0 * H);
                        assert!(
                            (jac[(2 * i + a, k)] - fd).abs() < 1e-8,
                            "n={n} {kind:?} J[{},{k}]",
                            2 * i + a
                        );
                    }
                }
            }
            // M = Jᵀ (M_cyl + M_add) J, assembled independently through the dense J.
            let sys = System::new(ring.clone(), Arc::new(FarField));
            let mut madd = DMatrix::zeros(0, 0);
            FarField
                .matrix(&ring.centres(&q), &ring.radii, &mut madd)
                .unwrap();
            for i in 0..n {
                madd[(2 * i, 2 * i)] += ring.radii[i].powi(2);
                madd[(2 * i + 1, 2 * i + 1)] += ring.radii[i].powi(2);
            }
            let m = jac.transpose() * madd * &jac;
            assert!(
                rel_err(&sys.mass_matrix(&q).unwrap(), &m) < 1e-14,
                "n={n} {kind:?}"
            );
        }
    }
}
