//! The three-stage Lobatto IIIA–IIIB pair (Jay 1996; HLW, *Geometric Numerical Integration*,
//! §II.2.2, Table II.2.2), a partitioned Runge–Kutta method: the coordinates `q` use the
//! Lobatto IIIA collocation tableau on `c = (0, 1/2, 1)`, the momenta `p` the IIIB tableau
//! `ā_ij = b_j (1 − a_ji / b_i)`, with the common weights `b = (1/6, 2/3, 1/6)`:
//!
//! ```text
//! IIIA:  0   |  0      0     0          IIIB:  0   | 1/6  −1/6   0
//!        1/2 |  5/24   1/3  −1/24              1/2 | 1/6   1/3   0
//!        1   |  1/6    2/3   1/6               1   | 1/6   5/6   0
//! ```
//!
//! The defining relation `b_i ā_ij + b_j a_ji = b_i b_j` makes the pair symplectic for any
//! Hamiltonian, separable or not (HLW Theorem VI.4.6); it is symmetric, of order 4, and conserves
//! `p_x, p_y` and `h` (quadratic invariants of the form `qᵀ D p`).

use super::tableau::{collocation, Tableau, TableauError};

/// Kind name in `methods/*.toml`.
pub const KIND: &str = "lobatto3ab";

/// The Lobatto IIIA–IIIB pair, IIIA checked for `B(4)`, `C(3)`, IIIB for its row sums.
pub fn tableau() -> Result<Tableau, TableauError> {
    let a = collocation(KIND, vec![0.0, 0.5, 1.0], 4)?;
    let s = a.s;
    let mut a_bar = vec![0.0; s * s];
    for i in 0..s {
        for j in 0..s {
            a_bar[i * s + j] = a.b[j] * (1.0 - a.a(j, i) / a.b[i]);
        }
    }
    Tableau::new(KIND, a.a_q, a_bar, a.b, a.c, 4, 3)
}
