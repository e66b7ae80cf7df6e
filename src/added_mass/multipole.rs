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
//! # Cost and caching
//!
//! Building `A` costs `O(n²N²)`, the LU `(2/3)(2nN)³` flops, the `2n` solves `O(n (2nN)²)`, the
//! derivatives one complex `nN × nN` by `nN × 2n` product, the kinetic gradient `O(n²N²)`. The
//! factorisation and the solutions are cached per thread for the last configuration (bit-exact
//! centres, radii and order), so `matrix` followed by `kinetic_gradient` at the same centres (as the
//! right-hand side does) factorises once.

use super::{check_overlap, zeroed, AddedMass, Order};
use crate::error::{Error, Result};
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::lu::partial_pivoting::{factor as lu_factor, solve as lu_solve};
use faer::linalg::matmul::matmul;
use faer::perm::PermRef;
use faer::{c64, Accum, Mat, Par};
use nalgebra::DMatrix;
use std::cell::RefCell;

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
/// Reference: docs/model.md §3; `docs/added_mass.md`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Multipole {
    /// Truncation order; default [`Order::Auto`] (error below [`AUTO_TOLERANCE`]).
    pub order: Order,
}

impl Multipole {
    /// The multipole model with the given truncation order.
    pub fn new(order: Order) -> Self {
        Multipole { order }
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
    }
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

/// Per-thread scratch: the factorised system of the last configuration and its solutions.
struct Workspace {
    /// `[order, n, centres bits…, radii bits…]` of the factorisation below; empty = none.
    key: Vec<u64>,
    order: usize,
    n: usize,
    /// `C(s, t)` for `s < 2N`, `t ≤ N`, row-major with stride `N + 1`.
    binom: Vec<f64>,
    binom_order: usize,
    /// LU factors of `A` (`2nN × 2nN`), in place.
    lu: Mat<f64>,
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
    mem: MemBuffer,
    /// Solutions for the `2n` unit velocities (`2nN × 2n`, interleaved re/im rows).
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
}

impl Default for Workspace {
    fn default() -> Self {
        Workspace {
            key: Vec::new(),
            order: 0,
            n: 0,
            binom: Vec::new(),
            binom_order: 0,
            lu: Mat::zeros(0, 0),
            perm: Vec::new(),
            perm_inv: Vec::new(),
            mem: MemBuffer::new(StackReq::empty()),
            sol: Mat::zeros(0, 0),
            pj: Vec::new(),
            pk: Vec::new(),
            g: Mat::zeros(0, 0),
            c: Mat::zeros(0, 0),
            y: Mat::zeros(0, 0),
            w: Mat::zeros(0, 0),
            cv: Vec::new(),
        }
    }
}

thread_local! {
    static WORKSPACE: RefCell<Workspace> = RefCell::new(Workspace::default());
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

    /// Assemble `A`, factorise it and solve the `2n` unit-velocity systems, unless this is the
    /// cached configuration.
    fn solve(&mut self, order: usize, centres: &[[f64; 2]], radii: &[f64]) -> Result<()> {
        if self.is_for(order, centres, radii) {
            return Ok(());
        }
        self.key.clear();
        let n = centres.len();
        let nn = order;
        let dim = 2 * n * nn;
        self.order = nn;
        self.n = n;
        self.binomials(nn);
        ensure(&mut self.lu, dim, dim);
        self.lu.fill(0.0);
        let w = nn + 1;
        for k in 0..n {
            for j in 0..n {
                if j == k {
                    continue;
                }
                self.pair_powers(centres, radii, k, j);
                for m in 1..=nn {
                    let col = 2 * (j * nn + m - 1);
                    for p in 1..=nn {
                        let row = 2 * (k * nn + p - 1);
                        // conj(K)_pm; K = Kr + i Ki, A block = [[−Kr, −Ki], [−Ki, Kr]].
                        let e = self.pk[p] * self.pj[m] * self.binom[(m + p - 1) * w + p];
                        let (kr, ki) = (e.re, -e.im);
                        self.lu[(row, col)] = -kr;
                        self.lu[(row + 1, col)] = -ki;
                        self.lu[(row, col + 1)] = -ki;
                        self.lu[(row + 1, col + 1)] = kr;
                    }
                }
            }
        }
        for i in 0..dim {
            self.lu[(i, i)] = 1.0;
        }
        self.perm.resize(dim, 0);
        self.perm_inv.resize(dim, 0);
        let req = StackReq::any_of(&[
            lu_factor::lu_in_place_scratch::<usize, f64>(dim, dim, Par::Seq, Default::default()),
            lu_solve::solve_in_place_scratch::<usize, f64>(dim, 2 * n, Par::Seq),
        ]);
        if self.mem.len() < req.unaligned_bytes_required() {
            self.mem = MemBuffer::new(req);
        }
        lu_factor::lu_in_place(
            self.lu.as_mut(),
            &mut self.perm,
            &mut self.perm_inv,
            Par::Seq,
            MemStack::new(&mut self.mem),
            Default::default(),
        );
        ensure(&mut self.sol, dim, 2 * n);
        self.sol.fill(0.0);
        for (l, a) in radii.iter().enumerate() {
            self.sol[(2 * l * nn, 2 * l)] = -a;
            self.sol[(2 * l * nn + 1, 2 * l + 1)] = -a;
        }
        let perm = PermRef::new_checked(&self.perm, &self.perm_inv, dim);
        lu_solve::solve_in_place(
            self.lu.as_ref(),
            self.lu.as_ref(),
            perm,
            self.sol.as_mut(),
            Par::Seq,
            MemStack::new(&mut self.mem),
        );
        let finite = (0..2 * n).all(|c| self.sol.col_as_slice(c).iter().all(|v| v.is_finite()));
        if !finite {
            return Err(Error::NonFinite {
                t: f64::NAN,
                what: format!("multipole solution (order {nn}, {n} cylinders)"),
            });
        }
        self.set_key(order, centres, radii);
        Ok(())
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
        WORKSPACE.with(|ws| {
            let mut ws = ws.borrow_mut();
            ws.solve(order, centres, radii)?;
            ws.matrix(radii, m);
            Ok(())
        })
    }

    fn matrix_and_derivatives(
        &self,
        centres: &[[f64; 2]],
        radii: &[f64],
        m: &mut DMatrix<f64>,
        dm: &mut Vec<DMatrix<f64>>,
    ) -> Result<()> {
        let order = self.order_for(centres, radii)?;
        WORKSPACE.with(|ws| {
            let mut ws = ws.borrow_mut();
            ws.solve(order, centres, radii)?;
            ws.matrix(radii, m);
            ws.derivatives(centres, radii, dm);
            Ok(())
        })
    }

    fn kinetic_gradient(
        &self,
        centres: &[[f64; 2]],
        radii: &[f64],
        v: &[f64],
        g: &mut [f64],
    ) -> Result<()> {
        let order = self.order_for(centres, radii)?;
        WORKSPACE.with(|ws| {
            let mut ws = ws.borrow_mut();
            ws.solve(order, centres, radii)?;
            ws.kinetic_gradient(centres, radii, v, g);
            Ok(())
        })
    }

    fn order_used(&self, centres: &[[f64; 2]], radii: &[f64]) -> Option<usize> {
        self.order_for(centres, radii).ok()
    }
}
