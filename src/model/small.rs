//! Fixed-size fast path of [`super::System`] for small rings (n ≤ [`MAX_N`]) with a pairwise
//! added-mass model ([`Pairwise`]): the same equations as the general path (docs/model.md §4), on
//! stack arrays whose sizes are compile-time constants, with no allocation and no dynamic
//! dispatch. The pair terms `w = 1/conj(d)`, `s = −2a_i²a_j²` of eqs. (4.1)–(4.3) come from
//! `far_field::pair_terms` and are computed once per evaluation, then shared by the mass matrix
//! (`s w²`) and the configuration force (`∂M/∂q` through `far_field::pair_gradient`).
//!
//! The angles' sines and cosines come from `libm::sincos` (one range reduction for both, inlined:
//! the standard library's two calls were a quarter of an n = 3 right-hand side).
//!
//! Every function returns `None` when the fast path cannot decide (the mass matrix failed its
//! block factorisation, or the cheap positive-definiteness test was inconclusive); the
//! caller then runs the general path, which produces the error with its numbers.

use super::ring::{Ring, RingKind};
use crate::added_mass::far_field::{pair_block, pair_gradient, pair_terms};
use crate::added_mass::Pairwise;
use libm::sincos as sin_cos;

/// Largest ring on the fast path.
pub(crate) const MAX_N: usize = 8;

/// The ring's parameters in fixed arrays, and which variant is evaluated.
#[derive(Debug, Clone)]
pub(crate) struct Small {
    model: Pairwise,
    n: usize,
    free: bool,
    locked: bool,
    eps: f64,
    a: [f64; MAX_N],
    a2: [f64; MAX_N],
    alpha: [f64; MAX_N],
    k: [f64; MAX_N],
}

/// Kinematics and pair terms at one configuration (`N` cylinders, `D` full coordinates).
struct Frame<const N: usize, const D: usize> {
    /// Full coordinates `Q` (locked: `Θ` repeated).
    q: [f64; D],
    centres: [[f64; 2]; N],
    tangents: [[f64; 2]; N],
    /// `(w, s)` of pair (i, j), i < j.
    pairs: [[((f64, f64), f64); N]; N],
    /// `R(s w²)` of pair (i, j), i < j, as `(re, im)`.
    blocks: [[(f64, f64); N]; N],
}

/// `self.f::<N, M, D>(args)` for the ring's size: `N = n` cylinders, `M = 2` ring-centre
/// coordinates of a free ring (0 for a fixed one), `D = N + M`.
macro_rules! dispatch {
    ($self:ident, $f:ident ( $($arg:expr),* )) => {
        match $self.free {
            true => dispatch!(@n $self, $f, 2 $(, $arg)*),
            false => dispatch!(@n $self, $f, 0 $(, $arg)*),
        }
    };
    (@n $self:ident, $f:ident, $m:literal $(, $arg:expr)*) => {
        match $self.n {
            2 => $self.$f::<2, $m, { 2 + $m }>($($arg),*),
            3 => $self.$f::<3, $m, { 3 + $m }>($($arg),*),
            4 => $self.$f::<4, $m, { 4 + $m }>($($arg),*),
            5 => $self.$f::<5, $m, { 5 + $m }>($($arg),*),
            6 => $self.$f::<6, $m, { 6 + $m }>($($arg),*),
            7 => $self.$f::<7, $m, { 7 + $m }>($($arg),*),
            8 => $self.$f::<8, $m, { 8 + $m }>($($arg),*),
            _ => None,
        }
    };
}

