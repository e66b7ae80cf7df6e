//! Gauss–Legendre collocation methods (Butcher 1964; HLW, *Geometric Numerical Integration*,
//! §II.1.3, §VI.4): nodes the roots of the shifted Legendre polynomial `P_s(2c − 1)`, order `2s`,
//! stage order `s`. Symplectic (`b_i a_ij + b_j a_ji = b_i b_j`) and symmetric: they conserve every
//! quadratic first integral exactly — here `p_x, p_y` and `h` — and keep the energy error
//! bounded, `O(h^{2s})`, without drift (HLW §IV.2, §IX.8). `s = 1` is the implicit midpoint rule.

use super::tableau::{collocation, gauss_legendre, Tableau, TableauError};

/// Kind names by stage count `s = 1 … 4`.
pub const KINDS: [&str; 4] = ["gauss2", "gauss4", "gauss6", "gauss8"];

/// The `s`-stage Gauss–Legendre tableau (`1 ≤ s ≤ 4`), checked for `B(2s)` and `C(s)`.
pub fn tableau(s: usize) -> Result<Tableau, TableauError> {
    let (c, _) = gauss_legendre(s);
    collocation(KINDS[s - 1], c, 2 * s)
}
