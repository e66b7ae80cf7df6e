//! The `2n` unit-velocity systems: iterative refinement from the reference inverse, the
//! Cholesky factorisation with explicit inverse, and the stationary `M_add` (module doc of
//! `multipole`, "Solve, reuse and cost").

use super::coupling::{ensure, Coupling};
use super::frames::rotate_modes;
use super::reuse::Reuse;
use super::workspace::{key_of, Block, Workspace};
use crate::added_mass::Order;
use crate::error::{Error, Result};
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt;
use faer::linalg::matmul::matmul;
use faer::{c64, Accum, Mat, Par};

/// One block of columns of the symmetrised system `B x = rhs` (`2 Σ N_k` rows each): the
/// right-hand sides, the iterate, its residual and preconditioner scratch.
pub(super) struct Columns {
    pub(super) rhs: Mat<f64>,
    pub(super) x: Mat<f64>,
    pub(super) r: Mat<f64>,
    pub(super) tmp: Mat<f64>,
}

impl Columns {
    pub(super) fn new() -> Self {
        let z = || Mat::zeros(0, 0);
        Columns {
            rhs: z(),
            x: z(),
            r: z(),
            tmp: z(),
        }
    }

    /// Zeroed `rows × cols` matrices (when the shape changes, or always with `reset`).
    pub(super) fn shape(&mut self, rows: usize, cols: usize, reset: bool) {
        if reset || self.x.nrows() != rows || self.x.ncols() != cols {
            for m in [&mut self.rhs, &mut self.x, &mut self.r, &mut self.tmp] {
                *m = Mat::zeros(rows, cols);
            }
        }
    }

    /// `r = rhs − B x = rhs − x + K̃ x` (structured product, no dense `B`). `t`, `s`: scratch.
    pub(super) fn residual(&mut self, cp: &Coupling, t: &mut Vec<f64>, s: &mut Vec<f64>) {
        for c in 0..self.r.ncols() {
            let (r, x) = (self.r.col_as_slice_mut(c), self.x.col_as_slice(c));
            let b = self.rhs.col_as_slice(c);
            r.iter_mut()
                .zip(b)
                .zip(x)
                .for_each(|((r, b), x)| *r = b - x);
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

/// `‖x‖∞` of a matrix; NaN if an entry is NaN (or entries of both infinite signs). Four independent lanes, so it
/// vectorises (the refinement takes two per iteration).
pub(super) fn max_abs(x: &Mat<f64>) -> f64 {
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

impl Workspace {
    /// `M_add` at this configuration (module doc, "Solve, reuse and cost"), unless it is the
    /// cached one: the `2n` systems are refined from the reference factorisation until the
    /// stationary matrix is at round-off, or solved by a fresh factorisation. `self.orders`
    /// holds the orders.
    pub(super) fn solve(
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
    pub(super) fn refine(
        &mut self,
        block: Block,
        goal: f64,
        max_iterations: usize,
    ) -> Option<usize> {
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
    pub(super) fn fresh(&mut self, centres: &[[f64; 2]], radii: &[f64]) -> Result<()> {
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

    /// Cholesky factorisation of `B` at the current configuration and its explicit inverse
    /// (applied by one dense product per refinement iteration), which becomes the reference.
    pub(super) fn factorise(&mut self, centres: &[[f64; 2]], radii: &[f64]) -> Result<()> {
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

    /// Finish the `2n` systems to the round-off floor (refinement, else a fresh solve) and
    /// unscale them into `sol`, for the derivatives.
    pub(super) fn finish(
        &mut self,
        max_iterations: usize,
        centres: &[[f64; 2]],
        radii: &[f64],
    ) -> Result<()> {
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
}

/// `s = Ŝ^−½ x` for one interleaved column (mode `p` of every cylinder divided by `√p`).
pub(super) fn unscale(cp: &Coupling, x: &[f64], s: &mut [f64]) {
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
