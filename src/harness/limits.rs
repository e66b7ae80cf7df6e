//! Limits of a run besides its step budget: a wall-clock time limit ([`Deadline`], defined with
//! the integrators so that the stability integrations use it too; `--max-seconds`, default
//! [`DEFAULT_MAX_SECONDS`]) and a cancel flag ([`Cancel`], set by the Python package on Ctrl-C).
//! Both are observers of the driver, called after every accepted step: a run that reaches its
//! limit, or is cancelled, stops with [`Error::Stopped`] (exit 1) naming `t` and the limit;
//! nothing of it is written (outputs are written only for finished runs). The `stability`
//! command's integrations (shooting, monodromy, Lyapunov, section, long study) share one limit
//! counted from the command's start.

use crate::error::{Error, Result};
use crate::integrators::{Observer, StepView};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

pub use crate::integrators::deadline::{Deadline, TimeLimit};

/// Default wall-clock limit of one run (seconds): one hour, about 50 times the longest run of
/// the report (fig. 4 under the multipole series, 250 000 steps, about a minute).
pub const DEFAULT_MAX_SECONDS: f64 = 3600.0;

/// Largest `--max-seconds` (a year).
pub const MAX_MAX_SECONDS: f64 = 3.2e7;

/// Check a time limit given as `key` (`--max-seconds`, `max_seconds`).
pub fn check_max_seconds(file: &str, key: &str, s: f64) -> Result<f64> {
    if s.is_finite() && s > 0.0 && s <= MAX_MAX_SECONDS {
        Ok(s)
    } else {
        Err(Error::input(
            file,
            key,
            format!("must be finite, > 0 and at most {MAX_MAX_SECONDS:e} seconds, got {s}"),
        ))
    }
}

/// Stops a run when its flag is set (from another thread).
#[derive(Debug, Clone, Default)]
pub struct Cancel(pub Arc<AtomicBool>);

impl Cancel {
    /// Set the flag: every run observing it stops after its current step.
    pub fn cancel(&self) {
        self.0.store(true, Ordering::SeqCst);
    }

    /// Whether it is set.
    pub fn is_cancelled(&self) -> bool {
        self.0.load(Ordering::SeqCst)
    }
}

impl Observer for Cancel {
    fn observe(&mut self, step: &StepView) -> Result<()> {
        if self.is_cancelled() {
            return Err(Error::Stopped {
                t: step.t,
                t_end: step.t_end,
                reason: "interrupted".into(),
            });
        }
        Ok(())
    }
}
