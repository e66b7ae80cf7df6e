//! The matrix of stage increments `h k_i` that diffsol's explicit Runge–Kutta keeps per step
//! (`RkState::diff`): diffsol's [`NalgebraMat`] with one kernel of our own, `gemv_cols`, which
//! forms the stage arguments `y + Σ_j a_ij h k_j` and the error estimate `Σ_j d_j h k_j`
//! (diffsol's `explicit_rk_solver::<M>` takes the stage matrix as a type parameter for this).
//!
//! Why: for lanes of more than 8 rows (fig. 5 has 10) diffsol hands `gemv_cols` to nalgebra's
//! generic `gemv`, ~406 instructions per RHS evaluation on fig. 5 (callgrind), half of diffsol's
//! stepping. The kernel here (fixed-size loops for the ring lengths of the fast path, AVX2 when
//! the CPU has it, like the explicit core's) takes ~200. It does the same arithmetic as that
//! `gemv`, element by element in the same order (`α c_0 x_0 + β y`, or `α c_0 x_0` for β = 0,
//! then `+ α c_j x_j` column by column; no fused multiply–add), so every result is bit for bit
//! the same. Everything else is diffsol's own code, forwarded.

use crate::integrators::explicit::by_len;
use diffsol::matrix::sparsity::{Dense, DenseRef};
use diffsol::{
    Context, DenseMatrix, IndexType, LaError, Matrix, MatrixCommon, NalgebraContext, NalgebraMat,
    NalgebraVec, NalgebraVecMut, NalgebraVecRef, Scale, Vector,
};
use std::ops::{Add, AddAssign, Mul, Sub, SubAssign};

type Idx = <NalgebraVec<f64> as Vector>::Index;

/// diffsol's dense nalgebra matrix with our `gemv_cols`.
#[derive(Clone, Debug)]
pub struct StageMat(NalgebraMat<f64>);

impl MatrixCommon for StageMat {
    type T = f64;
    type V = NalgebraVec<f64>;
    type C = NalgebraContext;
    type Inner = <NalgebraMat<f64> as MatrixCommon>::Inner;
    fn nrows(&self) -> IndexType {
        self.0.nrows()
    }
    fn ncols(&self) -> IndexType {
        self.0.ncols()
    }
    fn inner(&self) -> &Self::Inner {
        self.0.inner()
    }
}

impl Mul<Scale<f64>> for StageMat {
    type Output = StageMat;
    fn mul(self, s: Scale<f64>) -> StageMat {
        StageMat(self.0 * s)
    }
}
impl<'b> Add<&'b StageMat> for StageMat {
    type Output = StageMat;
    fn add(self, o: &'b StageMat) -> StageMat {
        StageMat(self.0 + &o.0)
    }
}
impl<'b> Sub<&'b StageMat> for StageMat {
    type Output = StageMat;
    fn sub(self, o: &'b StageMat) -> StageMat {
        StageMat(self.0 - &o.0)
    }
}
impl<'b> AddAssign<&'b StageMat> for StageMat {
    fn add_assign(&mut self, o: &'b StageMat) {
        self.0 += &o.0;
    }
}
impl<'b> SubAssign<&'b StageMat> for StageMat {
    fn sub_assign(&mut self, o: &'b StageMat) {
        self.0 -= &o.0;
    }
}

impl Matrix for StageMat {
    type Sparsity = Dense<Self>;
    type SparsityRef<'a> = DenseRef<'a, Self>;
    fn sparsity(&self) -> Option<Self::SparsityRef<'_>> {
        None
    }
    fn context(&self) -> &Self::C {
        self.0.context()
    }
    fn inner_mut(&mut self) -> &mut Self::Inner {
        self.0.inner_mut()
    }
    fn partition_indices_by_zero_diagonal(&self) -> (Idx, Idx) {
        self.0.partition_indices_by_zero_diagonal()
    }
    fn gemv(&self, alpha: f64, x: &Self::V, beta: f64, y: &mut Self::V) {
        self.0.gemv(alpha, x, beta, y)
    }
    fn copy_from(&mut self, other: &Self) {
        self.0.copy_from(&other.0)
    }
    fn zeros(nrows: IndexType, ncols: IndexType, ctx: Self::C) -> Self {
        StageMat(NalgebraMat::zeros(nrows, ncols, ctx))
    }
    fn new_from_sparsity(
        nrows: IndexType,
        ncols: IndexType,
        _sparsity: Option<Self::Sparsity>,
        ctx: Self::C,
    ) -> Self {
        Self::zeros(nrows, ncols, ctx)
    }
    fn from_diagonal(v: &Self::V) -> Self {
        StageMat(NalgebraMat::from_diagonal(v))
    }
    fn set_column(&mut self, j: IndexType, v: &Self::V) {
        self.0.set_column(j, v)
    }
    fn add_column_to_vector(&self, j: IndexType, v: &mut Self::V) {
        self.0.add_column_to_vector(j, v)
    }
    fn add_columns_to_batched_vector(&self, v: &mut Self::V) {
        self.0.add_columns_to_batched_vector(v)
    }
    fn set_data_with_indices(&mut self, dst: &Idx, src: &Idx, data: &Self::V) {
        self.0.set_data_with_indices(dst, src, data)
    }
    fn gather(&mut self, other: &Self, indices: &Idx) {
        self.0.gather(&other.0, indices)
    }
    fn scale_add_and_assign(&mut self, x: &Self, beta: f64, y: &Self) {
        self.0.scale_add_and_assign(&x.0, beta, &y.0)
    }
    fn triplet_iter(
        &self,
    ) -> (
        impl Iterator<Item = (IndexType, IndexType)> + '_,
        impl Iterator<Item = f64> + '_,
    ) {
        self.0.triplet_iter()
    }
    fn try_from_triplets(
        nrows: IndexType,
        ncols: IndexType,
        indices: Vec<(IndexType, IndexType)>,
        values: Vec<f64>,
        ctx: Self::C,
    ) -> Result<Self, LaError> {
        NalgebraMat::try_from_triplets(nrows, ncols, indices, values, ctx).map(StageMat)
    }
}

