//! The harness, laid out as its pipeline:
//!
//! 1. [`scenario`]: scenario files (ring, initial state, run, variants, checks, panels);
//!    [`method`]: method files; [`layout`]: layouts of the added-mass calculator;
//! 2. [`run`]: one run (scenario × method × model × variant) and its files;
//! 3. [`execute`]: the parallel executor shared by the report and the gate;
//! 4. [`analysis`]: derived quantities of a run; [`claims`]: measures and checks, verdicts;
//! 5. [`plots`]: the chart engine and the figure panels;
//! 6. [`report`]: settings, run matrix, work–precision study, document sections, JSON;
//! 7. [`gate`]: the regression gate (configuration, metrics, comparison);
//! 8. [`library`]: the [`Harness`] of scenarios, methods and models as values, the one entry of
//!    the report, the gate and the comparison ([`compare`]).
//!
//! [`long_time`]: long runs and the growth of their window means; [`stability`]: the
//! `hydroring stability` command (over the numerics of [`crate::stability`]).
//!
//! [`files`] holds the shared file input and output.

pub mod analysis;
pub mod cache;
pub mod claims;
pub mod compare;
pub mod execute;
pub mod files;
pub mod gate;
pub mod layout;
pub mod library;
pub mod limits;
pub mod long_time;
pub mod method;
pub mod parameter_sweep;
pub mod plots;
pub mod publish;
pub mod report;
pub mod rings_measures;
pub mod run;
pub mod scenario;
pub mod stability;

pub use gate::GateRun;
pub use method::load_method;
pub use report::Harness;
pub use run::{execute, execute_observed, RunResult, RunSpec, Summary};
pub use scenario::Scenario;
