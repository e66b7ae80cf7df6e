//! One error type for the whole crate. Variants carry the numbers that explain them; the CLI
//! maps [`Error::exit_code`] to the process status (2 = bad input, 1 = a run that failed).

use thiserror::Error;

/// Everything that can go wrong in hydroring.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum Error {
    /// A scenario, method or layout file (or a command-line value) is not acceptable.
    #[error("{file}: {key}: {reason}")]
    Input {
        /// The file (or `command line`).
        file: String,
        /// The key, e.g. `system.epsilon` or `check[2].of`.
        key: String,
        /// What is wrong.
        reason: String,
    },
    /// Two cylinders overlap or touch (at `t`, if during a run).
    #[error("{}cylinders {i} and {j} overlap: centre distance {distance:.6} <= a_{i} + a_{j} = {sum_radii:.6}{}",
        when(*t), config_note(centres))]
    Overlap {
        /// Time (scaled), when during a run.
        t: Option<f64>,
        /// First cylinder (1-based).
        i: usize,
        /// Second cylinder (1-based).
        j: usize,
        /// Centre distance.
        distance: f64,
        /// Sum of the two radii.
        sum_radii: f64,
        /// The configuration (centres).
        centres: Vec<[f64; 2]>,
    },
    /// Cylinders of several rings in one fluid overlap or touch (at `t`, if during a run).
    #[error("{}ring {ring_i} cylinder {i} and ring {ring_j} cylinder {j} are in contact: centre distance {distance:.6} <= sum of radii {sum_radii:.6}",
        when(*t))]
    Contact {
        /// Time (scaled), when during a run.
        t: Option<f64>,
        /// Ring of the first cylinder (1-based, in the order of the scenario's `[[rings]]`).
        ring_i: usize,
        /// First cylinder within its ring (1-based).
        i: usize,
        /// Ring of the second cylinder (1-based).
        ring_j: usize,
        /// Second cylinder within its ring (1-based).
        j: usize,
        /// Centre distance.
        distance: f64,
        /// Sum of the two radii.
        sum_radii: f64,
    },
    /// A mass matrix is not symmetric positive definite (Cholesky failed).
    #[error("{}the {which} matrix is not positive definite (model {model}, smallest eigenvalue {min_eigenvalue:.3e}){}",
        when(*t), config_note(centres))]
    NotPositiveDefinite {
        /// Time (scaled), when during a run.
        t: Option<f64>,
        /// Which matrix.
        which: &'static str,
        /// The added-mass model.
        model: String,
        /// Its smallest eigenvalue.
        min_eigenvalue: f64,
        /// The configuration (centres).
        centres: Vec<[f64; 2]>,
    },
    /// An added-mass model cannot evaluate this configuration (e.g. a series would need more
    /// terms than its cap because two cylinders nearly touch).
    #[error("{}{model} added mass: {reason}", when(*t))]
    Model {
        /// Time (scaled), when during a run.
        t: Option<f64>,
        /// The added-mass model.
        model: String,
        /// What is wrong.
        reason: String,
    },
    /// A state or derivative became NaN or infinite.
    #[error("{}non-finite value in {what}", when(Some(*t)))]
    NonFinite {
        /// Time of the failure.
        t: f64,
        /// What became non-finite.
        what: String,
    },
    /// The time integrator gave up.
    #[error("{}integrator {method} failed: {reason}", when(Some(*t)))]
    Integrator {
        /// Time (scaled).
        t: f64,
        /// The method.
        method: String,
        /// What is wrong.
        reason: String,
    },
    /// A Newton (or fixed-point) solve inside an implicit step did not converge.
    #[error("{}nonlinear solve of {method} did not converge after {iterations} iterations (residual {residual:.3e}, tolerance {tolerance:.3e})", when(Some(*t)))]
    Newton {
        /// Time (scaled).
        t: f64,
        /// The method.
        method: String,
        /// Iterations done.
        iterations: usize,
        /// Final residual (max norm).
        residual: f64,
        /// The tolerance.
        tolerance: f64,
    },
    /// The work budget ran out: an adaptive run took `max_steps` steps before `t_end`.
    #[error("{}work budget exhausted: {max_steps} steps taken before t_end = {t_end:e} (raise run.max_steps or --max-steps)", when(Some(*t)))]
    Budget {
        /// Time reached.
        t: f64,
        /// The budget (accepted steps).
        max_steps: usize,
        /// The final time that was not reached.
        t_end: f64,
    },
    /// A run stopped from outside before `t_end`: its time limit ran out, or it was
    /// interrupted (Ctrl-C in Python).
    #[error("{}stopped before t_end = {t_end:e}: {reason}", when(Some(*t)))]
    Stopped {
        /// Time reached.
        t: f64,
        /// The final time that was not reached.
        t_end: f64,
        /// Why (the limit, or the interrupt).
        reason: String,
    },
    /// Writing to standard output failed (a closed pipe is not this error: `console.rs` ends the
    /// process with status 141 instead).
    #[error("standard output: {reason}")]
    Output {
        /// Why.
        reason: String,
    },
    /// Another process holds the output's lock.
    #[error(
        "{path}: another hydroring process is writing this output; try again when it has finished"
    )]
    Busy {
        /// The output (directory or file).
        path: String,
    },
    /// Reading or writing a file failed.
    #[error("{path}: {reason}")]
    Io {
        /// The path.
        path: String,
        /// Why.
        reason: String,
    },
}

