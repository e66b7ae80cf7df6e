//! Finite-time Lyapunov exponents along a run: the tangent dynamics ([`super::variational`])
//! of `2d` vectors, re-orthonormalised by a QR factorisation `W = QR` every `interval` time
//! units (Benettin et al., Meccanica 15, 1980):
//!
//! ```text
//! λ_i(t) = (1/t) Σ_intervals ln |R_ii|
//! ```
//!
//! The statistical error of each exponent is the standard error of its estimates over
//! `blocks` consecutive blocks of the run. For a Hamiltonian flow the exponents come in pairs
//! `±λ` and sum to zero (Liouville: `tr J = 0`, the flow preserves volume).

use super::jacobian::FdJacobian;
use super::variational::{self, Tolerances};
use crate::error::{Error, Result};
use crate::model::System;
use nalgebra::DMatrix;

/// Settings of [`exponents`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LyapunovOptions {
    /// Length of the run (scaled time).
    pub t_end: f64,
    /// Time between re-orthonormalisations (default 1).
    pub interval: f64,
    /// Number of blocks for the statistical error (default 10).
    pub blocks: usize,
    /// Integration tolerances (default rtol = atol = 1e-10).
    pub tol: Tolerances,
    /// Finite-difference Jacobian settings of the tangent dynamics.
    pub jacobian: FdJacobian,
}

impl LyapunovOptions {
    /// Defaults for a run of length `t_end`.
    pub fn new(t_end: f64) -> LyapunovOptions {
        LyapunovOptions {
            t_end,
            interval: 1.0,
            blocks: 10,
            tol: Tolerances {
                rtol: 1e-10,
                atol: 1e-10,
                ..Tolerances::default()
            },
            jacobian: FdJacobian::default(),
        }
    }
}

/// Result of [`exponents`].
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Lyapunov {
    /// `λ_1 ≥ … ≥ λ_2d` (in the order of the QR columns), units ω_n.
    pub exponents: Vec<f64>,
    /// Standard error of each exponent over the blocks.
    pub std_errors: Vec<f64>,
    /// `Σ λ_i` and its standard error over the blocks.
    pub sum: f64,
    /// Standard error of the sum over the blocks.
    pub sum_std_error: f64,
    /// Length of the run.
    pub t_end: f64,
}

fn mean_and_error(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1.0).max(1.0);
    (m, (var / n).sqrt())
}

/// An error of the interval from `t0` in the run's time (a stop at the time limit names the
/// time of the whole run, like the work budget's).
fn at_run_time(e: Error, t0: f64, t_end: f64) -> Error {
    match e {
        Error::Stopped { t, reason, .. } => Error::Stopped {
            t: t0 + t,
            t_end,
            reason,
        },
        e => e.at_time(t0),
    }
}

/// Lyapunov exponents of the run from `y0` over `opts.t_end`; `opts.tol.time_limit` bounds the
/// whole run.
pub fn exponents(sys: &System, y0: &[f64], opts: &LyapunovOptions) -> Result<Lyapunov> {
    let n = sys.state_len();
    let bad = |key: &str, reason: String| Error::input("lyapunov", key, reason);
    if !(opts.t_end.is_finite() && opts.t_end > 0.0) {
        return Err(bad(
            "t_end",
            format!("must be finite and > 0, got {}", opts.t_end),
        ));
    }
    if !(opts.interval.is_finite() && opts.interval > 0.0) {
        return Err(bad(
            "interval",
            format!("must be finite and > 0, got {}", opts.interval),
        ));
    }
    let steps = (opts.t_end / opts.interval).ceil().max(1.0) as usize;
    let blocks = opts.blocks.clamp(1, steps);
    let dt = opts.t_end / steps as f64;
    let (mut y, mut w) = (y0.to_vec(), DMatrix::identity(n, n));
    let mut block_logs = vec![vec![0.0; n]; blocks];
    let mut block_time = vec![0.0; blocks];
    // `opts.tol.max_steps` bounds the steps of the whole run, summed over its intervals.
    let (mut taken, max_steps) = (0usize, opts.tol.max_steps);
    for k in 0..steps {
        let t0 = k as f64 * dt;
        let count = |s: &crate::integrators::explicit::ExplicitStep| {
            taken += 1;
            if taken >= max_steps {
                return Err(Error::Budget {
                    t: t0 + s.t(),
                    max_steps,
                    t_end: opts.t_end,
                });
            }
            Ok(true)
        };
        let (y1, w1) = variational::propagate(sys, &opts.jacobian, &y, &w, dt, &opts.tol, count)
            .map_err(|e| at_run_time(e, t0, opts.t_end))?;
        let qr = w1.qr();
        let r = qr.r();
        let b = k * blocks / steps;
        for i in 0..n {
            block_logs[b][i] += r[(i, i)].abs().ln();
        }
        block_time[b] += dt;
        y = y1;
        w = qr.q();
    }
    let per_block = |i: usize| -> Vec<f64> {
        (0..blocks)
            .map(|b| block_logs[b][i] / block_time[b])
            .collect()
    };
    let total: f64 = block_time.iter().sum();
    let exponents: Vec<f64> = (0..n)
        .map(|i| block_logs.iter().map(|l| l[i]).sum::<f64>() / total)
        .collect();
    let std_errors = (0..n).map(|i| mean_and_error(&per_block(i)).1).collect();
    let sums: Vec<f64> = (0..blocks)
        .map(|b| block_logs[b].iter().sum::<f64>() / block_time[b])
        .collect();
    Ok(Lyapunov {
        sum: exponents.iter().sum(),
        sum_std_error: mean_and_error(&sums).1,
        exponents,
        std_errors,
        t_end: total,
    })
}
