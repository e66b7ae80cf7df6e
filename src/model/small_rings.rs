//! Fixed-capacity fast path of [`super::Rings`] for a pairwise added-mass model ([`Pairwise`]):
//! the equations of docs/model.md §8 on stack arrays (no allocation, no dynamic dispatch), as
//! `model::small` does for one ring, and with its pieces: the pair terms `w = 1/conj(d)`,
//! `s = −2a_i²a_j²` and the block `R(s w²)` of eqs. (4.1)–(4.3) (`far_field::pair_terms`,
//! `pair_block`), the configuration force of each pair (`far_field::pair_gradient`), `R(b) v`
//! ([`Small::block_times`]) and the `LDLᵀ` solve ([`Small::solve_ldl`]).
//!
//! ```text
//! M = Σ_{i,j} J_iᵀ G_ij J_j,  G_ii = 2a_i² I₂ (body + self added mass),  G_ij = R(s w²) (i ≠ j)
//! J_i = [e_x e_y | t_i]  (columns x_O, y_O of the cylinder's ring if free, and its Θ_i)
//! ∂L/∂x_O,r = Σ_{i∈r} g_i,   ∂L/∂Θ_m = −ε_r Θ̇_m (GẊ)_m·n_m + g_m·t_m − ∂U/∂Θ_m
//! ```
//!
//! with `g_i = ½ Ẋᵀ ∂M_add/∂r_i Ẋ`. Arrays have a capacity `C ≥ dof ≥ N` picked per system from 8,
//! 12, 16 and 24 (the smallest that holds it); larger systems take the general path. Every function returns `None` when the
//! fast path cannot decide (a pivot not positive, the cheap positive-definiteness test
//! inconclusive); the caller then runs the general path, which produces the error with its numbers.

use super::ring::RingKind;
use super::rings::Placed;
use super::small::Small;
use crate::added_mass::far_field::{pair_block, pair_gradient, pair_terms};
use crate::added_mass::Pairwise;
use libm::sincos as sin_cos;

/// Largest system on the fast path (degrees of freedom, hence also cylinders).
const MAX: usize = 24;

/// Marks a cylinder of a fixed ring in [`SmallRings::cq`].
const PINNED: usize = usize::MAX;

/// The parameters of every cylinder in fixed arrays (index = cylinder of `X`).
#[derive(Debug, Clone)]
pub(crate) struct SmallRings {
    model: Pairwise,
    /// Cylinders `N` and coordinates `dof`.
    n: usize,
    dof: usize,
    a: [f64; MAX],
    a2: [f64; MAX],
    alpha: [f64; MAX],
    /// `ε_r` of the cylinder's ring and `1/ε_r`.
    eps: [f64; MAX],
    inv_eps: [f64; MAX],
    /// Spring constant from this cylinder to the next of its ring.
    k: [f64; MAX],
    /// The next cylinder of the ring (mod n_r).
    next: [usize; MAX],
    /// Index of `Θ_i` in `q`.
    th: [usize; MAX],
    /// Index of the ring's `x_O` in `q` ([`PINNED`] for a fixed ring).
    cq: [usize; MAX],
    /// A fixed ring's pin (zero for a free ring).
    pin: [[f64; 2]; MAX],
}

/// Kinematics and pair terms at one configuration, capacity `N` cylinders.
struct Frame<const N: usize> {
    centres: [[f64; 2]; N],
    tangents: [[f64; 2]; N],
    /// `(w, s)` of pair (i, j), i < j.
    pairs: [[((f64, f64), f64); N]; N],
    /// `R(s w²)` of pair (i, j), i < j, as `(re, im)`.
    blocks: [[(f64, f64); N]; N],
}

