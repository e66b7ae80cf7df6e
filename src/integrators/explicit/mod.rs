//! One adaptive explicit Runge–Kutta core driven by tableau data ([`Tableau`]): DOP853
//! ([`dop853`]) and Verner's 9(8) pair ([`verner98`]), on Hamilton's equations `y = (q, p)`.
//!
//! A step evaluates the stages `k_i = f(t + c_i h, y + h Σ_j a_ij k_j)`, proposes
//! `y₁ = y + h Σ b_i k_i`, and accepts it when the scaled RMS error
//! `‖e‖ = (1/N Σ (e_m / (atol + rtol max(|y_m|, |y₁_m|)))²)^½ ≤ 1` (Hairer, Nørsett & Wanner I,
//! §II.4). The next step is `h · clamp(0.9 ‖e‖^(−1/q + 0.2β) ‖e_prev‖^β, 0.333, 6)` (PI control,
//! β = [`BETA`]; no growth right after a rejection; a rejected step shrinks by
//! `clamp(0.9 ‖e‖^(−1/q + 0.2β), 0.333, 1)`), `q` the tableau's `error_order`. The last regular stage is `f(t + h, y₁)`, evaluated once the
//! step is accepted and reused as the next step's first stage (first same as last); the driver
//! reads the rates `q̇` from it. Dense-output stages are evaluated only for steps that are
//! interpolated. (diffsol's explicit Runge–Kutta takes one embedded error vector and a dense
//! output without extra stages, so neither pair fits it.)

pub mod dop853;
mod kernels;
mod solve;
pub mod verner98;

mod hermite;
pub(crate) use kernels::by_len;
#[cfg(test)]
pub(crate) use kernels::uniform;
use kernels::Kernels;
pub use solve::{ExplicitSolution, ExplicitStep};

use super::{drive, Integrator, RunConfig, RunOutput, Stepper};
use crate::dynamics::{Mechanical, VectorField};
use crate::error::{Error, Result};
use std::borrow::Cow;
use std::cell::RefCell;
use std::sync::Arc;

/// Exponent of the previous error in the step-size rule (Gustafsson's PI control as in Hairer's
/// codes): on fig. 5 at rtol = 1e-10 it cuts DOP853's rejected steps from 474 to 65 and its RHS
/// evaluations by 12 % against plain control (β = 0).
const BETA: f64 = 0.04;

/// `ln 10⁻⁴`: the previous error enters the step-size rule as at least 10⁻⁴ (as in Hairer's codes).
const LN_ERR_MIN: f64 = -9.210340371976184;

