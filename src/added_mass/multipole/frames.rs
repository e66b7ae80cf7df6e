//! Rotations between configurations: `B(R_φ X) = D_φ B(X) D_φᵀ` (module doc of `multipole`,
//! "Solve, reuse and cost"), the best rotation between two sets of centres, and the rotation of
//! modes and of Cartesian pairs.

use super::coupling::Coupling;
use faer::{c64, Mat};

/// Best rotation `u = e^(iφ)` taking the pair vectors of `reference` onto those of `centres`,
/// `φ = arg Σ_kj d_kj conj(d_kj,ref) / |d_kj,ref|⁴` (near pairs dominate), and the remaining
/// change `max_kj |d_kj − u d_kj,ref| / |d_kj,ref|`.
pub(super) fn rotation_between(centres: &[[f64; 2]], reference: &[[f64; 2]]) -> (c64, f64) {
    let r = reference;
    let pairs = || {
        (0..centres.len()).flat_map(move |k| {
            (k + 1..centres.len()).map(move |j| {
                let d = c64::new(centres[k][0] - centres[j][0], centres[k][1] - centres[j][1]);
                let e = c64::new(r[k][0] - r[j][0], r[k][1] - r[j][1]);
                (d, e)
            })
        })
    };
    let mut acc = c64::new(0.0, 0.0);
    for (d, e) in pairs() {
        let e2 = e.re * e.re + e.im * e.im;
        acc += d * e.conj() * (1.0 / (e2 * e2));
    }
    let norm = acc.re.hypot(acc.im);
    let u = if norm > 0.0 {
        c64::new(acc.re / norm, acc.im / norm)
    } else {
        c64::new(1.0, 0.0)
    };
    let mut change: f64 = 0.0;
    for (d, e) in pairs() {
        let g = d - u * e;
        change = change.max(g.re.hypot(g.im) / e.re.hypot(e.im));
    }
    (u, change)
}

/// `e^(i p φ)`, `p = 1..=count`, for the rotation `u = e^(iφ)` into `rot`.
pub(super) fn rotation_powers(u: c64, count: usize, rot: &mut Vec<c64>) {
    rot.clear();
    let mut z = u;
    for _ in 0..count {
        rot.push(z);
        z *= u;
    }
}

/// Rotate every mode-`p` pair of `x` (layout of `cp`) by `rot[p−1]` (`inverse`: by its
/// conjugate).
pub(super) fn rotate_modes(cp: &Coupling, rot: &[c64], x: &mut Mat<f64>, inverse: bool) {
    for col in 0..x.ncols() {
        let c = x.col_as_slice_mut(col);
        for k in 0..cp.n {
            let block = &mut c[2 * cp.offsets[k]..2 * cp.offsets[k + 1]];
            for (z, v) in rot.iter().zip(block.chunks_exact_mut(2)) {
                let z = if inverse { z.conj() } else { *z };
                let r = z * c64::new(v[0], v[1]);
                (v[0], v[1]) = (r.re, r.im);
            }
        }
    }
}

/// `max_kj |d_kj − d'_kj| / |d'_kj|` between two configurations (no rotation).
pub(super) fn pair_change(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    let mut change: f64 = 0.0;
    for k in 0..a.len() {
        for j in k + 1..a.len() {
            let (dx, dy) = (a[k][0] - a[j][0], a[k][1] - a[j][1]);
            let (ex, ey) = (b[k][0] - b[j][0], b[k][1] - b[j][1]);
            change = change.max((dx - ex).hypot(dy - ey) / ex.hypot(ey));
        }
    }
    change
}

/// Rotate every 2-vector of `v` by `u = e^(iφ)` (`inverse`: by `−φ`).
pub(super) fn rotate_pairs(u: c64, v: &mut [f64], inverse: bool) {
    let u = if inverse { u.conj() } else { u };
    for z in v.chunks_exact_mut(2) {
        let w = u * c64::new(z[0], z[1]);
        (z[0], z[1]) = (w.re, w.im);
    }
}
