//! The one-column products of the velocity solve by plain loops over row lanes, bit for bit
//! faer's, without faer's per-call work (several times the arithmetic at the fixed ring's
//! `D` = 40; docs/added_mass.md §4g).
//!
//! For these shapes faer's `matmul` accumulates every entry over the depth in order, one fused
//! multiply–add at a time from zero: nano-gemm's kernels for the residual's `N_k × N_j` by
//! `N_j × 2` pair blocks (`M N K ≤ 16³`, orders up to 45), which then store `1 · acc + 0`; its
//! column-major `matvec` for a matrix times one column. The loops here do the same per entry with
//! `mul_add`, compiled to FMA instructions, so the results are faer's bit for bit whatever the
//! order (tests `lane_products_equal_faer_at_every_order` in `coupling.rs` and
//! `matvec_equals_faer` here). They run only on CPUs with AVX2 and FMA, where faer's kernels
//! fuse too; elsewhere faer runs.

use super::coupling::Coupling;
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatMut, MatRef, Par};

/// Whether the CPU runs the lanes (AVX2 and FMA).
pub(super) fn available() -> bool {
    #[cfg(target_arch = "x86_64")]
    return std::arch::is_x86_feature_detected!("avx2")
        && std::arch::is_x86_feature_detected!("fma");
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// Lanes of a row of `c.h_lanes` (`H` padded with zeros), enough for [`LANE_MAX_ORDER`].
pub(super) const LANE_ROW: usize = 48;

/// Largest order at which [`Coupling::add_coupled`] applies one column by these lanes instead of
/// faer's small products: up to here every pair block has `N_k · 2 · N_j ≤ 16³`, where faer's
/// `matmul` runs nano-gemm.
pub(super) const LANE_MAX_ORDER: usize = 45;

/// [`Coupling::add_coupled`] for one column with every order at most [`LANE_MAX_ORDER`]:
/// false (nothing done) without the lanes.
pub(super) fn add_coupled(c: &Coupling, x: &[f64], out: &mut [f64]) -> bool {
    #[cfg(target_arch = "x86_64")]
    if available() {
        // SAFETY: `available()` checked AVX2 and FMA.
        unsafe { x86::add_coupled(c, x, out) };
        return true;
    }
    false
}

/// `dst = a x`, as faer's `matmul(dst, Replace, a, x, 1)` with `x`, `dst` one column each.
pub(super) fn matvec(dst: &mut [f64], a: MatRef<'_, f64>, x: &[f64]) {
    #[cfg(target_arch = "x86_64")]
    if available() {
        // SAFETY: `available()` checked AVX2 and FMA.
        unsafe { x86::matvec(a, x, dst) };
        return;
    }
    let n = dst.len();
    let (d, x) = (
        MatMut::from_column_major_slice_mut(dst, n, 1),
        MatRef::from_column_major_slice(x, x.len(), 1),
    );
    matmul(d, Accum::Replace, a, x, 1.0, Par::Seq)
}

/// [`matvec`] in single precision.
pub(super) fn matvec32(dst: &mut Mat<f32>, a: &Mat<f32>, x: &Mat<f32>) {
    #[cfg(target_arch = "x86_64")]
    if available() {
        // SAFETY: `available()` checked AVX2 and FMA.
        unsafe { x86::matvec(a.as_ref(), x.col_as_slice(0), dst.col_as_slice_mut(0)) };
        return;
    }
    matmul(
        dst.as_mut(),
        Accum::Replace,
        a.as_ref(),
        x.as_ref(),
        1.0f32,
        Par::Seq,
    )
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{Coupling, LANE_ROW};
    use faer::{c64, MatRef};

    /// # Safety
    /// The CPU must have AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn add_coupled(c: &Coupling, x: &[f64], out: &mut [f64]) {
        for k in 0..c.n {
            for j in (0..c.n).filter(|&j| j != k) {
                let (pk, pj) = c.pair(k, j);
                let (ok, nk, oj, nj) = c.extents(k, j);
                let (xj, outk) = (&x[2 * oj..2 * (oj + nj)], &mut out[2 * ok..2 * (ok + nk)]);
                let h = &c.h_lanes;
                // The rows this pair needs, in lanes of eight.
                match nk.div_ceil(8) {
                    1 => pair::<8>(h, &pj[1..], xj, &pk[1..], outk),
                    2 => pair::<16>(h, &pj[1..], xj, &pk[1..], outk),
                    3 => pair::<24>(h, &pj[1..], xj, &pk[1..], outk),
                    4 => pair::<32>(h, &pj[1..], xj, &pk[1..], outk),
                    5 => pair::<40>(h, &pj[1..], xj, &pk[1..], outk),
                    _ => pair::<48>(h, &pj[1..], xj, &pk[1..], outk),
                }
            }
        }
    }

    /// One ordered pair of [`add_coupled`]: `out_k += conj(P ∘ H (Q ∘ x_j))` on `L ≥ N_k` row
    /// lanes of the table `h` (rows of [`LANE_ROW`] lanes).
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    unsafe fn pair<const L: usize>(h: &[f64], q: &[c64], xj: &[f64], p: &[c64], outk: &mut [f64]) {
        let (mut sr, mut si) = ([0.0; L], [0.0; L]);
        for ((z, q), row) in xj.chunks_exact(2).zip(q).zip(h.chunks_exact(LANE_ROW)) {
            let t = q * c64::new(z[0], z[1]);
            let row = &row[..L];
            for l in 0..L {
                sr[l] = row[l].mul_add(t.re, sr[l]);
                si[l] = row[l].mul_add(t.im, si[l]);
            }
        }
        for (l, (z, q)) in outk.chunks_exact_mut(2).zip(p).enumerate() {
            // nano-gemm's store: 1 · acc + 0 (turns −0 into +0).
            let v = q * c64::new(1.0f64.mul_add(sr[l], 0.0), 1.0f64.mul_add(si[l], 0.0));
            z[0] += v.re;
            z[1] -= v.im;
        }
    }

    /// A float with a fused multiply–add (`mul_add`, one FMA instruction under the target
    /// features of the callers).
    pub(super) trait Fma: Copy {
        const ZERO: Self;
        fn fma(self, b: Self, c: Self) -> Self;
    }
    impl Fma for f64 {
        const ZERO: f64 = 0.0;
        #[inline(always)]
        fn fma(self, b: f64, c: f64) -> f64 {
            self.mul_add(b, c)
        }
    }
    impl Fma for f32 {
        const ZERO: f32 = 0.0;
        #[inline(always)]
        fn fma(self, b: f32, c: f32) -> f32 {
            self.mul_add(b, c)
        }
    }

    /// `y = a x` as faer's column-major `matvec`: `y = 0`, then `y += a_j x_j` column by column.
    ///
    /// # Safety
    /// The CPU must have AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn matvec<T: Fma>(a: MatRef<'_, T>, x: &[T], y: &mut [T]) {
        y.fill(T::ZERO);
        for (j, &xj) in x.iter().enumerate() {
            let col = a
                .col(j)
                .try_as_col_major()
                .expect("faer columns are contiguous");
            for (yi, &aij) in y.iter_mut().zip(col.as_slice()) {
                *yi = aij.fma(xj, *yi);
            }
        }
    }
}