/// How the local error is estimated from the stages (weights on stages `1…len`).
#[derive(Debug, Clone)]
pub enum ErrorEstimate {
    /// `e = h Σ ẽ_i k_i`, `ẽ = b − b̂` of an embedded pair (all zero: no estimate, for a
    /// fixed-step tableau file).
    Embedded(Cow<'static, [f64]>),
    /// Hairer's DOP853 estimate from a 5th-order (`e5`) and a 3rd-order (`e3`) difference:
    /// `‖e‖ = |h| ‖e5‖² / (‖e5‖² + 0.01 ‖e3‖²)^½` (RMS norms of `Σ e·k`).
    Dop853 {
        /// Weights of the 3rd-order difference.
        e3: &'static [f64],
        /// Weights of the 5th-order difference.
        e5: &'static [f64],
    },
}

/// The continuous extension on `t₀ + θh`, `θ ∈ [0, 1]`.
#[derive(Debug, Clone, Copy)]
pub enum Dense {
    /// Cubic Hermite on `(y₀, f₀, y₁, f₁)` (the first and the first-same-as-last stage),
    /// `O(h⁴)` between the steps: the dense output of tableau files, which give no interpolant
    /// ([`hermite`]).
    Hermite,
    /// DOP853's order-7 form: `r₀ = Δy`, `r₁ = h f₀ − Δy`, `r₂ = 2Δy − h(f₀ + f₁)`,
    /// `r₃₊ₖ = h Σ_i d_ki k_i`, `y = y₀ + θ(r₀ + (1−θ)(r₁ + θ(r₂ + (1−θ)(r₃ + θ(r₄ + (1−θ)(r₅ + θ r₆))))))`.
    Dop853 {
        /// The coefficients `d_ki` of `r₃ … r₆`.
        d: &'static [[f64; 16]; 4],
    },
    /// `y = y₀ + h Σ_i b_i(θ) k_i` with `b_i(θ) = Σ_{m=1}^{9} r_im θ^m` (one row per stage).
    Polynomial(&'static [[f64; 9]]),
}

/// The rows of `a`: the static data of a built-in pair, or the owned rows of a tableau file.
#[derive(Debug, Clone)]
pub enum Rows {
    /// Compile-time data.
    Static(&'static [&'static [f64]]),
    /// Rows read at run time.
    Owned(Vec<Vec<f64>>),
}

impl Rows {
    /// Row `i`: `a_i1 … a_i,i−1`.
    pub fn row(&self, i: usize) -> &[f64] {
        match self {
            Rows::Static(r) => r[i],
            Rows::Owned(r) => &r[i],
        }
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        match self {
            Rows::Static(r) => r.len(),
            Rows::Owned(r) => r.len(),
        }
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// An explicit Runge–Kutta pair as data. Row `i` of `a` holds `a_i1 … a_i,i−1`; stages
/// `stages …` (beyond the first `stages`) are the dense-output stages. The built-in pairs are
/// constants borrowing static data; a tableau file's pair owns its coefficients
/// ([`super::tableau_file`]); the core reads both the same way.
#[derive(Debug, Clone)]
pub struct Tableau {
    /// Kind name (`methods/*.toml`), used in errors.
    pub name: Cow<'static, str>,
    /// Order of the propagated solution.
    pub order: u32,
    /// `q` of the step-size rule `‖e‖^(−1/q)` (local error estimate `O(h^q)`).
    pub error_order: u32,
    /// Stages per step; the last is `f(t + h, y₁)` (its row of `a` equals `b`).
    pub stages: usize,
    /// Nodes `c_i`.
    pub c: Cow<'static, [f64]>,
    /// Rows `a_i1 … a_i,i−1` (propagation and dense-output stages).
    pub a: Rows,
    /// Weights `b_i` of the propagated solution.
    pub b: Cow<'static, [f64]>,
    /// The local error estimate.
    pub error: ErrorEstimate,
    /// The continuous extension.
    pub dense: Dense,
}

/// The tableau of an explicit integrator kind (`"dop853"`, `"verner98"`).
pub fn tableau(kind: super::Kind) -> Option<&'static Tableau> {
    // Constants are inlined at each use: statics give the one shared copy.
    static DOP853: Tableau = dop853::DOP853;
    static VERNER98: Tableau = verner98::VERNER98;
    match kind {
        super::Kind::Dop853 => Some(&DOP853),
        super::Kind::Verner98 => Some(&VERNER98),
        _ => None,
    }
}

/// An explicit pair with its tolerances (a configured [`Integrator`]).
#[derive(Debug, Clone)]
pub struct ExplicitRk {
    /// The pair (shared: a built-in constant or a tableau file's coefficients).
    pub tableau: Arc<Tableau>,
    /// Relative tolerance (default 1e-10).
    pub rtol: f64,
    /// Absolute tolerance on every component of (q, p) (default 1e-12).
    pub atol: f64,
    /// A fixed step instead of error control (for convergence studies; method-file key `dt`).
    pub dt: Option<f64>,
}

struct Rk<'a> {
    m: &'a ExplicitRk,
    t_end: f64,
    t: f64,
    t_prev: f64,
    h: f64,
    y: Vec<f64>,
    y_prev: Vec<f64>,
    ytmp: Vec<f64>,
    /// `f(t, y)` at the current state (the first-same-as-last stage).
    f_now: Vec<f64>,
    /// Stage derivatives, stage `j` at `k[j n .. (j + 1) n]` (all stages, dense ones included).
    k: RefCell<Vec<f64>>,
    /// The last step's dense-output coefficients ([`Rk::dense_coefficients`]), computed once
    /// per interpolated step and shared by every sample inside it.
    cont: RefCell<Dense853>,
    /// The error estimate's difference vectors (two).
    err: Vec<f64>,
    /// The argument of the stage being evaluated.
    args: Vec<f64>,
    /// The weights of `y₁` and the error differences ([`end_rows`]).
    end_w: Vec<f64>,
    /// The stage sums for this state length and CPU.
    kern: Kernels,
    steps: usize,
    rejected: usize,
    /// `ln ‖e‖` of the last accepted step (`‖e‖ ≥ 1e-4`), for the step-size rule.
    ln_err_old: f64,
}

/// The weights on stages `0 … s−2` of a step's end as three rows for [`Kernels::step_end`]:
/// `b`, then the error weights (DOP853: `e5`, `e3`; embedded: `ẽ`, zeros).
fn end_rows(tab: &Tableau) -> Vec<f64> {
    let (wa, wb) = match &tab.error {
        ErrorEstimate::Embedded(w) => (&w[..], &[][..]),
        ErrorEstimate::Dop853 { e3, e5 } => (*e5, *e3),
    };
    let t = tab.stages - 1;
    let mut c = vec![0.0; 3 * t];
    for (m, row) in [tab.a.row(t), wa, wb].into_iter().enumerate() {
        for (j, w) in row.iter().take(t).enumerate() {
            c[m * t + j] = *w;
        }
    }
    c
}

impl<'a> Rk<'a> {
    fn new(m: &'a ExplicitRk, sys: &dyn VectorField, y0: &[f64], t_end: f64) -> Result<Rk<'a>> {
        let n = y0.len();
        let tab = &*m.tableau;
        let mut rk = Rk {
            m,
            t_end,
            t: 0.0,
            t_prev: 0.0,
            h: 0.0,
            y: y0.to_vec(),
            y_prev: y0.to_vec(),
            ytmp: vec![0.0; n],
            f_now: vec![0.0; n],
            k: RefCell::new(vec![0.0; n * tab.c.len()]),
            cont: RefCell::new(Dense853 {
                ready: false,
                r: vec![0.0; 7 * n],
                tmp: vec![0.0; n],
            }),
            err: vec![0.0; 2 * n],
            args: vec![0.0; n],
            end_w: end_rows(tab),
            kern: Kernels::new(n),
            steps: 0,
            rejected: 0,
            ln_err_old: LN_ERR_MIN,
        };
        sys.rhs(0.0, y0, &mut rk.f_now)?;
        rk.k.get_mut()[..n].copy_from_slice(&rk.f_now);
        rk.h = match m.dt {
            Some(dt) => dt,
            None => rk.initial_step(sys)?,
        };
        Ok(rk)
    }

    fn scale(&self, a: f64, b: f64) -> f64 {
        self.m.atol + self.m.rtol * a.abs().max(b.abs())
    }

    /// Hairer's starting step (HNW I, §II.4): from `‖y₀‖`, `‖f₀‖` and one Euler trial step.
    fn initial_step(&mut self, sys: &dyn VectorField) -> Result<f64> {
        let k = self.k.get_mut();
        let n = self.y.len();
        let rms =
            |v: &mut dyn Iterator<Item = f64>| (v.map(|x| x * x).sum::<f64>() / n as f64).sqrt();
        let sk: Vec<f64> = self
            .y
            .iter()
            .map(|&v| self.m.atol + self.m.rtol * v.abs())
            .collect();
        let (k0, rest) = k.split_at_mut(n);
        let d0 = rms(&mut self.y.iter().zip(&sk).map(|(v, s)| v / s));
        let d1 = rms(&mut k0.iter().zip(&sk).map(|(v, s)| v / s));
        let h0 = if d0 < 1e-5 || d1 < 1e-5 {
            1e-6
        } else {
            0.01 * d0 / d1
        };
        let h0 = h0.min(self.t_end);
        self.kern.combine(&mut self.ytmp, &self.y, h0, &[1.0], k0);
        let k1 = &mut rest[..n];
        sys.rhs(self.t + h0, &self.ytmp, k1)?;
        let d2 = rms(&mut k1
            .iter()
            .zip(k0.iter())
            .zip(&sk)
            .map(|((a, b), s)| (a - b) / s))
            / h0;
        let dm = d1.max(d2);
        let h1 = if dm <= 1e-15 {
            (h0 * 1e-3).max(1e-6)
        } else {
            (0.01 / dm).powf(1.0 / (self.m.tableau.order as f64 + 1.0))
        };
        Ok((100.0 * h0).min(h1).min(self.t_end))
    }

    /// The scaled error norm of a trial step from `y` to `y1`, from the difference vectors
    /// `e = (Σ w_a k, Σ w_b k)` accumulated stage by stage, scaled once per component.
    fn error_norm(&self, h: f64, y1: &[f64], e: &[f64]) -> f64 {
        let n = self.y.len();
        let (ea, eb) = e.split_at(n);
        // One division per component for both differences.
        let inv = self.y.iter().zip(y1).map(|(a, b)| 1.0 / self.scale(*a, *b));
        match self.m.tableau.error {
            ErrorEstimate::Embedded(_) => {
                let sa = inv.zip(ea).fold(0.0, |sa, (v, a)| sa + (h * a * v).powi(2));
                (sa / n as f64).sqrt()
            }
            ErrorEstimate::Dop853 { .. } => {
                let (sa, sb) = inv
                    .zip(ea.iter().zip(eb))
                    .fold((0.0, 0.0), |(sa, sb), (v, (a, b))| {
                        (sa + (a * v).powi(2), sb + (b * v).powi(2))
                    });
                let den = sa + 0.01 * sb;
                let den = if den > 0.0 { den } else { 1.0 };
                h.abs() * sa / (den * n as f64).sqrt()
            }
        }
    }

    /// Stages `range` of a step of size `h` from `(t, y)` into `k` (`tmp`: scratch).
    fn stages(
        &self,
        sys: &dyn VectorField,
        k: &mut [f64],
        (t, y, h): (f64, &[f64], f64),
        range: std::ops::Range<usize>,
        tmp: &mut [f64],
    ) -> Result<()> {
        let tab = &*self.m.tableau;
        let n = y.len();
        for i in range {
            let (done, rest) = k.split_at_mut(i * n);
            self.kern.combine(tmp, y, h, tab.a.row(i), done);
            sys.rhs(t + tab.c[i] * h, tmp, &mut rest[..n])?;
        }
        Ok(())
    }

    /// The dense-output stages of the last step and what every sample inside it shares:
    /// DOP853's `r₀ … r₆` (7 vectors, into `c.r`); for a polynomial interpolant only the stages.
    fn dense_coefficients(&self, sys: &dyn VectorField, c: &mut Dense853) -> Result<()> {
        let tab = &*self.m.tableau;
        let n = self.y.len();
        let h = self.t - self.t_prev;
        let mut k = self.k.borrow_mut();
        let range = tab.stages..tab.c.len();
        self.stages(
            sys,
            &mut k,
            (self.t_prev, &self.y_prev, h),
            range,
            &mut c.tmp,
        )?;
        let Dense::Dop853 { d } = tab.dense else {
            return Ok(());
        };
        let r = &mut c.r;
        let (y0, y1) = (&self.y_prev, &self.y);
        let (f0, f1) = (&k[..n], &k[(tab.stages - 1) * n..tab.stages * n]);
        for i in 0..n {
            let dy = y1[i] - y0[i];
            r[i] = dy;
            r[n + i] = h * f0[i] - dy;
            r[2 * n + i] = 2.0 * dy - h * (f0[i] + f1[i]);
        }
        let rd = &mut r[3 * n..];
        self.kern.dense(rd, d.as_flattened(), &k);
        rd.iter_mut().for_each(|v| *v *= h);
        Ok(())
    }
}

/// Dense-output buffers of the last step: DOP853's `r₀ … r₆` and a stage scratch vector.
struct Dense853 {
    /// Whether `r` belongs to the last step.
    ready: bool,
    r: Vec<f64>,
    tmp: Vec<f64>,
}

impl Rk<'_> {
    /// The stages `1 … s−2` of a trial step of size `h` into `k` (stage 0 given), `y₁` into
    /// `y1`, the error differences into `e`. Each argument is formed at once from `y` and the
    /// earlier stages ([`Kernels::combine`]: the sum in registers, one call per stage), adding
    /// the same products in the same order as summing stage by stage would.
    fn trial(
        &mut self,
        sys: &dyn VectorField,
        k: &mut [f64],
        (h, y1): (f64, &mut [f64]),
        e: &mut [f64],
    ) -> Result<()> {
        let tab = &*self.m.tableau;
        let (s, n) = (tab.stages, self.y.len());
        for i in 1..s - 1 {
            let (done, rest) = k.split_at_mut(i * n);
            self.kern
                .combine(&mut self.args, &self.y, h, tab.a.row(i), done);
            sys.rhs(self.t + tab.c[i] * h, &self.args, &mut rest[..n])?;
        }
        self.kern
            .step_end(y1, e, &self.y, h, &self.end_w, &k[..(s - 1) * n]);
        Ok(())
    }

