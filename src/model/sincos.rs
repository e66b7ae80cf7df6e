//! `sin x` and `cos x` of one angle together, for the fixed-size fast path (`model::small`), where
//! the libm call was a quarter of a right-hand side's instructions. The argument is reduced by
//! π/2 (Cody–Waite: `r = (x − n P₁) − n P₂`, `P₁` the leading 33 bits of π/2, so `n P₁` and the
//! first difference are exact for |n| < 2²⁰), and `sin r`, `cos r` on [−π/4, π/4] are the
//! minimax polynomials of degree 13 and 14 published with fdlibm (Sun Microsystems, 1993,
//! `__kernel_sin`, `__kernel_cos`; error below one ulp there). Arguments beyond
//! [`REDUCED_RANGE`] and non-finite ones go to the standard library. Agreement with it is
//! checked to two units in the last place (tests below); the general path keeps the standard
//! library's, so `tests/fast_path.rs` also compares the two.

/// `sin r = r + r z Σ S_k z^(k−1)`, `z = r²` (fdlibm's `S1 … S6`, by their bit patterns).
const S: [f64; 6] = [
    f64::from_bits(0xBFC5_5555_5555_5549),
    f64::from_bits(0x3F81_1111_1110_F8A6),
    f64::from_bits(0xBF2A_01A0_19C1_61D5),
    f64::from_bits(0x3EC7_1DE3_57B1_FE7D),
    f64::from_bits(0xBE5A_E5E6_8A2B_9CEB),
    f64::from_bits(0x3DE5_D93A_5ACF_D57C),
];

/// `cos r = 1 − z/2 + z² Σ C_k z^(k−1)` (fdlibm's `C1 … C6`).
const C: [f64; 6] = [
    f64::from_bits(0x3FA5_5555_5555_554C),
    f64::from_bits(0xBF56_C16C_16C1_5177),
    f64::from_bits(0x3EFA_01A0_19CB_1590),
    f64::from_bits(0xBE92_7E4F_809C_52AD),
    f64::from_bits(0x3E21_EE9E_BDB4_B1C4),
    f64::from_bits(0xBDA8_FAE9_BE88_38D4),
];

/// The leading 33 bits of π/2 (1.57079632673412561417).
const PIO2_HI: f64 = f64::from_bits(0x3FF9_21FB_5440_0000);
/// `π/2 − PIO2_HI` (6.07710050650619224932e-11).
const PIO2_LO: f64 = f64::from_bits(0x3DD0_B461_1A62_6331);
/// `2/π`.
const TWO_OVER_PI: f64 = f64::from_bits(0x3FE4_5F30_6DC9_C883);
/// `1.5 · 2⁵²`: adding and subtracting it rounds to the nearest integer (|v| < 2⁵¹).
const ROUND: f64 = 6_755_399_441_055_744.0;
/// |x| below which the two-term reduction is exact enough (|n| < 2¹⁹).
pub(crate) const REDUCED_RANGE: f64 = 8.0e5;

/// `Σ p_k z^k`, k = 0 … 5 (Horner).
#[inline(always)]
fn poly(p: &[f64; 6], z: f64) -> f64 {
    p[0] + z * (p[1] + z * (p[2] + z * (p[3] + z * (p[4] + z * p[5]))))
}

/// `(sin x, cos x)`.
#[inline(always)]
pub(crate) fn sin_cos(x: f64) -> (f64, f64) {
    // NaN fails the comparison and goes to the standard library too.
    if x.abs() >= REDUCED_RANGE || x.is_nan() {
        return x.sin_cos();
    }
    let n = (x * TWO_OVER_PI + ROUND) - ROUND;
    let r = (x - n * PIO2_HI) - n * PIO2_LO;
    let z = r * r;
    let s = r + r * z * poly(&S, z);
    // cos r = w + ((1 − w) − z/2 + z² Σ…), w = 1 − z/2: the rounding of w carried separately.
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    let c = w + (((1.0 - w) - hz) + z * z * poly(&C, z));
    match (n as i64) & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

#[cfg(test)]
mod tests {
    use super::{sin_cos, REDUCED_RANGE};

    /// Against the standard library: within two ulps of 1 on a spread of arguments, near the
    /// quadrant boundaries and the multiples of π/2, and across the range; exact fall-back beyond.
    #[test]
    fn agrees_with_the_standard_library() {
        let mut xs: Vec<f64> = (-20_000..=20_000).map(|k| k as f64 * 1.37e-3).collect();
        for k in -400..=400 {
            let m = k as f64 * std::f64::consts::FRAC_PI_4;
            xs.extend([m, m + 1e-9, m - 1e-9, m.next_up(), m.next_down()]);
        }
        let mut v = 0.5f64;
        while v < REDUCED_RANGE {
            xs.extend([v, -v, v * 1.000_1]);
            v *= 1.37;
        }
        xs.extend([0.0, -0.0, 1e-300, REDUCED_RANGE * 0.999_999]);
        for &x in &xs {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            let tol = 2.0 * f64::EPSILON;
            assert!(
                (s - s0).abs() <= tol && (c - c0).abs() <= tol,
                "x = {x:e}: ({s:e}, {c:e}) vs ({s0:e}, {c0:e})"
            );
        }
        for x in [REDUCED_RANGE, 1e10, -3e7, f64::INFINITY] {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            assert!(
                s.to_bits() == s0.to_bits() || (s.is_nan() && s0.is_nan()),
                "x = {x:e}"
            );
            assert!(
                c.to_bits() == c0.to_bits() || (c.is_nan() && c0.is_nan()),
                "x = {x:e}"
            );
        }
        assert!(sin_cos(f64::NAN).0.is_nan());
    }
}