impl DenseMatrix for StageMat {
    fn update_backward_diff(&mut self, order: IndexType, d: &Self::V) {
        self.0.update_backward_diff(order, d)
    }
    fn update_backward_diff_transpose(&mut self, order: IndexType, d_bar: &mut Self::V) {
        self.0.update_backward_diff_transpose(order, d_bar)
    }
    fn fill(&mut self, value: f64) {
        self.0.fill(value)
    }
    fn mul_cols_by_transpose(&mut self, ncols: IndexType, rhs: &[f64]) {
        self.0.mul_cols_by_transpose(ncols, rhs)
    }
    fn mul_cols_by(&mut self, ncols: IndexType, rhs: &[f64]) {
        self.0.mul_cols_by(ncols, rhs)
    }
    /// `y = α A[:, start..end] x + β y`, in nalgebra `gemv`'s order of operations.
    fn gemv_cols(
        &self,
        start: usize,
        end: usize,
        alpha: f64,
        x: &[f64],
        beta: f64,
        y: &mut Self::V,
    ) {
        let nc = end.saturating_sub(start);
        let n = self.0.nrows();
        // batched vectors or matrices and empty ranges: diffsol's own kernel
        if nc == 0 || self.0.context().nbatch() != 1 || y.context().nbatch() != 1 {
            return self.0.gemv_cols(start, end, alpha, x, beta, y);
        }
        let x = &x[..nc];
        let cols = &self.0.inner().as_slice()[start * n..end * n];
        let y = y.batch_as_mut_slice(0);
        assert_eq!(y.len(), n, "gemv_cols: row mismatch");
        gemv(y, cols, x, alpha, beta);
    }
    fn ger_cols(&mut self, start: usize, end: usize, alpha: f64, x: &[f64], y: &Self::V) {
        self.0.ger_cols(start, end, alpha, x, y)
    }
    fn column(&self, i: IndexType) -> NalgebraVecRef<'_, f64> {
        self.0.column(i)
    }
    fn column_mut(&mut self, i: IndexType) -> NalgebraVecMut<'_, f64> {
        self.0.column_mut(i)
    }
    fn set_index(&mut self, i: IndexType, j: IndexType, value: f64) {
        self.0.set_index(i, j, value)
    }
    fn set_index_batch(&mut self, batch: IndexType, i: IndexType, j: IndexType, value: f64) {
        self.0.set_index_batch(batch, i, j, value)
    }
    fn get_index(&self, i: IndexType, j: IndexType) -> f64 {
        self.0.get_index(i, j)
    }
    fn resize_cols(&mut self, ncols: IndexType) {
        self.0.resize_cols(ncols)
    }
    fn from_vec(nrows: IndexType, ncols: IndexType, data: Vec<f64>, ctx: Self::C) -> Self {
        StageMat(NalgebraMat::from_vec(nrows, ncols, data, ctx))
    }
}

/// `y = α C x + β y` for the column-major `n × x.len()` block `cols`, `n = y.len()` (`x` not
/// empty), compiled for AVX2 when the CPU has it (checked at run time), else as is: the same
/// operations (no fused multiply–add), so the same results.
#[inline(always)]
fn gemv(y: &mut [f64], cols: &[f64], x: &[f64], alpha: f64, beta: f64) {
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn avx2(y: &mut [f64], cols: &[f64], x: &[f64], alpha: f64, beta: f64) {
        gemv_any(y, cols, x, alpha, beta)
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above).
        return unsafe { avx2(y, cols, x, alpha, beta) };
    }
    gemv_any(y, cols, x, alpha, beta)
}

