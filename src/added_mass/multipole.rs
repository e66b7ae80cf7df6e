//! Exact added mass of n circular cylinders by the multipole series (docs/model.md §3, "Added mass,
//! exact: multipole series"), truncated at `N` modes per cylinder, with the exact derivatives of
//! the **truncated** matrix with respect to every centre coordinate. Units ρπa² (radii in units
//! of the reference radius). Formulas and the auto-order rule: `docs/added_mass.md`.
//!
//! # The linear system
//!
//! Potential `w(z) = Σ_j Σ_{m=1..N} c_jm a_j^m (z − z_j)^(−m)`. The boundary condition on cylinder
//! k, matched mode by mode (`n = 1..N`), reads
//!
//! `c_kn − Σ_{j≠k} Σ_m K_{(k,n),(j,m)} conj(c_jm) = −U_k a_k δ_n1`,
//! `K_{(k,n),(j,m)} = (−1)^n C(m+n−1, n) a_j^m a_k^n / conj(d_kj)^(m+n)`, `d_kj = z_k − z_j`.
//!
//! With `c = x + iy` this is the real system `A [x; y] = rhs`, `A = I − K̂`,
//! `K̂ = [[Kr, Ki], [Ki, −Kr]]` (unknowns interleaved `(x_kn, y_kn)` in the code), solved for the
//! `2n` unit-velocity right-hand sides. The impulse
//! `P_k = −a_k (2 c_k1 + a_k U_k)` gives `M_(kα),(lβ) = −2 a_k [c_k1^(lβ)]_α − a_k² δ_kl δ_αβ`.
//!
//! # Derivatives
//!
//! `K_{(k,n),(j,m)} = (m/n) K_{(j,m),(k,n)}`, so with `S = diag(n)` the matrix `SK` is (complex)
//! symmetric and `Aᵀ = Ŝ A Ŝ⁻¹`: the adjoint solutions are the forward solutions rescaled, and
//! no extra solve is needed. Differentiating `A c = rhs` (`∂c = −A⁻¹ (∂A) c`) and contracting with
//! the adjoint gives, for the `nN × 2n` complex solution matrix `C`,
//!
//! `∂M/∂X = 2 Re(Cᵀ S conj(∂K) C)`.
//!
//! Only the blocks `(p, j)` and `(j, p)` of `K` depend on `z_p`, and holomorphically
//! (`conj(K_pj) ∝ d_pj^−(m+n)`), so with `G_pj = S ∂conj(K_pj)/∂x_p`
//! (`(G_pj)_nm = −n (m+n) conj(K_pj)_nm / d_pj`, and `G_jp = −G_pjᵀ`):
//!
//! `Y_p = Σ_{j≠p} G_pj C_j`, `Z_p = C_pᵀ Y_p + (C_pᵀ Y_p)ᵀ`,
//! `∂M/∂x_p = 2 Re Z_p`, `∂M/∂y_p = −2 Im Z_p`.
//!
//! The kinetic gradient `g = ½ Vᵀ (∂M/∂X) V` contracts with `c(V) = C V` first:
//! `t_pj = 2 c_pᵀ G_pj c_j`, `g_(x_p) = Σ_j Re t_pj`, `g_(y_p) = −Σ_j Im t_pj` (`t_jp = −t_pj`).
//!
//! # Structure
//!
//! Cylinder `k` carries `N_k` modes ([`auto_orders`]: from its own slowest pair; all equal for a
//! fixed order); the derivation above holds for any such truncation. With
//! `H_pm = C(m+p−1, p) √(p/m)` (a fixed real symmetric matrix), `P = (−a_k u)^p`,
//! `Q = (a_j u)^m`, `u = 1/d_kj`, the symmetrised coupling block is
//! `(K̃ x)_k = Σ_{j≠k} conj(P ∘ H (Q ∘ x_j))`: one real `N_k × N_j` by `N_j × 4n` product per
//! ordered pair, no dense matrix.
//!
//! # Solve, reuse and cost
//!
//! The code solves the symmetrised system `B = Ŝ^½ A Ŝ^−½ = I − K̃` (real symmetric positive
//! definite, eigenvalues `1 ± λ(K̂)`) by Cholesky, and keeps the explicit inverse of the last
//! factorised configuration. A nearby configuration (up to a rotation `φ`, under which
//! `B(R_φ X) = D_φ B(X) D_φᵀ` exactly) is solved by iterative refinement
//! `x ← x + D_φ B_ref⁻¹ D_φᵀ (rhs − B x)` from an affine combination of the recent solutions, to
//! the residual floor of a fresh solve, the residual by the structured product above; otherwise,
//! or if that does not converge quickly, `B` is assembled and factorised afresh ([`Reuse`],
//! `docs/added_mass.md` §2a). The state belongs to the instance (no thread-local or global
//! cache), so a run's numbers depend only on its own evaluations.
//!
//! [`AddedMass::matrix`] stops refining the `2n` columns once the stationary estimate
//! `M_add = 2 (Rᵀ x + xᵀ r) − a²` (`r = R − B x`, error `2 rᵀ B⁻¹ r`) is at round-off, about
//! the square root of the floor; [`AddedMass::kinetic_gradient`] then finishes only the one
//! column `x V` to the floor, and the derivatives finish all `2n`.
//!
//! # Velocity solve
//!
//! The equations of motion need `M_add` only through `(base + Jᵀ M_add J) v = p` and, at
//! `V = J v`, `M_add V` and the kinetic gradient ([`AddedMass::solve_velocity`]). With
//! `y = B⁻¹ R V` the unknowns `(v, y)` solve the bordered system
//! `B y − R J v = 0`, `(base − Jᵀ a² J) v + 2 Jᵀ Rᵀ y = p`, whose Schur complement in `v` is the
//! mass matrix. Rotated onto the reference (`X' = R_−φ X`, `J' = Rot_−φ J`: `v` unchanged,
//! `M_add V` and the gradient rotate back), it is solved by defect correction with the exact
//! block factorisation of the same system with `B_ref` in place of `B(X')`: `z = B_ref⁻¹ r₁`,
//! `δv = S̃⁻¹ (r₂ − 2 J'ᵀ Rᵀ z)` with `S̃ = base + J'ᵀ M_ref J'`, `δy = z + W J' δv`,
//! `W = B_ref⁻¹ R`, until both residuals reach their round-off floors. It contracts like the
//! refinement above but on one column: per iteration one structured residual and one `D × D`
//! product with a vector (in single precision: a preconditioner; the correction is accumulated
//! in double precision, so the floor is the double one). The Newton iterates of implicit
//! methods start from a recent solve that is closer than the reference.
//!
//! # Positive definiteness
//!
//! The eigenvalues of `B` are `1 ± λ` (`docs/added_mass.md` §2a), so
//! `λmax(B) < 2` makes `B` positive definite and `M_add = 2 Rᵀ B⁻¹ R − a² ⪰ (2/λmax − 1) a²`
//! positive definite. [`AddedMass::certifies_positive`] bounds
//! `λmax(B(X)) ≤ 2 − 1/‖B_ref⁻¹‖∞ + ‖K̃(X') − K̃_ref‖_F` from the pair powers, so the per-step
//! check forms no matrix.
//!
//! With `D = 2 Σ N_k`: a residual costs `4n Σ_{k≠j} N_k N_j` flops per column, a refinement
//! iteration one more `D²` product per column, a factorisation with inverse `≈ D³/2`
//! multiply-adds plus the `O(D²)` assembly, the derivatives one complex `ΣN × ΣN` by `ΣN × 2n`
//! product, the kinetic gradient `O(Σ N_k N_j)`. A change of the automatic orders along a run
//! re-indexes the reference inverse instead of refactorising (`Workspace::rebase`).

use super::{check_overlap, zeroed, AddedMass, Order, VelocityOutput, VelocityProblem};
use crate::error::{Error, Result};
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt;
use faer::linalg::matmul::matmul;
use faer::{c64, Accum, Mat, MatMut, MatRef, Par};
use nalgebra::{DMatrix, DVector};
use std::sync::Mutex;

/// Largest truncation order accepted (fixed or automatic).
pub const MAX_ORDER: usize = 200;

/// Target relative truncation error of [`Order::Auto`] (relative to the largest `a_i²`).
pub const AUTO_TOLERANCE: f64 = 1e-12;

/// Exact added mass by the multipole series, truncated at `order` modes per cylinder.
///
/// Works for any number of non-overlapping circles of any radii at any positions. Touching or
/// overlapping circles give [`Error::Overlap`]; a fixed order outside `1..=MAX_ORDER`, or an
/// automatic order that would exceed [`MAX_ORDER`] (cylinders nearly touching), gives
/// [`Error::Input`] with key `order`.
///
/// Each instance owns its evaluation state (the factorisation reused between nearby
/// configurations, see [`Reuse`]): results depend only on the sequence of calls made on this
/// instance, never on other instances or on threads. [`Clone`] gives a copy with fresh state;
/// [`super::by_name`] returns a new instance per call (one per run).
///
/// Reference: docs/model.md §3; `docs/added_mass.md`.
#[derive(Default)]
pub struct Multipole {
    /// Truncation order; default [`Order::Auto`] (error below [`AUTO_TOLERANCE`]).
    pub order: Order,
    /// Reuse of factorisations between evaluations; default [`Reuse::default`].
    pub reuse: Reuse,
    state: Mutex<Workspace>,
}

/// The parameters only (order, reuse), not the evaluation state: what identifies the model's
/// numbers (the harness deduplicates runs by it).
impl std::fmt::Debug for Multipole {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Multipole")
            .field("order", &self.order)
            .field("reuse", &self.reuse)
            .finish()
    }
}

impl Clone for Multipole {
    fn clone(&self) -> Self {
        Multipole::with_reuse(self.order, self.reuse)
    }
}

impl PartialEq for Multipole {
    fn eq(&self, other: &Self) -> bool {
        self.order == other.order && self.reuse == other.reuse
    }
}

/// When an evaluation reuses the factorisation of an earlier configuration (module doc,
/// "Reuse between evaluations"). Every field documents its default; `Default` matches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reuse {
    /// Reuse at all (default true). `false`: a fresh factorisation at every new configuration.
    pub enabled: bool,
    /// Largest configuration change `N · max_kj |d_kj − e^(iφ) d_kj,ref| / |d_kj,ref|` (after
    /// the best rotation `φ`) at which the reference factorisation is tried (default 0.5; the
    /// refinement's contraction per iteration is about this change / 17, measured on fig. 7;
    /// with the velocity solve and its low-order preconditioner 0.5 beats 0.25 by 5–9 % on
    /// figs. 5 and 7, RK45 and Gauss4).
    pub max_change: f64,
    /// Refinement iterations allowed before refactorising at the current configuration
    /// (default 8).
    pub max_iterations: usize,
    /// An evaluation that needed more than this many iterations makes the next one refactorise
    /// (default 4; an iteration costs about a sixth of a factorisation with its inverse, measured
    /// on fig. 7).
    pub refactor_iterations: usize,
    /// A velocity solve ([`AddedMass::solve_velocity`]) that needed more than this many
    /// iterations makes the next one refactorise (default 8; the bordered iteration goes to
    /// round-off from a zeroth-order start).
    pub refactor_velocity_iterations: usize,
}

impl Default for Reuse {
    fn default() -> Self {
        Reuse {
            enabled: true,
            max_change: 0.5,
            max_iterations: 8,
            refactor_iterations: 4,
            refactor_velocity_iterations: 8,
        }
    }
}

