//! The fixed-capacity fast path of `Rings` (`model::small_rings`, pairwise models) against the
//! general path (the 2 × 2-block assembly, Cholesky solve and the model's `kinetic_gradient`) on
//! seeded random states of several rings in one fluid: two free rings (its exact shape 6/10),
//! a free and a fixed ring (6/8), two fixed rings (6/6), and shapes on the capacity buckets
//! (three rings, unequal n, unequal radii). The general path is reached through a wrapper model
//! that hides its pairwise structure, so both run the same equations through different code.

use hydroring::added_mass::{AddedMass, Decoupled, FarField};
use hydroring::model::{Ring, RingKind, Rings};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;

mod common;
use common::{spaced_ring, Opaque};

/// `max |a − b| / max(‖b‖∞, 1)`.
fn rel(a: &[f64], b: &[f64]) -> f64 {
    let scale = b.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
        / scale
}

/// Rings of sizes `shape` (n, free?) placed side by side along x, 12 a between centres (close
/// enough for the pair terms across rings to matter, far enough for no contact).
fn rings(rng: &mut ChaCha8Rng, shape: &[(usize, bool)]) -> Vec<(Ring, [f64; 2])> {
    shape
        .iter()
        .enumerate()
        .map(|(k, &(n, free))| {
            let kind = if free {
                RingKind::Free
            } else {
                RingKind::Fixed
            };
            let centre = [12.0 * k as f64, rng.random_range(-2.0..2.0)];
            (spaced_ring(rng, n, kind), centre)
        })
        .collect()
}

/// A random state near the rest configuration: Θ small, free centres at their places.
fn state(rng: &mut ChaCha8Rng, parts: &[(Ring, [f64; 2])]) -> (Vec<f64>, Vec<f64>) {
    let (mut q, mut v) = (Vec::new(), Vec::new());
    for (ring, c) in parts {
        if ring.kind == RingKind::Free {
            q.extend([c[0], c[1]]);
            v.extend([rng.random_range(-0.5..0.5), rng.random_range(-0.5..0.5)]);
        }
        for _ in 0..ring.n {
            q.push(rng.random_range(-0.3..0.3));
            v.push(rng.random_range(-1.0..1.0));
        }
    }
    (q, v)
}

#[test]
fn the_fast_path_equals_the_general_path() {
    let shapes: [&[(usize, bool)]; 6] = [
        &[(3, true), (3, true)],
        &[(3, true), (3, false)],
        &[(3, false), (3, false)],
        &[(3, true), (4, true), (2, false)],
        &[(5, false), (3, true)],
        &[(4, true), (4, true), (3, true), (3, true)],
    ];
    let mut rng = ChaCha8Rng::seed_from_u64(22);
    let models: [Arc<dyn AddedMass>; 2] = [Arc::new(FarField), Arc::new(Decoupled)];
    let mut worst = [0.0f64; 3];
    for shape in shapes {
        for model in &models {
            for _ in 0..5 {
                let parts = rings(&mut rng, shape);
                let fast = Rings::new(parts.clone(), model.clone());
                let general = Rings::new(parts.clone(), Arc::new(Opaque(model.clone())));
                let (q, v) = state(&mut rng, &parts);
                let d = q.len();
                let p = general.momentum(&q, &v).unwrap();
                let y = [q.clone(), p.clone()].concat();
                let (mut a, mut b) = (vec![0.0; 2 * d], vec![0.0; 2 * d]);
                fast.rhs(&y, &mut a).unwrap();
                general.rhs(&y, &mut b).unwrap();
                let (mut fa, mut fb) = (vec![0.0; d], vec![0.0; d]);
                fast.lagrangian_force(&q, &v, &mut fa).unwrap();
                general.lagrangian_force(&q, &v, &mut fb).unwrap();
                let (mut va, mut vb) = (vec![0.0; d], vec![0.0; d]);
                fast.velocity(&q, &p, &mut va).unwrap();
                general.velocity(&q, &p, &mut vb).unwrap();
                let errs = [rel(&a, &b), rel(&fa, &fb), rel(&va, &vb)];
                for (w, e) in worst.iter_mut().zip(errs) {
                    *w = w.max(e);
                }
                // q̇ = M⁻¹ p recovers the rates the momenta were formed from.
                assert!(rel(&va, &v) < 1e-12, "{shape:?}: {va:?} vs {v:?}");
                fast.check_configuration(&q).unwrap();
            }
        }
    }
    println!(
        "fast vs general: rhs {:.1e}, force {:.1e}, velocity {:.1e}",
        worst[0], worst[1], worst[2]
    );
    // Round-off of O(10) terms of size ≤ 10 in a solve of condition ≤ 1e3.
    assert!(worst.iter().all(|&e| e < 1e-12), "{worst:?}");
}

#[test]
fn contact_falls_back_to_the_general_paths_error() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut parts = rings(&mut rng, &[(3, true), (3, true)]);
    // Ring 2 a copy of ring 1 at its place: every cylinder lies on one of the other ring.
    parts[1] = parts[0].clone();
    let sys = Rings::new(parts.clone(), Arc::new(FarField));
    let (q, _) = state(&mut rng, &parts);
    let err = sys.check_configuration(&q).unwrap_err().to_string();
    assert!(err.contains("ring 1") && err.contains("ring 2"), "{err}");
}