/// [`gemv`] for the instruction set of the caller: a fixed-size loop for the state lengths of
/// rings on the fast path, blocks of rows otherwise. `α c x` is `(α c) x` as in nalgebra's
/// `axcpy`; with α = 1 (every call of diffsol's explicit Runge–Kutta) that is `c x` exactly.
#[inline(always)]
fn gemv_any(y: &mut [f64], cols: &[f64], x: &[f64], alpha: f64, beta: f64) {
    if alpha == 1.0 {
        by_len!(y.len(), N => gemv_block::<N, true>(y, 0, cols, x, alpha, beta),
            gemv_rows::<true>(y, cols, x, alpha, beta))
    } else {
        by_len!(y.len(), N => gemv_block::<N, false>(y, 0, cols, x, alpha, beta),
            gemv_rows::<false>(y, cols, x, alpha, beta))
    }
}

/// [`gemv`] for any number of rows: blocks of 4, then 2, then 1 rows, each summed over the
/// columns in registers and stored once.
#[inline(always)]
fn gemv_rows<const UNIT_ALPHA: bool>(
    y: &mut [f64],
    cols: &[f64],
    x: &[f64],
    alpha: f64,
    beta: f64,
) {
    let n = y.len();
    let mut r = 0;
    while r + 4 <= n {
        gemv_block::<4, UNIT_ALPHA>(y, r, cols, x, alpha, beta);
        r += 4;
    }
    if r + 2 <= n {
        gemv_block::<2, UNIT_ALPHA>(y, r, cols, x, alpha, beta);
        r += 2;
    }
    if r < n {
        gemv_block::<1, UNIT_ALPHA>(y, r, cols, x, alpha, beta);
    }
}

/// Rows `r..r + R` of [`gemv_rows`], each element summed as nalgebra's `gemv` sums it:
/// `α c_0 x_0 + β y` (`α c_0 x_0` when β = 0), then `α c_j x_j + acc` for j = 1, 2, ….
#[inline(always)]
fn gemv_block<const R: usize, const UNIT_ALPHA: bool>(
    y: &mut [f64],
    r: usize,
    cols: &[f64],
    x: &[f64],
    alpha: f64,
    beta: f64,
) {
    let n = y.len();
    let term = |c: f64, xj: f64| if UNIT_ALPHA { c * xj } else { alpha * c * xj };
    let yr: &mut [f64; R] = (&mut y[r..r + R]).try_into().unwrap();
    let c0: &[f64; R] = cols[r..r + R].try_into().unwrap();
    let mut acc = [0.0; R];
    if beta == 0.0 {
        for k in 0..R {
            acc[k] = term(c0[k], x[0]);
        }
    } else {
        for k in 0..R {
            acc[k] = term(c0[k], x[0]) + beta * yr[k];
        }
    }
    for (j, &xj) in x.iter().enumerate().skip(1) {
        let cj: &[f64; R] = cols[j * n + r..j * n + r + R].try_into().unwrap();
        for k in 0..R {
            acc[k] += term(cj[k], xj);
        }
    }
    *yr = acc;
}

#[cfg(test)]
mod tests {
    use super::*;
    use diffsol::VectorCommon;

    /// Our `gemv_cols` against diffsol's, bit for bit: fixed-size and generic lengths, every
    /// column range, β = 0, 1 and other, α = 1 and other.
    #[test]
    fn gemv_cols_matches_diffsol_bit_for_bit() {
        let ctx = NalgebraContext::default();
        let mut next = crate::integrators::explicit::uniform();
        for n in [1, 2, 3, 5, 7, 10, 13, 20, 22, 31] {
            let nc = 8;
            let data: Vec<f64> = (0..n * nc).map(|_| next()).collect();
            let ours = StageMat(NalgebraMat::from_vec(n, nc, data.clone(), ctx));
            let theirs = NalgebraMat::from_vec(n, nc, data, ctx);
            let x: Vec<f64> = (0..nc).map(|_| next()).collect();
            let y0: Vec<f64> = (0..n).map(|_| next()).collect();
            for (start, end) in (0..=nc).flat_map(|s| (s..=nc).map(move |e| (s, e))) {
                for alpha in [1.0, -0.3] {
                    for beta in [0.0, 1.0, 0.7] {
                        let mut a = NalgebraVec::from_vec(y0.clone(), ctx);
                        let mut b = a.clone();
                        ours.gemv_cols(start, end, alpha, &x, beta, &mut a);
                        theirs.gemv_cols(start, end, alpha, &x, beta, &mut b);
                        let bits = |v: &NalgebraVec<f64>| {
                            v.inner().iter().map(|e| e.to_bits()).collect::<Vec<_>>()
                        };
                        assert_eq!(
                            bits(&a),
                            bits(&b),
                            "n {n}, cols {start}..{end}, α {alpha}, β {beta}"
                        );
                    }
                }
            }
        }
    }
}
