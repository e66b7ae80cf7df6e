//! Far-field pairwise added mass, the paper's eqs. (4.1)–(4.3) (docs/model.md §3):
//!
//! `(M_add)_ii = a_i² I₂`, and for `i ≠ j`, `d = r_j − r_i`,
//! `(M_add)_ij = −(2 a_i² a_j² / |d|²) [[c, s], [s, −c]]`, `c = (dx² − dy²)/|d|²`, `s = 2 dx dy/|d|²`.
//!
//! In complex notation (`d = dx + i dy`) the block is `−2 a_i² a_j² R(1/conj(d)²)` with
//! `R(z) = [[Re z, Im z], [Im z, −Re z]]`, and `uᵀ R(z) w = Re(conj(z) U W)` for `U = u_x + i u_y`,
//! `W = w_x + i w_y`. This gives the derivatives in closed form:
//! `∂/∂dx conj(d)⁻² = −2 conj(d)⁻³`, `∂/∂dy conj(d)⁻² = 2i conj(d)⁻³`.
//!
//! Only the leading term of the exact multipole series; it can lose positive definiteness before
//! the cylinders touch (checked by the caller, see `model::System`).

use super::{fill_self_blocks, zeroed, AddedMass, Pairwise};
use crate::error::Result;
use nalgebra::DMatrix;

/// The paper's far-field pairwise model.
#[derive(Debug, Clone, Copy, Default)]
pub struct FarField;

/// Complex helpers on `(re, im)` pairs.
#[inline]
fn cmul(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0)
}

/// Write `s R(z)` into the 2×2 block at `(2i, 2j)` and its transpose at `(2j, 2i)`.
#[inline]
fn put_block(m: &mut DMatrix<f64>, i: usize, j: usize, z: (f64, f64), s: f64) {
    let (re, im) = (s * z.0, s * z.1);
    m[(2 * i, 2 * j)] += re;
    m[(2 * i, 2 * j + 1)] += im;
    m[(2 * i + 1, 2 * j)] += im;
    m[(2 * i + 1, 2 * j + 1)] -= re;
    m[(2 * j, 2 * i)] += re;
    m[(2 * j + 1, 2 * i)] += im;
    m[(2 * j, 2 * i + 1)] += im;
    m[(2 * j + 1, 2 * i + 1)] -= re;
}

/// For the pair (i, j): `d = r_j − r_i`, `w = 1/conj(d)` and the prefactor `−2 a_i² a_j²`.
#[inline]
fn pair(centres: &[[f64; 2]], radii: &[f64], i: usize, j: usize) -> ((f64, f64), f64) {
    let d = [centres[j][0] - centres[i][0], centres[j][1] - centres[i][1]];
    pair_terms(d, radii[i] * radii[i], radii[j] * radii[j])
}

/// The pair terms of eqs. (4.1)–(4.3) from `d = r_j − r_i` and the squared radii:
/// `w = 1/conj(d) = d/|d|²` and `s = −2 a_i² a_j²`. The block `(M_add)_ij` is `s R(w²)`
/// ([`pair_block`]), its gradient term [`pair_gradient`]. Shared with the fixed-size fast path
/// (`model::small`), so both evaluate one formula.
#[inline(always)]
pub(crate) fn pair_terms(d: [f64; 2], ai2: f64, aj2: f64) -> ((f64, f64), f64) {
    let r2 = d[0] * d[0] + d[1] * d[1];
    ((d[0] / r2, d[1] / r2), -2.0 * ai2 * aj2)
}

/// `(re, im)` of the block `(M_add)_ij = R(s w²)`.
#[inline(always)]
pub(crate) fn pair_block(w: (f64, f64), s: f64) -> (f64, f64) {
    let w2 = cmul(w, w);
    (s * w2.0, s * w2.1)
}

/// The gradient of `−2 a_i² a_j² Re(U_i U_j / d²)` with respect to `d = r_j − r_i` (added to
/// `r_j`, subtracted from `r_i`): `(Re(−2C/d³), Im(2C/d³))`, `C = s U_i U_j`.
#[inline(always)]
pub(crate) fn pair_gradient(w: (f64, f64), s: f64, ui: (f64, f64), uj: (f64, f64)) -> (f64, f64) {
    let w3 = cmul(cmul(w, w), w);
    // 1/d = conj(w); 1/d³ = conj(w³)
    let inv_d3 = (w3.0, -w3.1);
    let c = cmul(ui, uj);
    let c2d3 = cmul((2.0 * s * c.0, 2.0 * s * c.1), inv_d3);
    (-c2d3.0, c2d3.1)
}

impl AddedMass for FarField {
    fn name(&self) -> &str {
        "far-field"
    }

    fn pairwise(&self) -> Option<Pairwise> {
        Some(Pairwise::FarField)
    }

    fn matrix(&self, centres: &[[f64; 2]], radii: &[f64], m: &mut DMatrix<f64>) -> Result<()> {
        fill_self_blocks(radii, m);
        let n = centres.len();
        for i in 0..n {
            for j in i + 1..n {
                let (w, s) = pair(centres, radii, i, j);
                put_block(m, i, j, pair_block(w, s), 1.0);
            }
        }
        Ok(())
    }

    fn matrix_and_derivatives(
        &self,
        centres: &[[f64; 2]],
        radii: &[f64],
        m: &mut DMatrix<f64>,
        dm: &mut Vec<DMatrix<f64>>,
    ) -> Result<()> {
        self.matrix(centres, radii, m)?;
        let n = centres.len();
        zeroed(dm, 2 * n, 2 * n);
        for i in 0..n {
            for j in i + 1..n {
                let (w, s) = pair(centres, radii, i, j);
                let w3 = cmul(cmul(w, w), w);
                // ∂/∂dx: −2 conj(d)⁻³; ∂/∂dy: 2i conj(d)⁻³; d = r_j − r_i.
                let ddx = (-2.0 * w3.0, -2.0 * w3.1);
                let ddy = (-2.0 * w3.1, 2.0 * w3.0);
                put_block(&mut dm[2 * j], i, j, ddx, s);
                put_block(&mut dm[2 * j + 1], i, j, ddy, s);
                put_block(&mut dm[2 * i], i, j, ddx, -s);
                put_block(&mut dm[2 * i + 1], i, j, ddy, -s);
            }
        }
        Ok(())
    }

    /// `½ Vᵀ M_add V = Σ_{i<j} −2 a_i² a_j² Re(U_i U_j / d²) + const`, so with `C = −2a_i²a_j² U_i U_j`
    /// the gradient with respect to `d` is `(Re(−2C/d³), Im(2C/d³))`, `+` on `r_j`, `−` on `r_i`.
    fn kinetic_gradient(
        &self,
        centres: &[[f64; 2]],
        radii: &[f64],
        v: &[f64],
        g: &mut [f64],
    ) -> Result<()> {
        g.fill(0.0);
        let n = centres.len();
        for i in 0..n {
            let ui = (v[2 * i], v[2 * i + 1]);
            for j in i + 1..n {
                let (w, s) = pair(centres, radii, i, j);
                let uj = (v[2 * j], v[2 * j + 1]);
                let (gx, gy) = pair_gradient(w, s, ui, uj);
                g[2 * j] += gx;
                g[2 * j + 1] += gy;
                g[2 * i] -= gx;
                g[2 * i + 1] -= gy;
            }
        }
        Ok(())
    }
}
