//! Radau IIA collocation methods (Ehle 1969; Hairer & Wanner, *Solving ODEs II*, §IV.5): nodes the
//! zeros of `P_s(2c − 1) − P_{s−1}(2c − 1)`, `c_s = 1`; order `2s − 1`, stage order `s`, stiffly
//! accurate (`b_j = a_sj`), L-stable. Not symplectic and not symmetric: in this harness they are
//! the contrast to the Gauss methods — the energy and `h` errors drift in proportion to the
//! local error, while `p_x, p_y` (linear invariants) stay at round-off.

use super::tableau::{collocation, Tableau, TableauError};

/// `radau3` (`s = 2`, nodes `1/3, 1`).
pub const RADAU3: &str = "radau3";
/// `radau5` (`s = 3`, nodes `(4 ∓ √6)/10, 1`).
pub const RADAU5: &str = "radau5";

/// The two-stage Radau IIA tableau, checked for `B(3)` and `C(2)`.
pub fn radau3() -> Result<Tableau, TableauError> {
    collocation(RADAU3, vec![1.0 / 3.0, 1.0], 3)
}

/// The three-stage Radau IIA tableau, checked for `B(5)` and `C(3)`.
pub fn radau5() -> Result<Tableau, TableauError> {
    let r6 = 6.0_f64.sqrt();
    collocation(RADAU5, vec![(4.0 - r6) / 10.0, (4.0 + r6) / 10.0, 1.0], 5)
}
