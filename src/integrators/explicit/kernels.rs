//! The stage sums of the explicit core (`y + h Σ_j a_ij k_j` and its kin), as kernels chosen once
//! per run for the state length and the CPU ([`Kernels::new`]): fixed-size loops that keep the
//! sums in registers for the state lengths of rings on the fast path (even, ≤ 20), and an AVX2
//! build of each when the CPU has it. A call is then one indirect call, without the per-call
//! feature test and length dispatch. Every build does the same operations in the same order (no
//! fused multiply–add), so every result is the same bit for bit.

/// `$body` with the const `$N` equal to `$len` for the state lengths of rings on the fast path
/// (even, ≤ 20: fixed-size loops that keep the vectors in registers), else `$other`.
macro_rules! by_len {
    ($len:expr, $N:ident => $body:expr, $other:expr) => {
        by_len!(@ $len, $N, $body, $other, 2 4 6 8 10 12 14 16 18 20)
    };
    (@ $len:expr, $N:ident, $body:expr, $other:expr, $($n:literal)*) => {
        match $len {
            $($n => { const $N: usize = $n; $body })*
            _ => $other,
        }
    };
}
pub(crate) use by_len;

/// `out = y + h Σ_j w_j k_j` ([`Kernels::combine`]).
type CombineFn = unsafe fn(&mut [f64], &[f64], f64, &[f64], &[f64]);

