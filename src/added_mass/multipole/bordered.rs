//! The bordered iteration of the velocity solve: defect correction with the block
//! factorisation that has `B_ref` in place of `B(X')`, and its low-order single-precision
//! preconditioner (module doc of `multipole`, "Velocity solve").

use super::coupling::Coupling;
use super::frames::rotate_modes;
use super::lanes;
use super::orders::{order_at, pair_ratio, PRECONDITIONER_TOLERANCE};
use super::solve::max_abs;
use super::velocity::{mode1_dot, set_mode1};
use super::workspace::Workspace;
use crate::added_mass::VelocityProblem;
use faer::dyn_stack::MemStack;
use faer::linalg::cholesky::llt;
use faer::{Mat, Par};
use nalgebra::{DMatrix, DVector};

/// Scratch of the velocity solve ([`Workspace::bordered`]), in the frame rotated onto the
/// reference (`X' = R_−φ X`, `J' = Rot_−φ J`): the generalised velocity `v`, `V = J' v`,
/// `u = 2 Rᵀ y − a² V` (`= M_add(X') V` at convergence) and the small residual and correction
/// vectors; the single-precision operands of `B_ref⁻¹`.
pub(super) struct Bordered {
    pub(super) centres: Vec<[f64; 2]>,
    pub(super) jacobian: DMatrix<f64>,
    /// `M_ref J'` and the Schur complement `base + J'ᵀ M_ref J'`.
    pub(super) mj: DMatrix<f64>,
    pub(super) schur: DMatrix<f64>,
    pub(super) v: DVector<f64>,
    pub(super) dv: DVector<f64>,
    pub(super) r2: DVector<f64>,
    pub(super) base_v: DVector<f64>,
    pub(super) jt: DVector<f64>,
    pub(super) big_v: DVector<f64>,
    pub(super) u: DVector<f64>,
    pub(super) small: DVector<f64>,
    pub(super) r32: Mat<f32>,
    pub(super) z32: Mat<f32>,
    /// Where each mode of the preconditioner sits in the current layout (`usize::MAX`: a mode
    /// the current orders lack).
    pub(super) index: Vec<usize>,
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
    pub(super) fn shape(&mut self, d: usize, n2: usize, dim: usize) {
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

impl Workspace {
    /// The velocity solve's low-order preconditioner at the reference ([`PRECONDITIONER_TOLERANCE`]):
    /// `B` assembled on the first `L_k` modes of each cylinder, Cholesky, inverse, in single
    /// precision. Runs after a successful factorisation of the whole `B`, so it is positive
    /// definite too (a principal submatrix); should it still fail, the preconditioner falls
    /// back to the identity.
    pub(super) fn preconditioner(&mut self, centres: &[[f64; 2]], radii: &[f64]) {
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

    /// Where each mode of the low-order preconditioner sits in the current layout, into
    /// `index` (`usize::MAX`: a mode the current orders lack).
    pub(super) fn low_order_index(&self, index: &mut Vec<usize>) {
        let cp = &self.coupling;
        index.clear();
        for (k, &l) in self.pre_orders.iter().enumerate() {
            for p in 0..l {
                for a in 0..2 {
                    let inside = p < cp.orders[k];
                    let at = 2 * (cp.offsets[k] + p) + a;
                    index.push(if inside { at } else { usize::MAX });
                }
            }
        }
    }

    /// `one.tmp = P one.r` with the low-order preconditioner `P`: the inverse of `B_ref` on the
    /// modes of [`Self::low_order_index`] (`bd.index`), in single precision, and the identity on
    /// the others.
    pub(super) fn low_order_precondition(&mut self, bd: &mut Bordered) {
        let z = self.one.tmp.col_as_slice_mut(0);
        let r = self.one.r.col_as_slice(0);
        z.copy_from_slice(r);
        let r32 = bd.r32.col_as_slice_mut(0);
        for (a, &i) in r32.iter_mut().zip(&bd.index) {
            *a = if i == usize::MAX { 0.0 } else { r[i] as f32 };
        }
        lanes::matvec32(&mut bd.z32, &self.pre32, &bd.r32);
        for (b, &i) in bd.z32.col_as_slice(0).iter().zip(&bd.index) {
            if i != usize::MAX {
                z[i] = f64::from(*b);
            }
        }
    }

    /// Iterative refinement of the one-column system (`one`: `B x = rhs` from the `x` it holds)
    /// with the low-order preconditioner ([`Self::low_order_precondition`]), to the round-off
    /// floor `8 ε ‖B_ref‖∞ ‖x‖∞` or stalled within 64 times of it, like [`Self::refine`] (no
    /// rotation: the problem is in the reference frame). `Some(iterations)`, or `None` after
    /// `max_iterations` corrections or a stall above that.
    pub(super) fn refine_low(&mut self, max_iterations: usize) -> Option<usize> {
        let mut bd = std::mem::take(&mut self.bordered);
        ensure32(&mut bd.r32, self.pre32.nrows());
        ensure32(&mut bd.z32, self.pre32.nrows());
        self.low_order_index(&mut bd.index);
        let mut prev = f64::INFINITY;
        let mut done = None;
        for it in 0..=max_iterations {
            self.one.residual(&self.coupling, &mut self.t, &mut self.s);
            let r = max_abs(&self.one.r);
            let floor = 8.0 * f64::EPSILON * self.ref_norm * max_abs(&self.one.x);
            let stalled = r > 0.5 * prev;
            if r <= floor || (stalled && r <= 64.0 * floor) {
                done = Some(it);
                break;
            }
            if stalled || it == max_iterations || !r.is_finite() {
                break;
            }
            prev = r;
            self.low_order_precondition(&mut bd);
            let (x, z) = (self.one.x.col_as_slice_mut(0), self.one.tmp.col_as_slice(0));
            x.iter_mut().zip(z).for_each(|(x, z)| *x += z);
        }
        self.bordered = bd;
        done
    }

    /// The bordered system `B y = R J' v`, `(base − J'ᵀ a² J') v + 2 J'ᵀ Rᵀ y = p` (its Schur
    /// complement in `v` is the mass matrix) by defect correction with the block factorisation
    /// that has `B_ref` in place of `B(X')` (module doc): from zero until both residuals reach
    /// their round-off floors (or stall there). Leaves `v` and `u = M_add(X') J' v` in `bd`, `y`
    /// in `self.one.x`. `None`: no convergence within `max_iterations` corrections, or the
    /// approximate Schur complement is not positive definite.
    pub(super) fn bordered(
        &mut self,
        bd: &mut Bordered,
        prob: &VelocityProblem<'_>,
        radii: &[f64],
        max_iterations: usize,
        start: Option<usize>,
    ) -> Option<usize> {
        let (n2, d) = (2 * self.coupling.n, prob.p.len());
        bd.shape(d, n2, self.pre32.nrows());
        self.low_order_index(&mut bd.index);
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
        if zero_r1 {
            self.one.tmp.col_as_slice_mut(0).fill(0.0);
        } else {
            self.low_order_precondition(bd);
        }
        let cp = &self.coupling;
        let z = self.one.tmp.col_as_slice(0);
        mode1_dot(cp, radii, z, bd.small.as_mut_slice());
        bd.jt.gemv_tr(2.0, &bd.jacobian, &bd.small, 0.0);
        bd.dv.copy_from(&bd.r2);
        bd.dv -= &bd.jt;
        chol.solve_mut(&mut bd.dv);
        bd.small.gemv(1.0, &bd.jacobian, &bd.dv, 0.0);
        lanes::matvec(
            self.one.r.col_as_slice_mut(0),
            self.w_ref.as_ref(),
            bd.small.as_slice(),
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