    /// Trial steps from `(t, y)` until one is accepted; then `y`, `t`, `f_now` hold the new state.
    fn attempt_until_accepted(
        &mut self,
        sys: &dyn VectorField,
        k: &mut [f64],
        tmp: &mut Vec<f64>,
    ) -> Result<()> {
        let m = self.m;
        let tab = &*m.tableau;
        let mut e = std::mem::take(&mut self.err);
        let mut no_growth = false;
        let r = loop {
            let remaining = self.t_end - self.t;
            // Within round-off of the end: finish there instead of leaving a sliver.
            let last = self.h >= remaining - 1e-12 * self.t_end.abs().max(1.0);
            let h = if last { remaining } else { self.h };
            let fixed = self.m.dt.is_some();
            if h.is_nan() || h <= 1e-14 * self.t.abs().max(1.0) {
                break Err(Error::Integrator {
                    t: self.t,
                    method: tab.name.to_string(),
                    reason: format!("step size underflow (h = {h:e})"),
                });
            }
            if let Err(err) = self.trial(sys, k, (h, tmp), &mut e) {
                break Err(err);
            }
            let err = if fixed {
                0.0
            } else {
                self.error_norm(h, tmp, &e)
            };
            // ‖e‖^(−1/q + 0.2β) ‖e_prev‖^β as one exponential of logarithms.
            let (expo, ln_err) = (-(1.0 / tab.error_order as f64 - 0.2 * BETA), err.ln());
            if err <= 1.0 {
                let fac = 0.9 * (expo * ln_err + BETA * self.ln_err_old).exp();
                self.ln_err_old = ln_err.max(LN_ERR_MIN);
                let fac = if no_growth { fac.min(1.0) } else { fac };
                self.h = self.m.dt.unwrap_or(h * fac.clamp(0.333, 6.0));
                std::mem::swap(&mut self.y_prev, &mut self.y);
                std::mem::swap(&mut self.y, tmp);
                let t_new = if last { self.t_end } else { self.t + h };
                if let Err(err) = sys.rhs(t_new, &self.y, &mut self.f_now) {
                    break Err(err);
                }
                self.t_prev = self.t;
                self.t = t_new;
                self.steps += 1;
                break Ok(());
            }
            // NaN errors (a stage left the physical region) shrink the step the most.
            self.h = h * if err.is_finite() {
                (0.9 * (expo * ln_err).exp()).clamp(0.333, 1.0)
            } else {
                0.333
            };
            no_growth = true;
            self.rejected += 1;
        };
        self.err = e;
        r
    }
}

impl Rk<'_> {
    /// One accepted step of `sys` ([`Stepper::step`] for any vector field).
    fn advance(&mut self, sys: &dyn VectorField) -> Result<()> {
        let (s, n) = (self.m.tableau.stages, self.y.len());
        let mut k = std::mem::take(self.k.get_mut());
        let mut tmp = std::mem::take(&mut self.ytmp);
        k[..n].copy_from_slice(&self.f_now);
        let r = self.attempt_until_accepted(sys, &mut k, &mut tmp);
        if r.is_ok() {
            k[(s - 1) * n..s * n].copy_from_slice(&self.f_now);
        }
        self.ytmp = tmp;
        self.k.replace(k);
        self.cont.get_mut().ready = false;
        r
    }