/// `R` sums over the same stages at once ([`Kernels::step_end`], [`Kernels::dense`]).
type RowsFn<const R: usize> = unsafe fn(&mut [f64], &mut [f64], Row0<'_>, [f64; R], &[f64], &[f64]);

/// Where the first of the sums of a [`RowsFn`] starts: at `y`, or (`None`) at zero like the others.
type Row0<'a> = Option<&'a [f64]>;

/// The kernels for one state length and instruction set.
#[derive(Clone, Copy)]
pub(super) struct Kernels {
    combine: CombineFn,
    step_end: RowsFn<3>,
    dense: RowsFn<4>,
}

/// `fn $set::<N>() -> Kernels`: the kernels for `N` components (0: any length), each built with
/// the target features `$feat`.
macro_rules! kernel_set {
    ($set:ident $(, $feat:literal)?) => {
        fn $set<const N: usize>() -> Kernels {
            $(#[target_feature(enable = $feat)])?
            fn combine<const N: usize>(out: &mut [f64], y: &[f64], h: f64, w: &[f64], k: &[f64]) {
                combine_n::<N>(out, y, h, w, k)
            }
            $(#[target_feature(enable = $feat)])?
            fn rows<const R: usize, const N: usize>(
                o0: &mut [f64], rest: &mut [f64], y: Row0<'_>, s: [f64; R], w: &[f64], k: &[f64],
            ) {
                rows_n::<R, N>(o0, rest, y, s, w, k)
            }
            Kernels { combine: combine::<N>, step_end: rows::<3, N>, dense: rows::<4, N> }
        }
    };
}

kernel_set!(plain);
#[cfg(target_arch = "x86_64")]
kernel_set!(avx2, "avx2");

impl Kernels {
    /// The kernels for states of `n` components on this CPU.
    pub(super) fn new(n: usize) -> Kernels {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            return by_len!(n, N => avx2::<N>(), avx2::<0>());
        }
        by_len!(n, N => plain::<N>(), plain::<0>())
    }

    /// `out = y + h Σ_j w_j k_j`, zero weights skipped (stage `j` of `k` at `k[j n ..]`,
    /// `n = out.len()`; terms added in the order of `j`).
    pub(super) fn combine(&self, out: &mut [f64], y: &[f64], h: f64, w: &[f64], k: &[f64]) {
        // SAFETY: `new` chose the AVX2 build only on a CPU that has AVX2.
        unsafe { (self.combine)(out, y, h, w, k) }
    }

    /// The end of a trial step, one pass over its stages `k`: `y1 = y + h Σ_j w_0j k_j` and the
    /// error differences `e_m = Σ_j w_mj k_j`, `m = 1, 2` (into `e[(m−1) n ..]`); `w` holds the
    /// three rows, one weight per stage each.
    pub(super) fn step_end(
        &self,
        y1: &mut [f64],
        e: &mut [f64],
        y: &[f64],
        h: f64,
        w: &[f64],
        k: &[f64],
    ) {
        // SAFETY: as in `combine`.
        unsafe { (self.step_end)(y1, e, Some(y), [h, 1.0, 1.0], w, k) }
    }

    /// `out_m = Σ_j w_mj k_j` for four rows (`out`: 4 vectors, `w`: 4 rows of one weight per
    /// stage): DOP853's dense-output sums.
    pub(super) fn dense(&self, out: &mut [f64], w: &[f64], k: &[f64]) {
        let (o0, rest) = out.split_at_mut(out.len() / 4);
        // SAFETY: as in `combine`.
        unsafe { (self.dense)(o0, rest, None, [1.0; 4], w, k) }
    }
}

/// [`Kernels::combine`] for a state of `N` components (`N = 0`: of any length).
#[inline(always)]
fn combine_n<const N: usize>(out: &mut [f64], y: &[f64], h: f64, w: &[f64], k: &[f64]) {
    if N > 0 {
        // The sum stays in registers across the stages.
        let mut o: [f64; N] = y.try_into().unwrap();
        sum_into::<N>(&mut o, h, w, k);
        out.copy_from_slice(&o);
    } else {
        out.copy_from_slice(y);
        sum_into::<N>(out, h, w, k);
    }
}

/// `out += h Σ_j w_j k_j` term by term ([`axpy`]), zero weights skipped.
#[inline(always)]
fn sum_into<const N: usize>(out: &mut [f64], h: f64, w: &[f64], k: &[f64]) {
    for (wj, kj) in w.iter().zip(k.chunks_exact(out.len())) {
        if *wj != 0.0 {
            axpy::<N>(out, h * wj, kj);
        }
    }
}

/// `R` sums `o_m = [y +] s_m Σ_j w_mj k_j` at once (`y` for `m = 0` only, when given): row 0
/// into `o0`, rows `1 … R−1` into `rest`; `w`: `R` rows of one weight per stage. Each stage is
/// loaded once for the `R` sums, which stay in registers (`N > 0`); each sum adds the same
/// products in the same order as [`combine_n`] (from `y` or zeros).
#[inline(always)]
fn rows_n<const R: usize, const N: usize>(
    o0: &mut [f64],
    rest: &mut [f64],
    y: Row0<'_>,
    s: [f64; R],
    w: &[f64],
    k: &[f64],
) {
    let n = o0.len();
    let ns = k.len() / n;
    if N == 0 {
        let start = |o: &mut [f64], m: usize| {
            match y.filter(|_| m == 0) {
                Some(y) => o.copy_from_slice(y),
                None => o.fill(0.0),
            }
            sum_into::<0>(o, s[m], &w[m * ns..(m + 1) * ns], k);
        };
        start(o0, 0);
        for (m, o) in rest.chunks_exact_mut(n).enumerate() {
            start(o, m + 1);
        }
        return;
    }
    let mut o = [[0.0; N]; R];
    if let Some(y) = y {
        o[0] = y.try_into().unwrap();
    }
    for (j, kj) in k.chunks_exact(N).enumerate() {
        for (m, om) in o.iter_mut().enumerate() {
            let c = w[m * ns + j];
            if c != 0.0 {
                axpy::<N>(om, s[m] * c, kj);
            }
        }
    }
    o0.copy_from_slice(&o[0]);
    rest.copy_from_slice(o[1..].as_flattened());
}

/// `out += s x`, with a compile-time length `N` when `N > 0`.
#[inline(always)]
fn axpy<const N: usize>(out: &mut [f64], s: f64, x: &[f64]) {
    if N > 0 {
        let (o, x): (&mut [f64; N], &[f64; N]) = (out.try_into().unwrap(), x.try_into().unwrap());
        for (o, x) in o.iter_mut().zip(x) {
            *o += s * x;
        }
    } else {
        for (o, x) in out.iter_mut().zip(x) {
            *o += s * x;
        }
    }
}

/// Reproducible numbers in [-1, 1) for the bit-for-bit tests of the stage-sum kernels
/// (xorshift64).
#[cfg(test)]
pub(crate) fn uniform() -> impl FnMut() -> f64 {
    let mut seed = 0x2545_f491_4f6c_dd1d_u64;
    move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every build (fixed-size and any length, plain and AVX2) against the plain sums term by
    /// term, bit for bit, with zero weights among the others.
    #[test]
    fn kernels_match_term_by_term_sums_bit_for_bit() {
        let mut next = uniform();
        let bits = |v: &[f64]| v.iter().map(|e| e.to_bits()).collect::<Vec<_>>();
        for n in [1, 2, 3, 10, 20, 22] {
            let s = 7;
            let k: Vec<f64> = (0..n * s).map(|_| next()).collect();
            let y: Vec<f64> = (0..n).map(|_| next()).collect();
            let w: Vec<f64> = (0..4 * s)
                .map(|i| if i % 3 == 1 { 0.0 } else { next() })
                .collect();
            let h = 0.37;
            // The reference: term by term, in the order of the stages.
            let sum = |start: &[f64], h: f64, w: &[f64]| {
                let mut o = start.to_vec();
                for (j, wj) in w.iter().enumerate().filter(|(_, wj)| **wj != 0.0) {
                    for (m, om) in o.iter_mut().enumerate() {
                        *om += h * wj * k[j * n + m];
                    }
                }
                o
            };
            let zero = vec![0.0; n];
            let mut sets = vec![Kernels::new(n), by_len!(n, N => plain::<N>(), plain::<0>())];
            sets.push(plain::<0>());
            for kern in sets {
                let mut out = vec![0.0; n];
                kern.combine(&mut out, &y, h, &w[..s], &k);
                assert_eq!(bits(&out), bits(&sum(&y, h, &w[..s])), "combine, n {n}");
                let (mut y1, mut e) = (vec![0.0; n], vec![0.0; 2 * n]);
                kern.step_end(&mut y1, &mut e, &y, h, &w[..3 * s], &k);
                assert_eq!(bits(&y1), bits(&sum(&y, h, &w[..s])), "y1, n {n}");
                for m in 0..2 {
                    let want = sum(&zero, 1.0, &w[(m + 1) * s..(m + 2) * s]);
                    assert_eq!(bits(&e[m * n..(m + 1) * n]), bits(&want), "e{m}, n {n}");
                }
                let mut d = vec![0.0; 4 * n];
                kern.dense(&mut d, &w, &k);
                for m in 0..4 {
                    let want = sum(&zero, 1.0, &w[m * s..(m + 1) * s]);
                    assert_eq!(
                        bits(&d[m * n..(m + 1) * n]),
                        bits(&want),
                        "dense {m}, n {n}"
                    );
                }
            }
        }
    }
}
