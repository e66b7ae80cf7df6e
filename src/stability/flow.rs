//! Adaptive Dormand–Prince 5(4) (Dormand & Prince, J. Comput. Appl. Math. 6, 1980; Hairer,
//! Nørsett & Wanner, *Solving ODEs I*, table II.5.2) for an autonomous field `ẏ = f(y)` given
//! as a closure. The stability analysis needs it because its fields are not Hamilton's
//! equations alone: the tangent dynamics `(ẏ, Ẇ) = (f(y), J(y) W)` ([`super::variational`]).
//!
//! Error control: `err = rms_i (e_i / (atol + rtol·max(|y0_i|, |y1_i|)))`, step accepted when
//! `err ≤ 1`, new step `h · clamp(0.9 err^(−1/5), 0.2, 5)`. The last step lands exactly on
//! `t_end`. Every accepted step is shown to an observer as a [`StepView`], whose
//! [`StepView::dense`] gives the state at any time inside the step by one extra step from its
//! start (so to the same local accuracy as the step itself).

use crate::error::{Error, Result};

/// A vector field `dy = f(y)`.
pub type Field<'a> = dyn Fn(&[f64], &mut [f64]) -> Result<()> + 'a;

/// Tolerances of [`integrate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerances {
    /// Relative tolerance (default 1e-12).
    pub rtol: f64,
    /// Absolute tolerance (default 1e-12).
    pub atol: f64,
    /// Cap on accepted + rejected steps (default 10⁸): a run that needs more is an error.
    pub max_steps: usize,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            rtol: 1e-12,
            atol: 1e-12,
            max_steps: 100_000_000,
        }
    }
}

/// Stage coefficients `a_sj` (nodes 0, 1/5, 3/10, 4/5, 8/9, 1, 1; autonomous fields need no nodes).
const A: [&[f64]; 7] = [
    &[],
    &[0.2],
    &[3.0 / 40.0, 9.0 / 40.0],
    &[44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0],
    &[
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
    ],
    &[
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
    ],
    &[
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
/// 5th-order weights minus the embedded 4th-order ones.
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

/// Stage storage of one step.
struct Stages {
    k: Vec<Vec<f64>>,
    tmp: Vec<f64>,
}

impl Stages {
    fn new(n: usize) -> Stages {
        Stages {
            k: vec![vec![0.0; n]; 7],
            tmp: vec![0.0; n],
        }
    }

    /// One step of size `h` from `y0` (with `k[0] = f(y0)` already set); the 5th-order result
    /// into `y1`, `k[6] = f(y1)`; returns the weighted error norm.
    fn step(
        &mut self,
        f: &Field,
        y0: &[f64],
        h: f64,
        y1: &mut [f64],
        tol: &Tolerances,
    ) -> Result<f64> {
        let n = y0.len();
        for (s, row) in A.iter().enumerate().skip(1) {
            for (i, (t, y)) in self.tmp.iter_mut().zip(y0).enumerate() {
                let acc: f64 = row.iter().enumerate().map(|(j, a)| a * self.k[j][i]).sum();
                *t = y + h * acc;
            }
            f(&self.tmp, &mut self.k[s])?;
        }
        // Stage 7 was evaluated at the 5th-order solution (FSAL): A[6] are the weights.
        y1.copy_from_slice(&self.tmp);
        let mut sum = 0.0;
        for i in 0..n {
            let e: f64 = (0..7).map(|s| E[s] * self.k[s][i]).sum::<f64>() * h;
            let sc = tol.atol + tol.rtol * y0[i].abs().max(y1[i].abs());
            sum += (e / sc) * (e / sc);
        }
        Ok((sum / n as f64).sqrt())
    }
}

/// One accepted step, shown to observers.
pub struct StepView<'a> {
    /// Start time of the step.
    pub t0: f64,
    /// State at `t0`.
    pub y0: &'a [f64],
    /// End time of the step.
    pub t1: f64,
    /// State at `t1`.
    pub y1: &'a [f64],
    field: &'a Field<'a>,
    tol: Tolerances,
}

impl StepView<'_> {
    /// The state at `t ∈ [t0, t1]`: one Dormand–Prince step of size `t − t0` from `(t0, y0)`.
    pub fn dense(&self, t: f64) -> Result<Vec<f64>> {
        let n = self.y0.len();
        let mut y = self.y0.to_vec();
        let h = t - self.t0;
        if h == 0.0 {
            return Ok(y);
        }
        let mut st = Stages::new(n);
        (self.field)(self.y0, &mut st.k[0])?;
        st.step(self.field, self.y0, h, &mut y, &self.tol)?;
        Ok(y)
    }
}

