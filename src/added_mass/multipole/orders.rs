//! Truncation orders: the convergence ratio of a pair, the automatic order per cylinder
//! (module doc of `multipole`, "Structure"; `docs/added_mass.md` §3) and the size limit of the
//! dense matrices.

use crate::error::{Error, Result};

/// Largest truncation order accepted (fixed or automatic).
pub const MAX_ORDER: usize = 200;

/// Target relative truncation error of [`Order::Auto`](crate::added_mass::Order::Auto) (relative to the largest `a_i²`).
pub const AUTO_TOLERANCE: f64 = 1e-12;

/// Largest memory of the dense series matrices (`B`, its factor and its inverse, each
/// `(2nN)²` doubles), checked before they are allocated.
pub const MAX_MATRIX_BYTES: f64 = 1e9;

/// `order` if the matrices of `n` cylinders at that order fit [`MAX_MATRIX_BYTES`].
pub(super) fn check_size(n: usize, order: usize) -> Result<usize> {
    check_modes(n, order, n * order).map(|()| order)
}

/// Whether the matrices for these per-cylinder orders fit [`MAX_MATRIX_BYTES`].
pub(super) fn check_orders(orders: &[usize]) -> Result<()> {
    let max = orders.iter().max().copied().unwrap_or(0);
    check_modes(orders.len(), max, orders.iter().sum())
}

/// Whether `modes = Σ N_k` modes of `n` cylinders (orders up to `order`) fit: the matrices
/// have dimension `2 modes`.
fn check_modes(n: usize, order: usize, modes: usize) -> Result<()> {
    let dim = 2.0 * modes as f64;
    let bytes = 3.0 * 8.0 * dim * dim;
    if bytes > MAX_MATRIX_BYTES {
        return Err(Error::Model {
            t: None,
            model: "multipole".into(),
            reason: format!(
                "{n} cylinders at order up to {order} need {:.1} GB of matrices, more than the \
                 limit of {:.1} GB (fewer cylinders or a lower order)",
                bytes / 1e9,
                MAX_MATRIX_BYTES / 1e9
            ),
        });
    }
    Ok(())
}

/// Geometric convergence ratio of the truncated series for the pair of circles with radii `a1`,
/// `a2` at centre distance `d > a1 + a2`: `q = e^(−2 ξ_min)`, `ξ_min = asinh(c / max(a1, a2))`,
/// `c² = [d² − (a1+a2)²][d² − (a1−a2)²]/(4d²)` (bipolar coordinates of the pair: the circles are
/// `ξ = ξ_1, −ξ_2` with foci at distance `a_i e^(−ξ_i)` from centre i). For equal radii
/// `cosh ξ = d/(2a)` and this is docs/model.md's `e^(−2ξ)`. For unequal radii the larger circle
/// (smaller `ξ`) sets the rate: its multipole coefficients decay like `e^(−ξ_i m)` and the
/// re-expanded field on it like `e^(−ξ_i n)`; the measured rate matches this, not `e^(−ξ_1−ξ_2)`
/// (see `docs/added_mass.md`).
pub fn pair_ratio(a1: f64, a2: f64, d: f64) -> f64 {
    if (d * d).is_infinite() {
        // d > 1e154 (d² overflows): q ≈ (a/d)² underflows to 0.
        return 0.0;
    }
    let c2 = (d * d - (a1 + a2).powi(2)) * (d * d - (a1 - a2).powi(2)) / (4.0 * d * d);
    let c = c2.max(0.0).sqrt();
    (-2.0 * (c / a1.max(a2)).asinh()).exp()
}

/// The slowest-converging pair: `(q, i, j)` with the largest [`pair_ratio`] (0-based indices),
/// `None` for fewer than two cylinders.
pub fn slowest_pair(centres: &[[f64; 2]], radii: &[f64]) -> Option<(f64, usize, usize)> {
    let mut best: Option<(f64, usize, usize)> = None;
    for i in 0..centres.len() {
        for j in i + 1..centres.len() {
            let d = (centres[j][0] - centres[i][0]).hypot(centres[j][1] - centres[i][1]);
            let q = pair_ratio(radii[i], radii[j], d);
            if best.is_none_or(|b| q > b.0) {
                best = Some((q, i, j));
            }
        }
    }
    best
}

