//! The one time loop every integrator runs through (an executor with observers). It takes steps,
//! checks each accepted state (finite, no overlap, positive-definite added mass), counts the
//! statistics, and hands every accepted step to its observers: the [`Sampler`] of the uniform
//! output grid (dense output), the [`DriftMonitor`] of the invariants, and any observer of the
//! caller ([`RunConfig::observe`]: progress display, Poincaré sections, …). What is checked
//! when, and what it costs: docs/monitoring.md.

use super::Stepper;
use crate::dynamics::{Invariants, Mechanical, Observation};
use crate::error::{Error, Result};
use serde::Serialize;
use std::cell::RefCell;
use std::time::Instant;

/// Default work budget of a run ([`RunConfig::max_steps`]): a fixed-step run above it is refused
/// before it starts, an adaptive run stops with [`Error::Budget`].
pub use crate::dynamics::DEFAULT_MAX_STEPS;

/// What to integrate to, what to record, and who watches.
pub struct RunConfig<'a> {
    /// Final time (scaled, units 1/ω_n); the run starts at t = 0.
    pub t_end: f64,
    /// Number of uniformly spaced output times, 0 and `t_end` included (≥ 2).
    pub samples: usize,
    /// Work budget: the run fails with [`Error::Budget`] when it has taken this many accepted
    /// steps before `t_end` (default [`DEFAULT_MAX_STEPS`]).
    pub max_steps: usize,
    /// Observers called after every accepted step besides the driver's own sampler and drift
    /// monitor (progress display, Poincaré sections, …); the caller keeps ownership.
    pub observers: RefCell<Vec<&'a mut dyn Observer>>,
}

impl<'a> RunConfig<'a> {
    /// Integrate to `t_end` with `samples` output times and no extra observer.
    pub fn new(t_end: f64, samples: usize) -> RunConfig<'a> {
        RunConfig {
            t_end,
            samples,
            max_steps: DEFAULT_MAX_STEPS,
            observers: RefCell::new(Vec::new()),
        }
    }

    /// Add an observer.
    pub fn observe(self, o: &'a mut dyn Observer) -> RunConfig<'a> {
        self.observers.borrow_mut().push(o);
        self
    }
}

/// One accepted step as the observers see it.
pub struct StepView<'a> {
    /// The system being integrated.
    pub sys: &'a dyn Mechanical,
    /// The stepper, for dense output inside the step ([`Stepper::interpolate`]).
    pub stepper: &'a dyn Stepper,
    /// Time before the step.
    pub t_prev: f64,
    /// Time after the step.
    pub t: f64,
    /// Final time of the run.
    pub t_end: f64,
    /// The state `y = (q, p)` after the step (system coordinates).
    pub state: &'a [f64],
    /// The total invariants of that state (E, h, p_x, p_y), computed once per step from the
    /// rates the step already has where it has them ([`Mechanical::invariants`]).
    pub invariants: &'a Invariants,
}

/// Watches a run (the executor/observer pattern): called once per accepted step, in order.
/// An error stops the run with that error.
pub trait Observer {
    /// The step just taken.
    fn observe(&mut self, step: &StepView) -> Result<()>;
}

/// Samples the uniform output grid by dense output.
pub struct Sampler {
    grid: Vec<f64>,
    next: usize,
    buf: Vec<f64>,
    /// The observations taken so far.
    pub samples: Vec<Sample>,
}

impl Sampler {
    /// `n ≥ 2` times from 0 to `t_end`, the first taken from `initial`.
    pub fn new(t_end: f64, n: usize, initial: &Observation, len: usize) -> Sampler {
        let n = n.max(2);
        let mut samples = Vec::with_capacity(n);
        samples.push(Sample {
            t: 0.0,
            obs: initial.clone(),
        });
        Sampler {
            grid: (0..n).map(|k| t_end * k as f64 / (n - 1) as f64).collect(),
            next: 1,
            buf: vec![0.0; len],
            samples,
        }
    }
}