/// Counters of one [`integrate`] call.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FlowStats {
    /// Accepted steps.
    pub steps: usize,
    /// Rejected steps.
    pub rejected: usize,
}

/// Integrate `ẏ = f(y)` from `y0` at `t = 0` to `t_end > 0`; `on_step` sees every accepted step
/// and may stop the integration early by returning `Ok(false)`. Returns the final time, state
/// and the counters.
pub fn integrate(
    f: &Field,
    y0: &[f64],
    t_end: f64,
    tol: &Tolerances,
    mut on_step: impl FnMut(&StepView) -> Result<bool>,
) -> Result<(f64, Vec<f64>, FlowStats)> {
    let n = y0.len();
    let fail = |t: f64, reason: String| Error::Integrator {
        t,
        method: "dopri5 (stability)".into(),
        reason,
    };
    if !(t_end.is_finite() && t_end > 0.0) {
        return Err(fail(
            0.0,
            format!("end time must be finite and > 0, got {t_end}"),
        ));
    }
    let mut st = Stages::new(n);
    let (mut t, mut y, mut y1) = (0.0, y0.to_vec(), vec![0.0; n]);
    f(&y, &mut st.k[0])?;
    let mut h = (1e-2f64).min(t_end);
    let mut stats = FlowStats::default();
    while t < t_end {
        if stats.steps + stats.rejected >= tol.max_steps {
            return Err(fail(t, format!("more than {} steps", tol.max_steps)));
        }
        let last = t + h >= t_end * (1.0 - 1e-15);
        let hs = if last { t_end - t } else { h };
        let err = st.step(f, &y, hs, &mut y1, tol)?;
        if !err.is_finite() || y1.iter().any(|v| !v.is_finite()) {
            if hs < 1e-14 * t_end {
                return Err(Error::NonFinite {
                    t,
                    what: "the tangent-dynamics state".into(),
                });
            }
            h = 0.25 * hs;
            stats.rejected += 1;
            continue;
        }
        let fac = (0.9 * err.max(1e-10).powf(-0.2)).clamp(0.2, 5.0);
        if err > 1.0 {
            stats.rejected += 1;
            h = hs * fac.min(1.0);
            if h < 1e-14 * t_end.max(1.0) {
                return Err(fail(t, format!("step size underflow (h = {h:.3e})")));
            }
            continue;
        }
        let t1 = if last { t_end } else { t + hs };
        stats.steps += 1;
        let view = StepView {
            t0: t,
            y0: &y,
            t1,
            y1: &y1,
            field: f,
            tol: *tol,
        };
        let go_on = on_step(&view)?;
        std::mem::swap(&mut y, &mut y1);
        let k6 = std::mem::take(&mut st.k[6]);
        st.k[6] = std::mem::replace(&mut st.k[0], k6);
        t = t1;
        h = hs * fac;
        if !go_on {
            break;
        }
    }
    Ok((t, y, stats))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Harmonic oscillator over 10 periods: 5th-order accurate to the tolerance.
    #[test]
    fn oscillator_to_tolerance() {
        let f = |y: &[f64], dy: &mut [f64]| -> Result<()> {
            dy[0] = y[1];
            dy[1] = -y[0];
            Ok(())
        };
        let t = 20.0 * std::f64::consts::PI;
        let (tf, y, _) =
            integrate(&f, &[1.0, 0.0], t, &Tolerances::default(), |_| Ok(true)).unwrap();
        assert_eq!(tf, t);
        assert!((y[0] - 1.0).abs() < 1e-10 && y[1].abs() < 1e-10, "{y:?}");
    }

    #[test]
    fn dense_output_inside_a_step() {
        let f = |y: &[f64], dy: &mut [f64]| -> Result<()> {
            dy[0] = y[0];
            Ok(())
        };
        let mut worst: f64 = 0.0;
        integrate(&f, &[1.0], 2.0, &Tolerances::default(), |s| {
            let tm = 0.5 * (s.t0 + s.t1);
            worst = worst.max((s.dense(tm)?[0] - tm.exp()).abs() / tm.exp());
            Ok(true)
        })
        .unwrap();
        assert!(worst < 1e-11, "{worst}");
    }
}