/// A fast-path entry point `$name` and its twin `$avx` compiled for AVX2 CPUs, chosen at run
/// time: three-operand instructions (no register copies around every two-operand SSE2
/// operation) and wider vectors. Both run the same operations in the same order (no fused
/// multiply–add, no reassociation), so their results agree bit for bit.
macro_rules! twin {
    ($(#[$doc:meta])* fn $name:ident / $avx:ident ($($a:ident: $t:ty),*) => $f:ident) => {
        $(#[$doc])*
        pub(crate) fn $name(&self, $($a: $t),*) -> Option<()> {
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2 (checked just above).
                return unsafe { self.$avx($($a),*) };
            }
            dispatch!(self, $f($($a),*))
        }

        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        fn $avx(&self, $($a: $t),*) -> Option<()> {
            dispatch!(self, $f($($a),*))
        }
    };
}

impl Small {
    /// The fast path for `ring` with `model`, if the ring is small enough.
    pub(crate) fn new(ring: &Ring, model: Option<Pairwise>, locked: bool) -> Option<Small> {
        let model = model?;
        let n = ring.n;
        if n > MAX_N {
            return None;
        }
        let fill = |v: &[f64]| {
            let mut out = [0.0; MAX_N];
            out[..n].copy_from_slice(v);
            out
        };
        Some(Small {
            model,
            n,
            free: ring.kind == RingKind::Free,
            locked,
            eps: ring.epsilon,
            a: fill(&ring.radii),
            a2: fill(&ring.radii.iter().map(|a| a * a).collect::<Vec<_>>()),
            alpha: fill(&ring.alpha),
            k: fill(&ring.springs),
        })
    }

    twin! {
        /// Hamilton's equations `dy = (M⁻¹p, ∂L/∂q)` at `y = (q, p)` (system coordinates).
        fn rhs / rhs_avx2 (y: &[f64], dy: &mut [f64]) => rhs_n
    }

    twin! {
        /// `q̇ = M(q)⁻¹ p`.
        fn velocity / velocity_avx2 (q: &[f64], p: &[f64], qdot: &mut [f64]) => velocity_n
    }

    twin! {
        /// `q̇ = M(q)⁻¹ p` with the centres and tangents at `q` (one frame for both: an observation).
        fn velocity_kinematics / velocity_kinematics_avx2 (
            q: &[f64], p: &[f64], qdot: &mut [f64], centres: &mut [[f64; 2]], tangents: &mut [[f64; 2]]
        ) => velocity_kinematics_n
    }

    twin! {
        /// `∂L/∂q (q, q̇)` (system coordinates).
        fn lagrangian_force / lagrangian_force_avx2 (q: &[f64], qdot: &[f64], f: &mut [f64]) => force_n
    }

    twin! {
        /// `Some(())` when the configuration certainly passes the per-step checks: no two circles
        /// touch (`|d|² > (a_i + a_j)²`) and `M_add` is positive definite by the sufficient
        /// block-Gershgorin condition on `D^{-1/2} M_add D^{-1/2}`, `D = diag(a_i² I₂)`:
        /// `Σ_{j≠i} 2 a_i a_j / |d_ij|² < 1` for every i (the scaled pair block has spectral norm
        /// `2 a_i a_j / |d|²`). `None`: inconclusive, run the full check.
        fn configuration_ok / configuration_ok_avx2 (q: &[f64]) => check_n
    }

    fn dof_sys<const N: usize, const O: usize, const D: usize>(&self) -> usize {
        if self.locked {
            O + 1
        } else {
            N + O
        }
    }

    /// Full coordinates from the system's (`Θ` repeated when locked).
    #[inline(always)]
    fn expand<const N: usize, const O: usize, const D: usize>(&self, q: &[f64]) -> [f64; D] {
        let mut out = [0.0; D];
        out[..O].copy_from_slice(&q[..O]);
        for i in 0..N {
            out[O + i] = if self.locked { q[O] } else { q[O + i] };
        }
        out
    }

    #[inline(always)]
    fn frame<const N: usize, const O: usize, const D: usize>(&self, q: &[f64]) -> Frame<N, D> {
        let qf = self.expand::<N, O, D>(q);
        let r0 = if O == 2 { [qf[0], qf[1]] } else { [0.0; 2] };
        let inv_eps = 1.0 / self.eps;
        let mut f = Frame {
            q: qf,
            centres: [[0.0; 2]; N],
            tangents: [[0.0; 2]; N],
            pairs: [[((0.0, 0.0), 0.0); N]; N],
            blocks: [[(0.0, 0.0); N]; N],
        };
        for i in 0..N {
            let (s, c) = sin_cos(self.alpha[i] + self.eps * qf[O + i]);
            f.centres[i] = [r0[0] + inv_eps * c, r0[1] + inv_eps * s];
            f.tangents[i] = [-s, c];
        }
        if self.model == Pairwise::FarField {
            for i in 0..N {
                for j in i + 1..N {
                    let d = [
                        f.centres[j][0] - f.centres[i][0],
                        f.centres[j][1] - f.centres[i][1],
                    ];
                    let (w, s) = pair_terms(d, self.a2[i], self.a2[j]);
                    f.pairs[i][j] = (w, s);
                    let b = pair_block(w, s);
                    f.blocks[i][j] = b;
                }
            }
        }
        f
    }

    /// `R(b) v` for the pair block `R(b) = [[re, im], [im, −re]]`.
    #[inline(always)]
    pub(crate) fn block_times((re, im): (f64, f64), v: [f64; 2]) -> [f64; 2] {
        [re * v[0] + im * v[1], im * v[0] - re * v[1]]
    }

    /// The full mass matrix `Jᵀ G J` (docs/model.md §2), reduced `Bᵀ M B` when locked; returns its
    /// size. Each pair's blocks `G_ij t_j`, `G_ji t_i` are formed once; unlocked, only the lower
    /// triangle is written (all the solve reads).
    #[inline(always)]
    fn mass<const N: usize, const O: usize, const D: usize>(
        &self,
        f: &Frame<N, D>,
        m: &mut [[f64; D]; D],
    ) -> usize {
        let mut full = [[0.0; D]; D];
        // Column sums Σ_i G_ij t_j (the x–Θ_j block), accumulated in the order i = 0 … N−1.
        let mut col = [[0.0; 2]; N];
        let far = self.model == Pairwise::FarField;
        for i in 0..N {
            let ti = f.tangents[i];
            let gt = [2.0 * self.a2[i] * ti[0], 2.0 * self.a2[i] * ti[1]];
            full[O + i][O + i] = ti[0] * gt[0] + ti[1] * gt[1];
            col[i] = [col[i][0] + gt[0], col[i][1] + gt[1]];
            for j in i + 1..N {
                if !far {
                    break;
                }
                let tj = f.tangents[j];
                let b = f.blocks[i][j];
                let (u, v) = (Self::block_times(b, ti), Self::block_times(b, tj));
                full[O + j][O + i] = tj[0] * u[0] + tj[1] * u[1];
                col[i] = [col[i][0] + u[0], col[i][1] + u[1]];
                col[j] = [col[j][0] + v[0], col[j][1] + v[1]];
            }
        }
        if O == 2 {
            let mut s = [[0.0; 2]; 2];
            for i in 0..N {
                s[0][0] += 2.0 * self.a2[i];
                s[1][1] += 2.0 * self.a2[i];
                for j in i + 1..N {
                    if !far {
                        break;
                    }
                    let (re, im) = f.blocks[i][j];
                    s[0][0] += 2.0 * re;
                    s[0][1] += 2.0 * im;
                    s[1][1] -= 2.0 * re;
                }
            }
            full[0][0] = s[0][0];
            full[1][0] = s[0][1];
            full[1][1] = s[1][1];
            for (j, c) in col.iter().enumerate() {
                full[O + j][0] = c[0];
                full[O + j][1] = c[1];
            }
        }
        if !self.locked {
            *m = full;
            return N + O;
        }
        // Bᵀ M B: every entry of the symmetric M, the upper from the lower triangle.
        let red = |k: usize| k.min(O);
        *m = [[0.0; D]; D];
        for r in 0..N + O {
            for c in 0..N + O {
                let v = if c <= r { full[r][c] } else { full[c][r] };
                m[red(r)][red(c)] += v;
            }
        }
        O + 1
    }

    /// `∂L/∂Q` (full coordinates) at the frame with full rates `qd / σ`, reduced to the system's:
    /// the velocity terms are quadratic in the rates, so they are computed from `qd` and
    /// multiplied by `scale2 = 1/σ²`.
    #[inline(always)]
    fn force<const N: usize, const O: usize, const D: usize>(
        &self,
        f: &Frame<N, D>,
        qd: &[f64; D],
        scale2: f64,
        out: &mut [f64],
    ) {
        let mut xdot = [[0.0; 2]; N];
        let v0 = if O == 2 { [qd[0], qd[1]] } else { [0.0; 2] };
        for i in 0..N {
            let th = qd[O + i];
            xdot[i] = [v0[0] + th * f.tangents[i][0], v0[1] + th * f.tangents[i][1]];
        }
        let mut grad = [[0.0; 2]; N];
        // (G ẋ)_m = 2a_m² ẋ_m + Σ_{j≠m} R(b_mj) ẋ_j, summed over j in increasing order.
        let mut gx: [[f64; 2]; N] =
            std::array::from_fn(|i| [2.0 * self.a2[i] * xdot[i][0], 2.0 * self.a2[i] * xdot[i][1]]);
        if self.model == Pairwise::FarField {
            for i in 0..N {
                let ui = (xdot[i][0], xdot[i][1]);
                for j in i + 1..N {
                    let b = f.blocks[i][j];
                    let (u, v) = (Self::block_times(b, xdot[j]), Self::block_times(b, xdot[i]));
                    gx[i] = [gx[i][0] + u[0], gx[i][1] + u[1]];
                    gx[j] = [gx[j][0] + v[0], gx[j][1] + v[1]];
                    let (w, s) = f.pairs[i][j];
                    let (gx, gy) = pair_gradient(w, s, ui, (xdot[j][0], xdot[j][1]));
                    grad[j][0] += gx;
                    grad[j][1] += gy;
                    grad[i][0] -= gx;
                    grad[i][1] -= gy;
                }
            }
        }
        let th = &f.q[O..O + N];
        let mut du = [0.0; N];
        for i in 0..N {
            let j = (i + 1) % N;
            let s = self.k[i] * (th[j] - th[i]);
            du[j] += s;
            du[i] -= s;
        }
        out[..O].fill(0.0);
        if self.locked {
            out[O] = 0.0;
        }
        for m in 0..N {
            let t = f.tangents[m];
            let g = gx[m];
            let centripetal = -self.eps * qd[O + m] * (g[0] * t[1] - g[1] * t[0]);
            let fluid = grad[m][0] * t[0] + grad[m][1] * t[1];
            let fm = scale2 * (centripetal + fluid) - du[m];
            if self.locked {
                out[O] += fm;
            } else {
                out[O + m] = fm;
            }
        }
    }

    /// [`Small::solve`] with a compile-time size in each branch (so the loops unroll).
    #[inline(always)]
    fn solve_sized<const O: usize, const D: usize>(
        m: &mut [[f64; D]; D],
        locked: bool,
        b: &mut [f64],
    ) -> Option<f64> {
        if locked {
            Self::solve(m, O + 1, b)
        } else {
            Self::solve(m, D, b)
        }
    }

    /// Solve `M x = b` in place up to a returned scale `σ > 0` (`b` becomes `σ x`; `M` symmetric
    /// of size `d`, lower triangle read and overwritten) by block elimination: the leading
    /// unknowns in pairs, each 2×2 pivot block `P` inverted explicitly (one division), the last
    /// `r ≤ 3` unknowns by [`Small::solve_last`]. Sizes `d > 7` (n = 8 free ring, fixed rings of
    /// 8) use [`Small::solve_ldl`]: there the longer Schur updates cost more than the divisions
    /// they take off the chain (one n = 8 right-hand side 605 ns with `LDLᵀ`, 690 ns blocked;
    /// n = 3: 117 → 95 ns, n = 5: 289 → 219 ns blocked).
    /// `None` if a pivot block or the last block is not positive definite (Sylvester's minors),
    /// i.e. `M` is not. The chain of dependent divisions, the latency that bounds a small solve,
    /// is at most about `d/2` long instead of the `d` of an `LDLᵀ` factorisation; for odd `d`
    /// (the n = 3 free ring) there is none before the caller's division by `σ`.
    #[inline(always)]
    fn solve<const D: usize>(m: &mut [[f64; D]; D], d: usize, b: &mut [f64]) -> Option<f64> {
        if d > 7 {
            return Self::solve_ldl(m, d, b).map(|()| 1.0);
        }
        let mut k = 0;
        while d - k > 3 {
            Self::eliminate_pair(m, (d, k, d % 2 == 1), b)?;
            k += 2;
        }
        let sigma = Self::solve_last(m, k, d - k, b)?;
        while k > 0 {
            k -= 2;
            // σ x_P = P⁻¹ (σ b_P − Σ_i B_iᵀ σ x_i).
            let (mut r0, mut r1) = (sigma * b[k], sigma * b[k + 1]);
            for i in k + 2..d {
                r0 -= m[i][k] * b[i];
                r1 -= m[i][k + 1] * b[i];
            }
            let (i00, i10, i11) = (m[k][k], m[k + 1][k], m[k + 1][k + 1]);
            (b[k], b[k + 1]) = (i00 * r0 + i10 * r1, i10 * r0 + i11 * r1);
        }
        Some(sigma)
    }

    /// [`Small::solve`] for `d > 7`: `M x = b` in place by `M = L D Lᵀ` (`L` unit lower triangular; `M` of size `d`,
    /// lower triangle read; `L` overwrites it below the diagonal, `D⁻¹` on it); `None` if a pivot
    /// is not positive (`M` not positive definite). No square roots: each column waits for one
    /// division only, the latency that bounds a small solve.
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // textbook index form of the factorisation and substitution
    pub(crate) fn solve_ldl<const D: usize>(
        m: &mut [[f64; D]; D],
        d: usize,
        b: &mut [f64],
    ) -> Option<()> {
        let mut piv = [0.0; D];
        for j in 0..d {
            // w_k = L_jk D_k (k < j); D_j = M_jj − Σ L_jk w_k.
            let mut w = [0.0; D];
            let mut s = m[j][j];
            for k in 0..j {
                w[k] = m[j][k] * piv[k];
                s -= m[j][k] * w[k];
            }
            if s.is_nan() || s <= 0.0 {
                return None;
            }
            piv[j] = s;
            let inv = 1.0 / s;
            m[j][j] = inv;
            // Two rows at a time (two independent chains sharing the loads of `w`); each entry
            // takes its products in the order k = 0, 1, … as one row alone would.
            let mut i = j + 1;
            while i + 1 < d {
                let (mut t0, mut t1) = (m[i][j], m[i + 1][j]);
                for k in 0..j {
                    t0 -= m[i][k] * w[k];
                    t1 -= m[i + 1][k] * w[k];
                }
                m[i][j] = t0 * inv;
                m[i + 1][j] = t1 * inv;
                i += 2;
            }
            if i < d {
                let mut t = m[i][j];
                for k in 0..j {
                    t -= m[i][k] * w[k];
                }
                m[i][j] = t * inv;
            }
        }
        for i in 0..d {
            let mut s = b[i];
            for k in 0..i {
                s -= m[i][k] * b[k];
            }
            b[i] = s;
        }
        for i in (0..d).rev() {
            let mut s = b[i] * m[i][i];
            for k in i + 1..d {
                s -= m[k][i] * b[k];
            }
            b[i] = s;
        }
        Some(())
    }

    /// One block step of [`Small::solve`] on the pivot block `P` = rows/columns `k, k + 1`: `P⁻¹`
    /// replaces `P` (the rows `B_i` below it stay, for the back substitution), and the trailing
    /// block and right-hand side become their Schur complements, `S_ij − B_i P⁻¹ B_jᵀ` and
    /// `b_i − B_i P⁻¹ b_P`. With `scaled`, both are multiplied by `det P > 0` and formed with
    /// `adj(P)` instead, so the division `1/det P` (then needed only by the back substitution)
    /// runs beside the rest of the elimination; used when the last block is the 3×3 solved by
    /// its adjugate, whose scale [`Small::solve`] returns anyway (before the two `LDLᵀ` pivots of
    /// an even size the unscaled form stays, the closer one on the near-singular n = 2 free ring).
    #[inline(always)]
    fn eliminate_pair<const D: usize>(
        m: &mut [[f64; D]; D],
        (d, k, scaled): (usize, usize, bool),
        b: &mut [f64],
    ) -> Option<()> {
        let (p00, p10, p11) = (m[k][k], m[k + 1][k], m[k + 1][k + 1]);
        let det = p00 * p11 - p10 * p10;
        if !(p00 > 0.0 && det > 0.0) {
            return None;
        }
        let inv = 1.0 / det;
        let (i00, i10, i11) = (p11 * inv, -p10 * inv, p00 * inv);
        (m[k][k], m[k + 1][k], m[k + 1][k + 1]) = (i00, i10, i11);
        // x_i = P⁻¹ B_iᵀ, or adj(P) B_iᵀ when scaled.
        let (a00, a10, a11, c) = if scaled {
            (p11, -p10, p00, det)
        } else {
            (i00, i10, i11, 1.0)
        };
        let mut x = [[0.0; 2]; D];
        for i in k + 2..d {
            let (b0, b1) = (m[i][k], m[i][k + 1]);
            x[i] = [a00 * b0 + a10 * b1, a10 * b0 + a11 * b1];
            for j in k + 2..=i {
                m[i][j] = c * m[i][j] - (b0 * x[j][0] + b1 * x[j][1]);
            }
            b[i] = c * b[i] - (x[i][0] * b[k] + x[i][1] * b[k + 1]);
        }
        Some(())
    }

    /// The last `r ≤ 3` unknowns of [`Small::solve`] (rows `k …`, block `S`, its leading minors
    /// checked positive; returns the scale `σ` of [`Small::solve`]): three by the adjugate,
    /// `σ x = adj(S) b` with `σ = det S`, the division left to the caller; two by two
    /// `LDLᵀ` pivots, which on the near-singular n = 2 free ring agree with the general path's
    /// Cholesky solve 3× more closely than the 2×2 adjugate (4e-14 against 1.6e-13 relative).
    #[inline(always)]
    fn solve_last<const D: usize>(
        m: &[[f64; D]; D],
        k: usize,
        r: usize,
        b: &mut [f64],
    ) -> Option<f64> {
        let s = |i: usize, j: usize| m[k + i][k + j];
        match r {
            0 => Some(1.0),
            1 => {
                let s00 = s(0, 0);
                (s00 > 0.0).then(|| {
                    b[k] /= s00;
                    1.0
                })
            }
            2 => {
                let (s00, s10, s11) = (s(0, 0), s(1, 0), s(1, 1));
                let l = s10 / s00;
                let d1 = s11 - l * s10;
                if !(s00 > 0.0 && d1 > 0.0) {
                    return None;
                }
                let (b0, b1) = (b[k], b[k + 1]);
                let x1 = (b1 - l * b0) / d1;
                b[k] = (b0 - s10 * x1) / s00;
                b[k + 1] = x1;
                Some(1.0)
            }
            _ => {
                let (s00, s10, s11) = (s(0, 0), s(1, 0), s(1, 1));
                let (s20, s21, s22) = (s(2, 0), s(2, 1), s(2, 2));
                // Cofactors (the adjugate is symmetric).
                let c00 = s11 * s22 - s21 * s21;
                let c10 = s21 * s20 - s10 * s22;
                let c20 = s10 * s21 - s11 * s20;
                let c11 = s00 * s22 - s20 * s20;
                let c21 = s10 * s20 - s00 * s21;
                let c22 = s00 * s11 - s10 * s10;
                let det = s00 * c00 + s10 * c10 + s20 * c20;
                if !(s00 > 0.0 && c22 > 0.0 && det > 0.0) {
                    return None;
                }
                let (b0, b1, b2) = (b[k], b[k + 1], b[k + 2]);
                b[k] = c00 * b0 + c10 * b1 + c20 * b2;
                b[k + 1] = c10 * b0 + c11 * b1 + c21 * b2;
                b[k + 2] = c20 * b0 + c21 * b1 + c22 * b2;
                Some(det)
            }
        }
    }

    #[inline(always)]
    fn velocity_kinematics_n<const N: usize, const O: usize, const D: usize>(
        &self,
        q: &[f64],
        p: &[f64],
        qdot: &mut [f64],
        centres: &mut [[f64; 2]],
        tangents: &mut [[f64; 2]],
    ) -> Option<()> {
        let f = self.frame::<N, O, D>(q);
        centres[..N].copy_from_slice(&f.centres);
        tangents[..N].copy_from_slice(&f.tangents);
        self.velocity_at::<N, O, D>(&f, p, qdot)
    }

    #[inline(always)]
    fn velocity_n<const N: usize, const O: usize, const D: usize>(
        &self,
        q: &[f64],
        p: &[f64],
        qdot: &mut [f64],
    ) -> Option<()> {
        let f = self.frame::<N, O, D>(q);
        self.velocity_at::<N, O, D>(&f, p, qdot)
    }

    /// `q̇ = M⁻¹ p` at the frame `f`.
    #[inline(always)]
    fn velocity_at<const N: usize, const O: usize, const D: usize>(
        &self,
        f: &Frame<N, D>,
        p: &[f64],
        qdot: &mut [f64],
    ) -> Option<()> {
        let mut m = [[0.0; D]; D];
        let d = self.mass::<N, O, D>(f, &mut m);
        qdot[..d].copy_from_slice(&p[..d]);
        let inv = 1.0 / Self::solve_sized::<O, D>(&mut m, self.locked, qdot)?;
        qdot[..d].iter_mut().for_each(|v| *v *= inv);
        Some(())
    }

    #[inline(always)]
    fn force_n<const N: usize, const O: usize, const D: usize>(
        &self,
        q: &[f64],
        qdot: &[f64],
        out: &mut [f64],
    ) -> Option<()> {
        let f = self.frame::<N, O, D>(q);
        let qd = self.expand::<N, O, D>(qdot);
        self.force::<N, O, D>(&f, &qd, 1.0, out);
        Some(())
    }

    #[inline(always)]
    fn rhs_n<const N: usize, const O: usize, const D: usize>(
        &self,
        y: &[f64],
        dy: &mut [f64],
    ) -> Option<()> {
        let d = self.dof_sys::<N, O, D>();
        let (q, p) = y.split_at(d);
        let (dq, dp) = dy.split_at_mut(d);
        let f = self.frame::<N, O, D>(q);
        let mut m = [[0.0; D]; D];
        self.mass::<N, O, D>(&f, &mut m);
        dq.copy_from_slice(p);
        // σ q̇ without the division by σ, which runs beside the force (quadratic in q̇).
        let sigma = Self::solve_sized::<O, D>(&mut m, self.locked, dq)?;
        let inv = 1.0 / sigma;
        let qd = self.expand::<N, O, D>(dq);
        self.force::<N, O, D>(&f, &qd, inv * inv, dp);
        dq.iter_mut().for_each(|v| *v *= inv);
        Some(())
    }

    #[inline(always)]
    fn check_n<const N: usize, const O: usize, const D: usize>(&self, q: &[f64]) -> Option<()> {
        let f = self.frame::<N, O, D>(q);
        let mut row = [0.0; N];
        for i in 0..N {
            for j in i + 1..N {
                let d = [
                    f.centres[j][0] - f.centres[i][0],
                    f.centres[j][1] - f.centres[i][1],
                ];
                let r2 = d[0] * d[0] + d[1] * d[1];
                let s = self.a[i] + self.a[j];
                if r2.is_nan() || r2 <= s * s {
                    return None;
                }
                let c = 2.0 * self.a[i] * self.a[j] / r2;
                row[i] += c;
                row[j] += c;
            }
        }
        let pd = self.model == Pairwise::SelfOnly || row[..N].iter().all(|&r| r < 1.0);
        pd.then_some(())
    }
}