/// Reproducible numbers in [0, 1) for the bit-for-bit tests of the lanes (xorshift64).
#[cfg(test)]
pub(super) fn uniform() -> impl FnMut() -> f64 {
    let mut seed = 0x2545_f491_4f6c_dd1d_u64;
    move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Random matrices of every size up to 130 × 12 and 70 × 70: the lanes' products equal
    /// faer's bit for bit, in double and single precision.
    #[test]
    fn matvec_equals_faer() {
        if !available() {
            return;
        }
        let mut next = uniform();
        let mut uniform = move || next() - 0.5;
        let shapes = (1..=130).flat_map(|m| (1..=12).map(move |n| (m, n)));
        for (m, n) in shapes.chain((1..=70).map(|m| (m, m))) {
            let a = Mat::from_fn(m, n, |_, _| uniform());
            let x = Mat::from_fn(n, 1, |_, _| uniform());
            let (mut ours, mut theirs) = (Mat::zeros(m, 1), Mat::zeros(m, 1));
            matvec(ours.col_as_slice_mut(0), a.as_ref(), x.col_as_slice(0));
            matmul(
                theirs.as_mut(),
                Accum::Replace,
                a.as_ref(),
                x.as_ref(),
                1.0,
                Par::Seq,
            );
            for i in 0..m {
                assert_eq!(
                    ours[(i, 0)].to_bits(),
                    theirs[(i, 0)].to_bits(),
                    "{m} x {n}, row {i}"
                );
            }
            let a32 = Mat::from_fn(m, n, |i, j| a[(i, j)] as f32);
            let x32 = Mat::from_fn(n, 1, |i, _| x[(i, 0)] as f32);
            let (mut ours, mut theirs) = (Mat::<f32>::zeros(m, 1), Mat::<f32>::zeros(m, 1));
            matvec32(&mut ours, &a32, &x32);
            matmul(
                theirs.as_mut(),
                Accum::Replace,
                a32.as_ref(),
                x32.as_ref(),
                1.0f32,
                Par::Seq,
            );
            for i in 0..m {
                assert_eq!(
                    ours[(i, 0)].to_bits(),
                    theirs[(i, 0)].to_bits(),
                    "f32 {m} x {n}, row {i}"
                );
            }
        }
    }
}
