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
//! `K̂ = [[Kr, Ki], [Ki, −Kr]]` (unknowns interleaved `(x_kn, y_kn)` in the code). One dense LU
//! (faer, partial pivoting) serves the `2n` unit-velocity right-hand sides. The impulse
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
//! # Solve, reuse and cost
//!
//! The code solves the symmetrised system `B = Ŝ^½ A Ŝ^−½` (real symmetric positive definite,
//! eigenvalues `1 ± λ(K̂)`) by Cholesky, and keeps the explicit inverse of the last factorised
//! configuration. A nearby configuration (up to a rotation `φ`, under which
//! `B(R_φ X) = D_φ B(X) D_φᵀ` exactly) is solved by iterative refinement
//! `x ← x + D_φ B_ref⁻¹ D_φᵀ (rhs − B x)` from the nearest recent solution, to the residual floor
//! of a fresh solve; otherwise, or if that does not converge quickly, `B` is factorised afresh
//! ([`Reuse`], `docs/added_mass.md` §2a). The state belongs to the instance (no thread-local or
//! global cache), so a run's numbers depend only on its own evaluations.
//!
//! Building `B` costs `O(n²N²)`, a factorisation with inverse `≈ (2nN)³` flops, a refinement
//! iteration two `(2nN)² × 2n` products, the derivatives one complex `nN × nN` by `nN × 2n`
//! product, the kinetic gradient `O(n²N²)`. `matrix` followed by `kinetic_gradient` at the same
//! centres (as the right-hand side does) solves once.

use super::{check_overlap, zeroed, AddedMass, Order};
use crate::error::{Error, Result};
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt;
use faer::linalg::matmul::matmul;
use faer::{c64, Accum, Mat, Par};
use nalgebra::DMatrix;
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
#[derive(Debug, Default)]
pub struct Multipole {
    /// Truncation order; default [`Order::Auto`] (error below [`AUTO_TOLERANCE`]).
    pub order: Order,
    /// Reuse of factorisations between evaluations; default [`Reuse::default`].
    pub reuse: Reuse,
    state: Mutex<Workspace>,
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
    /// the best rotation `φ`) at which the reference factorisation is tried (default 0.25; the
    /// refinement's contraction per iteration is about this change / 17, measured on fig. 7).
    pub max_change: f64,
    /// Refinement iterations allowed before refactorising at the current configuration
    /// (default 6).
    pub max_iterations: usize,
    /// An evaluation that needed more than this many iterations makes the next one refactorise
    /// (default 3).
    pub refactor_iterations: usize,
}

