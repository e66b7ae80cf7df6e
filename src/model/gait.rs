//! A gait: the ring's shape prescribed in time in the normal-mode coordinates of
//! docs/model.md §6, `Θ = V Γ`, by `n − 1` periodic expressions `Γ_2(t) … Γ_n(t)` of period `T`
//! (docs/model.md §9). `Γ_1` (the rigid rotation) and, for a free ring, the centre stay free.
//!
//! The expressions are evaluated in second-order jets ([`crate::expr::eval_jet`]), so the
//! shape `Γ_s(t)`, its rate `Γ̇_s(t)` and acceleration `Γ̈_s(t)` are exact to round-off.

use crate::error::{Error, Result};
use crate::expr;

/// Points per period at which [`Gait::new`] checks finiteness and periodicity.
pub const CHECK_POINTS: usize = 64;

/// Relative tolerance of the periodicity check: `|Γ(t + T) − Γ(t)| ≤ tol · (1 + max |Γ|)`, and
/// the same for `Γ̇` (round-off of the expressions, far below any physical shape change).
pub const PERIODIC_TOLERANCE: f64 = 1e-9;

/// The shape and its first two time derivatives at one time (`Γ_2 … Γ_n`).
#[derive(Debug, Clone, PartialEq)]
pub struct Shape {
    /// `Γ_s(t)`.
    pub g: Vec<f64>,
    /// `Γ̇_s(t)`.
    pub gd: Vec<f64>,
    /// `Γ̈_s(t)`.
    pub gdd: Vec<f64>,
}

/// Validated gait expressions and period.
#[derive(Debug, Clone, PartialEq)]
pub struct Gait {
    /// `Γ_2(t) … Γ_n(t)`, expressions of `t` (scaled time).
    pub gamma: Vec<String>,
    /// Period `T` (scaled time, > 0).
    pub period: f64,
}

impl Gait {
    /// Validate for a ring of `n` cylinders: `n − 1` expressions, a period > 0, every
    /// expression finite with finite derivatives at [`CHECK_POINTS`] points of `[0, T]` and
    /// periodic there ([`PERIODIC_TOLERANCE`]). Errors name `gamma`, `gamma[k]` (1-based, `Γ_{k+1}`)
    /// or `period` under the file `gait`.
    pub fn new(n: usize, gamma: Vec<String>, period: f64) -> Result<Gait> {
        let bad = |key: String, reason: String| Err(Error::input("gait", key, reason));
        if gamma.len() + 1 != n {
            return bad(
                "gamma".into(),
                format!(
                    "expected {} expressions (Γ2 … Γ{n} of the {n}-cylinder ring), got {}",
                    n - 1,
                    gamma.len()
                ),
            );
        }
        if !(period.is_finite() && period > 0.0) {
            return bad(
                "period".into(),
                format!("must be finite and > 0, got {period}"),
            );
        }
        for (k, src) in gamma.iter().enumerate() {
            if let Err(reason) = check_periodic(src, period) {
                return bad(format!("gamma[{}]", k + 1), reason);
            }
        }
        Ok(Gait { gamma, period })
    }

    /// Number of shape coordinates, `n − 1`.
    pub fn len(&self) -> usize {
        self.gamma.len()
    }

    /// Whether there are no shape coordinates (never for a validated gait).
    pub fn is_empty(&self) -> bool {
        self.gamma.is_empty()
    }

    /// `Γ_s`, `Γ̇_s`, `Γ̈_s` at `t`; an input error naming `gait.gamma[k]` where an expression is
    /// not finite.
    pub fn shape(&self, t: f64) -> Result<Shape> {
        let k = self.len();
        let mut s = Shape {
            g: vec![0.0; k],
            gd: vec![0.0; k],
            gdd: vec![0.0; k],
        };
        for (i, src) in self.gamma.iter().enumerate() {
            let j = expr::eval_jet(src, "t", t)
                .map_err(|e| Error::input("gait", format!("gamma[{}]", i + 1), e))?;
            s.g[i] = j.v;
            s.gd[i] = j.d1;
            s.gdd[i] = j.d2;
        }
        Ok(s)
    }

    /// Whole cycles in `[0, t_end]`: `⌊t_end / T⌋` (with a relative slack of 1e-9).
    pub fn cycles(&self, t_end: f64) -> usize {
        let r = t_end / self.period;
        (r + 1e-9 * r.max(1.0)).floor().max(0.0) as usize
    }

