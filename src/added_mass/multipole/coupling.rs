//! The interaction matrices: the structure of `B = I − K̃` (orders, offsets, the fixed
//! matrices `H` and `D`, the pair powers), `K̃ x` without forming `B`, and `B` assembled for a
//! factorisation (module doc of `multipole`, "Structure").

use super::lanes::{self, LANE_MAX_ORDER, LANE_ROW};
use faer::linalg::matmul::matmul;
use faer::{c64, Accum, Mat, MatMut, MatRef, Par};

/// The configuration-dependent structure of the symmetrised system `B = I − K̃` (module doc,
/// "Structure"): modes per cylinder, the fixed real matrix `H`, and the powers of every ordered
/// pair. `K̃` is applied from these in `O(Σ_{k≠j} N_k N_j)` per right-hand side without forming
/// `B`; `B` itself is assembled only for a factorisation.
#[derive(Default)]
pub(super) struct Coupling {
    pub(super) n: usize,
    /// Modes `N_k` per cylinder and offsets `o_k = Σ_{l<k} N_l` (length n + 1, complex index).
    pub(super) orders: Vec<usize>,
    pub(super) offsets: Vec<usize>,
    /// `max_k N_k`: the tables below are for this order.
    pub(super) nmax: usize,
    /// `C(s, t)` for `s < 2 nmax`, `t ≤ nmax`, row-major with stride `nmax + 1`.
    pub(super) binom: Vec<f64>,
    /// `H_pm = C(m+p−1, p) √(p/m)` (symmetric) for `p, m = 1..=nmax`, stored 0-based, stride `nmax`.
    pub(super) h: Vec<f64>,
    /// `D_rm = (m+r) C(m+r−1, r)` for `r, m = 1..=nmax`, stored like `h` (derivatives).
    pub(super) d: Vec<f64>,
    pub(super) table_order: usize,
    /// `H` with rows of [`LANE_ROW`] lanes, zero beyond `nmax` (for `nmax ≤` [`LANE_MAX_ORDER`];
    /// the one-column kernel of [`Coupling::add_coupled`]).
    pub(super) h_lanes: Vec<f64>,
    /// For the ordered pair `(k, j)` at `2 (k n + j) (nmax + 1)`: `(−a_k u)^p`, then `(a_j u)^m`,
    /// `p, m = 0..=nmax`, `u = 1/d_kj`; `conj(K_kj)_pm = C(m+p−1, p) (−a_k u)^p (a_j u)^m`.
    pub(super) powers: Vec<c64>,
    /// `u = 1/d_kj` at `k n + j`.
    pub(super) inv_d: Vec<c64>,
}

impl Coupling {
    /// Total complex unknowns `Σ N_k`.
    pub(super) fn modes(&self) -> usize {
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
        self.h_lanes.clear();
        if nn <= LANE_MAX_ORDER {
            self.h_lanes.resize(nn * LANE_ROW, 0.0);
            for (m, row) in self.h_lanes.chunks_exact_mut(LANE_ROW).enumerate() {
                row[..nn].copy_from_slice(&self.h[m * nn..(m + 1) * nn]);
            }
        }
        self.table_order = nn;
    }

    /// Orders, offsets, tables and pair powers at this configuration.
    pub(super) fn set(&mut self, orders: &[usize], centres: &[[f64; 2]], radii: &[f64]) {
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
    pub(super) fn extents(&self, k: usize, j: usize) -> (usize, usize, usize, usize) {
        let (o, n) = (&self.offsets, &self.orders);
        (o[k], n[k], o[j], n[j])
    }

    /// `((−a_k u)^p, (a_j u)^m)`, `p, m = 0..=nmax`, of the ordered pair `(k, j)`.
    pub(super) fn pair(&self, k: usize, j: usize) -> (&[c64], &[c64]) {
        let w = self.nmax + 1;
        let base = 2 * (k * self.n + j) * w;
        self.powers[base..base + 2 * w].split_at(w)
    }

    /// `out += K̃ x` for every column (`B = I − K̃`, interleaved rows): for each ordered pair,
    /// `(K̃ x)_k += conj(P ∘ H (Q ∘ x_j))` with `P = (−a_k u)^p`, `Q = (a_j u)^m` (module doc): one
    /// real `N_k × N_j` by `N_j × 4n` product per pair. `t`, `s`: scratch.
    pub(super) fn add_coupled(
        &self,
        x: &Mat<f64>,
        out: &mut Mat<f64>,
        t: &mut Vec<f64>,
        s: &mut Vec<f64>,
    ) {
        let (nc, hs) = (x.ncols(), self.nmax);
        if nc == 1 && hs <= LANE_MAX_ORDER {
            let (x, out) = (x.col_as_slice(0), out.col_as_slice_mut(0));
            if lanes::add_coupled(self, x, out) {
                return;
            }
        }
        self.add_coupled_faer(x, out, t, s);
    }

    /// [`Self::add_coupled`] by faer's products (any number of columns, any order).
    fn add_coupled_faer(
        &self,
        x: &Mat<f64>,
        out: &mut Mat<f64>,
        t: &mut Vec<f64>,
        s: &mut Vec<f64>,
    ) {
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
    pub(super) fn assemble(&self, b: &mut Mat<f64>) {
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
}

/// `1/(z_k − z_j)`.
#[inline]
fn inv_distance(centres: &[[f64; 2]], k: usize, j: usize) -> c64 {
    let d = c64::new(centres[k][0] - centres[j][0], centres[k][1] - centres[j][1]);
    d.inv()
}

/// Resize a faer matrix (contents unspecified afterwards).
pub(super) fn ensure<T: faer::traits::ComplexField>(m: &mut Mat<T>, rows: usize, cols: usize) {
    if m.nrows() != rows || m.ncols() != cols {
        *m = Mat::zeros(rows, cols);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every pair of orders the lanes take (2…45 each, on three cylinders with both of them and
    /// a third), at random centres and columns: the lanes' sums equal faer's bit for bit.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn lane_products_equal_faer_at_every_order() {
        if !lanes::available() {
            return;
        }
        let mut uniform = lanes::uniform();
        let (mut t, mut s) = (Vec::new(), Vec::new());
        for a in 2..=LANE_MAX_ORDER {
            for b in 2..=LANE_MAX_ORDER {
                let orders = [a, b, 2 + (a * b) % (LANE_MAX_ORDER - 1)];
                let centres: Vec<[f64; 2]> = (0..3)
                    .map(|i| [3.0 * i as f64 + uniform(), 2.0 * uniform()])
                    .collect();
                let radii = [1.0, 0.5 + uniform(), 0.8];
                let mut c = Coupling::default();
                c.set(&orders, &centres, &radii);
                let dim = 2 * c.modes();
                let x = Mat::from_fn(dim, 1, |_, _| uniform() - 0.5);
                let start = Mat::from_fn(dim, 1, |_, _| uniform() - 0.5);
                let (mut ours, mut faer) = (start.clone(), start.clone());
                c.add_coupled(&x, &mut ours, &mut t, &mut s);
                c.add_coupled_faer(&x, &mut faer, &mut t, &mut s);
                for i in 0..dim {
                    assert_eq!(
                        ours[(i, 0)].to_bits(),
                        faer[(i, 0)].to_bits(),
                        "orders {orders:?}, row {i}: lanes {:e}, faer {:e}",
                        ours[(i, 0)],
                        faer[(i, 0)]
                    );
                }
            }
        }
    }
}
