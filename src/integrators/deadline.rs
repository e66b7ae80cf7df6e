//! The wall-clock limit of an integration ([`Deadline`]): a driver observer (runs, `--max-seconds`)
//! and a per-step check of the stability integrations (the stability module, whose
//! tolerances carry a [`TimeLimit`]). A run or integration that reaches it stops with
//! [`Error::Stopped`] (exit 1) naming `t` and the limit.
//!
//! Why a time limit: the step budget counts steps, not their cost, and inside every documented
//! limit a step can cost seconds (the multipole series at order 200 on fig. 5, a fixed ring of
//! 1000 cylinders), so the step budget alone allowed days. The time limit bounds every run,
//! whatever one of its steps costs, to `max_seconds` plus one step.

use super::{Observer, StepView};
use crate::error::{Error, Result};
use std::time::Instant;

/// A wall-clock limit: `max_seconds` from `start` (one limit may span several integrations,
/// e.g. all of a `stability` command's).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeLimit {
    /// When the time started counting.
    pub start: Instant,
    /// Seconds allowed from `start`.
    pub max_seconds: f64,
}

impl TimeLimit {
    /// `max_seconds` from now on.
    pub fn from_now(max_seconds: f64) -> TimeLimit {
        TimeLimit {
            start: Instant::now(),
            max_seconds,
        }
    }

    /// Seconds used so far.
    pub fn used(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    /// The error of an integration stopped by this limit at `t` (of `t_end`), `used` seconds
    /// after `start`.
    pub fn stopped(&self, t: f64, t_end: f64, used: f64) -> Error {
        Error::Stopped {
            t,
            t_end,
            reason: format!(
                "time limit of {} s reached after {used:.1} s (raise --max-seconds)",
                self.max_seconds
            ),
        }
    }
}

/// Stops a run after its [`TimeLimit`]. The clock is read every `every` steps: reading it at
/// every step cost 1–2 % of a fig. 5 DOP853 run (~2.5 µs a step), so `every` doubles (up to
/// [`MAX_EVERY`]) while the steps between two readings took less than [`CHEAP`], and falls back
/// to 1 otherwise: cheap steps are checked every ~0.1–0.6 ms, costly ones (a multipole series at
/// a high order, seconds a step) at every step.
#[derive(Debug)]
pub struct Deadline {
    limit: TimeLimit,
    /// Steps between clock readings.
    every: u32,
    /// Steps since the last reading.
    since: u32,
    /// Seconds since `start` at the last reading.
    last: f64,
}

/// Largest number of steps between two clock readings.
const MAX_EVERY: u32 = 256;

/// Below this interval between readings (seconds) the next interval doubles.
const CHEAP: f64 = 1e-4;

impl Deadline {
    /// From now on, `max_seconds`.
    pub fn new(max_seconds: f64) -> Deadline {
        Deadline::of(TimeLimit::from_now(max_seconds))
    }

    /// Watching `limit` (which may have started before).
    pub fn of(limit: TimeLimit) -> Deadline {
        Deadline {
            limit,
            every: 1,
            since: 0,
            last: 0.0,
        }
    }

    /// Called after a step that reached `t` (of a run to `t_end`): an error once the limit is
    /// passed.
    pub fn check(&mut self, t: f64, t_end: f64) -> Result<()> {
        self.since += 1;
        if self.since < self.every {
            return Ok(());
        }
        let used = self.limit.used();
        self.every = match used - self.last < CHEAP {
            true => (2 * self.every).min(MAX_EVERY),
            false => 1,
        };
        (self.since, self.last) = (0, used);
        if used > self.limit.max_seconds {
            return Err(self.limit.stopped(t, t_end, used));
        }
        Ok(())
    }
}

impl Observer for Deadline {
    fn observe(&mut self, step: &StepView) -> Result<()> {
        self.check(step.t, step.t_end)
    }
}
