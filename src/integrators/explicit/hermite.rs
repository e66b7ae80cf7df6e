//! The dense output of a tableau file's explicit pair, which gives no interpolant of its own:
//! cubic Hermite interpolation on the step's ends and slopes (HNW I, §II.6),
//!
//! ```text
//! y(t₀ + θh) = (2θ³ − 3θ² + 1) y₀ + (θ³ − 2θ² + θ) h f₀ + (−2θ³ + 3θ²) y₁ + (θ³ − θ²) h f₁
//! ```
//!
//! with `f₀ = f(t₀, y₀)` (the first stage) and `f₁ = f(t₀ + h, y₁)` (the first-same-as-last
//! stage): no extra evaluation. Its own error is `O(h⁴)`: a pair of order `p > 3` keeps order
//! `p` at the steps and order 3 … 4 between them (the harness's output grids at a fixed `dt`
//! put the samples on step ends).

/// `out = y(t₀ + θh)` from `(y₀, f₀)`, `(y₁, f₁)` and `h` (module doc).
pub fn interpolate(
    out: &mut [f64],
    (y0, f0): (&[f64], &[f64]),
    (y1, f1): (&[f64], &[f64]),
    h: f64,
    th: f64,
) {
    let (t2, t3) = (th * th, th * th * th);
    let (h00, h10) = (2.0 * t3 - 3.0 * t2 + 1.0, t3 - 2.0 * t2 + th);
    let (h01, h11) = (-2.0 * t3 + 3.0 * t2, t3 - t2);
    for (i, o) in out.iter_mut().enumerate() {
        *o = h00 * y0[i] + h10 * h * f0[i] + h01 * y1[i] + h11 * h * f1[i];
    }
}