impl Observer for Sampler {
    fn observe(&mut self, s: &StepView) -> Result<()> {
        while self.next < self.grid.len() && self.grid[self.next] <= s.t * (1.0 + 1e-14) {
            let ts = self.grid[self.next];
            if (ts - s.t).abs() <= 1e-12 * s.t.abs().max(1.0) {
                self.buf.copy_from_slice(s.state);
            } else {
                s.stepper.interpolate(s.sys, ts, &mut self.buf)?;
            }
            let o = s.sys.observe(ts, &self.buf).map_err(|e| e.at_time(ts))?;
            self.samples.push(Sample { t: ts, obs: o });
            self.next += 1;
        }
        Ok(())
    }
}

/// Largest deviation of the total invariants from their initial values over every step.
pub struct DriftMonitor {
    initial: Invariants,
    /// The deviations so far (`energy_rel` is set by [`DriftMonitor::finish`]).
    pub drift: Drift,
}

impl DriftMonitor {
    /// Deviations from `initial`.
    pub fn new(initial: Invariants) -> DriftMonitor {
        DriftMonitor {
            initial,
            drift: Drift {
                px: initial.px.map(|_| 0.0),
                py: initial.py.map(|_| 0.0),
                ..Drift::default()
            },
        }
    }

    /// The drift with `energy_rel = max |E − E0| / |E0|` (absolute when `E0 = 0`).
    pub fn finish(mut self) -> Drift {
        let e0 = self.initial.energy;
        self.drift.energy_rel = if e0 != 0.0 {
            self.drift.energy / e0.abs()
        } else {
            self.drift.energy
        };
        self.drift
    }
}

impl Observer for DriftMonitor {
    fn observe(&mut self, s: &StepView) -> Result<()> {
        let (tot, i0, d) = (s.invariants, &self.initial, &mut self.drift);
        d.energy = d.energy.max((tot.energy - i0.energy).abs());
        d.h = d.h.max((tot.h - i0.h).abs());
        d.px = max_opt(d.px, deviation(tot.px, i0.px));
        d.py = max_opt(d.py, deviation(tot.py, i0.py));
        Ok(())
    }
}

/// Counters of one run (docs/interface.md `stats`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Stats {
    /// Accepted steps.
    pub steps: usize,
    /// Rejected steps (adaptive methods).
    pub rejected: usize,
    /// Vector-field evaluations: right-hand sides `(q, p) ↦ (q̇, ṗ)` and generalised forces
    /// `∂L/∂q` (variational methods), each about one right-hand side of work.
    pub rhs_evals: usize,
    /// Newton / fixed-point iterations (implicit methods).
    pub newton_iterations: usize,
    /// Wall-clock time of the loop, seconds.
    pub wall_seconds: f64,
    /// Smallest accepted step (methods that choose their steps; the last, landing step
    /// excluded unless it is the only one).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dt_min: Option<f64>,
    /// Largest accepted step (as `dt_min`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dt_max: Option<f64>,
}

/// The range of the accepted steps, the last one held back (it may be shortened to land on
/// `t_end`).
#[derive(Debug, Clone, Copy, Default)]
struct StepRange {
    min: f64,
    max: f64,
    pending: Option<f64>,
}

impl StepRange {
    fn push(&mut self, dt: f64) {
        if let Some(p) = self.pending.replace(dt) {
            self.fold(p);
        }
    }

    fn fold(&mut self, dt: f64) {
        if self.min == 0.0 || dt < self.min {
            self.min = dt;
        }
        self.max = self.max.max(dt);
    }

    /// `(dt_min, dt_max)`; the held-back step counts only when it is the only one.
    fn finish(mut self) -> (Option<f64>, Option<f64>) {
        if self.max == 0.0 {
            if let Some(p) = self.pending {
                self.fold(p);
            }
        }
        if self.max == 0.0 {
            return (None, None);
        }
        (Some(self.min), Some(self.max))
    }
}

/// Largest deviation from the initial value over every accepted step.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Drift {
    #[serde(rename = "E")]
    /// Energy `E`.
    pub energy: f64,
    /// Angular momentum `h`.
    pub h: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    /// Linear momentum `p_x` (free ring).
    pub px: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    /// Linear momentum `p_y` (free ring).
    pub py: Option<f64>,
    /// `max |E − E0| / |E0|`.
    #[serde(skip)]
    pub energy_rel: f64,
}

/// One output time.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Time (scaled).
    pub t: f64,
    /// The observation.
    pub obs: Observation,
}

