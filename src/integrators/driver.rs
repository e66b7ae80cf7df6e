//! The one time loop every integrator runs through. It takes steps, checks each accepted state
//! (finite, no overlap, positive-definite added mass), monitors the invariants at every step,
//! samples the uniform output grid by dense output, and counts the statistics. What is checked
//! when, and what it costs: docs/monitoring.md.

use super::Stepper;
use crate::error::{Error, Result};
use crate::model::{Observation, System};
use serde::Serialize;
use std::time::Instant;

/// What to integrate to and what to record.
#[derive(Debug, Clone)]
pub struct RunConfig {
    /// Final time (scaled, units 1/ω_n); the run starts at t = 0.
    pub t_end: f64,
    /// Number of uniformly spaced output times, 0 and `t_end` included (≥ 2).
    pub samples: usize,
    /// Progress bar advanced in time units (position = ⌊1000 t / t_end⌋ of 1000).
    pub progress: Option<indicatif::ProgressBar>,
}

/// Counters of one run (INTERFACE.md `stats`).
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
}

/// Largest deviation from the initial value over every accepted step.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Drift {
    #[serde(rename = "E")]
    pub energy: f64,
    pub h: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub px: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub py: Option<f64>,
    /// `max |E − E0| / |E0|`.
    #[serde(skip)]
    pub energy_rel: f64,
}

/// One output time.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub t: f64,
    pub obs: Observation,
}

/// Result of [`drive`].
#[derive(Debug, Clone)]
pub struct RunOutput {
    /// Observations on the uniform grid.
    pub samples: Vec<Sample>,
    /// State at t = 0 and at the end (`t_end`).
    pub initial: Observation,
    pub last: Observation,
    /// Final state `y = (q, p)` in the system's coordinates.
    pub final_state: Vec<f64>,
    pub drift: Drift,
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

/// Run `stepper` from its current state to `cfg.t_end`. The stepper must start at t = 0.
pub fn drive(sys: &System, stepper: &mut dyn Stepper, cfg: &RunConfig) -> Result<RunOutput> {
    let wall = Instant::now();
    let evals0 = sys.rhs_evals();
    let d = sys.dof();
    let t_end = cfg.t_end;
    let y0 = stepper.state().to_vec();
    sys.check_configuration(&y0[..d])
        .map_err(|e| e.at_time(0.0))?;
    let initial = sys
        .observe(&y0[..d], &y0[d..])
        .map_err(|e| e.at_time(0.0))?;
    let n_samples = cfg.samples.max(2);
    let grid = |k: usize| t_end * k as f64 / (n_samples - 1) as f64;
    let mut samples = Vec::with_capacity(n_samples);
    samples.push(Sample {
        t: 0.0,
        obs: initial.clone(),
    });
    let mut next = 1;
    let mut drift = Drift {
        px: initial.total.px.map(|_| 0.0),
        py: initial.total.py.map(|_| 0.0),
        ..Drift::default()
    };
    let e0 = initial.total.energy;
    let mut steps = 0;
    let mut buf = vec![0.0; y0.len()];
    while stepper.time() < t_end {
        let t_prev = stepper.time();
        stepper.step(sys).map_err(|e| e.at_time(t_prev))?;
        steps += 1;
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
        sys.check_configuration(&y[..d]).map_err(|e| e.at_time(t))?;
        let qdot = stepper.derivative().map(|f| &f[..d]);
        let tot = sys.invariants(y, qdot).map_err(|e| e.at_time(t))?;
        drift.energy = drift.energy.max((tot.energy - e0).abs());
        drift.h = drift.h.max((tot.h - initial.total.h).abs());
        drift.px = max_opt(drift.px, deviation(tot.px, initial.total.px));
        drift.py = max_opt(drift.py, deviation(tot.py, initial.total.py));
        while next < n_samples && grid(next) <= t * (1.0 + 1e-14) {
            let ts = grid(next);
            if (ts - t).abs() <= 1e-12 * t.abs().max(1.0) {
                buf.copy_from_slice(y);
            } else {
                stepper.interpolate(sys, ts, &mut buf)?;
            }
            let o = sys
                .observe(&buf[..d], &buf[d..])
                .map_err(|e| e.at_time(ts))?;
            samples.push(Sample { t: ts, obs: o });
            next += 1;
        }
        if let Some(pb) = &cfg.progress {
            pb.set_position((1000.0 * stepper.time() / t_end) as u64);
        }
    }
    let y = stepper.state();
    let last = sys
        .observe(&y[..d], &y[d..])
        .map_err(|e| e.at_time(stepper.time()))?;
    drift.energy_rel = if e0 != 0.0 {
        drift.energy / e0.abs()
    } else {
        drift.energy
    };
    let stats = Stats {
        steps,
        rejected: stepper.rejected(),
        rhs_evals: sys.rhs_evals() - evals0,
        newton_iterations: stepper.newton_iterations(),
        wall_seconds: wall.elapsed().as_secs_f64(),
    };
    Ok(RunOutput {
        samples,
        initial,
        last,
        final_state: stepper.state().to_vec(),
        drift,
        stats,
    })
}