impl SmallRings {
    /// The fast path for the rings `parts` with `model`, if they fit in the largest capacity.
    pub(crate) fn new(parts: &[Placed], model: Option<Pairwise>) -> Option<SmallRings> {
        let model = model?;
        let n: usize = parts.iter().map(|p| p.ring.n).sum();
        let dof: usize = parts.iter().map(|p| p.ring.dof()).sum();
        if dof > MAX {
            return None;
        }
        let mut s = SmallRings {
            model,
            n,
            dof,
            a: [0.0; MAX],
            a2: [0.0; MAX],
            alpha: [0.0; MAX],
            eps: [0.0; MAX],
            inv_eps: [0.0; MAX],
            k: [0.0; MAX],
            next: [0; MAX],
            th: [0; MAX],
            cq: [PINNED; MAX],
            pin: [[0.0; 2]; MAX],
        };
        for p in parts {
            let (ring, o) = (&p.ring, p.ring.offset());
            for m in 0..ring.n {
                let i = p.c0 + m;
                (s.a[i], s.a2[i]) = (ring.radii[m], ring.radii[m] * ring.radii[m]);
                (s.alpha[i], s.eps[i], s.k[i]) = (ring.alpha[m], ring.epsilon, ring.springs[m]);
                s.inv_eps[i] = 1.0 / ring.epsilon;
                s.next[i] = p.c0 + (m + 1) % ring.n;
                s.th[i] = p.q0 + o + m;
                if ring.kind == RingKind::Free {
                    s.cq[i] = p.q0;
                } else {
                    s.pin[i] = p.pin;
                }
            }
        }
        Some(s)
    }