/// Counters of one instance (for benchmarks and reports): evaluations at a new configuration,
/// fresh factorisations among them, refinement iterations in total.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ReuseStats {
    /// Evaluations at a new configuration.
    pub solves: usize,
    /// Fresh factorisations among them.
    pub factorisations: usize,
    /// Refinement iterations of the `2n` unit-velocity systems in total.
    pub iterations: usize,
    /// Refinement iterations of the velocity column of a kinetic gradient after
    /// [`AddedMass::matrix`] in total.
    pub vector_iterations: usize,
    /// Velocity solves: calls of [`AddedMass::solve_velocity`] and
    /// [`AddedMass::velocity_products`].
    pub velocity_solves: usize,
    /// Their iterations in total (bordered, and single-column).
    pub velocity_iterations: usize,
}

impl Multipole {
    /// The multipole model with the given truncation order (default reuse).
    pub fn new(order: Order) -> Self {
        Multipole::with_reuse(order, Reuse::default())
    }

    /// The multipole model with the given order and reuse policy.
    pub fn with_reuse(order: Order, reuse: Reuse) -> Self {
        Multipole {
            order,
            reuse,
            state: Mutex::new(Workspace::default()),
        }
    }

    /// Counters since construction.
    pub fn stats(&self) -> ReuseStats {
        self.lock().stats
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Workspace> {
        // A panic while holding the lock leaves at worst a stale cache key: clear it.
        self.state.lock().unwrap_or_else(|p| {
            let mut g = p.into_inner();
            g.key.clear();
            g.reference.clear();
            g
        })
    }

    /// Largest truncation order over the cylinders at this configuration (checks overlap first).
    pub fn order_for(&self, centres: &[[f64; 2]], radii: &[f64]) -> Result<usize> {
        check_overlap(centres, radii)?;
        match self.order {
            Order::Fixed(n) if (1..=MAX_ORDER).contains(&n) => Ok(n),
            Order::Fixed(n) => Err(Error::input(
                "added-mass",
                "order",
                format!("multipole order {n} outside 1..={MAX_ORDER}"),
            )),
            Order::Auto => auto_order(centres, radii),
        }
        .and_then(|order| check_size(centres.len(), order))
    }
}

/// Largest memory of the dense series matrices (`B`, its factor and its inverse, each
/// `(2nN)²` doubles), checked before they are allocated.
pub const MAX_MATRIX_BYTES: f64 = 1e9;

/// `order` if the matrices of `n` cylinders at that order fit [`MAX_MATRIX_BYTES`].
fn check_size(n: usize, order: usize) -> Result<usize> {
    check_modes(n, order, n * order).map(|()| order)
}

/// Whether the matrices for these per-cylinder orders fit [`MAX_MATRIX_BYTES`].
fn check_orders(orders: &[usize]) -> Result<()> {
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
fn order_at(q: f64, tolerance: f64) -> f64 {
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
/// The configuration-dependent structure of the symmetrised system `B = I − K̃` (module doc,
/// "Structure"): modes per cylinder, the fixed real matrix `H`, and the powers of every ordered
/// pair. `K̃` is applied from these in `O(Σ_{k≠j} N_k N_j)` per right-hand side without forming
/// `B`; `B` itself is assembled only for a factorisation.
#[derive(Default)]
struct Coupling {
    n: usize,
    /// Modes `N_k` per cylinder and offsets `o_k = Σ_{l<k} N_l` (length n + 1, complex index).
    orders: Vec<usize>,
    offsets: Vec<usize>,
    /// `max_k N_k`: the tables below are for this order.
    nmax: usize,
    /// `C(s, t)` for `s < 2 nmax`, `t ≤ nmax`, row-major with stride `nmax + 1`.
    binom: Vec<f64>,
    /// `H_pm = C(m+p−1, p) √(p/m)` (symmetric) for `p, m = 1..=nmax`, stored 0-based, stride `nmax`.
    h: Vec<f64>,
    /// `D_rm = (m+r) C(m+r−1, r)` for `r, m = 1..=nmax`, stored like `h` (derivatives).
    d: Vec<f64>,
    table_order: usize,
    /// For the ordered pair `(k, j)` at `2 (k n + j) (nmax + 1)`: `(−a_k u)^p`, then `(a_j u)^m`,
    /// `p, m = 0..=nmax`, `u = 1/d_kj`; `conj(K_kj)_pm = C(m+p−1, p) (−a_k u)^p (a_j u)^m`.
    powers: Vec<c64>,
    /// `u = 1/d_kj` at `k n + j`.
    inv_d: Vec<c64>,
}

impl Coupling {
    /// Total complex unknowns `Σ N_k`.
    fn modes(&self) -> usize {
        self.offsets[self.n]
    }

    /// Tables for `nmax` (Pascal's rule), unless they are already for it.
    fn tables(&mut self) {
        let nn = self.nmax;
        if self.table_order == nn {
            return;
        }
        let w = nn + 1;
        self.binom.clear();
        self.binom.resize(2 * nn * w, 0.0);
        for s in 0..2 * nn {
            self.binom[s * w] = 1.0;
            for t in 1..=s.min(nn) {
                let up = if t < s {
                    self.binom[(s - 1) * w + t]
                } else {
                    0.0
                };
                self.binom[s * w + t] = self.binom[(s - 1) * w + t - 1] + up;
            }
        }
        self.h.clear();
        self.h.resize(nn * nn, 0.0);
        self.d.clear();
        self.d.resize(nn * nn, 0.0);
        for p in 1..=nn {
            for m in 1..=nn {
                let b = self.binom[(m + p - 1) * w + p];
                self.h[(p - 1) * nn + m - 1] = b * (p as f64 / m as f64).sqrt();
                self.d[(p - 1) * nn + m - 1] = b * (m + p) as f64;
            }
        }
        self.table_order = nn;
    }

    /// Orders, offsets, tables and pair powers at this configuration.
    fn set(&mut self, orders: &[usize], centres: &[[f64; 2]], radii: &[f64]) {
        let n = centres.len();
        self.n = n;
        self.orders.clear();
        self.orders.extend_from_slice(orders);
        self.offsets.clear();
        self.offsets.push(0);
        for (k, nk) in orders.iter().enumerate() {
            self.offsets.push(self.offsets[k] + nk);
        }
        self.nmax = orders.iter().copied().max().unwrap_or(1);
        self.tables();
        let w = self.nmax + 1;
        self.powers.resize(2 * n * n * w, c64::new(0.0, 0.0));
        self.inv_d.resize(n * n, c64::new(0.0, 0.0));
        for k in 0..n {
            for j in (0..n).filter(|&j| j != k) {
                let u = inv_distance(centres, k, j);
                self.inv_d[k * n + j] = u;
                let (bk, bj) = (-u * radii[k], u * radii[j]);
                let base = 2 * (k * n + j) * w;
                let (pk, pj) = self.powers[base..base + 2 * w].split_at_mut(w);
                let (mut zk, mut zj) = (c64::new(1.0, 0.0), c64::new(1.0, 0.0));
                for (a, b) in pk.iter_mut().zip(pj.iter_mut()) {
                    (*a, *b) = (zk, zj);
                    zk *= bk;
                    zj *= bj;
                }
            }
        }
    }

    /// `(o_k, N_k, o_j, N_j)`: where the modes of cylinders `k` and `j` start, and how many.
    fn extents(&self, k: usize, j: usize) -> (usize, usize, usize, usize) {
        let (o, n) = (&self.offsets, &self.orders);
        (o[k], n[k], o[j], n[j])
    }

    /// `((−a_k u)^p, (a_j u)^m)`, `p, m = 0..=nmax`, of the ordered pair `(k, j)`.
    fn pair(&self, k: usize, j: usize) -> (&[c64], &[c64]) {
        let w = self.nmax + 1;
        let base = 2 * (k * self.n + j) * w;
        self.powers[base..base + 2 * w].split_at(w)
    }

    /// `out += K̃ x` for every column (`B = I − K̃`, interleaved rows): for each ordered pair,
    /// `(K̃ x)_k += conj(P ∘ H (Q ∘ x_j))` with `P = (−a_k u)^p`, `Q = (a_j u)^m` (module doc): one
    /// real `N_k × N_j` by `N_j × 4n` product per pair. `t`, `s`: scratch.
    fn add_coupled(&self, x: &Mat<f64>, out: &mut Mat<f64>, t: &mut Vec<f64>, s: &mut Vec<f64>) {
        let (nc, hs) = (x.ncols(), self.nmax);
        let w = 2 * nc;
        // `t`, `s`: column-major `nmax × 2nc`, columns (re, im) per right-hand side.
        t.resize(hs * w, 0.0);
        s.resize(hs * w, 0.0);
        for k in 0..self.n {
            for j in (0..self.n).filter(|&j| j != k) {
                let (pk, pj) = self.pair(k, j);
                let (ok, nk, oj, nj) = self.extents(k, j);
                for c in 0..nc {
                    let col = &x.col_as_slice(c)[2 * oj..2 * (oj + nj)];
                    let (tr, ti) = t[2 * c * hs..(2 * c + 2) * hs].split_at_mut(hs);
                    for (m, z) in col.chunks_exact(2).enumerate() {
                        let v = pj[m + 1] * c64::new(z[0], z[1]);
                        (tr[m], ti[m]) = (v.re, v.im);
                    }
                }
                let h = MatRef::from_column_major_slice_with_stride(&self.h, nk, nj, hs);
                let tv = MatRef::from_column_major_slice_with_stride(t, nj, w, hs);
                let sv = MatMut::from_column_major_slice_with_stride_mut(s, nk, w, hs);
                matmul(sv, Accum::Replace, h, tv, 1.0, Par::Seq);
                for c in 0..nc {
                    let col = &mut out.col_as_slice_mut(c)[2 * ok..2 * (ok + nk)];
                    let (sr, si) = s[2 * c * hs..(2 * c + 2) * hs].split_at(hs);
                    for (p, z) in col.chunks_exact_mut(2).enumerate() {
                        let v = pk[p + 1] * c64::new(sr[p], si[p]);
                        z[0] += v.re;
                        z[1] -= v.im;
                    }
                }
            }
        }
    }

    /// The dense `B` (both triangles) into `b`, resized to `2 Σ N_k`.
    fn assemble(&self, b: &mut Mat<f64>) {
        let dim = 2 * self.modes();
        ensure(b, dim, dim);
        b.fill(0.0);
        for i in 0..dim {
            b[(i, i)] = 1.0;
        }
        let hs = self.nmax;
        for k in 0..self.n {
            for j in (0..self.n).filter(|&j| j != k) {
                let (pk, pj) = self.pair(k, j);
                let (ok, nk, oj, nj) = self.extents(k, j);
                for m in 0..nj {
                    let col = 2 * (oj + m);
                    for p in 0..nk {
                        // conj(K̃)_pm = e; the 2 × 2 block is [[−e.re, e.im], [e.im, e.re]].
                        let e = pk[p + 1] * pj[m + 1] * self.h[p * hs + m];
                        let row = 2 * (ok + p);
                        b[(row, col)] = -e.re;
                        b[(row + 1, col)] = e.im;
                        b[(row, col + 1)] = e.im;
                        b[(row + 1, col + 1)] = e.re;
                    }
                }
            }
        }
    }

    /// `G_pj = S ∂conj(K_pj)/∂x_p` into the `(p, j)` block of `g` (module doc, "Derivatives").
    fn derivative_block(&self, p: usize, j: usize, g: &mut Mat<c64>) {
        let (pk, pj) = self.pair(p, j);
        let u = self.inv_d[p * self.n + j];
        let hs = self.nmax;
        let (op, np, oj, nj) = self.extents(p, j);
        for m in 1..=nj {
            let um = pj[m] * u;
            for r in 1..=np {
                let s = -(r as f64) * self.d[(r - 1) * hs + m - 1];
                g[(op + r - 1, oj + m - 1)] = pk[r] * um * s;
            }
        }
    }
}

/// One block of columns of the symmetrised system `B x = rhs` (`2 Σ N_k` rows each): the
/// right-hand sides, the iterate, its residual and preconditioner scratch.
struct Columns {
    rhs: Mat<f64>,
    x: Mat<f64>,
    r: Mat<f64>,
    tmp: Mat<f64>,
}

impl Columns {
    fn new() -> Self {
        let z = || Mat::zeros(0, 0);
        Columns {
            rhs: z(),
            x: z(),
            r: z(),
            tmp: z(),
        }
    }

    /// Zeroed `rows × cols` matrices (when the shape changes, or always with `reset`).
    fn shape(&mut self, rows: usize, cols: usize, reset: bool) {
        if reset || self.x.nrows() != rows || self.x.ncols() != cols {
            for m in [&mut self.rhs, &mut self.x, &mut self.r, &mut self.tmp] {
                *m = Mat::zeros(rows, cols);
            }
        }
    }

    /// `r = rhs − B x = rhs − x + K̃ x` (structured product, no dense `B`). `t`, `s`: scratch.
    fn residual(&mut self, cp: &Coupling, t: &mut Vec<f64>, s: &mut Vec<f64>) {
        self.r.copy_from(&self.rhs);
        for c in 0..self.r.ncols() {
            let (r, x) = (self.r.col_as_slice_mut(c), self.x.col_as_slice(c));
            r.iter_mut().zip(x).for_each(|(r, x)| *r -= x);
        }
        cp.add_coupled(&self.x, &mut self.r, t, s);
    }

    /// `x += D_φ B_ref⁻¹ D_φᵀ r` (`r` is overwritten), `rot[p−1] = e^(i p φ)`.
    fn precondition(&mut self, cp: &Coupling, inv: &Mat<f64>, rot: &[c64]) {
        let rotated = !rot.iter().all(|z| z.re == 1.0 && z.im == 0.0);
        if rotated {
            rotate_modes(cp, rot, &mut self.r, true);
        }
        matmul(
            self.tmp.as_mut(),
            Accum::Replace,
            inv.as_ref(),
            self.r.as_ref(),
            1.0,
            Par::Seq,
        );
        if rotated {
            rotate_modes(cp, rot, &mut self.tmp, false);
        }
        for col in 0..self.x.ncols() {
            let (x, t) = (self.x.col_as_slice_mut(col), self.tmp.col_as_slice(col));
            x.iter_mut().zip(t).for_each(|(x, t)| *x += t);
        }
    }
}

/// Which block of columns [`Workspace::refine`] iterates: the `2n` unit-velocity systems, or
/// the one system of the current velocity (kinetic gradient).
#[derive(Clone, Copy, PartialEq)]
enum Block {
    All,
    One,
}

/// Per-instance state: the structure of the last configuration, the reference factorisation
/// (explicit inverse of `B`) and the solutions.
struct Workspace {
    /// `[order spec, n, centres bits…, radii bits…]` of the solutions below; empty = none.
    key: Vec<u64>,
    /// Orders at the configuration being solved (scratch of the order rule).
    orders: Vec<usize>,
    coupling: Coupling,
    /// Cholesky factor scratch, and `B⁻¹` at the reference configuration (both triangles).
    chol: Mat<f64>,
    inv: Mat<f64>,
    /// The velocity solve's preconditioner: the inverse of `B_ref` on its first `pre_orders[k]`
    /// modes per cylinder ([`PRECONDITIONER_TOLERANCE`]), in single precision (the iteration
    /// corrects in double precision, so it still converges to the double-precision floor).
    pre32: Mat<f32>,
    pre_orders: Vec<usize>,
    /// Factorisation scratch.
    mem: MemBuffer,
    /// Centres, radii and orders of the reference factorisation; empty = none.
    reference: Vec<[f64; 2]>,
    ref_radii: Vec<f64>,
    ref_orders: Vec<usize>,
    /// Orders at the last factorisation (`ref_orders` follows [`Workspace::rebase`]).
    fact_orders: Vec<usize>,
    /// `‖B‖∞` and `‖B⁻¹‖∞` at the reference configuration (scales of the residual tests).
    ref_norm: f64,
    inv_norm: f64,
    /// Iterations the last solve of the `2n` systems, and the last velocity solve, needed.
    last_iterations: usize,
    last_velocity_iterations: usize,
    /// Scaled solutions `B_ref⁻¹ R` of the `2n` unit-velocity systems at the reference, and
    /// `M_add` there (`2n × 2n`, column-major).
    w_ref: Mat<f64>,
    m_ref: Vec<f64>,
    /// Pair powers of the reference configuration (as `Coupling::powers`), for
    /// [`Workspace::certify`].
    ref_powers: Vec<c64>,
    /// Recent velocity solves, oldest first (cleared when the orders change).
    warm: std::collections::VecDeque<Warm>,
    /// Velocity-solve scratch ([`Workspace::bordered`]).
    bordered: Bordered,
    /// `e^(i p φ)`, `p = 1..=nmax`: the rotation `φ` from the reference configuration to the
    /// current one (`B(R_φ X) = D_φ B(X) D_φᵀ`, module doc).
    rot: Vec<c64>,
    /// Recent configurations and their scaled solutions, oldest first (same orders as `coupling`;
    /// cleared when they change).
    recent: std::collections::VecDeque<(Vec<[f64; 2]>, Mat<f64>)>,
    /// The `2n` unit-velocity systems (`x`: scaled solutions `Ŝ^½ c`, the initial guess of the
    /// next configuration) and the one system of the velocity `V` of a kinetic gradient.
    all: Columns,
    one: Columns,
    /// Whether `all.x` is at the round-off floor (fresh solve or finished refinement); else it
    /// is converged only as far as the stationary matrix needs (module doc, "Solve").
    at_floor: bool,
    /// `M_add` at this configuration (`2n × 2n`, column-major).
    madd: Vec<f64>,
    /// Unscaled solutions `c` of the `2n` systems (interleaved re/im rows), for derivatives.
    sol: Mat<f64>,
    /// Scratch of [`Coupling::add_coupled`].
    t: Vec<f64>,
    s: Vec<f64>,
    /// Derivative scratch: `G` (`ΣN × ΣN`), `C` (`ΣN × 2n`), `Y = G C`, `W_p` (`2n × 2n`).
    g: Mat<c64>,
    c: Mat<c64>,
    y: Mat<c64>,
    w: Mat<c64>,
    /// Kinetic-gradient scratch: `c(V)`, length `ΣN`, and `pj[m] c_jm` of one pair.
    cv: Vec<c64>,
    q: Vec<c64>,
    stats: ReuseStats,
}

impl std::fmt::Debug for Workspace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Workspace")
            .field("orders", &self.coupling.orders)
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

/// Number of recent configurations whose solutions serve as initial guesses (the stages of
/// a step and the iterates of a Newton solve revisit nearby configurations out of order).
const RECENT: usize = 4;
impl Default for Workspace {
    fn default() -> Self {
        let z = || Mat::zeros(0, 0);
        Workspace {
            key: Vec::new(),
            orders: Vec::new(),
            coupling: Coupling::default(),
            chol: z(),
            inv: z(),
            pre32: Mat::zeros(0, 0),
            pre_orders: Vec::new(),
            mem: MemBuffer::new(StackReq::empty()),
            reference: Vec::new(),
            ref_radii: Vec::new(),
            ref_orders: Vec::new(),
            fact_orders: Vec::new(),
            ref_norm: 0.0,
            inv_norm: 0.0,
            last_iterations: 0,
            last_velocity_iterations: 0,
            w_ref: z(),
            m_ref: Vec::new(),
            bordered: Bordered::default(),
            warm: Default::default(),
            ref_powers: Vec::new(),
            rot: Vec::new(),
            recent: Default::default(),
            all: Columns::new(),
            one: Columns::new(),
            at_floor: false,
            madd: Vec::new(),
            sol: z(),
            t: Vec::new(),
            s: Vec::new(),
            g: Mat::zeros(0, 0),
            c: Mat::zeros(0, 0),
            y: Mat::zeros(0, 0),
            w: Mat::zeros(0, 0),
            cv: Vec::new(),
            q: Vec::new(),
            stats: ReuseStats::default(),
        }
    }
}

/// Best rotation `u = e^(iφ)` taking the pair vectors of `reference` onto those of `centres`,
/// `φ = arg Σ_kj d_kj conj(d_kj,ref) / |d_kj,ref|⁴` (near pairs dominate), and the remaining
/// change `max_kj |d_kj − u d_kj,ref| / |d_kj,ref|`.
fn rotation_between(centres: &[[f64; 2]], reference: &[[f64; 2]]) -> (c64, f64) {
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

/// `‖x‖∞` of a matrix; NaN if an entry is NaN (or entries of both infinite signs). Four independent lanes, so it
/// vectorises (the refinement takes two per iteration).
fn max_abs(x: &Mat<f64>) -> f64 {
    let (mut max, mut sum) = ([0.0_f64; 4], [0.0_f64; 4]);
    for c in 0..x.ncols() {
        let col = x.col_as_slice(c);
        let chunks = col.chunks_exact(4);
        for v in chunks.remainder() {
            max[0] = max[0].max(v.abs());
            sum[0] += v;
        }
        for ch in chunks {
            for i in 0..4 {
                let a = ch[i].abs();
                max[i] = if a > max[i] { a } else { max[i] };
                sum[i] += ch[i];
            }
        }
    }
    if sum.iter().sum::<f64>().is_nan() {
        return f64::NAN;
    }
    max.iter().fold(0.0, |a: f64, b| a.max(*b))
}

/// `1/(z_k − z_j)`.
#[inline]
fn inv_distance(centres: &[[f64; 2]], k: usize, j: usize) -> c64 {
    let d = c64::new(centres[k][0] - centres[j][0], centres[k][1] - centres[j][1]);
    d.inv()
}

/// Resize a faer matrix (contents unspecified afterwards).
fn ensure<T: faer::traits::ComplexField>(m: &mut Mat<T>, rows: usize, cols: usize) {
    if m.nrows() != rows || m.ncols() != cols {
        *m = Mat::zeros(rows, cols);
    }
}

/// `e^(i p φ)`, `p = 1..=count`, for the rotation `u = e^(iφ)` into `rot`.
fn rotation_powers(u: c64, count: usize, rot: &mut Vec<c64>) {
    rot.clear();
    let mut z = u;
    for _ in 0..count {
        rot.push(z);
        z *= u;
    }
}

/// Rotate every mode-`p` pair of `x` (layout of `cp`) by `rot[p−1]` (`inverse`: by its
/// conjugate).
fn rotate_modes(cp: &Coupling, rot: &[c64], x: &mut Mat<f64>, inverse: bool) {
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

/// Directions of the affine fit kept: eigenvalues of `AᵀA` above this fraction of the largest
/// (singular values above 1e-4 of the largest).
const WELL_DETERMINED: f64 = 1e-6;

/// Affine weights `w` (`Σ w_i = 1`) of the recent configurations whose rotated pair vectors
/// `u_i d_kj,i` (`fits[i] = (u_i, change_i)`, [`rotation_between`]) best match the pair vectors
/// `d_kj` of `centres`, in the relative least-squares sense (`|Δd_kj| / |d_kj|`). Falls back to the
/// nearest configuration alone when the fit extrapolates far (`|w_i| > 4`) or is not finite.
fn affine_weights(
    centres: &[[f64; 2]],
    recent: &std::collections::VecDeque<(Vec<[f64; 2]>, Mat<f64>)>,
    fits: &[(c64, f64)],
) -> Vec<f64> {
    let nearest = (0..fits.len())
        .min_by(|&a, &b| fits[a].1.total_cmp(&fits[b].1))
        .expect("non-empty");
    let mut w = vec![0.0; fits.len()];
    w[nearest] = 1.0;
    let others: Vec<usize> = (0..fits.len()).filter(|&i| i != nearest).collect();
    if others.is_empty() {
        return w;
    }
    let pair = |c: &[[f64; 2]], k: usize, j: usize| c64::new(c[k][0] - c[j][0], c[k][1] - c[j][1]);
    // Columns a_i = g_i − g_nearest, target b = d − g_nearest, g_i = u_i d_i (relative units).
    let n = centres.len();
    let rows: Vec<(usize, usize)> = (0..n)
        .flat_map(|k| (k + 1..n).map(move |j| (k, j)))
        .collect();
    let m = others.len();
    let mut ata = DMatrix::<f64>::zeros(m, m);
    let mut atb = nalgebra::DVector::<f64>::zeros(m);
    for &(k, j) in &rows {
        let d = pair(centres, k, j);
        let scale = 1.0 / (d.re * d.re + d.im * d.im).sqrt();
        let g = |i: usize| fits[i].0 * pair(&recent[i].0, k, j) * scale;
        let (gb, b) = (g(nearest), d * scale - g(nearest));
        let cols: Vec<c64> = others.iter().map(|&i| g(i) - gb).collect();
        for (r, cr) in cols.iter().enumerate() {
            atb[r] += cr.re * b.re + cr.im * b.im;
            for (c, cc) in cols.iter().enumerate() {
                ata[(r, c)] += cr.re * cc.re + cr.im * cc.im;
            }
        }
    }
    // Least squares restricted to the well-determined directions: nearly coincident
    // configurations (the stages of a step that share a time, the last Newton iterates) make
    // `AᵀA` nearly singular, and the full solution would extrapolate along their tiny difference.
    let eig = nalgebra::SymmetricEigen::new(ata);
    let top = eig.eigenvalues.iter().fold(0.0_f64, |a, l| a.max(*l));
    let mut sol = nalgebra::DVector::<f64>::zeros(m);
    for (i, &l) in eig.eigenvalues.iter().enumerate() {
        if l > WELL_DETERMINED * top {
            let v = eig.eigenvectors.column(i);
            sol += v * (v.dot(&atb) / l);
        }
    }
    if std::env::var_os("MPDBG").is_some() {
        eprintln!("SOL {:?} {:?}", sol.as_slice(), eig.eigenvalues.as_slice());
    }
    if sol.iter().any(|v| !v.is_finite() || v.abs() > 4.0) {
        return w;
    }
    for (r, &i) in others.iter().enumerate() {
        w[i] = sol[r];
    }
    w[nearest] = 1.0 - sol.sum();
    w
}

/// The key of a configuration: `order` (0 for automatic), `n`, the bits of centres and radii.
fn key_of(order: Order, centres: &[[f64; 2]], radii: &[f64], key: &mut Vec<u64>) {
    key.clear();
    key.push(match order {
        Order::Auto => 0,
        Order::Fixed(n) => n as u64,
    });
    key.push(centres.len() as u64);
    key.extend(centres.iter().flat_map(|c| c.iter()).map(|v| v.to_bits()));
    key.extend(radii.iter().map(|r| r.to_bits()));
}

impl Workspace {
    fn is_for(&self, order: Order, centres: &[[f64; 2]], radii: &[f64]) -> bool {
        let n = centres.len();
        let spec = match order {
            Order::Auto => 0,
            Order::Fixed(n) => n as u64,
        };
        if self.key.len() != 2 + 3 * n || self.key[0] != spec || self.key[1] != n as u64 {
            return false;
        }
        let cs = centres.iter().flat_map(|c| c.iter());
        cs.chain(radii.iter())
            .zip(&self.key[2..])
            .all(|(v, k)| v.to_bits() == *k)
    }

    /// `M_add` at this configuration (module doc, "Solve, reuse and cost"), unless it is the
    /// cached one: the `2n` systems are refined from the reference factorisation until the
    /// stationary matrix is at round-off, or solved by a fresh factorisation. `self.orders`
    /// holds the orders.
    fn solve(
        &mut self,
        order: Order,
        reuse: &Reuse,
        centres: &[[f64; 2]],
        radii: &[f64],
    ) -> Result<()> {
        self.key.clear();
        self.layout(centres, radii);
        self.stats.solves += 1;
        let try_reference = reuse.enabled
            && self.last_iterations <= reuse.refactor_iterations
            && self.near_reference(reuse, centres, radii).is_some();
        if try_reference {
            self.initial_guess(centres);
        }
        let goal = self.matrix_goal(radii);
        let refined = try_reference
            .then(|| self.refine(Block::All, goal, reuse.max_iterations))
            .flatten();
        match refined {
            Some(it) => {
                self.last_iterations = it;
                self.at_floor = false;
            }
            None => self.fresh(centres, radii)?,
        }
        if !max_abs(&self.all.x).is_finite() {
            return Err(Error::NonFinite {
                t: f64::NAN,
                what: format!(
                    "multipole solution (order {}, {} cylinders)",
                    self.coupling.nmax,
                    centres.len()
                ),
            });
        }
        self.stationary_matrix(radii);
        if reuse.enabled {
            self.remember(centres);
        }
        key_of(order, centres, radii, &mut self.key);
        Ok(())
    }

    /// Residual `‖r‖∞` at which the stationary matrix of [`Self::stationary_matrix`] is at
    /// round-off: its error `2 rᵀ B⁻¹ r` per entry is at most `4 D ‖r‖∞² ‖B_ref⁻¹‖∞` (`‖B⁻¹‖₂ ≤
    /// 2 ‖B_ref⁻¹‖∞` while the refinement contracts by ½ or better), so
    /// `‖r‖∞ ≤ a_max (ε / (4 D ‖B_ref⁻¹‖∞))^½` keeps it below `ε a_max²`.
    fn matrix_goal(&self, radii: &[f64]) -> f64 {
        let amax = radii.iter().fold(0.0_f64, |m, a| m.max(*a));
        let dim = self.all.x.nrows() as f64;
        amax * (f64::EPSILON / (4.0 * dim * self.inv_norm)).sqrt()
    }

    /// Refine one block of columns, `x ← x + D_φ B_ref⁻¹ D_φᵀ (rhs − B x)`, until the residual
    /// reaches `goal` or the floor of a fresh solve, `‖r‖∞ ≤ 8 ε ‖B_ref‖∞ ‖x‖∞`, or stalls there
    /// (`‖r‖` no longer halves while `≤ 64×` the floor). Returns the iterations, `None` if it
    /// did not converge within `max_iterations`. On return `r` is the residual of `x`.
    fn refine(&mut self, block: Block, goal: f64, max_iterations: usize) -> Option<usize> {
        let Workspace {
            coupling,
            inv,
            rot,
            t,
            s,
            all,
            one,
            stats,
            ..
        } = self;
        let cols = if block == Block::All { all } else { one };
        let mut prev = f64::INFINITY;
        for it in 0..=max_iterations {
            cols.residual(coupling, t, s);
            let r = max_abs(&cols.r);
            let floor = 8.0 * f64::EPSILON * self.ref_norm * max_abs(&cols.x);
            let stalled = r > 0.5 * prev;
            if std::env::var_os("MPDBG").is_some() {
                eprintln!(
                    "DBG {} {} {:e} {:e} {:e}",
                    block == Block::All,
                    it,
                    r,
                    floor,
                    goal
                );
            }
            if r <= floor.max(goal) || (stalled && r <= 64.0 * floor) {
                return Some(it);
            }
            if stalled || it == max_iterations || !r.is_finite() {
                break;
            }
            prev = r;
            cols.precondition(coupling, inv, rot);
            if block == Block::All {
                stats.iterations += 1;
            }
        }
        self.last_iterations = usize::MAX;
        None
    }

    /// Factorise at this configuration (the new reference) and solve the `2n` systems directly
    /// (`κ(B) ≈ 2`: at round-off, no polish).
    fn fresh(&mut self, centres: &[[f64; 2]], radii: &[f64]) -> Result<()> {
        self.factorise(centres, radii)?;
        let (x, p, r) = (
            self.all.x.as_mut(),
            self.inv.as_ref(),
            self.all.rhs.as_ref(),
        );
        matmul(x, Accum::Replace, p, r, 1.0, Par::Seq);
        self.last_iterations = 0;
        self.at_floor = true;
        Ok(())
    }

    /// `M_add` of the `2n` systems' iterate into `madd` ([`stationary_into`]; the residual
    /// term is omitted after a fresh solve).
    fn stationary_matrix(&mut self, radii: &[f64]) {
        let r = (!self.at_floor).then_some(&self.all.r);
        stationary_into(&self.coupling, radii, &self.all.x, r, &mut self.madd);
    }

    /// The structure at this configuration and the right-hand sides `−a_l U_l` in mode 1; buffers
    /// are zeroed, and the recent solutions dropped, when the orders change (the reference
    /// keeps its own orders, checked by [`Self::near_reference`]).
    fn layout(&mut self, centres: &[[f64; 2]], radii: &[f64]) {
        let n = centres.len();
        let same = self.coupling.orders == self.orders && self.coupling.n == n;
        self.coupling.set(&self.orders, centres, radii);
        let dim = 2 * self.coupling.modes();
        if !same || self.all.x.nrows() != dim || self.all.x.ncols() != 2 * n {
            self.all.shape(dim, 2 * n, true);
            self.one.shape(dim, 1, true);
            self.sol = Mat::zeros(dim, 2 * n);
            self.recent.clear();
            self.warm.clear();
        }
        for (l, a) in radii.iter().enumerate() {
            let r = 2 * self.coupling.offsets[l];
            self.all.rhs[(r, 2 * l)] = -a;
            self.all.rhs[(r + 1, 2 * l + 1)] = -a;
        }
    }

    /// Whether the reference factorisation may serve this configuration: same size and radii,
    /// and `N · max |Δd_kj| / |d_kj| ≤ reuse.max_change` after the best rotation `u = e^(iφ)`;
    /// sets `rot` (its powers) and returns `u`. Orders that differ from the reference's are
    /// served by [`Self::rebase`].
    fn near_reference(
        &mut self,
        reuse: &Reuse,
        centres: &[[f64; 2]],
        radii: &[f64],
    ) -> Option<c64> {
        if self.reference.len() != centres.len() || self.ref_radii != radii {
            return None;
        }
        if self.ref_orders != self.orders {
            self.rebase();
        }
        let nmax = self.orders.iter().copied().max().unwrap_or(1);
        let (u, change) = rotation_between(centres, &self.reference);
        rotation_powers(u, nmax, &mut self.rot);
        (nmax as f64 * change <= reuse.max_change).then_some(u)
    }

    /// Initial guess `Σ_i w_i D_i x_i` from the recent solutions `x_i`, each rotated onto this
    /// configuration (`D_i`), with the affine weights of [`affine_weights`]: first order in the
    /// configuration change where the nearest solution alone is zeroth order (fewer refinement
    /// iterations). The last solution if there is none.
    fn initial_guess(&mut self, centres: &[[f64; 2]]) {
        let fits: Vec<(c64, f64)> = self
            .recent
            .iter()
            .map(|(c, _)| rotation_between(centres, c))
            .collect();
        if fits.is_empty() {
            return;
        }
        let weights = affine_weights(centres, &self.recent, &fits);
        if std::env::var_os("MPDBG").is_some() {
            eprintln!(
                "GUESS {:?} {:?}",
                weights,
                fits.iter().map(|f| f.1).collect::<Vec<_>>()
            );
        }
        let mut rot = Vec::with_capacity(self.coupling.nmax);
        let (xs, tmp) = (&mut self.all.x, &mut self.all.tmp);
        xs.fill(0.0);
        for (i, w) in weights.iter().enumerate().filter(|(_, w)| **w != 0.0) {
            tmp.copy_from(&self.recent[i].1);
            rotation_powers(fits[i].0, self.coupling.nmax, &mut rot);
            rotate_modes(&self.coupling, &rot, tmp, false);
            for col in 0..xs.ncols() {
                let (x, t) = (xs.col_as_slice_mut(col), tmp.col_as_slice(col));
                x.iter_mut().zip(t).for_each(|(x, t)| *x += w * t);
            }
        }
    }

    /// Remember this configuration and its solution (the oldest of [`RECENT`] is dropped).
    fn remember(&mut self, centres: &[[f64; 2]]) {
        let mut entry = if self.recent.len() >= RECENT {
            self.recent.pop_front().expect("non-empty")
        } else {
            (Vec::new(), Mat::zeros(0, 0))
        };
        entry.0.clear();
        entry.0.extend_from_slice(centres);
        let xs = &self.all.x;
        if entry.1.nrows() != xs.nrows() || entry.1.ncols() != xs.ncols() {
            entry.1 = xs.clone();
        } else {
            entry.1.copy_from(xs);
        }
        self.recent.push_back(entry);
    }

    /// Cholesky factorisation of `B` at the current configuration and its explicit inverse
    /// (applied by one dense product per refinement iteration), which becomes the reference.
    fn factorise(&mut self, centres: &[[f64; 2]], radii: &[f64]) -> Result<()> {
        self.coupling.assemble(&mut self.chol);
        let dim = self.chol.nrows();
        self.ref_norm = max_column_sum(&self.chol);
        let req = StackReq::any_of(&[
            llt::factor::cholesky_in_place_scratch::<f64>(dim, Par::Seq, Default::default()),
            llt::inverse::inverse_scratch::<f64>(dim, Par::Seq),
        ]);
        if self.mem.len() < req.unaligned_bytes_required() {
            self.mem = MemBuffer::new(req);
        }
        let fac = llt::factor::cholesky_in_place(
            self.chol.as_mut(),
            Default::default(),
            Par::Seq,
            MemStack::new(&mut self.mem),
            Default::default(),
        );
        if let Err(e) = fac {
            self.reference.clear();
            return Err(Error::Model {
                t: None,
                model: "multipole".into(),
                reason: format!(
                    "the symmetrised multipole system (order {}, {} cylinders) is not positive \
                     definite ({e}): cylinders too close for the truncated series",
                    self.coupling.nmax, self.coupling.n
                ),
            });
        }
        ensure(&mut self.inv, dim, dim);
        let stack = MemStack::new(&mut self.mem);
        llt::inverse::inverse(self.inv.as_mut(), self.chol.as_ref(), Par::Seq, stack);
        for c in 0..dim {
            for r in 0..c {
                self.inv[(r, c)] = self.inv[(c, r)];
            }
        }
        self.inv_norm = max_column_sum(&self.inv);
        ensure(&mut self.w_ref, dim, self.all.rhs.ncols());
        let (w, p, r) = (
            self.w_ref.as_mut(),
            self.inv.as_ref(),
            self.all.rhs.as_ref(),
        );
        matmul(w, Accum::Replace, p, r, 1.0, Par::Seq);
        stationary_into(&self.coupling, radii, &self.w_ref, None, &mut self.m_ref);
        self.rot.clear();
        self.rot.resize(self.coupling.nmax, c64::new(1.0, 0.0));
        self.reference.clear();
        self.reference.extend_from_slice(centres);
        self.ref_radii.clear();
        self.ref_radii.extend_from_slice(radii);
        self.ref_orders.clone_from(&self.coupling.orders);
        self.ref_powers.clone_from(&self.coupling.powers);
        self.fact_orders.clone_from(&self.coupling.orders);
        self.preconditioner(centres, radii);
        self.stats.factorisations += 1;
        Ok(())
    }

    /// The velocity solve's low-order preconditioner at the reference ([`PRECONDITIONER_TOLERANCE`]):
    /// `B` assembled on the first `L_k` modes of each cylinder, Cholesky, inverse, in single
    /// precision. Runs after a successful factorisation of the whole `B`, so it is positive
    /// definite too (a principal submatrix); should it still fail, the preconditioner falls
    /// back to the identity.
    fn preconditioner(&mut self, centres: &[[f64; 2]], radii: &[f64]) {
        let n = centres.len();
        self.pre_orders.clear();
        for k in 0..n {
            let mut q: f64 = 0.0;
            for j in (0..n).filter(|&j| j != k) {
                let d = (centres[j][0] - centres[k][0]).hypot(centres[j][1] - centres[k][1]);
                q = q.max(pair_ratio(radii[k], radii[j], d));
            }
            let nk = self.coupling.orders[k];
            let l = order_at(q, PRECONDITIONER_TOLERANCE);
            self.pre_orders
                .push(if l < nk as f64 { l as usize } else { nk });
        }
        let mut low = Coupling::default();
        low.set(&self.pre_orders, centres, radii);
        let mut b = Mat::zeros(0, 0);
        low.assemble(&mut b);
        let dim = b.nrows();
        let stack = MemStack::new(&mut self.mem);
        let fac = llt::factor::cholesky_in_place(
            b.as_mut(),
            Default::default(),
            Par::Seq,
            stack,
            Default::default(),
        );
        let mut inv = Mat::zeros(dim, dim);
        if fac.is_ok() {
            let stack = MemStack::new(&mut self.mem);
            llt::inverse::inverse(inv.as_mut(), b.as_ref(), Par::Seq, stack);
        } else {
            self.pre_orders.iter_mut().for_each(|l| *l = 0);
        }
        self.pre32 = Mat::from_fn(dim, dim, |r, c| {
            let v = if r >= c { inv[(r, c)] } else { inv[(c, r)] };
            v as f32
        });
    }

    /// `M_add` from the cached solve.
    fn matrix(&self, m: &mut DMatrix<f64>) {
        let n2 = 2 * self.coupling.n;
        if m.nrows() != n2 || m.ncols() != n2 {
            *m = DMatrix::zeros(n2, n2);
        }
        m.as_mut_slice().copy_from_slice(&self.madd);
    }

    /// Finish the `2n` systems to the round-off floor (refinement, else a fresh solve) and
    /// unscale them into `sol`, for the derivatives.
    fn finish(&mut self, max_iterations: usize, centres: &[[f64; 2]], radii: &[f64]) -> Result<()> {
        if !self.at_floor {
            if self.refine(Block::All, 0.0, max_iterations).is_none() {
                self.fresh(centres, radii)?;
            }
            self.at_floor = true;
        }
        for col in 0..self.sol.ncols() {
            let (x, s) = (self.all.x.col_as_slice(col), self.sol.col_as_slice_mut(col));
            unscale(&self.coupling, x, s);
        }
        Ok(())
    }

    /// Complex solution matrix `C` (`ΣN × 2n`) from the real interleaved one.
    fn complex_solutions(&mut self) {
        let (n, modes) = (self.coupling.n, self.coupling.modes());
        ensure(&mut self.c, modes, 2 * n);
        for col in 0..2 * n {
            for r in 0..modes {
                self.c[(r, col)] = c64::new(self.sol[(2 * r, col)], self.sol[(2 * r + 1, col)]);
            }
        }
    }

    /// `∂M/∂X_c` into `dm` from the finished solutions ([`Self::finish`], module doc).
    fn derivatives(&mut self, dm: &mut Vec<DMatrix<f64>>) {
        let (n, modes) = (self.coupling.n, self.coupling.modes());
        if n < 2 {
            zeroed(dm, 2 * n, 2 * n);
            return;
        }
        // Every entry is written below: resize without zeroing.
        dm.resize_with(2 * n, || DMatrix::zeros(2 * n, 2 * n));
        for d in dm.iter_mut() {
            if d.nrows() != 2 * n || d.ncols() != 2 * n {
                *d = DMatrix::zeros(2 * n, 2 * n);
            }
        }
        self.complex_solutions();
        ensure(&mut self.g, modes, modes);
        self.g.fill(c64::new(0.0, 0.0));
        for p in 0..n {
            for j in (0..n).filter(|&j| j != p) {
                self.coupling.derivative_block(p, j, &mut self.g);
            }
        }
        ensure(&mut self.y, modes, 2 * n);
        matmul(
            self.y.as_mut(),
            Accum::Replace,
            self.g.as_ref(),
            self.c.as_ref(),
            c64::new(1.0, 0.0),
            Par::Seq,
        );
        ensure(&mut self.w, 2 * n, 2 * n);
        for p in 0..n {
            let (op, np) = (self.coupling.offsets[p], self.coupling.orders[p]);
            matmul(
                self.w.as_mut(),
                Accum::Replace,
                self.c.as_ref().subrows(op, np).transpose(),
                self.y.as_ref().subrows(op, np),
                c64::new(1.0, 0.0),
                Par::Seq,
            );
            let (dx, rest) = dm[2 * p..].split_at_mut(1);
            let (dx, dy) = (dx[0].as_mut_slice(), rest[0].as_mut_slice());
            let w = self.w.as_ref();
            for s in 0..2 * n {
                let (ws, dxs, dys) = (w.col(s), &mut dx[2 * n * s..], &mut dy[2 * n * s..]);
                for r in 0..2 * n {
                    let z = ws[r] + w[(s, r)];
                    dxs[r] = 2.0 * z.re;
                    dys[r] = -2.0 * z.im;
                }
            }
        }
    }

    /// The solution `c(V) = C V` of the one system `B y = R V` into `cv`, at the round-off
    /// floor: refined from `x V` (the `2n` systems' iterate) when those are not at the floor;
    /// a fresh solve if that does not converge.
    fn velocity_solution(
        &mut self,
        v: &[f64],
        max_iterations: usize,
        centres: &[[f64; 2]],
        radii: &[f64],
    ) -> Result<()> {
        let combine = |m: &Mat<f64>, out: &mut Mat<f64>| {
            let o = out.col_as_slice_mut(0);
            o.fill(0.0);
            for (col, vc) in v.iter().enumerate().filter(|(_, vc)| **vc != 0.0) {
                let c = m.col_as_slice(col);
                o.iter_mut().zip(c).for_each(|(o, c)| *o += vc * c);
            }
        };
        combine(&self.all.x, &mut self.one.x);
        if !self.at_floor {
            combine(&self.all.rhs, &mut self.one.rhs);
            let done = self.refine(Block::One, 0.0, max_iterations);
            self.stats.vector_iterations += done.unwrap_or(0);
            if done.is_none() {
                self.fresh(centres, radii)?;
                combine(&self.all.x, &mut self.one.x);
            }
        }
        self.cv_from_one();
        Ok(())
    }

    /// `g = ½ Vᵀ (∂M/∂X) V` from `c(V)` ([`Self::velocity_solution`], module doc).
    fn kinetic_gradient(&mut self, g: &mut [f64]) {
        let cp = &self.coupling;
        let n = cp.n;
        g.fill(0.0);
        if n < 2 {
            return;
        }
        let hs = cp.nmax;
        for p in 0..n {
            for j in p + 1..n {
                let (pk, pj) = cp.pair(p, j);
                let u = cp.inv_d[p * n + j];
                let (op, oj, nj) = (cp.offsets[p], cp.offsets[j], cp.orders[j]);
                // t = 2 c_pᵀ G_pj c_j, (G_pj)_rm = −r D_rm pk[r] pj[m] u.
                self.q.clear();
                let cj = &self.cv[oj..oj + nj];
                self.q.extend(cj.iter().zip(&pj[1..]).map(|(c, z)| c * z));
                let mut t = c64::new(0.0, 0.0);
                let cpv = &self.cv[op..op + cp.orders[p]];
                for (r, (c, z)) in cpv.iter().zip(&pk[1..]).enumerate() {
                    let row = &cp.d[r * hs..r * hs + nj];
                    let inner = row
                        .iter()
                        .zip(&self.q)
                        .fold(c64::new(0.0, 0.0), |a, (d, q)| a + q * d);
                    t += c * z * inner * ((r + 1) as f64);
                }
                t *= u * -2.0;
                g[2 * p] += t.re;
                g[2 * p + 1] -= t.im;
                g[2 * j] -= t.re;
                g[2 * j + 1] += t.im;
            }
        }
    }
}

/// `s = Ŝ^−½ x` for one interleaved column (mode `p` of every cylinder divided by `√p`).
fn unscale(cp: &Coupling, x: &[f64], s: &mut [f64]) {
    for k in 0..cp.n {
        let range = 2 * cp.offsets[k]..2 * cp.offsets[k + 1];
        let pairs = x[range.clone()]
            .chunks_exact(2)
            .zip(s[range].chunks_exact_mut(2));
        for (p, (x, s)) in pairs.enumerate() {
            let f = 1.0 / ((p + 1) as f64).sqrt();
            s[0] = x[0] * f;
            s[1] = x[1] * f;
        }
    }
}

/// `M_add = 2 Rᵀ B⁻¹ R − diag(a²)` into `m` (`2n × 2n`, column-major) from the iterate `x` of
/// the `2n` systems (`R`: their right-hand sides, `−a_l` in mode 1, so `2 (Rᵀ x)_(kα),(lβ) =
/// −2 a_k [c_k1^(lβ)]_α`), with the stationary correction `xᵀ r` when the residual `r = R − B x`
/// is given: `Rᵀ B⁻¹ R = Rᵀ x + xᵀ r + rᵀ B⁻¹ r`, so the error is second order in `r`.
/// Symmetrised.
fn stationary_into(
    cp: &Coupling,
    radii: &[f64],
    x: &Mat<f64>,
    r: Option<&Mat<f64>>,
    m: &mut Vec<f64>,
) {
    let n2 = 2 * cp.n;
    m.clear();
    m.resize(n2 * n2, 0.0);
    for j in 0..n2 {
        let xj = x.col_as_slice(j);
        for i in 0..n2 {
            let a = radii[i / 2];
            let mut v = -a * xj[2 * cp.offsets[i / 2] + i % 2];
            if let Some(r) = r {
                let xi = x.col_as_slice(i);
                v += xi
                    .iter()
                    .zip(r.col_as_slice(j))
                    .map(|(x, r)| x * r)
                    .sum::<f64>();
            }
            let own = if i == j { a * a } else { 0.0 };
            m[j * n2 + i] = 2.0 * v - own;
        }
    }
    for j in 0..n2 {
        for i in 0..j {
            let mean = 0.5 * (m[j * n2 + i] + m[i * n2 + j]);
            m[j * n2 + i] = mean;
            m[i * n2 + j] = mean;
        }
    }
}

/// `‖m‖₁` (largest column sum of absolute values; `= ‖m‖∞` for the symmetric matrices here).
fn max_column_sum(m: &Mat<f64>) -> f64 {
    (0..m.ncols())
        .map(|c| m.col_as_slice(c).iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// Scratch of the velocity solve ([`Workspace::bordered`]), in the frame rotated onto the
/// reference (`X' = R_−φ X`, `J' = Rot_−φ J`): the generalised velocity `v`, `V = J' v`,
/// `u = 2 Rᵀ y − a² V` (`= M_add(X') V` at convergence) and the small residual and correction
/// vectors; the single-precision operands of `B_ref⁻¹`.
struct Bordered {
    centres: Vec<[f64; 2]>,
    jacobian: DMatrix<f64>,
    /// `M_ref J'` and the Schur complement `base + J'ᵀ M_ref J'`.
    mj: DMatrix<f64>,
    schur: DMatrix<f64>,
    v: DVector<f64>,
    dv: DVector<f64>,
    r2: DVector<f64>,
    base_v: DVector<f64>,
    jt: DVector<f64>,
    big_v: DVector<f64>,
    u: DVector<f64>,
    small: DVector<f64>,
    r32: Mat<f32>,
    z32: Mat<f32>,
    /// Where each mode of the preconditioner sits in the current layout (`usize::MAX`: a mode
    /// the current orders lack).
    index: Vec<usize>,
}

impl Default for Bordered {
    fn default() -> Self {
        let z = || DVector::zeros(0);
        Bordered {
            centres: Vec::new(),
            jacobian: DMatrix::zeros(0, 0),
            mj: DMatrix::zeros(0, 0),
            schur: DMatrix::zeros(0, 0),
            v: z(),
            dv: z(),
            r2: z(),
            base_v: z(),
            jt: z(),
            big_v: z(),
            u: z(),
            small: z(),
            r32: Mat::zeros(0, 0),
            z32: Mat::zeros(0, 0),
            index: Vec::new(),
        }
    }
}

impl Bordered {
    /// Vectors for `d` generalised and `n2` Cartesian coordinates, `D` modes.
    fn shape(&mut self, d: usize, n2: usize, dim: usize) {
        for b in [
            &mut self.v,
            &mut self.dv,
            &mut self.r2,
            &mut self.base_v,
            &mut self.jt,
        ] {
            if b.len() != d {
                *b = DVector::zeros(d);
            }
        }
        for b in [&mut self.big_v, &mut self.u, &mut self.small] {
            if b.len() != n2 {
                *b = DVector::zeros(n2);
            }
        }
        ensure32(&mut self.r32, dim);
        ensure32(&mut self.z32, dim);
    }
}

/// A `dim × 1` single-precision column (contents unspecified).
fn ensure32(m: &mut Mat<f32>, dim: usize) {
    if m.nrows() != dim || m.ncols() != 1 {
        *m = Mat::zeros(dim, 1);
    }
}

/// A recent velocity solve: configuration, momenta, `v` and `y` in the true frame.
struct Warm {
    centres: Vec<[f64; 2]>,
    p: Vec<f64>,
    v: DVector<f64>,
    y: Mat<f64>,
    rot: Vec<c64>,
}

impl Default for Warm {
    fn default() -> Self {
        Warm {
            centres: Vec::new(),
            p: Vec::new(),
            v: DVector::zeros(0),
            y: Mat::zeros(0, 0),
            rot: Vec::new(),
        }
    }
}

/// Estimated relative error below which a recent velocity solve is a better start than zero
/// (the zeroth-order start reaches about 1e-4 after its first correction, measured on fig. 7).
const WARM: f64 = 1e-6;

/// `max_kj |d_kj − d'_kj| / |d'_kj|` between two configurations (no rotation).
fn pair_change(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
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

/// `out_(lβ) = (Rᵀ y)_(lβ) = −a_l y_(l,1,β)`: the mode-1 entries of one column, scaled.
fn mode1_dot(cp: &Coupling, radii: &[f64], y: &[f64], out: &mut [f64]) {
    for (l, a) in radii.iter().enumerate() {
        let r = 2 * cp.offsets[l];
        out[2 * l] = -a * y[r];
        out[2 * l + 1] = -a * y[r + 1];
    }
}

/// `col = R V`: `−a_l V_l` in mode 1 of cylinder l, zero elsewhere.
fn set_mode1(cp: &Coupling, radii: &[f64], v: &[f64], col: &mut [f64]) {
    col.fill(0.0);
    for (l, a) in radii.iter().enumerate() {
        let r = 2 * cp.offsets[l];
        col[r] = -a * v[2 * l];
        col[r + 1] = -a * v[2 * l + 1];
    }
}

/// Rotate every 2-vector of `v` by `u = e^(iφ)` (`inverse`: by `−φ`).
fn rotate_pairs(u: c64, v: &mut [f64], inverse: bool) {
    let u = if inverse { u.conj() } else { u };
    for z in v.chunks_exact_mut(2) {
        let w = u * c64::new(z[0], z[1]);
        (z[0], z[1]) = (w.re, w.im);
    }
}

impl Workspace {
    /// Re-index the reference inverse and `W = B_ref⁻¹ R` from the reference's orders to
    /// `self.orders` (same cylinders): a mode both have keeps its entries, a mode only the new
    /// orders have gets the identity (and no `W`), a mode they drop is dropped. This serves only
    /// as a preconditioner, off by the coupling of the modes in between (`|K̃_(k,p),(j,1)| ≈
    /// (a/d)^(p+1)`, about 1e-7 at the closest pairs of figs. 5–11 against the geometric change
    /// of ~1e-3 it already absorbs), so a change of the auto orders along a run no longer forces
    /// a factorisation.
    fn rebase(&mut self) {
        let offsets = |orders: &[usize]| {
            let mut o = vec![0];
            orders.iter().for_each(|n| o.push(o[o.len() - 1] + n));
            o
        };
        let (old, new) = (offsets(&self.ref_orders), offsets(&self.orders));
        let mut map = Vec::with_capacity(2 * new[new.len() - 1]);
        for (k, &nk) in self.orders.iter().enumerate() {
            for p in 0..nk {
                let from = (p < self.ref_orders[k]).then_some(old[k] + p);
                map.push(from.map(|o| 2 * o));
                map.push(from.map(|o| 2 * o + 1));
            }
        }
        let dim = map.len();
        let inv = &self.inv;
        self.inv = Mat::from_fn(dim, dim, |i, j| match (map[i], map[j]) {
            (Some(a), Some(b)) => inv[(a, b)],
            _ => f64::from(u8::from(i == j)),
        });
        let w = &self.w_ref;
        self.w_ref = Mat::from_fn(dim, w.ncols(), |i, c| map[i].map_or(0.0, |a| w[(a, c)]));
        self.ref_orders.clone_from(&self.orders);
    }

    /// Whether `M_add(X) ≻ 0` follows from the reference factorisation (module doc,
    /// "Positive definiteness"): with `X' = R_−φ X` and `B(X) = D_φ B(X') D_φᵀ`,
    /// `λmax(B(X)) ≤ λmax(B_ref) + ‖B(X') − B_ref‖_F ≤ 2 − 1/‖B_ref⁻¹‖∞ + ‖K̃(X') − K̃_ref‖_F`;
    /// below 2, `B(X)` is positive definite and `M_add = 2 Rᵀ B⁻¹ R − a² ⪰ (2/λmax − 1) a² ≻ 0`.
    /// When the orders changed since the factorisation, `B_ref` stands for its principal
    /// submatrix on the modes both have, extended by the identity on new modes: by interlacing
    /// its spectrum stays within that of `B_ref` and 1, so the bound holds with the same
    /// `‖B_ref⁻¹‖∞`. `false` when the reference is not near (radii, `Reuse::max_change`) or the
    /// bound is not below 2 with a 10 % margin.
    fn certify(&mut self, reuse: &Reuse, centres: &[[f64; 2]], radii: &[f64]) -> bool {
        let Some(u) = self.near_reference(reuse, centres, radii) else {
            return false;
        };
        self.key.clear();
        let rotated: Vec<[f64; 2]> = centres
            .iter()
            .map(|c| {
                let z = u.conj() * c64::new(c[0], c[1]);
                [z.re, z.im]
            })
            .collect();
        self.layout(&rotated, radii);
        let cp = &self.coupling;
        let (hs, w) = (cp.nmax, cp.nmax + 1);
        let fo = &self.fact_orders;
        let wr = fo.iter().copied().max().unwrap_or(1) + 1;
        let zero = c64::new(0.0, 0.0);
        let mut lanes = [0.0_f64; 4];
        for k in 0..cp.n {
            for j in (0..cp.n).filter(|&j| j != k) {
                let base = 2 * (k * cp.n + j) * w;
                let (pk, pj) = cp.powers[base..base + 2 * w].split_at(w);
                let rbase = 2 * (k * cp.n + j) * wr;
                let (rk, rj) = self.ref_powers[rbase..rbase + 2 * wr].split_at(wr);
                let nk = cp.orders[k];
                for m in 1..=cp.orders[j] {
                    // Row m of the symmetric H is contiguous in p; entries the reference lacks
                    // (modes beyond its orders) count in full.
                    let h = &cp.h[(m - 1) * hs..(m - 1) * hs + nk];
                    let (b, d) = (pj[m], if m <= fo[j] { rj[m] } else { zero });
                    for (i, (a, h)) in pk[1..=nk].iter().zip(h).enumerate() {
                        let c = if i < fo[k] { rk[i + 1] } else { zero };
                        let e = *a * b - c * d;
                        lanes[i % 4] += (e.re * e.re + e.im * e.im) * (h * h);
                    }
                }
            }
        }
        // Each complex entry is a real 2 × 2 block of Frobenius norm √2 |e|.
        let frobenius = (2.0 * lanes.iter().sum::<f64>()).sqrt();
        frobenius <= 0.9 / self.inv_norm
    }

    /// [`AddedMass::solve_velocity`] at this configuration (module doc, "Velocity solve"). Near
    /// the reference the problem is rotated onto it (`X' = R_−φ X`, `J' = Rot_−φ J`; `v` is
    /// unchanged, `M_add V` and the gradient rotate back by `φ`) and solved by the bordered
    /// iteration; otherwise, or when that does not converge, `B` is factorised afresh here.
    fn velocity_solve(
        &mut self,
        reuse: &Reuse,
        centres: &[[f64; 2]],
        radii: &[f64],
        prob: &VelocityProblem<'_>,
        out: VelocityOutput<'_>,
    ) -> Result<()> {
        let mut bd = std::mem::take(&mut self.bordered);
        let near = self.reference_frame(reuse, centres, radii, &mut bd.centres);
        let u = near.unwrap_or(c64::new(1.0, 0.0));
        bd.jacobian.clone_from(prob.jacobian);
        for mut col in bd.jacobian.column_iter_mut() {
            rotate_pairs(u, col.as_mut_slice(), true);
        }
        let fresh = |ws: &mut Workspace, bd: &Bordered| ws.factorise(&bd.centres, radii);
        let mut result = if near.is_none() {
            fresh(self, &bd)
        } else {
            Ok(())
        };
        let limit = 2 * reuse.max_iterations;
        let mut done = None;
        if result.is_ok() {
            let start = self.warm_start(centres, prob.p);
            done = self.bordered(&mut bd, prob, radii, limit, start);
            if done.is_none() && near.is_some() {
                result = fresh(self, &bd);
                if result.is_ok() {
                    done = self.bordered(&mut bd, prob, radii, limit, None);
                }
            }
        }
        self.bordered = bd;
        result?;
        let Some(it) = done else {
            return Err(self.velocity_failure(prob, centres));
        };
        self.last_velocity_iterations = it;
        self.stats.velocity_iterations += it;
        self.remember_velocity(u, centres, prob.p);
        let bd = &self.bordered;
        out.v.copy_from_slice(bd.v.as_slice());
        out.madd_v.copy_from_slice(bd.u.as_slice());
        rotate_pairs(u, out.madd_v, false);
        if let Some(g) = out.gradient {
            self.one_gradient(u, g);
        }
        Ok(())
    }

    /// The frame of the velocity solves: the key cleared (the coupling is about to change), the
    /// reference tried ([`Self::near_reference`]), `rotated = R_−φ X` (`φ = 0` when it is not
    /// near) and the layout at it. Returns the rotation `e^(iφ)` if the reference is near.
    fn reference_frame(
        &mut self,
        reuse: &Reuse,
        centres: &[[f64; 2]],
        radii: &[f64],
        rotated: &mut Vec<[f64; 2]>,
    ) -> Option<c64> {
        self.key.clear();
        self.stats.velocity_solves += 1;
        let near = (reuse.enabled
            && self.last_velocity_iterations <= reuse.refactor_velocity_iterations)
            .then(|| self.near_reference(reuse, centres, radii))
            .flatten();
        let u = near.unwrap_or(c64::new(1.0, 0.0));
        rotated.clear();
        rotated.extend(centres.iter().map(|c| {
            let z = u.conj() * c64::new(c[0], c[1]);
            [z.re, z.im]
        }));
        self.layout(rotated, radii);
        near
    }

    /// `c = Ŝ^−½ y` of the one-column system (`one.x`) into `cv`.
    fn cv_from_one(&mut self) {
        let (y, c) = (self.one.x.col_as_slice(0), self.one.tmp.col_as_slice_mut(0));
        unscale(&self.coupling, y, c);
        self.cv.clear();
        self.cv
            .extend(c.chunks_exact(2).map(|z| c64::new(z[0], z[1])));
    }

    /// The kinetic gradient from the one-column system in the frame rotated by `−φ`, rotated
    /// back by `u = e^(iφ)`, into `g`.
    fn one_gradient(&mut self, u: c64, g: &mut [f64]) {
        self.cv_from_one();
        self.kinetic_gradient(g);
        rotate_pairs(u, g, false);
    }

    /// [`AddedMass::velocity_products`] at this configuration: the one system `B y = R V`,
    /// rotated onto the reference like [`Self::velocity_solve`], refined from `W V'` to the
    /// round-off floor (a fresh factorisation when the reference is far or that fails); then
    /// `M_add V = 2 Rᵀ y − a² V` and the kinetic gradient from `c(V) = Ŝ^−½ y`.
    fn products(
        &mut self,
        reuse: &Reuse,
        centres: &[[f64; 2]],
        radii: &[f64],
        v: &[f64],
        madd_v: &mut [f64],
        gradient: Option<&mut [f64]>,
    ) -> Result<()> {
        let mut rotated = Vec::with_capacity(centres.len());
        let near = self.reference_frame(reuse, centres, radii, &mut rotated);
        let u = near.unwrap_or(c64::new(1.0, 0.0));
        if near.is_none() {
            self.factorise(&rotated, radii)?;
        }
        let nmax = self.coupling.nmax;
        self.rot.clear();
        self.rot.resize(nmax, c64::new(1.0, 0.0));
        let mut vr = v.to_vec();
        rotate_pairs(u, &mut vr, true);
        set_mode1(&self.coupling, radii, &vr, self.one.rhs.col_as_slice_mut(0));
        let start = |ws: &mut Workspace| {
            let vv = MatRef::from_column_major_slice(&vr, vr.len(), 1);
            matmul(
                ws.one.x.as_mut(),
                Accum::Replace,
                ws.w_ref.as_ref(),
                vv,
                1.0,
                Par::Seq,
            );
        };
        start(self);
        let limit = 2 * reuse.max_iterations;
        let mut done = self.refine(Block::One, 0.0, limit);
        if done.is_none() && near.is_some() {
            self.factorise(&rotated, radii)?;
            start(self);
            done = self.refine(Block::One, 0.0, limit);
        }
        let it = done.ok_or_else(|| Error::Model {
            t: None,
            model: "multipole".into(),
            reason: format!(
                "the velocity system (order {}, {} cylinders) did not converge after a fresh \
                 factorisation",
                self.coupling.nmax, self.coupling.n
            ),
        })?;
        self.last_velocity_iterations = it;
        self.stats.velocity_iterations += it;
        mode1_dot(&self.coupling, radii, self.one.x.col_as_slice(0), madd_v);
        for (i, m) in madd_v.iter_mut().enumerate() {
            let a = radii[i / 2];
            *m = 2.0 * *m - a * a * vr[i];
        }
        rotate_pairs(u, madd_v, false);
        if let Some(g) = gradient {
            self.one_gradient(u, g);
        }
        Ok(())
    }

    /// The recent velocity solve to start from, if one is so close (configuration change
    /// `N · max |Δd_kj| / |d_kj|` and relative momentum change both below [`WARM`]) that it
    /// beats the zeroth-order start (the iterates of a Newton solve); `None` otherwise.
    fn warm_start(&self, centres: &[[f64; 2]], p: &[f64]) -> Option<usize> {
        let nmax = self.coupling.nmax as f64;
        let pmax = p.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let distance = |w: &Warm| {
            let dp =
                w.p.iter()
                    .zip(p)
                    .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
            (nmax * pair_change(centres, &w.centres)).max(dp / pmax)
        };
        let (i, d) = self
            .warm
            .iter()
            .map(distance)
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(&b.1))?;
        (d < WARM).then_some(i)
    }

    /// Remember this velocity solve (its `y` rotated back to the true frame by `u`) as a warm
    /// start; the oldest of [`RECENT`] is dropped.
    fn remember_velocity(&mut self, u: c64, centres: &[[f64; 2]], p: &[f64]) {
        let mut w = if self.warm.len() >= RECENT {
            self.warm.pop_front().expect("non-empty")
        } else {
            Warm::default()
        };
        w.centres.clear();
        w.centres.extend_from_slice(centres);
        w.p.clear();
        w.p.extend_from_slice(p);
        w.v.clone_from(&self.bordered.v);
        w.y.clone_from(&self.one.x);
        rotation_powers(u, self.coupling.nmax, &mut w.rot);
        rotate_modes(&self.coupling, &w.rot, &mut w.y, false);
        self.warm.push_back(w);
    }

    /// The error of a velocity solve that failed after a fresh factorisation: the mass matrix
    /// (from the fresh `M_add`) is not positive definite, or the iteration did not converge.
    fn velocity_failure(&self, prob: &VelocityProblem<'_>, centres: &[[f64; 2]]) -> Error {
        let n2 = 2 * self.coupling.n;
        let m = DMatrix::from_column_slice(n2, n2, &self.m_ref);
        let j = &self.bordered.jacobian;
        let mass = prob.base + j.transpose() * m * j;
        let min = mass.symmetric_eigenvalues().min();
        if min <= 0.0 || !min.is_finite() {
            return Error::NotPositiveDefinite {
                t: None,
                which: "mass",
                model: "multipole".into(),
                min_eigenvalue: min,
                centres: centres.to_vec(),
            };
        }
        Error::Model {
            t: None,
            model: "multipole".into(),
            reason: format!(
                "the velocity solve (order {}, {} cylinders) did not converge after a fresh \
                 factorisation",
                self.coupling.nmax, self.coupling.n
            ),
        }
    }

    /// The bordered system `B y = R J' v`, `(base − J'ᵀ a² J') v + 2 J'ᵀ Rᵀ y = p` (its Schur
    /// complement in `v` is the mass matrix) by defect correction with the block factorisation
    /// that has `B_ref` in place of `B(X')` (module doc): from zero until both residuals reach
    /// their round-off floors (or stall there). Leaves `v` and `u = M_add(X') J' v` in `bd`, `y`
    /// in `self.one.x`. `None`: no convergence within `max_iterations` corrections, or the
    /// approximate Schur complement is not positive definite.
    fn bordered(
        &mut self,
        bd: &mut Bordered,
        prob: &VelocityProblem<'_>,
        radii: &[f64],
        max_iterations: usize,
        start: Option<usize>,
    ) -> Option<usize> {
        let (n2, d) = (2 * self.coupling.n, prob.p.len());
        bd.shape(d, n2, self.pre32.nrows());
        bd.index.clear();
        let cp = &self.coupling;
        for (k, &l) in self.pre_orders.iter().enumerate() {
            for p in 0..l {
                for a in 0..2 {
                    let inside = p < cp.orders[k];
                    let at = 2 * (cp.offsets[k] + p) + a;
                    bd.index.push(if inside { at } else { usize::MAX });
                }
            }
        }
        let mref = nalgebra::DMatrixView::from_slice(&self.m_ref, n2, n2);
        bd.mj.resize_mut(n2, d, 0.0);
        bd.mj.gemm(1.0, &mref, &bd.jacobian, 0.0);
        bd.schur.clone_from(prob.base);
        bd.schur.gemm_tr(1.0, &bd.jacobian, &bd.mj, 1.0);
        let chol = nalgebra::Cholesky::new(bd.schur.clone())?;
        match start {
            Some(i) => {
                let w = &self.warm[i];
                bd.v.copy_from(&w.v);
                self.one.x.copy_from(&w.y);
                rotate_modes(&self.coupling, &self.rot, &mut self.one.x, true);
            }
            None => {
                bd.v.fill(0.0);
                self.one.x.fill(0.0);
                bd.r2.copy_from_slice(prob.p);
                self.correct(bd, radii, &chol, true);
            }
        }
        let mut prev = f64::INFINITY;
        for it in 0..=max_iterations {
            let ratio = self.bordered_residual(bd, prob, radii);
            if ratio <= 1.0 || (ratio > 0.5 * prev && ratio <= 64.0) {
                return Some(it);
            }
            if ratio > 0.5 * prev || it == max_iterations || !ratio.is_finite() {
                return None;
            }
            prev = ratio;
            self.correct(bd, radii, &chol, false);
        }
        None
    }

    /// Residuals of the bordered system at `(v, y)`: `one.r = R V − B y`, `bd.r2 = p − base v −
    /// J'ᵀ u` with `V = J' v`, `u = 2 Rᵀ y − a² V`. Returns the larger ratio of a residual to its
    /// round-off floor (`8 ε ‖B_ref‖∞ ‖y‖∞`, and `8 ε` times the sizes of the terms of `r2`).
    fn bordered_residual(
        &mut self,
        bd: &mut Bordered,
        prob: &VelocityProblem<'_>,
        radii: &[f64],
    ) -> f64 {
        let cp = &self.coupling;
        bd.big_v.gemv(1.0, &bd.jacobian, &bd.v, 0.0);
        set_mode1(
            cp,
            radii,
            bd.big_v.as_slice(),
            self.one.rhs.col_as_slice_mut(0),
        );
        self.one.residual(cp, &mut self.t, &mut self.s);
        mode1_dot(cp, radii, self.one.x.col_as_slice(0), bd.u.as_mut_slice());
        for (i, u) in bd.u.iter_mut().enumerate() {
            let a = radii[i / 2];
            *u = 2.0 * *u - a * a * bd.big_v[i];
        }
        bd.base_v.gemv(1.0, prob.base, &bd.v, 0.0);
        bd.jt.gemv_tr(1.0, &bd.jacobian, &bd.u, 0.0);
        for (k, r) in bd.r2.iter_mut().enumerate() {
            *r = prob.p[k] - bd.base_v[k] - bd.jt[k];
        }
        let floor2 = 8.0 * f64::EPSILON * (bd.base_v.amax() + bd.jt.amax())
            + 8.0 * f64::EPSILON * prob.p.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let floor1 = 8.0 * f64::EPSILON * self.ref_norm * max_abs(&self.one.x);
        // A zero residual is converged even on a zero floor (p = 0: the fluid at rest).
        let over = |r: f64, floor: f64| if r == 0.0 { 0.0 } else { r / floor };
        over(max_abs(&self.one.r), floor1).max(over(bd.r2.amax(), floor2))
    }

    /// One correction of the bordered iteration from the residuals (`one.r`, `bd.r2`; `one.r`
    /// taken as zero when `zero_r1`): `z = B_ref⁻¹ r1` (single precision: a preconditioner),
    /// `δv = S̃⁻¹ (r2 − 2 J'ᵀ Rᵀ z)` with `S̃ = base + J'ᵀ M_ref J'`, `δy = z + W J' δv` with
    /// `W = B_ref⁻¹ R`.
    fn correct(
        &mut self,
        bd: &mut Bordered,
        radii: &[f64],
        chol: &nalgebra::Cholesky<f64, nalgebra::Dyn>,
        zero_r1: bool,
    ) {
        let cp = &self.coupling;
        let z = self.one.tmp.col_as_slice_mut(0);
        if zero_r1 {
            z.fill(0.0);
        } else {
            // The identity on the modes outside the preconditioner, its inverse on those inside.
            let r = self.one.r.col_as_slice(0);
            z.copy_from_slice(r);
            let r32 = bd.r32.col_as_slice_mut(0);
            for (a, &i) in r32.iter_mut().zip(&bd.index) {
                *a = if i == usize::MAX { 0.0 } else { r[i] as f32 };
            }
            let (zv, p, r) = (bd.z32.as_mut(), self.pre32.as_ref(), bd.r32.as_ref());
            matmul(zv, Accum::Replace, p, r, 1.0, Par::Seq);
            for (b, &i) in bd.z32.col_as_slice(0).iter().zip(&bd.index) {
                if i != usize::MAX {
                    z[i] = f64::from(*b);
                }
            }
        }
        mode1_dot(cp, radii, z, bd.small.as_mut_slice());
        bd.jt.gemv_tr(2.0, &bd.jacobian, &bd.small, 0.0);
        bd.dv.copy_from(&bd.r2);
        bd.dv -= &bd.jt;
        chol.solve_mut(&mut bd.dv);
        bd.small.gemv(1.0, &bd.jacobian, &bd.dv, 0.0);
        let sv = MatRef::from_column_major_slice(bd.small.as_slice(), bd.small.len(), 1);
        matmul(
            self.one.r.as_mut(),
            Accum::Replace,
            self.w_ref.as_ref(),
            sv,
            1.0,
            Par::Seq,
        );
        let (y, z, w) = (
            self.one.x.col_as_slice_mut(0),
            self.one.tmp.col_as_slice(0),
            self.one.r.col_as_slice(0),
        );
        for ((y, z), w) in y.iter_mut().zip(z).zip(w) {
            *y += z + w;
        }
        bd.v += &bd.dv;
    }
}

impl Multipole {
    /// Orders per cylinder at this configuration into `out` (fixed: all equal; automatic:
    /// [`auto_orders`]). Does not check overlap.
    fn orders_into(&self, centres: &[[f64; 2]], radii: &[f64], out: &mut Vec<usize>) -> Result<()> {
        match self.order {
            Order::Fixed(n) if (1..=MAX_ORDER).contains(&n) => {
                out.clear();
                out.resize(centres.len(), n);
                Ok(())
            }
            Order::Fixed(n) => Err(Error::input(
                "added-mass",
                "order",
                format!("multipole order {n} outside 1..={MAX_ORDER}"),
            )),
            Order::Auto => auto_orders(centres, radii, out),
        }
    }

    /// The orders at this configuration into `ws.orders`, checked against the size limit.
    fn set_orders(&self, ws: &mut Workspace, centres: &[[f64; 2]], radii: &[f64]) -> Result<()> {
        let mut orders = std::mem::take(&mut ws.orders);
        let found = self
            .orders_into(centres, radii, &mut orders)
            .and_then(|()| check_orders(&orders));
        ws.orders = orders;
        found
    }

    /// `f` on the workspace after the overlap check and with the orders of this configuration
    /// set ([`Self::set_orders`]): the entry of the velocity solves.
    fn with_orders<T>(
        &self,
        centres: &[[f64; 2]],
        radii: &[f64],
        f: impl FnOnce(&mut Workspace) -> Result<T>,
    ) -> Result<T> {
        check_overlap(centres, radii)?;
        let mut ws = self.lock();
        self.set_orders(&mut ws, centres, radii)?;
        f(&mut ws)
    }

    /// The workspace holding the solutions at this configuration (solved unless cached).
    fn evaluate(
        &self,
        centres: &[[f64; 2]],
        radii: &[f64],
    ) -> Result<std::sync::MutexGuard<'_, Workspace>> {
        check_overlap(centres, radii)?;
        let mut ws = self.lock();
        if ws.is_for(self.order, centres, radii) {
            return Ok(ws);
        }
        self.set_orders(&mut ws, centres, radii)?;
        ws.solve(self.order, &self.reuse, centres, radii)?;
        Ok(ws)
    }
}

impl AddedMass for Multipole {
    fn name(&self) -> &str {
        "multipole"
    }

    /// 5·10⁵ steps: the series (velocity solve) costs about 0.1 ms a step with RK45 on fig. 7
    /// and up to about 1 ms with the implicit methods on the closest pairs (about a minute with
    /// RK45, minutes on fig. 5's implicit runs), above the 250 000 steps of the report's longest
    /// multipole runs (fig. 4, dt = 0.01 to t = 2500).
    fn default_max_steps(&self) -> usize {
        500_000
    }

    /// A copy with the same order and reuse and fresh evaluation state ([`Clone`]).
    fn fresh(&self) -> Option<std::sync::Arc<dyn AddedMass>> {
        Some(std::sync::Arc::new(self.clone()))
    }

    fn with_order(&self, order: Order) -> Option<std::sync::Arc<dyn AddedMass>> {
        Some(std::sync::Arc::new(Multipole::with_reuse(
            order, self.reuse,
        )))
    }

    fn matrix(&self, centres: &[[f64; 2]], radii: &[f64], m: &mut DMatrix<f64>) -> Result<()> {
        self.evaluate(centres, radii)?.matrix(m);
        Ok(())
    }

    fn matrix_and_derivatives(
        &self,
        centres: &[[f64; 2]],
        radii: &[f64],
        m: &mut DMatrix<f64>,
        dm: &mut Vec<DMatrix<f64>>,
    ) -> Result<()> {
        let mut ws = self.evaluate(centres, radii)?;
        ws.matrix(m);
        ws.finish(self.reuse.max_iterations, centres, radii)?;
        ws.derivatives(dm);
        Ok(())
    }

    fn kinetic_gradient(
        &self,
        centres: &[[f64; 2]],
        radii: &[f64],
        v: &[f64],
        g: &mut [f64],
    ) -> Result<()> {
        let mut ws = self.evaluate(centres, radii)?;
        ws.velocity_solution(v, self.reuse.max_iterations, centres, radii)?;
        ws.kinetic_gradient(g);
        Ok(())
    }

    fn solves_velocity(&self) -> bool {
        true
    }

    fn certifies_positive(&self, centres: &[[f64; 2]], radii: &[f64]) -> bool {
        let mut ws = self.lock();
        let found = self.set_orders(&mut ws, centres, radii).is_ok();
        found && self.reuse.enabled && ws.certify(&self.reuse, centres, radii)
    }

    fn solve_velocity(
        &self,
        centres: &[[f64; 2]],
        radii: &[f64],
        problem: &VelocityProblem<'_>,
        out: VelocityOutput<'_>,
    ) -> Option<Result<()>> {
        Some(self.with_orders(centres, radii, |ws| {
            ws.velocity_solve(&self.reuse, centres, radii, problem, out)
        }))
    }

    fn velocity_products(
        &self,
        centres: &[[f64; 2]],
        radii: &[f64],
        v: &[f64],
        madd_v: &mut [f64],
        gradient: Option<&mut [f64]>,
    ) -> Option<Result<()>> {
        Some(self.with_orders(centres, radii, |ws| {
            ws.products(&self.reuse, centres, radii, v, madd_v, gradient)
        }))
    }

    fn order_used(&self, centres: &[[f64; 2]], radii: &[f64]) -> Option<usize> {
        self.order_for(centres, radii).ok()
    }
}
