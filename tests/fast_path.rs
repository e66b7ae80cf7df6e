//! The fixed-size fast path of `System` (small rings, pairwise models) against the general path
//! on seeded random configurations: n = 2…8, unequal radii, fixed and free rings, the coupled
//! (far-field), decoupled and locked variants. The general path is reached through a wrapper
//! model that hides its pairwise structure, so both run the same formulas through different code.

use hydroring::added_mass::{AddedMass, Decoupled, FarField};
use hydroring::model::{Ring, RingKind, System};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;

mod common;
use common::{spaced_ring, Opaque};

fn amax(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// `max |a − b| / max(‖b‖∞, floor)`. `floor` is the size of the terms that make up `b`, so
/// that a component that cancels to round-off (e.g. the torque on a locked fixed ring, zero by
/// symmetry) is compared with the terms it cancels from.
fn rel(a: &[f64], b: &[f64], floor: f64) -> f64 {
    let d = a
        .iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    d / amax(b).max(floor)
}

fn compare(fast: &System, general: &System, rng: &mut ChaCha8Rng, what: &str) {
    let d = fast.dof();
    let q: Vec<f64> = (0..d).map(|_| rng.random_range(-0.3..0.3)).collect();
    let qdot: Vec<f64> = (0..d).map(|_| rng.random_range(-1.0..1.0)).collect();
    let p = general.momentum(&q, &qdot).unwrap();
    let y = [q.clone(), p.clone()].concat();
    let (mut a, mut b) = (vec![0.0; 2 * d], vec![0.0; 2 * d]);
    fast.rhs(&y, &mut a).unwrap();
    general.rhs(&y, &mut b).unwrap();
    let kmax = amax(&fast.ring().springs);
    // ṗ is made of velocity² terms and spring forces.
    let force_scale = (amax(&b[..d]) * amax(&p)).max(kmax * amax(&q));
    assert!(
        rel(&a[..d], &b[..d], 0.0) <= 1e-13,
        "{what}: q̇ {a:?} vs {b:?}"
    );
    assert!(
        rel(&a[d..], &b[d..], force_scale) <= 1e-13,
        "{what}: ṗ {a:?} vs {b:?}"
    );
    let (mut va, mut vb) = (vec![0.0; d], vec![0.0; d]);
    fast.velocity(&q, &p, &mut va).unwrap();
    general.velocity(&q, &p, &mut vb).unwrap();
    assert!(rel(&va, &vb, 0.0) <= 1e-13, "{what}: velocity");
    let force_scale = (amax(&qdot) * amax(&p)).max(kmax * amax(&q));
    fast.lagrangian_force(&q, &qdot, &mut va).unwrap();
    general.lagrangian_force(&q, &qdot, &mut vb).unwrap();
    assert!(
        rel(&va, &vb, force_scale) <= 1e-13,
        "{what}: ∂L/∂q {va:?} vs {vb:?}"
    );
    fast.check_configuration(&q).unwrap();
    general.check_configuration(&q).unwrap();
    let inv = fast.invariants(&y, Some(&a[..d])).unwrap();
    let obs = general.observe(&q, &p).unwrap().total;
    let pairs = [(inv.energy, obs.energy), (inv.h, obs.h)];
    for (x, e) in pairs
        .into_iter()
        .chain(inv.px.zip(obs.px))
        .chain(inv.py.zip(obs.py))
    {
        assert!(
            (x - e).abs() <= 1e-13 * e.abs().max(1.0),
            "{what}: invariant {x} vs {e}"
        );
    }
}

#[test]
fn fast_path_matches_general_path_to_1e13() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let far: Arc<dyn AddedMass> = Arc::new(FarField);
    let dec: Arc<dyn AddedMass> = Arc::new(Decoupled);
    for n in 2..=8 {
        for kind in [RingKind::Free, RingKind::Fixed] {
            for _ in 0..5 {
                let ring = spaced_ring(&mut rng, n, kind);
                for (model, locked) in [(&far, false), (&dec, false), (&far, true)] {
                    let opaque: Arc<dyn AddedMass> = Arc::new(Opaque(model.clone()));
                    let (fast, general) = if locked {
                        (
                            System::locked(ring.clone(), model.clone()),
                            System::locked(ring.clone(), opaque),
                        )
                    } else {
                        (
                            System::new(ring.clone(), model.clone()),
                            System::new(ring.clone(), opaque),
                        )
                    };
                    let what = format!("n = {n} {kind:?} {} locked = {locked}", model.name());
                    compare(&fast, &general, &mut rng, &what);
                }
            }
        }
    }
}

/// Touching circles and an indefinite far-field `M_add` are still reported on the fast path
/// (the cheap sufficient test is inconclusive near contact and the full check decides): over a
/// scan of neighbour spacings of three unit circles both paths give the same verdict.
#[test]
fn fast_path_reports_overlap_and_indefinite_added_mass() {
    let far: Arc<dyn AddedMass> = Arc::new(FarField);
    let third = 2.0 * std::f64::consts::PI / 3.0;
    let (mut ok, mut err) = (0, 0);
    for k in 0..200 {
        let spacing = 1.9 + 0.005 * k as f64;
        let eps = 2.0 * (std::f64::consts::PI / 3.0).sin() / spacing;
        let ring = Ring::new(
            eps,
            vec![1.0; 3],
            vec![0.0, third, 2.0 * third],
            vec![1.0; 3],
            RingKind::Fixed,
        )
        .unwrap();
        let fast = System::new(ring.clone(), far.clone());
        let general = System::new(ring, Arc::new(Opaque(far.clone())));
        let q = vec![0.0; 3];
        let (a, b) = (
            fast.check_configuration(&q),
            general.check_configuration(&q),
        );
        assert_eq!(format!("{a:?}"), format!("{b:?}"), "spacing {spacing}");
        if a.is_ok() {
            ok += 1;
        } else {
            err += 1;
        }
    }
    assert!(
        ok > 0 && err > 0,
        "scan should cross the boundary: {ok} ok, {err} errors"
    );
}
