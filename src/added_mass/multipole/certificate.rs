//! The positive-definiteness certificate of `M_add(X)` from the reference factorisation,
//! without forming a matrix (module doc of `multipole`, "Positive definiteness").

use super::reuse::Reuse;
use super::workspace::Workspace;
use faer::c64;

impl Workspace {
    /// Whether `M_add(X) ≻ 0` follows from the reference factorisation (module doc,
    /// "Positive definiteness"): with `X' = R_−φ X` and `B(X) = D_φ B(X') D_φᵀ`,
    /// `λmax(B(X)) ≤ λmax(B_ref) + ‖B(X') − B_ref‖_F ≤ 2 − 1/‖B_ref⁻¹‖∞ + ‖K̃(X') − K̃_ref‖_F`;
    /// below 2, `B(X)` is positive definite and `M_add = 2 Rᵀ B⁻¹ R − a² ⪰ (2/λmax − 1) a² ≻ 0`.
    /// When the orders changed since the factorisation, `B_ref` stands for its principal
    /// submatrix on the modes both have, extended by the identity on new modes: by interlacing
    /// its spectrum stays within that of `B_ref` and 1, so the bound holds with the same
    /// `‖B_ref⁻¹‖∞`. `false` when the reference is not near (radii, `Reuse::max_change`) or the
    /// bound is not below 2 with a 10 % margin.
    pub(super) fn certify(&mut self, reuse: &Reuse, centres: &[[f64; 2]], radii: &[f64]) -> bool {
        let Some(u) = self.near_reference(reuse, centres, radii) else {
            return false;
        };
        self.key.clear();
        let rotated: Vec<[f64; 2]> = centres
            .iter()
            .map(|c| {
                let z = u.conj() * c64::new(c[0], c[1]);
                [z.re, z.im]
            })
            .collect();
        self.layout(&rotated, radii);
        let cp = &self.coupling;
        let (hs, w) = (cp.nmax, cp.nmax + 1);
        let fo = &self.fact_orders;
        let wr = fo.iter().copied().max().unwrap_or(1) + 1;
        let zero = c64::new(0.0, 0.0);
        let mut lanes = [0.0_f64; 4];
        for k in 0..cp.n {
            for j in (0..cp.n).filter(|&j| j != k) {
                let base = 2 * (k * cp.n + j) * w;
                let (pk, pj) = cp.powers[base..base + 2 * w].split_at(w);
                let rbase = 2 * (k * cp.n + j) * wr;
                let (rk, rj) = self.ref_powers[rbase..rbase + 2 * wr].split_at(wr);
                let nk = cp.orders[k];
                for m in 1..=cp.orders[j] {
                    // Row m of the symmetric H is contiguous in p; entries the reference lacks
                    // (modes beyond its orders) count in full.
                    let h = &cp.h[(m - 1) * hs..(m - 1) * hs + nk];
                    let (b, d) = (pj[m], if m <= fo[j] { rj[m] } else { zero });
                    for (i, (a, h)) in pk[1..=nk].iter().zip(h).enumerate() {
                        let c = if i < fo[k] { rk[i + 1] } else { zero };
                        let e = *a * b - c * d;
                        lanes[i % 4] += (e.re * e.re + e.im * e.im) * (h * h);
                    }
                }
            }
        }
        // Each complex entry is a real 2 × 2 block of Frobenius norm √2 |e|.
        let frobenius = (2.0 * lanes.iter().sum::<f64>()).sqrt();
        frobenius <= 0.9 / self.inv_norm
    }
}