/// Prefactor of the truncation-error bound `max |M_N − M| ≤ AUTO_PREFACTOR · q^N · max a_i²` used
/// by [`auto_order`]. Measured `max |M_N − M| / q^N`: ≤ 0.2 for pairs of any radius ratio, ≤ 2 for
/// rings of 3–8 cylinders, ≤ 2.8 for a cylinder surrounded by six at d/a = 2.1 (the most
/// neighbours a circle can have); 10 leaves a margin (`docs/added_mass.md`).
pub const AUTO_PREFACTOR: f64 = 10.0;

/// Smallest `N ≥ 2` with `AUTO_PREFACTOR · q^N ≤ AUTO_TOLERANCE` (infinite for `q ≥ 1`, NaN for NaN).
fn order_for_ratio(q: f64) -> f64 {
    order_at(q, AUTO_TOLERANCE)
}

/// Smallest `N ≥ 2` with `AUTO_PREFACTOR · q^N ≤ tolerance`.
pub(super) fn order_at(q: f64, tolerance: f64) -> f64 {
    if q <= 0.0 {
        2.0
    } else if q < 1.0 {
        ((tolerance / AUTO_PREFACTOR).ln() / q.ln()).ceil().max(2.0)
    } else {
        f64::INFINITY
    }
}

/// Relative coupling below which modes are left out of the velocity solve's preconditioner:
/// it inverts `B_ref` only on the modes `p ≤ L_k` with `AUTO_PREFACTOR · q_k^L_k ≤` this (fig. 7:
/// 14 of 24), the identity elsewhere, so it is off by the coupling of the modes left out, about
/// this much, next to the geometric change of ~4e-3 per iteration it already absorbs.
pub const PRECONDITIONER_TOLERANCE: f64 = 1e-6;

/// Automatic truncation order of the whole configuration: the largest of [`auto_orders`], i.e.
/// the order of the slowest pair ([`slowest_pair`]); 1 for a single cylinder (exact). Does not
/// check overlap.
pub fn auto_order(centres: &[[f64; 2]], radii: &[f64]) -> Result<usize> {
    let mut orders = Vec::new();
    auto_orders(centres, radii, &mut orders)?;
    Ok(orders.iter().copied().max().unwrap_or(1))
}

/// Automatic truncation orders per cylinder into `orders`: `N_k` is the smallest `N ≥ 2` with
/// `AUTO_PREFACTOR · q_k^N ≤ AUTO_TOLERANCE`, `q_k = max_{j≠k}` [`pair_ratio`] `(a_k, a_j, d_kj)`
/// (the slowest pair that contains cylinder k); `[1]` for a single cylinder (exact). A cylinder
/// far from every other needs fewer modes than the closest pair (fig. 7: 12 against 24,
/// `docs/added_mass.md` §3). An order beyond [`MAX_ORDER`] is an error naming the pair. Does not
/// check overlap.
pub fn auto_orders(centres: &[[f64; 2]], radii: &[f64], orders: &mut Vec<usize>) -> Result<()> {
    let n = centres.len();
    orders.clear();
    if n < 2 {
        orders.resize(n, 1);
        return Ok(());
    }
    // The slowest pair of each cylinder; `pair_ratio` is symmetric, so once per pair.
    let mut slowest = vec![(f64::NEG_INFINITY, 0); n];
    for k in 0..n {
        for j in k + 1..n {
            let d = (centres[j][0] - centres[k][0]).hypot(centres[j][1] - centres[k][1]);
            let r = pair_ratio(radii[k], radii[j], d);
            for (i, other) in [(k, j), (j, k)] {
                if r > slowest[i].0 || r.is_nan() {
                    slowest[i] = (r, other);
                }
            }
        }
    }
    for (k, &(q, jq)) in slowest.iter().enumerate() {
        let need = order_for_ratio(q);
        if need.is_nan() || need > MAX_ORDER as f64 {
            return Err(too_close(centres, radii, k.min(jq), k.max(jq), q, need));
        }
        orders.push(need as usize);
    }
    Ok(())
}

/// The error of an automatic order beyond [`MAX_ORDER`] for the pair `(i, j)` (0-based).
fn too_close(centres: &[[f64; 2]], radii: &[f64], i: usize, j: usize, q: f64, need: f64) -> Error {
    let d = (centres[j][0] - centres[i][0]).hypot(centres[j][1] - centres[i][1]);
    Error::Model {
        t: None,
        model: "multipole".into(),
        reason: format!(
            "auto order {need} exceeds {MAX_ORDER}: cylinders {} and {} nearly \
             touch (distance {d:.6}, a_{} + a_{} = {:.6}, ratio q = {q:.6})",
            i + 1,
            j + 1,
            i + 1,
            j + 1,
            radii[i] + radii[j]
        ),
    }
}