    /// The state at `t` inside the last step ([`Stepper::interpolate`] for any vector field).
    fn dense_at(&self, sys: &dyn VectorField, t: f64, out: &mut [f64]) -> Result<()> {
        let tab = &*self.m.tableau;
        let h = self.t - self.t_prev;
        let mut cont = self.cont.borrow_mut();
        if !cont.ready {
            self.dense_coefficients(sys, &mut cont)?;
            cont.ready = true;
        }
        let th = if h > 0.0 { (t - self.t_prev) / h } else { 1.0 };
        match tab.dense {
            Dense::Polynomial(r) => {
                let mut w = [0.0; 32];
                for (wi, ri) in w.iter_mut().zip(r) {
                    *wi = ri.iter().rev().fold(0.0, |acc, c| (acc + c) * th);
                }
                self.kern
                    .combine(out, &self.y_prev, h, &w[..r.len()], &self.k.borrow());
            }
            Dense::Hermite => {
                let n = out.len();
                let k = self.k.borrow();
                let (f0, f1) = (&k[..n], &k[(tab.stages - 1) * n..tab.stages * n]);
                hermite::interpolate(out, (&self.y_prev, f0), (&self.y, f1), h, th);
            }
            Dense::Dop853 { .. } => {
                let n = out.len();
                let r = &cont.r;
                let (u, y0) = (1.0 - th, &self.y_prev);
                for (i, o) in out.iter_mut().enumerate() {
                    let c = |m: usize| r[m * n + i];
                    let p = c(3) + th * (c(4) + u * (c(5) + th * c(6)));
                    *o = y0[i] + th * (c(0) + u * (c(1) + th * (c(2) + u * p)));
                }
            }
        }
        Ok(())
    }
}

impl Stepper for Rk<'_> {
    fn step(&mut self, sys: &dyn Mechanical) -> Result<()> {
        self.advance(sys)
    }

    fn time(&self) -> f64 {
        self.t
    }

    fn state(&self) -> &[f64] {
        &self.y
    }

    fn derivative(&self) -> Option<&[f64]> {
        Some(&self.f_now)
    }

    fn interpolate(&self, sys: &dyn Mechanical, t: f64, out: &mut [f64]) -> Result<()> {
        self.dense_at(sys, t, out)
    }

    fn rejected(&self) -> usize {
        self.rejected
    }

    fn variable_steps(&self) -> bool {
        self.m.dt.is_none()
    }
}

impl Integrator for ExplicitRk {
    fn integrate(&self, sys: &dyn Mechanical, y0: &[f64], cfg: &RunConfig) -> Result<RunOutput> {
        let mut rk = Rk::new(self, sys, y0, cfg.t_end).map_err(|e| e.at_time(0.0))?;
        drive(sys, &mut rk, cfg)
    }
}