/// Result of [`drive`].
#[derive(Debug, Clone)]
pub struct RunOutput {
    /// Observations on the uniform grid.
    pub samples: Vec<Sample>,
    /// State at t = 0 and at the end (`t_end`).
    pub initial: Observation,
    /// State at the end (`t_end`).
    pub last: Observation,
    /// Final state `y = (q, p)` in the system's coordinates.
    pub final_state: Vec<f64>,
    /// Largest deviations of the invariants.
    pub drift: Drift,
    /// Work done.
    pub stats: Stats,
}

fn deviation(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    Some((a? - b?).abs())
}

fn max_opt(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(x), Some(y)) => Some(x.max(y)),
        (x, None) => x,
        (None, y) => y,
    }
}

/// Take one step and check the new state: finite, time advanced, admissible configuration;
/// return the new time and the state's total invariants.
fn advance(sys: &dyn Mechanical, stepper: &mut dyn Stepper) -> Result<(f64, Invariants)> {
    let d = sys.dof();
    let t_prev = stepper.time();
    stepper.step(sys).map_err(|e| e.at_time(t_prev))?;
    let t = stepper.time();
    let y = stepper.state();
    if y.iter().any(|v| !v.is_finite()) {
        return Err(Error::NonFinite {
            t,
            what: "the state (q, p)".into(),
        });
    }
    if t <= t_prev {
        return Err(Error::Integrator {
            t,
            method: "driver".into(),
            reason: format!("step did not advance time (t = {t_prev})"),
        });
    }
    sys.check_configuration(t, &y[..d])
        .map_err(|e| e.at_time(t))?;
    let qdot = stepper.derivative().map(|f| &f[..d]);
    let inv = sys.invariants(t, y, qdot).map_err(|e| e.at_time(t))?;
    Ok((t, inv))
}

/// Run `stepper` from its current state to `cfg.t_end`, calling the sampler, the drift monitor
/// and `cfg.observers` after every accepted step. The stepper must start at t = 0.
pub fn drive(
    sys: &dyn Mechanical,
    stepper: &mut dyn Stepper,
    cfg: &RunConfig,
) -> Result<RunOutput> {
    let wall = Instant::now();
    let evals0 = sys.evaluations();
    let d = sys.dof();
    let y0 = stepper.state().to_vec();
    let t0 = stepper.time();
    sys.check_configuration(t0, &y0[..d])
        .map_err(|e| e.at_time(t0))?;
    let initial = sys.observe(t0, &y0).map_err(|e| e.at_time(t0))?;
    let mut sampler = Sampler::new(cfg.t_end, cfg.samples, &initial, y0.len());
    let mut monitor = DriftMonitor::new(initial.total);
    let mut extra = cfg.observers.borrow_mut();
    let mut steps = 0;
    let mut range = StepRange::default();
    while stepper.time() < cfg.t_end {
        let t_prev = stepper.time();
        if steps >= cfg.max_steps {
            return Err(Error::Budget {
                t: t_prev,
                max_steps: cfg.max_steps,
                t_end: cfg.t_end,
            });
        }
        let (t, inv) = advance(sys, stepper)?;
        steps += 1;
        range.push(t - t_prev);
        let view = StepView {
            sys,
            stepper: &*stepper,
            t_prev,
            t,
            t_end: cfg.t_end,
            state: stepper.state(),
            invariants: &inv,
        };
        sampler.observe(&view)?;
        monitor.observe(&view)?;
        for o in extra.iter_mut() {
            o.observe(&view)?;
        }
    }
    let y = stepper.state();
    let t = stepper.time();
    let last = sys.observe(t, y).map_err(|e| e.at_time(t))?;
    let (dt_min, dt_max) = match stepper.variable_steps() {
        true => range.finish(),
        false => (None, None),
    };
    let stats = Stats {
        dt_min,
        dt_max,
        steps,
        rejected: stepper.rejected(),
        rhs_evals: sys.evaluations() - evals0,
        newton_iterations: stepper.newton_iterations(),
        wall_seconds: wall.elapsed().as_secs_f64(),
    };
    Ok(RunOutput {
        samples: sampler.samples,
        initial,
        last,
        final_state: stepper.state().to_vec(),
        drift: monitor.finish(),
        stats,
    })
}
