//! The harness: scenario and method files, runs and their output.

pub mod expr;
pub mod layout;
pub mod method;
pub mod run;
pub mod scenario;

pub use method::load_method;
pub use run::{execute, RunResult, RunSpec, Summary};
pub use scenario::Scenario;
