//! The fixed-step clock shared by every fixed-step scheme through [`OneStep`]: steps of `dt`
//! from `t = 0`, the last one shortened to land exactly on `t_end`, and the dense output.
//!
//! ## Dense output
//!
//! Cubic Hermite interpolation between the two endpoints of the last step, using the states
//! `y0, y1` and the vector field `f(t0, y0), f(t1, y1)` (two evaluations of `VectorField::rhs`, made only for
//! steps that contain an output time, and cached):
//!
//! ```text
//! y(t0 + s h) = (2s³ − 3s² + 1) y0 + (s³ − 2s² + s) h f(y0) + (−2s³ + 3s²) y1 + (s³ − s²) h f(y1)
//! ```
//!
//! Its own error is `O(h⁴)`, below the `O(h²)` (or `O(h⁴)`) error of the schemes at the nodes.
//! A scheme with more accurate step data overrides it through [`OneStep::dense_output`]: the
//! implicit Runge–Kutta methods of stage order `q ≥ 3` (Gauss6, Gauss8, Radau5) interpolate
//! their stage slopes, `O(h^{q+2})` between the steps ([`super::implicit_rk::dense`]). On the
//! harness's output grids
//! the sample spacing is a multiple of the step, so samples fall on step ends and every method
//! keeps its nodal order there.

use super::{drive, Integrator, RunConfig, RunOutput, Stepper};
use crate::dynamics::Mechanical;
use crate::error::{Error, Result};
use std::cell::RefCell;

/// A configured fixed-step method: its step and how it builds its one-step map. Every such
/// method is an [`Integrator`] through the shared [`FixedStepper`] and driver loop.
pub trait FixedStepMethod: Send + Sync {
    /// The one-step map.
    type Scheme: OneStep;
    /// Step size (scaled time, units 1/ω_n).
    fn dt(&self) -> f64;
    /// A fresh one-step map for `sys`.
    fn scheme(&self, sys: &dyn Mechanical) -> Self::Scheme;
    /// A stepper at `y0`, `t = 0`, that ends exactly at `t_end`.
    fn stepper(
        &self,
        sys: &dyn Mechanical,
        y0: &[f64],
        t_end: f64,
    ) -> Result<FixedStepper<Self::Scheme>> {
        Ok(FixedStepper::new(self.scheme(sys), y0, self.dt(), t_end))
    }
}

impl<M: FixedStepMethod> Integrator for M {
    fn integrate(&self, sys: &dyn Mechanical, y0: &[f64], cfg: &RunConfig) -> Result<RunOutput> {
        let mut s = self.stepper(sys, y0, cfg.t_end)?;
        drive(sys, &mut s, cfg)
    }
}

/// The object-safe face of a [`FixedStepMethod`], so that methods can be held without knowing
/// their scheme type (the registry, and compositions of any base method).
pub trait DynFixedStep: Send + Sync {
    /// Step size.
    fn step_size(&self) -> f64;
    /// A fresh one-step map for `sys`, boxed.
    fn boxed_scheme(&self, sys: &dyn Mechanical) -> Box<dyn OneStep>;
}

impl<M: FixedStepMethod> DynFixedStep for M
where
    M::Scheme: 'static,
{
    fn step_size(&self) -> f64 {
        self.dt()
    }
    fn boxed_scheme(&self, sys: &dyn Mechanical) -> Box<dyn OneStep> {
        Box::new(self.scheme(sys))
    }
}

impl FixedStepMethod for std::sync::Arc<dyn DynFixedStep> {
    type Scheme = Box<dyn OneStep>;
    fn dt(&self) -> f64 {
        (**self).step_size()
    }
    fn scheme(&self, sys: &dyn Mechanical) -> Box<dyn OneStep> {
        (**self).boxed_scheme(sys)
    }
}

impl OneStep for Box<dyn OneStep> {
    fn name(&self) -> &str {
        (**self).name()
    }
    fn advance(
        &mut self,
        sys: &dyn Mechanical,
        t: f64,
        h: f64,
        nominal: bool,
        y0: &[f64],
        y1: &mut [f64],
    ) -> Result<()> {
        (**self).advance(sys, t, h, nominal, y0, y1)
    }
    fn newton_iterations(&self) -> usize {
        (**self).newton_iterations()
    }
    fn dense_output(&self, ends: &StepEnds<'_>, theta: f64, out: &mut [f64]) -> bool {
        (**self).dense_output(ends, theta, out)
    }
}

/// The method-specific part of a fixed-step scheme: one step `y0 ↦ y1` of size `h`.
pub trait OneStep {
    /// Kind name (as in `methods/*.toml`), used in errors.
    fn name(&self) -> &str;
    /// Advance `y0` at time `t` by `h` into `y1`. `nominal` is `false` for the shortened last
    /// step (its unknowns should not enter the extrapolation history).
    fn advance(
        &mut self,
        sys: &dyn Mechanical,
        t: f64,
        h: f64,
        nominal: bool,
        y0: &[f64],
        y1: &mut [f64],
    ) -> Result<()>;
    /// Newton iterations so far.
    fn newton_iterations(&self) -> usize;
    /// `y(t0 + θh)` of the last step from the scheme's own data into `out`, where the scheme
    /// has a dense output more accurate than the cubic Hermite; `false` (the default) selects
    /// the cubic Hermite.
    fn dense_output(&self, _ends: &StepEnds<'_>, _theta: f64, _out: &mut [f64]) -> bool {
        false
    }
}

/// The endpoint data of the last step, shared by every dense output: step `h`, `y0` and the
/// slopes `f(y0)`, `f(y1)`.
#[derive(Debug, Clone, Copy)]
pub struct StepEnds<'a> {
    /// Step size (scaled time).
    pub h: f64,
    /// State at the step's start.
    pub y0: &'a [f64],
    /// `f(y0)`.
    pub f0: &'a [f64],
    /// `f(y1)`.
    pub f1: &'a [f64],
}