    /// The loop's mean shape `Γ̄ = (1/T) ∫ Γ_s dt` and its signed area matrix
    /// `S_ij = ∮ (Γ_j − Γ̄_j) dΓ_i = ∫_0^T (Γ_j − Γ̄_j) Γ̇_i dt` (antisymmetric for a closed loop;
    /// `S_23 = −S_32` is the signed area of the loop in the `(Γ3, Γ2)` plane: a loop that runs
    /// counter-clockwise in the `(Γ2, Γ3)` plane has `S_32 = +area`). Trapezoidal rule on
    /// `points` nodes, spectrally accurate for a smooth periodic gait.
    pub fn loop_moments(&self, points: usize) -> Result<(Vec<f64>, nalgebra::DMatrix<f64>)> {
        let k = self.len();
        let dt = self.period / points as f64;
        let shapes: Vec<Shape> = (0..points)
            .map(|i| self.shape(i as f64 * dt))
            .collect::<Result<_>>()?;
        let mean: Vec<f64> = (0..k)
            .map(|j| shapes.iter().map(|s| s.g[j]).sum::<f64>() / points as f64)
            .collect();
        let mut area = nalgebra::DMatrix::zeros(k, k);
        for s in &shapes {
            for i in 0..k {
                for j in 0..k {
                    area[(i, j)] += (s.g[j] - mean[j]) * s.gd[i] * dt;
                }
            }
        }
        Ok((mean, area))
    }
}

/// Finite value and derivatives at [`CHECK_POINTS`] points of `[0, T]`, and `Γ(t + T) = Γ(t)`,
/// `Γ̇(t + T) = Γ̇(t)` there.
fn check_periodic(src: &str, period: f64) -> std::result::Result<(), String> {
    let mut worst = (0.0_f64, 0.0_f64, 0.0_f64);
    let mut scale = 0.0_f64;
    for i in 0..CHECK_POINTS {
        let t = period * i as f64 / CHECK_POINTS as f64;
        let a = expr::eval_jet(src, "t", t)?;
        let b = expr::eval_jet(src, "t", t + period)?;
        scale = scale.max(a.v.abs()).max(a.d1.abs() * period);
        let d = (a.v - b.v).abs().max((a.d1 - b.d1).abs() * period);
        if d > worst.0 {
            worst = (d, t, a.v - b.v);
        }
    }
    if worst.0 > PERIODIC_TOLERANCE * (1.0 + scale) {
        return Err(format!(
            "not periodic with gait.period = {period}: Γ(t) − Γ(t + T) = {:e} at t = {} \
             (or the rate differs; tolerance {PERIODIC_TOLERANCE:e} relative)",
            worst.2, worst.1
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation_names_the_key() {
        let g = |v: &[&str], p: f64| Gait::new(3, v.iter().map(|s| s.to_string()).collect(), p);
        assert!(g(&["0.2*sin(t)", "0.2*cos(t)"], 2.0 * std::f64::consts::PI).is_ok());
        let e = g(&["0.2*sin(t)"], 1.0).unwrap_err().to_string();
        assert!(e.contains("gamma") && e.contains("expected 2"), "{e}");
        let e = g(&["0.2*sin(t)", "t"], std::f64::consts::TAU)
            .unwrap_err()
            .to_string();
        assert!(e.contains("gamma[2]") && e.contains("not periodic"), "{e}");
        let e = g(&["0.2*sin(t)", "1/sin(t)"], std::f64::consts::TAU)
            .unwrap_err()
            .to_string();
        assert!(e.contains("gamma[2]") && e.contains("not finite"), "{e}");
        let e = g(&["0", "0"], 0.0).unwrap_err().to_string();
        assert!(e.contains("period"), "{e}");
    }

    /// A circle of radius a run clockwise in the (Γ2, Γ3) plane: S_32 = −πa², S_23 = +πa².
    #[test]
    fn loop_area_of_a_circle() {
        let g = Gait::new(
            3,
            vec!["0.2*sin(t)".into(), "0.2*cos(t)".into()],
            2.0 * std::f64::consts::PI,
        )
        .unwrap();
        let (mean, s) = g.loop_moments(256).unwrap();
        let area = std::f64::consts::PI * 0.04;
        assert!(mean.iter().all(|m| m.abs() < 1e-15));
        assert!((s[(1, 0)] + area).abs() < 1e-14, "{}", s[(1, 0)]);
        assert!((s[(0, 1)] - area).abs() < 1e-14);
        assert!(s[(0, 0)].abs() < 1e-15 && s[(1, 1)].abs() < 1e-15);
    }
}