impl Default for Reuse {
    fn default() -> Self {
        Reuse {
            enabled: true,
            max_change: 0.25,
            max_iterations: 6,
            refactor_iterations: 3,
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
    /// Refinement iterations in total.
    pub iterations: usize,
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

    /// Truncation order at this configuration (checks overlap first).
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
    let dim = 2.0 * n as f64 * order as f64;
    let bytes = 3.0 * 8.0 * dim * dim;
    if bytes > MAX_MATRIX_BYTES {
        return Err(Error::Model {
            t: None,
            model: "multipole".into(),
            reason: format!(
                "{n} cylinders at order {order} need {:.1} GB of matrices, more than the limit \
                 of {:.1} GB (fewer cylinders or a lower order)",
                bytes / 1e9,
                MAX_MATRIX_BYTES / 1e9
            ),
        });
    }
    Ok(order)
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

/// Automatic truncation order: the smallest `N ≥ 2` with `AUTO_PREFACTOR · q^N ≤ AUTO_TOLERANCE`
/// for the slowest pair ([`slowest_pair`]); 1 for a single cylinder (exact). Does not check overlap.
pub fn auto_order(centres: &[[f64; 2]], radii: &[f64]) -> Result<usize> {
    let Some((q, i, j)) = slowest_pair(centres, radii) else {
        return Ok(1);
    };
    let need = if q <= 0.0 {
        2.0
    } else if q < 1.0 {
        ((AUTO_TOLERANCE / AUTO_PREFACTOR).ln() / q.ln())
            .ceil()
            .max(2.0)
    } else {
        f64::INFINITY
    };
    if need.is_nan() || need > MAX_ORDER as f64 {
        let d = (centres[j][0] - centres[i][0]).hypot(centres[j][1] - centres[i][1]);
        return Err(Error::Model {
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
        });
    }
    Ok(need as usize)
}

/// Per-instance state: the symmetrised system of the last configuration, the reference
/// factorisation (explicit inverse) and the solutions.
struct Workspace {
    /// `[order, n, centres bits…, radii bits…]` of the solutions below; empty = none.
    key: Vec<u64>,
    order: usize,
    n: usize,
    /// `C(s, t)` for `s < 2N`, `t ≤ N`, row-major with stride `N + 1`.
    binom: Vec<f64>,
    /// `C(m+p−1, p) √(p/m)` for `m, p = 1..=N`, row-major in `m` with stride `N + 1`.
    coef: Vec<f64>,
    binom_order: usize,
    /// The symmetrised matrix `B = Ŝ^½ A Ŝ^−½` at the current configuration (`2nN × 2nN`);
    /// its diagonal blocks are the identity and are written only when it is (re)allocated.
    b: Mat<f64>,
    /// `B⁻¹` at the reference configuration (symmetric, both triangles).
    inv: Mat<f64>,
    /// Cholesky factor scratch.
    chol: Mat<f64>,
    /// Centres, radii and order of the reference factorisation; empty = none.
    reference: Vec<[f64; 2]>,
    ref_radii: Vec<f64>,
    ref_order: usize,
    /// `‖B‖∞` at the reference configuration (scale of the residual test).
    ref_norm: f64,
    /// Iterations the last refinement needed.
    last_iterations: usize,
    /// `e^(i p φ)`, `p = 1..=N`: the rotation `φ` from the reference configuration to the
    /// current one (`B(R_φ X) = D_φ B(X) D_φᵀ`, module doc).
    rot: Vec<c64>,
    /// Preconditioner scratch (`2nN × 2n`).
    tmp: Mat<f64>,
    /// Recent configurations and their scaled solutions, oldest first.
    recent: std::collections::VecDeque<(Vec<[f64; 2]>, Mat<f64>)>,
    mem: MemBuffer,
    /// Scaled solutions `Ŝ^½ x` of the last configuration (initial guess of the next one).
    xs: Mat<f64>,
    /// Right-hand sides (`2nN × 2n`) and residual scratch.
    rhs: Mat<f64>,
    res: Mat<f64>,
    /// Solutions for the `2n` unit velocities (`2nN × 2n`, interleaved re/im rows, unscaled).
    sol: Mat<f64>,
    /// Powers `(a_j u)^m`, `(−a_k u)^n`, `m, n = 0..=N`.
    pj: Vec<c64>,
    pk: Vec<c64>,
    /// Derivative scratch: `G` (`nN × nN`), `C` (`nN × 2n`), `Y = G C`, `W_p` (`2n × 2n`).
    g: Mat<c64>,
    c: Mat<c64>,
    y: Mat<c64>,
    w: Mat<c64>,
    /// Kinetic-gradient scratch: `c(V)`, length `nN`.
    cv: Vec<c64>,
    stats: ReuseStats,
}

impl Default for Workspace {
    fn default() -> Self {
        let z = || Mat::zeros(0, 0);
        Workspace {
            key: Vec::new(),
            order: 0,
            n: 0,
            binom: Vec::new(),
            coef: Vec::new(),
            binom_order: 0,
            b: z(),
            inv: z(),
            chol: z(),
            reference: Vec::new(),
            ref_radii: Vec::new(),
            ref_order: 0,
            ref_norm: 0.0,
            last_iterations: 0,
            rot: Vec::new(),
            tmp: z(),
            recent: Default::default(),
            mem: MemBuffer::new(StackReq::empty()),
            xs: z(),
            rhs: z(),
            res: z(),
            sol: z(),
            pj: Vec::new(),
            pk: Vec::new(),
            g: Mat::zeros(0, 0),
            c: Mat::zeros(0, 0),
            y: Mat::zeros(0, 0),
            w: Mat::zeros(0, 0),
            cv: Vec::new(),
            stats: ReuseStats::default(),
        }
    }
}

impl std::fmt::Debug for Workspace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Workspace")
            .field("order", &self.order)
            .field("n", &self.n)
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

/// Number of recent configurations whose solutions serve as initial guesses (the stages of
/// a step and the iterates of a Newton solve revisit nearby configurations out of order).
const RECENT: usize = 4;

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

/// `‖x‖∞` of a matrix.
fn max_abs(x: &Mat<f64>) -> f64 {
    (0..x.ncols())
        .flat_map(|c| x.col_as_slice(c).iter())
        .fold(0.0, |a: f64, v| a.max(v.abs()))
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

impl Workspace {
    fn is_for(&self, order: usize, centres: &[[f64; 2]], radii: &[f64]) -> bool {
        let n = centres.len();
        if self.key.len() != 2 + 3 * n || self.key[0] != order as u64 || self.key[1] != n as u64 {
            return false;
        }
        let cs = centres.iter().flat_map(|c| c.iter());
        cs.chain(radii.iter())
            .zip(&self.key[2..])
            .all(|(v, k)| v.to_bits() == *k)
    }

    fn set_key(&mut self, order: usize, centres: &[[f64; 2]], radii: &[f64]) {
        self.key.clear();
        self.key.push(order as u64);
        self.key.push(centres.len() as u64);
        for c in centres {
            self.key.push(c[0].to_bits());
            self.key.push(c[1].to_bits());
        }
        self.key.extend(radii.iter().map(|r| r.to_bits()));
    }

    /// Binomial table for order `nn` (Pascal's rule).
    fn binomials(&mut self, nn: usize) {
        if self.binom_order == nn {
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
        self.coef.clear();
        self.coef.resize(w * w, 0.0);
        for m in 1..=nn {
            for p in 1..=nn {
                self.coef[m * w + p] =
                    self.binom[(m + p - 1) * w + p] * (p as f64 / m as f64).sqrt();
            }
        }
        self.binom_order = nn;
        self.pj.resize(nn + 1, c64::new(0.0, 0.0));
        self.pk.resize(nn + 1, c64::new(0.0, 0.0));
    }

    /// Powers for the ordered pair `(k, j)`: `pj[m] = (a_j u)^m`, `pk[n] = (−a_k u)^n`,
    /// `u = 1/d_kj`; then `conj(K_kj)_nm = C(m+n−1, n) pk[n] pj[m]`. Returns `u`.
    fn pair_powers(&mut self, centres: &[[f64; 2]], radii: &[f64], k: usize, j: usize) -> c64 {
        let u = inv_distance(centres, k, j);
        let (bj, bk) = (u * radii[j], -u * radii[k]);
        let (mut pj, mut pk) = (c64::new(1.0, 0.0), c64::new(1.0, 0.0));
        for m in 0..=self.order {
            self.pj[m] = pj;
            self.pk[m] = pk;
            pj *= bj;
            pk *= bk;
        }
        u
    }

    /// Solutions of the `2n` unit-velocity systems at this configuration (module doc, "Reuse
    /// between evaluations"), unless it is the cached one.
    fn solve(
        &mut self,
        order: usize,
        reuse: &Reuse,
        centres: &[[f64; 2]],
        radii: &[f64],
    ) -> Result<()> {
        if self.is_for(order, centres, radii) {
            return Ok(());
        }
        self.key.clear();
        let n = centres.len();
        self.order = order;
        self.n = n;
        self.binomials(order);
        self.assemble(centres, radii);
        self.stats.solves += 1;
        let try_reference = reuse.enabled && self.near_reference(reuse, centres, radii);
        if try_reference {
            self.initial_guess(centres);
        }
        let converged = try_reference && self.refine(reuse.max_iterations);
        if !converged {
            self.factorise(centres, radii)?;
            self.set_rotation(c64::new(1.0, 0.0));
            // The fresh solution from the explicit inverse, polished to the residual floor.
            matmul(
                self.xs.as_mut(),
                Accum::Replace,
                self.inv.as_ref(),
                self.rhs.as_ref(),
                1.0,
                Par::Seq,
            );
            self.refine(reuse.max_iterations);
        }
        if !max_abs(&self.xs).is_finite() {
            return Err(Error::NonFinite {
                t: f64::NAN,
                what: format!("multipole solution (order {order}, {n} cylinders)"),
            });
        }
        self.unscale();
        if reuse.enabled {
            self.remember(centres);
        }
        self.set_key(order, centres, radii);
        Ok(())
    }

    /// Whether the reference factorisation may serve this configuration: same size and order,
    /// the last refinement was quick, and `N · max |Δd_kj| / |d_kj| ≤ reuse.max_change`.
    fn near_reference(&mut self, reuse: &Reuse, centres: &[[f64; 2]], radii: &[f64]) -> bool {
        if self.reference.len() != centres.len()
            || self.ref_order != self.order
            || self.ref_radii != radii
            || self.last_iterations > reuse.refactor_iterations
        {
            return false;
        }
        let (u, change) = rotation_between(centres, &self.reference);
        self.set_rotation(u);
        self.order as f64 * change <= reuse.max_change
    }

    /// Initial guess: the solution of the nearest of the recent configurations (same size),
    /// rotated onto this one; the last solution if none is comparable.
    fn initial_guess(&mut self, centres: &[[f64; 2]]) {
        let best = self
            .recent
            .iter()
            .enumerate()
            .filter(|(_, (c, x))| c.len() == centres.len() && x.nrows() == self.xs.nrows())
            .map(|(i, (c, _))| (i, rotation_between(centres, c)))
            .min_by(|a, b| a.1 .1.total_cmp(&b.1 .1));
        let Some((i, (u, _))) = best else {
            return;
        };
        self.xs.copy_from(&self.recent[i].1);
        let mut rot = Vec::with_capacity(self.order);
        let mut z = u;
        for _ in 0..self.order {
            rot.push(z);
            z *= u;
        }
        Self::rotate(&rot, self.n, &mut self.xs, false);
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
        if entry.1.nrows() != self.xs.nrows() || entry.1.ncols() != self.xs.ncols() {
            entry.1 = self.xs.clone();
        } else {
            entry.1.copy_from(&self.xs);
        }
        self.recent.push_back(entry);
    }

    /// `rot[p−1] = u^p` for the rotation `u = e^(iφ)` (all ones for `u = 1`).
    fn set_rotation(&mut self, u: c64) {
        self.rot.clear();
        let mut z = u;
        for _ in 0..self.order {
            self.rot.push(z);
            z *= u;
        }
    }

    /// Rotate every mode-`p` pair of `x` by `rot[p−1]` (`inverse`: by its conjugate).
    fn rotate(rot: &[c64], n: usize, x: &mut Mat<f64>, inverse: bool) {
        let nn = rot.len();
        for col in 0..x.ncols() {
            let c = x.col_as_slice_mut(col);
            for k in 0..n {
                for (p, z) in rot.iter().enumerate() {
                    let z = if inverse { z.conj() } else { *z };
                    let r = 2 * (k * nn + p);
                    let v = z * c64::new(c[r], c[r + 1]);
                    c[r] = v.re;
                    c[r + 1] = v.im;
                }
            }
        }
    }

    /// `B` at these centres (off-diagonal blocks; the identity blocks are set on allocation) and
    /// the right-hand sides `−a_l U_l` in mode 1.
    fn assemble(&mut self, centres: &[[f64; 2]], radii: &[f64]) {
        let (n, nn) = (self.n, self.order);
        let dim = 2 * n * nn;
        if self.b.nrows() != dim {
            self.b = Mat::identity(dim, dim);
            self.rhs = Mat::zeros(dim, 2 * n);
            self.res = Mat::zeros(dim, 2 * n);
            self.xs = Mat::zeros(dim, 2 * n);
            self.sol = Mat::zeros(dim, 2 * n);
            self.tmp = Mat::zeros(dim, 2 * n);
            self.reference.clear();
        }
        for (l, a) in radii.iter().enumerate() {
            self.rhs[(2 * l * nn, 2 * l)] = -a;
            self.rhs[(2 * l * nn + 1, 2 * l + 1)] = -a;
        }
        let w = nn + 1;
        for k in 0..n {
            for j in 0..n {
                if j == k {
                    continue;
                }
                self.pair_powers(centres, radii, k, j);
                let row0 = 2 * k * nn;
                for m in 1..=nn {
                    let col = 2 * (j * nn + m - 1);
                    let (pjm, coef) = (self.pj[m], &self.coef[m * w..(m + 1) * w]);
                    let pk = &self.pk;
                    // conj(K)_pm √(p/m) = (kr − i ki); B block = [[−kr, −ki], [−ki, kr]].
                    let c0 = &mut self.b.col_as_slice_mut(col)[row0..row0 + 2 * nn];
                    for p in 1..=nn {
                        let e = pk[p] * pjm * coef[p];
                        c0[2 * p - 2] = -e.re;
                        c0[2 * p - 1] = e.im;
                    }
                    let c1 = &mut self.b.col_as_slice_mut(col + 1)[row0..row0 + 2 * nn];
                    for p in 1..=nn {
                        let e = pk[p] * pjm * coef[p];
                        c1[2 * p - 2] = e.im;
                        c1[2 * p - 1] = e.re;
                    }
                }
            }
        }
    }

    /// Cholesky factorisation of `B` at the current configuration and its explicit inverse,
    /// which becomes the reference.
    fn factorise(&mut self, centres: &[[f64; 2]], radii: &[f64]) -> Result<()> {
        let dim = self.b.nrows();
        let req = StackReq::any_of(&[
            llt::factor::cholesky_in_place_scratch::<f64>(dim, Par::Seq, Default::default()),
            llt::inverse::inverse_scratch::<f64>(dim, Par::Seq),
        ]);
        if self.mem.len() < req.unaligned_bytes_required() {
            self.mem = MemBuffer::new(req);
        }
        if self.chol.nrows() != dim {
            self.chol = Mat::zeros(dim, dim);
            self.inv = Mat::zeros(dim, dim);
        }
        self.chol.copy_from(&self.b);
        let stack = MemStack::new(&mut self.mem);
        let fac = llt::factor::cholesky_in_place(
            self.chol.as_mut(),
            Default::default(),
            Par::Seq,
            stack,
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
                    self.order, self.n
                ),
            });
        }
        llt::inverse::inverse(
            self.inv.as_mut(),
            self.chol.as_ref(),
            Par::Seq,
            MemStack::new(&mut self.mem),
        );
        for c in 0..dim {
            for r in 0..c {
                self.inv[(r, c)] = self.inv[(c, r)];
            }
        }
        self.ref_norm = (0..dim)
            .map(|c| self.b.col_as_slice(c).iter().map(|v| v.abs()).sum::<f64>())
            .fold(0.0, f64::max);
        self.reference.clear();
        self.reference.extend_from_slice(centres);
        self.ref_radii.clear();
        self.ref_radii.extend_from_slice(radii);
        self.ref_order = self.order;
        self.stats.factorisations += 1;
        Ok(())
    }

    /// Iterative refinement `x ← x + B_ref⁻¹ (rhs − B x)` from `xs` until the residual reaches
    /// the floor of a fresh solve, `‖r‖∞ ≤ 8 ε ‖B_ref‖∞ ‖x‖∞`, or stalls there (`‖r‖` no longer
    /// halves while `≤ 64×` the floor). Returns whether it converged within `max_iterations`.
    fn refine(&mut self, max_iterations: usize) -> bool {
        let mut prev = f64::INFINITY;
        for it in 0..=max_iterations {
            self.res.copy_from(&self.rhs);
            matmul(
                self.res.as_mut(),
                Accum::Add,
                self.b.as_ref(),
                self.xs.as_ref(),
                -1.0,
                Par::Seq,
            );
            let r = max_abs(&self.res);
            let floor = 8.0 * f64::EPSILON * self.ref_norm * max_abs(&self.xs);
            let stalled = r > 0.5 * prev;
            if r <= floor || (stalled && r <= 64.0 * floor) {
                self.last_iterations = it;
                return true;
            }
            if stalled || it == max_iterations || !r.is_finite() {
                break;
            }
            prev = r;
            self.precondition();
            self.stats.iterations += 1;
        }
        self.last_iterations = usize::MAX;
        false
    }

    /// `xs += D_φ B_ref⁻¹ D_φᵀ res` (`res` is overwritten).
    fn precondition(&mut self) {
        let n = self.n;
        if self.rot.iter().all(|z| z.re == 1.0 && z.im == 0.0) {
            let (x, p, r) = (self.xs.as_mut(), self.inv.as_ref(), self.res.as_ref());
            matmul(x, Accum::Add, p, r, 1.0, Par::Seq);
            return;
        }
        Self::rotate(&self.rot, n, &mut self.res, true);
        let (t, p, r) = (self.tmp.as_mut(), self.inv.as_ref(), self.res.as_ref());
        matmul(t, Accum::Replace, p, r, 1.0, Par::Seq);
        Self::rotate(&self.rot, n, &mut self.tmp, false);
        for col in 0..2 * n {
            let (x, t) = (self.xs.col_as_slice_mut(col), self.tmp.col_as_slice(col));
            x.iter_mut().zip(t).for_each(|(x, t)| *x += t);
        }
    }

    /// `sol = Ŝ^−½ xs` (mode `p` rows divided by `√p`).
    fn unscale(&mut self) {
        let (n, nn) = (self.n, self.order);
        for col in 0..2 * n {
            let (x, s) = (self.xs.col_as_slice(col), self.sol.col_as_slice_mut(col));
            for k in 0..n {
                for p in 1..=nn {
                    let f = 1.0 / (p as f64).sqrt();
                    let r = 2 * (k * nn + p - 1);
                    s[r] = x[r] * f;
                    s[r + 1] = x[r + 1] * f;
                }
            }
        }
    }

    /// `M_add` from the cached solutions.
    fn matrix(&self, radii: &[f64], m: &mut DMatrix<f64>) {
        let (n, nn) = (self.n, self.order);
        if m.nrows() != 2 * n || m.ncols() != 2 * n {
            *m = DMatrix::zeros(2 * n, 2 * n);
        }
        for col in 0..2 * n {
            for (k, ak) in radii.iter().enumerate().take(n) {
                for a in 0..2 {
                    let r = 2 * k + a;
                    let own = if r == col { ak * ak } else { 0.0 };
                    m[(r, col)] = -2.0 * ak * self.sol[(2 * k * nn + a, col)] - own;
                }
            }
        }
    }

    /// Complex solution matrix `C` (`nN × 2n`) from the real interleaved one.
    fn complex_solutions(&mut self) {
        let (n, nn) = (self.n, self.order);
        ensure(&mut self.c, n * nn, 2 * n);
        for col in 0..2 * n {
            for r in 0..n * nn {
                self.c[(r, col)] = c64::new(self.sol[(2 * r, col)], self.sol[(2 * r + 1, col)]);
            }
        }
    }

    /// `∂M/∂X_c` into `dm` from the cached solutions (see the module doc).
    fn derivatives(&mut self, centres: &[[f64; 2]], radii: &[f64], dm: &mut Vec<DMatrix<f64>>) {
        let (n, nn) = (self.n, self.order);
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
        ensure(&mut self.g, n * nn, n * nn);
        let w = nn + 1;
        for p in 0..n {
            for j in 0..n {
                if j == p {
                    for m in 0..nn {
                        for r in 0..nn {
                            self.g[(p * nn + r, j * nn + m)] = c64::new(0.0, 0.0);
                        }
                    }
                    continue;
                }
                let u = self.pair_powers(centres, radii, p, j);
                for m in 1..=nn {
                    let um = self.pj[m] * u;
                    for r in 1..=nn {
                        let s = -((r * (m + r)) as f64) * self.binom[(m + r - 1) * w + r];
                        self.g[(p * nn + r - 1, j * nn + m - 1)] = self.pk[r] * um * s;
                    }
                }
            }
        }
        ensure(&mut self.y, n * nn, 2 * n);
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
            matmul(
                self.w.as_mut(),
                Accum::Replace,
                self.c.as_ref().subrows(p * nn, nn).transpose(),
                self.y.as_ref().subrows(p * nn, nn),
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

    /// `g = ½ Vᵀ (∂M/∂X) V` from the cached solutions (see the module doc).
    fn kinetic_gradient(&mut self, centres: &[[f64; 2]], radii: &[f64], v: &[f64], g: &mut [f64]) {
        let (n, nn) = (self.n, self.order);
        g.fill(0.0);
        if n < 2 {
            return;
        }
        // c(V) = C V, from the interleaved real solutions.
        self.cv.clear();
        self.cv.resize(n * nn, c64::new(0.0, 0.0));
        for (col, vc) in v.iter().enumerate().take(2 * n) {
            if *vc == 0.0 {
                continue;
            }
            let s = self.sol.col_as_slice(col);
            for (r, c) in self.cv.iter_mut().enumerate() {
                *c += c64::new(s[2 * r], s[2 * r + 1]) * *vc;
            }
        }
        let w = nn + 1;
        for p in 0..n {
            for j in p + 1..n {
                let u = self.pair_powers(centres, radii, p, j);
                // t = 2 c_pᵀ G_pj c_j, (G_pj)_rm = −r (m+r) C(m+r−1, r) pk[r] pj[m] u.
                let mut t = c64::new(0.0, 0.0);
                for r in 1..=nn {
                    let mut inner = c64::new(0.0, 0.0);
                    for m in 1..=nn {
                        let s = ((m + r) as f64) * self.binom[(m + r - 1) * w + r];
                        inner += self.pj[m] * self.cv[j * nn + m - 1] * s;
                    }
                    t += self.cv[p * nn + r - 1] * self.pk[r] * inner * (r as f64);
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

impl AddedMass for Multipole {
    fn name(&self) -> &'static str {
        "multipole"
    }

    fn matrix(&self, centres: &[[f64; 2]], radii: &[f64], m: &mut DMatrix<f64>) -> Result<()> {
        let order = self.order_for(centres, radii)?;
        {
            let mut ws = self.lock();
            ws.solve(order, &self.reuse, centres, radii)?;
            ws.matrix(radii, m);
            Ok(())
        }
    }

    fn matrix_and_derivatives(
        &self,
        centres: &[[f64; 2]],
        radii: &[f64],
        m: &mut DMatrix<f64>,
        dm: &mut Vec<DMatrix<f64>>,
    ) -> Result<()> {
        let order = self.order_for(centres, radii)?;
        {
            let mut ws = self.lock();
            ws.solve(order, &self.reuse, centres, radii)?;
            ws.matrix(radii, m);
            ws.derivatives(centres, radii, dm);
            Ok(())
        }
    }

    fn kinetic_gradient(
        &self,
        centres: &[[f64; 2]],
        radii: &[f64],
        v: &[f64],
        g: &mut [f64],
    ) -> Result<()> {
        let order = self.order_for(centres, radii)?;
        {
            let mut ws = self.lock();
            ws.solve(order, &self.reuse, centres, radii)?;
            ws.kinetic_gradient(centres, radii, v, g);
            Ok(())
        }
    }

    fn order_used(&self, centres: &[[f64; 2]], radii: &[f64]) -> Option<usize> {
        self.order_for(centres, radii).ok()
    }
}