/// Cached `f(y0), f(y1)` of one step for the dense output.
#[derive(Debug, Clone)]
struct Slopes {
    step: usize,
    f0: Vec<f64>,
    f1: Vec<f64>,
}

/// A fixed-step scheme driven by the shared loop: steps of `dt` from `t = 0`, the last one
/// shortened so that the run ends exactly at `t_end`; cubic Hermite dense output (module doc).
#[derive(Debug, Clone)]
pub struct FixedStepper<S> {
    scheme: S,
    dt: f64,
    t_end: f64,
    /// Number of steps to `t_end`.
    n_steps: usize,
    /// Steps taken.
    k: usize,
    t: f64,
    t_prev: f64,
    y: Vec<f64>,
    y_prev: Vec<f64>,
    y_next: Vec<f64>,
    slopes: RefCell<Option<Slopes>>,
}

impl<S: OneStep> FixedStepper<S> {
    /// Start `scheme` at `y0`, `t = 0`, with step `dt` to `t_end`.
    pub fn new(scheme: S, y0: &[f64], dt: f64, t_end: f64) -> FixedStepper<S> {
        // A relative slack of 1e-9 keeps t_end/dt = 10000.000000000002 from adding a step of
        // 1e-14: steps shorter than that are absorbed into the previous one's rounding.
        let r = t_end / dt;
        let n_steps = ((r - 1e-9 * r.max(1.0)).ceil() as usize).max(1);
        FixedStepper {
            scheme,
            dt,
            t_end,
            n_steps,
            k: 0,
            t: 0.0,
            t_prev: 0.0,
            y: y0.to_vec(),
            y_prev: y0.to_vec(),
            y_next: vec![0.0; y0.len()],
            slopes: RefCell::new(None),
        }
    }

    /// The scheme (for its counters).
    pub fn scheme(&self) -> &S {
        &self.scheme
    }

    /// Number of steps this stepper takes to reach `t_end`.
    pub fn total_steps(&self) -> usize {
        self.n_steps
    }

    /// Start time of step `k`.
    fn start(&self, k: usize) -> f64 {
        k as f64 * self.dt
    }
}

impl<S: OneStep> Stepper for FixedStepper<S> {
    fn step(&mut self, sys: &dyn Mechanical) -> Result<()> {
        if self.k >= self.n_steps {
            return Err(Error::Integrator {
                t: self.t,
                method: self.scheme.name().into(),
                reason: format!("asked to step past t_end = {}", self.t_end),
            });
        }
        let last = self.k + 1 == self.n_steps;
        let (t1, h) = if last {
            (self.t_end, self.t_end - self.start(self.k))
        } else {
            (self.start(self.k + 1), self.dt)
        };
        self.scheme
            .advance(sys, self.t, h, !last, &self.y, &mut self.y_next)?;
        std::mem::swap(&mut self.y_prev, &mut self.y);
        std::mem::swap(&mut self.y, &mut self.y_next);
        self.t_prev = self.t;
        self.t = t1;
        self.k += 1;
        Ok(())
    }

    fn time(&self) -> f64 {
        self.t
    }

    fn state(&self) -> &[f64] {
        &self.y
    }

    fn interpolate(&self, sys: &dyn Mechanical, t: f64, out: &mut [f64]) -> Result<()> {
        let h = self.t - self.t_prev;
        if h <= 0.0 {
            out.copy_from_slice(&self.y);
            return Ok(());
        }
        let mut cache = self.slopes.borrow_mut();
        if cache.as_ref().is_none_or(|c| c.step != self.k) {
            let mut f0 = vec![0.0; self.y.len()];
            let mut f1 = vec![0.0; self.y.len()];
            sys.rhs(self.t_prev, &self.y_prev, &mut f0)?;
            sys.rhs(self.t, &self.y, &mut f1)?;
            *cache = Some(Slopes {
                step: self.k,
                f0,
                f1,
            });
        }
        let c = cache.as_ref().expect("filled above");
        let s = ((t - self.t_prev) / h).clamp(0.0, 1.0);
        let ends = StepEnds {
            h,
            y0: &self.y_prev,
            f0: &c.f0,
            f1: &c.f1,
        };
        if self.scheme.dense_output(&ends, s, out) {
            return Ok(());
        }
        let (s2, s3) = (s * s, s * s * s);
        let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
        let h10 = (s3 - 2.0 * s2 + s) * h;
        let h01 = -2.0 * s3 + 3.0 * s2;
        let h11 = (s3 - s2) * h;
        for (i, o) in out.iter_mut().enumerate() {
            *o = h00 * self.y_prev[i] + h10 * c.f0[i] + h01 * self.y[i] + h11 * c.f1[i];
        }
        Ok(())
    }

    fn newton_iterations(&self) -> usize {
        self.scheme.newton_iterations()
    }
}

/// `‖y‖∞`, the scale of the Newton tolerance (the default of
/// [`Mechanical::tolerance_scale`]).
pub fn state_scale(y: &[f64]) -> f64 {
    crate::dynamics::sup_norm(y)
}

/// The step `dt` of a fixed-step kind: required, finite and > 0 (an input error naming `dt`).
pub fn require_dt(method: &str, dt: Option<f64>) -> Result<f64> {
    match dt {
        Some(h) if h.is_finite() && h > 0.0 => Ok(h),
        Some(h) => Err(Error::input(
            method,
            "dt",
            format!("must be finite and > 0, got {h}"),
        )),
        None => Err(Error::input(
            method,
            "dt",
            "required for fixed-step integrators (e.g. dt = 0.01)".to_string(),
        )),
    }
}
