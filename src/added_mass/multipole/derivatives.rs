//! Exact derivatives of the truncated matrix, `∂M/∂X = 2 Re(Cᵀ S conj(∂K) C)`, and the kinetic
//! gradient `½ Vᵀ (∂M/∂X) V` from the one column `c(V)` (module doc of `multipole`,
//! "Derivatives").

use super::coupling::{ensure, Coupling};
use super::workspace::{Block, Workspace};
use crate::added_mass::zeroed;
use crate::error::Result;
use faer::linalg::matmul::matmul;
use faer::{c64, Accum, Mat, Par};
use nalgebra::DMatrix;

impl Coupling {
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

impl Workspace {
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
    pub(super) fn derivatives(&mut self, dm: &mut Vec<DMatrix<f64>>) {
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
    pub(super) fn velocity_solution(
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
    pub(super) fn kinetic_gradient(&mut self, g: &mut [f64]) {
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