    /// Hamilton's equations `dy = (M⁻¹p, ∂L/∂q)` at `y = (q, p)`.
    pub(crate) fn rhs(&self, y: &[f64], dy: &mut [f64]) -> Option<()> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            return unsafe { self.rhs_avx2(y, dy) };
        }
        self.rhs_any(y, dy)
    }

    /// [`SmallRings::rhs`] compiled for AVX2 (as `model::small`'s twins: the same operations in
    /// the same order, no fused multiply–add, so both agree bit for bit).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn rhs_avx2(&self, y: &[f64], dy: &mut [f64]) -> Option<()> {
        self.rhs_any(y, dy)
    }

    #[inline(always)]
    fn rhs_any(&self, y: &[f64], dy: &mut [f64]) -> Option<()> {
        match (self.n, self.dof) {
            (6, 10) => self.rhs_c::<6, 10, true>(y, dy),
            (6, 8) => self.rhs_c::<6, 8, true>(y, dy),
            (6, 6) => self.rhs_c::<6, 6, true>(y, dy),
            (_, 0..=8) => self.rhs_c::<8, 8, false>(y, dy),
            (_, 9..=12) => self.rhs_c::<12, 12, false>(y, dy),
            (_, 13..=16) => self.rhs_c::<16, 16, false>(y, dy),
            _ => self.rhs_c::<MAX, MAX, false>(y, dy),
        }
    }

    /// `q̇ = M(q)⁻¹ p`.
    pub(crate) fn velocity(&self, q: &[f64], p: &[f64], qdot: &mut [f64]) -> Option<()> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            return unsafe { self.velocity_avx2(q, p, qdot) };
        }
        self.velocity_any(q, p, qdot)
    }

    /// [`SmallRings::velocity`] compiled for AVX2 (as `model::small`'s twins: the same operations in
    /// the same order, no fused multiply–add, so both agree bit for bit).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn velocity_avx2(&self, q: &[f64], p: &[f64], qdot: &mut [f64]) -> Option<()> {
        self.velocity_any(q, p, qdot)
    }

    #[inline(always)]
    fn velocity_any(&self, q: &[f64], p: &[f64], qdot: &mut [f64]) -> Option<()> {
        match (self.n, self.dof) {
            (6, 10) => self.velocity_c::<6, 10, true>(q, p, qdot),
            (6, 8) => self.velocity_c::<6, 8, true>(q, p, qdot),
            (6, 6) => self.velocity_c::<6, 6, true>(q, p, qdot),
            (_, 0..=8) => self.velocity_c::<8, 8, false>(q, p, qdot),
            (_, 9..=12) => self.velocity_c::<12, 12, false>(q, p, qdot),
            (_, 13..=16) => self.velocity_c::<16, 16, false>(q, p, qdot),
            _ => self.velocity_c::<MAX, MAX, false>(q, p, qdot),
        }
    }

    /// `∂L/∂q (q, q̇)`.
    pub(crate) fn lagrangian_force(&self, q: &[f64], qdot: &[f64], f: &mut [f64]) -> Option<()> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            return unsafe { self.lagrangian_force_avx2(q, qdot, f) };
        }
        self.lagrangian_force_any(q, qdot, f)
    }

    /// [`SmallRings::lagrangian_force`] compiled for AVX2 (as `model::small`'s twins: the same operations in
    /// the same order, no fused multiply–add, so both agree bit for bit).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn lagrangian_force_avx2(&self, q: &[f64], qdot: &[f64], f: &mut [f64]) -> Option<()> {
        self.lagrangian_force_any(q, qdot, f)
    }

    #[inline(always)]
    fn lagrangian_force_any(&self, q: &[f64], qdot: &[f64], f: &mut [f64]) -> Option<()> {
        match (self.n, self.dof) {
            (6, 10) => self.force_c::<6, 10, true>(q, qdot, f),
            (6, 8) => self.force_c::<6, 8, true>(q, qdot, f),
            (6, 6) => self.force_c::<6, 6, true>(q, qdot, f),
            (_, 0..=8) => self.force_c::<8, 8, false>(q, qdot, f),
            (_, 9..=12) => self.force_c::<12, 12, false>(q, qdot, f),
            (_, 13..=16) => self.force_c::<16, 16, false>(q, qdot, f),
            _ => self.force_c::<MAX, MAX, false>(q, qdot, f),
        }
    }

    /// `Some(())` when the configuration certainly passes the per-step checks: no two circles
    /// (of one ring or of two) touch, and `M_add ≻ 0` by the block-Gershgorin condition
    /// `Σ_{j≠i} 2 a_i a_j / |d_ij|² < 1` of `model::small`. `None`: inconclusive.
    pub(crate) fn configuration_ok(&self, q: &[f64]) -> Option<()> {
        match (self.n, self.dof) {
            (6, _) => self.check_c::<6, 6, true>(q),
            _ => self.check_c::<MAX, MAX, false>(q),
        }
    }

    #[inline(always)]
    fn check_c<const N: usize, const D: usize, const E: bool>(&self, q: &[f64]) -> Option<()> {
        let (n, _) = self.sizes::<N, D, E>();
        let mut row = [0.0; N];
        let (c, _) = self.kinematics::<N, E>(q);
        for i in 0..n {
            for j in i + 1..n {
                let d = [c[j][0] - c[i][0], c[j][1] - c[i][1]];
                let r2 = d[0] * d[0] + d[1] * d[1];
                let s = self.a[i] + self.a[j];
                if r2.is_nan() || r2 <= s * s {
                    return None;
                }
                let x = 2.0 * self.a[i] * self.a[j] / r2;
                row[i] += x;
                row[j] += x;
            }
        }
        let pd = self.model == Pairwise::SelfOnly || row[..n].iter().all(|&r| r < 1.0);
        pd.then_some(())
    }

    /// Cylinders and coordinates: the capacities `N`, `D` themselves when the system has
    /// exactly that shape (`E`, so that the loops have compile-time bounds), else its own.
    #[inline(always)]
    fn sizes<const N: usize, const D: usize, const E: bool>(&self) -> (usize, usize) {
        if E {
            (N, D)
        } else {
            (self.n, self.dof)
        }
    }

    /// Centres and tangents of every cylinder at `q` (docs/model.md §2 within each ring).
    #[inline(always)]
    fn kinematics<const N: usize, const E: bool>(
        &self,
        q: &[f64],
    ) -> ([[f64; 2]; N], [[f64; 2]; N]) {
        let (mut c, mut t) = ([[0.0; 2]; N], [[0.0; 2]; N]);
        let n = if E { N } else { self.n };
        for i in 0..n {
            let r0 = match self.cq[i] {
                PINNED => self.pin[i],
                k => [q[k], q[k + 1]],
            };
            let (s, co) = sin_cos(self.alpha[i] + self.eps[i] * q[self.th[i]]);
            let inv_eps = self.inv_eps[i];
            c[i] = [r0[0] + inv_eps * co, r0[1] + inv_eps * s];
            t[i] = [-s, co];
        }
        (c, t)
    }

    /// The kinematics at `q`; the pair terms are filled by [`SmallRings::mass`] (or
    /// [`SmallRings::fill_pairs`] when no mass matrix is formed).
    #[inline(always)]
    fn frame<const N: usize, const D: usize, const E: bool>(&self, q: &[f64]) -> Frame<N> {
        let (centres, tangents) = self.kinematics::<N, E>(q);
        Frame {
            centres,
            tangents,
            pairs: [[((0.0, 0.0), 0.0); N]; N],
            blocks: [[(0.0, 0.0); N]; N],
        }
    }

    /// The pair terms `(w, s)` and the block `R(s w²)` of pair (i, j), i < j, stored in the frame.
    #[inline(always)]
    fn pair<const N: usize>(&self, f: &mut Frame<N>, i: usize, j: usize) -> (f64, f64) {
        let (ci, cj) = (f.centres[i], f.centres[j]);
        let (w, s) = pair_terms([cj[0] - ci[0], cj[1] - ci[1]], self.a2[i], self.a2[j]);
        f.pairs[i][j] = (w, s);
        let b = pair_block(w, s);
        f.blocks[i][j] = b;
        b
    }

    /// Every pair's terms into the frame.
    #[inline(always)]
    fn fill_pairs<const N: usize, const D: usize, const E: bool>(&self, f: &mut Frame<N>) {
        let (n, _) = self.sizes::<N, D, E>();
        if self.model == Pairwise::FarField {
            for i in 0..n {
                for j in i + 1..n {
                    self.pair(f, i, j);
                }
            }
        }
    }

    /// The lower triangle of `M = Jᵀ G J` (size `dof`) at the frame.
    #[inline(always)]
    fn mass<const N: usize, const D: usize, const E: bool>(
        &self,
        f: &mut Frame<N>,
        m: &mut [[f64; D]; D],
    ) {
        let (n, _) = self.sizes::<N, D, E>();
        for i in 0..n {
            let (t, g, th) = (f.tangents[i], 2.0 * self.a2[i], self.th[i]);
            m[th][th] += g * (t[0] * t[0] + t[1] * t[1]);
            if self.cq[i] != PINNED {
                let k = self.cq[i];
                m[k][k] += g;
                m[k + 1][k + 1] += g;
                m[th][k] += g * t[0];
                m[th][k + 1] += g * t[1];
            }
        }
        if self.model != Pairwise::FarField {
            return;
        }
        for i in 0..n {
            let (ti, thi, ki) = (f.tangents[i], self.th[i], self.cq[i]);
            for j in i + 1..n {
                let (tj, thj, kj) = (f.tangents[j], self.th[j], self.cq[j]);
                let b = self.pair(f, i, j);
                let (u, v) = (Small::block_times(b, ti), Small::block_times(b, tj));
                // J_iᵀ G_ij J_j into the lower triangle. Cylinders are numbered ring by ring and a
                // ring's centre columns precede its Θ's, so Θ_j's row is below Θ_i's and ring i's
                // centre; Θ_i against ring j's centre depends on whether it is i's own ring.
                m[thj][thi] += ti[0] * v[0] + ti[1] * v[1];
                if ki != PINNED {
                    m[thj][ki] += v[0];
                    m[thj][ki + 1] += v[1];
                }
                if kj == PINNED {
                    continue;
                }
                if ki == kj {
                    // One free ring: G_ij and G_ji fall on the same centre block.
                    m[thi][kj] += u[0];
                    m[thi][kj + 1] += u[1];
                    m[kj][kj] += 2.0 * b.0;
                    m[kj + 1][kj] += 2.0 * b.1;
                    m[kj + 1][kj + 1] -= 2.0 * b.0;
                } else {
                    m[kj][thi] += u[0];
                    m[kj + 1][thi] += u[1];
                    if ki != PINNED {
                        m[kj][ki] += b.0;
                        m[kj][ki + 1] += b.1;
                        m[kj + 1][ki] += b.1;
                        m[kj + 1][ki + 1] -= b.0;
                    }
                }
            }
        }
    }

    /// `Ẋ_i = ṙ_O + Θ̇_i t_i` at the frame.
    #[inline(always)]
    fn cartesian<const N: usize, const D: usize, const E: bool>(
        &self,
        f: &Frame<N>,
        qd: &[f64],
    ) -> [[f64; 2]; N] {
        let mut x = [[0.0; 2]; N];
        let (n, _) = self.sizes::<N, D, E>();
        for (i, xi) in x.iter_mut().enumerate().take(n) {
            let v0 = match self.cq[i] {
                PINNED => [0.0; 2],
                k => [qd[k], qd[k + 1]],
            };
            let (th, t) = (qd[self.th[i]], f.tangents[i]);
            *xi = [v0[0] + th * t[0], v0[1] + th * t[1]];
        }
        x
    }

    /// `∂L/∂q` into `out` at the frame with rates `qd` (docs/model.md §8).
    #[inline(always)]
    fn force<const N: usize, const D: usize, const E: bool>(
        &self,
        f: &Frame<N>,
        q: &[f64],
        qd: &[f64],
        out: &mut [f64],
    ) {
        let (n, d) = self.sizes::<N, D, E>();
        let xdot = self.cartesian::<N, D, E>(f, qd);
        let mut grad = [[0.0; 2]; N];
        let mut gx = [[0.0; 2]; N];
        for i in 0..n {
            gx[i] = [2.0 * self.a2[i] * xdot[i][0], 2.0 * self.a2[i] * xdot[i][1]];
        }
        if self.model == Pairwise::FarField {
            for i in 0..n {
                let ui = (xdot[i][0], xdot[i][1]);
                for j in i + 1..n {
                    let b = f.blocks[i][j];
                    let (u, v) = (
                        Small::block_times(b, xdot[j]),
                        Small::block_times(b, xdot[i]),
                    );
                    gx[i] = [gx[i][0] + u[0], gx[i][1] + u[1]];
                    gx[j] = [gx[j][0] + v[0], gx[j][1] + v[1]];
                    let (w, s) = f.pairs[i][j];
                    let (px, py) = pair_gradient(w, s, ui, (xdot[j][0], xdot[j][1]));
                    grad[j] = [grad[j][0] + px, grad[j][1] + py];
                    grad[i] = [grad[i][0] - px, grad[i][1] - py];
                }
            }
        }
        out[..d].fill(0.0);
        for i in 0..n {
            let (j, th) = (self.next[i], self.th[i]);
            let s = self.k[i] * (q[self.th[j]] - q[th]);
            out[self.th[j]] -= s;
            out[th] += s;
        }
        for m in 0..n {
            let (t, g, th) = (f.tangents[m], gx[m], self.th[m]);
            let centripetal = -self.eps[m] * qd[th] * (g[0] * t[1] - g[1] * t[0]);
            out[th] += centripetal + grad[m][0] * t[0] + grad[m][1] * t[1];
            if self.cq[m] != PINNED {
                let k = self.cq[m];
                out[k] += grad[m][0];
                out[k + 1] += grad[m][1];
            }
        }
    }

    #[inline(always)]
    fn velocity_c<const N: usize, const D: usize, const E: bool>(
        &self,
        q: &[f64],
        p: &[f64],
        qdot: &mut [f64],
    ) -> Option<()> {
        let (_, d) = self.sizes::<N, D, E>();
        let mut f = self.frame::<N, D, E>(q);
        let mut m = [[0.0; D]; D];
        self.mass::<N, D, E>(&mut f, &mut m);
        qdot[..d].copy_from_slice(&p[..d]);
        Small::solve_ldl(&mut m, d, qdot)
    }

    #[inline(always)]
    fn force_c<const N: usize, const D: usize, const E: bool>(
        &self,
        q: &[f64],
        qdot: &[f64],
        out: &mut [f64],
    ) -> Option<()> {
        let mut f = self.frame::<N, D, E>(q);
        self.fill_pairs::<N, D, E>(&mut f);
        self.force::<N, D, E>(&f, q, qdot, out);
        Some(())
    }

    #[inline(always)]
    fn rhs_c<const N: usize, const D: usize, const E: bool>(
        &self,
        y: &[f64],
        dy: &mut [f64],
    ) -> Option<()> {
        let (_, d) = self.sizes::<N, D, E>();
        let (q, p) = y.split_at(d);
        let (dq, dp) = dy.split_at_mut(d);
        let mut f = self.frame::<N, D, E>(q);
        let mut m = [[0.0; D]; D];
        self.mass::<N, D, E>(&mut f, &mut m);
        dq.copy_from_slice(p);
        Small::solve_ldl(&mut m, d, dq)?;
        self.force::<N, D, E>(&f, q, dq, dp);
        Some(())
    }
}