fn when(t: Option<f64>) -> String {
    match t {
        Some(t) => format!("at t = {t:.6}: "),
        None => String::new(),
    }
}

fn config_note(centres: &[[f64; 2]]) -> String {
    if centres.is_empty() {
        return String::new();
    }
    let c: Vec<String> = centres
        .iter()
        .map(|c| format!("({:.4}, {:.4})", c[0], c[1]))
        .collect();
    format!("; centres {}", c.join(" "))
}

impl Error {
    /// Process exit status for this error: 2 for bad input, 1 for a run that failed.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Input { .. } | Error::Io { .. } => 2,
            Error::Overlap { t: None, .. }
            | Error::Contact { t: None, .. }
            | Error::NotPositiveDefinite { t: None, .. }
            | Error::Model { t: None, .. } => 2,
            _ => 1,
        }
    }

    /// The simulation time at which a run failed (`None` for errors outside a run).
    pub fn time(&self) -> Option<f64> {
        match self {
            Error::Overlap { t, .. }
            | Error::Contact { t, .. }
            | Error::NotPositiveDefinite { t, .. }
            | Error::Model { t, .. } => *t,
            Error::NonFinite { t, .. }
            | Error::Integrator { t, .. }
            | Error::Newton { t, .. }
            | Error::Budget { t, .. }
            | Error::Stopped { t, .. } => Some(*t),
            Error::Input { .. } | Error::Io { .. } | Error::Busy { .. } | Error::Output { .. } => {
                None
            }
        }
    }

    /// Attach the simulation time to an error raised by a time-less computation.
    pub fn at_time(self, time: f64) -> Self {
        match self {
            Error::Overlap {
                i,
                j,
                distance,
                sum_radii,
                centres,
                ..
            } => Error::Overlap {
                t: Some(time),
                i,
                j,
                distance,
                sum_radii,
                centres,
            },
            Error::NotPositiveDefinite {
                which,
                model,
                min_eigenvalue,
                centres,
                ..
            } => Error::NotPositiveDefinite {
                t: Some(time),
                which,
                model,
                min_eigenvalue,
                centres,
            },
            Error::Contact {
                ring_i,
                i,
                ring_j,
                j,
                distance,
                sum_radii,
                ..
            } => Error::Contact {
                t: Some(time),
                ring_i,
                i,
                ring_j,
                j,
                distance,
                sum_radii,
            },
            Error::Model { model, reason, .. } => Error::Model {
                t: Some(time),
                model,
                reason,
            },
            Error::NonFinite { t, what } if t.is_nan() => Error::NonFinite { t: time, what },
            e => e,
        }
    }

    /// An [`Error::Io`] naming `path`.
    pub fn io(path: &std::path::Path, e: std::io::Error) -> Self {
        Error::Io {
            path: path.display().to_string(),
            reason: e.to_string(),
        }
    }

    /// Shorthand for an [`Error::Input`].
    pub fn input(
        file: impl Into<String>,
        key: impl Into<String>,
        reason: impl Into<String>,
    ) -> Self {
        Error::Input {
            file: file.into(),
            key: key.into(),
            reason: shorten(reason.into()),
        }
    }
}

/// Longest reason an [`Error::Input`] keeps (characters): input echoed in a message (a
/// 1 MB expression, a long TOML line) is cut here.
pub const MAX_REASON_CHARS: usize = 600;

/// `s` cut to [`MAX_REASON_CHARS`] characters, saying how much was left out.
pub fn shorten(s: String) -> String {
    match s.char_indices().nth(MAX_REASON_CHARS) {
        None => s,
        Some((cut, _)) => format!(
            "{}… ({} more characters)",
            &s[..cut],
            s[cut..].chars().count()
        ),
    }
}

/// Result with the crate's error.
pub type Result<T, E = Error> = std::result::Result<T, E>;
