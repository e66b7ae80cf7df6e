//! The harness: scenario and method files, runs and their output.

pub mod analysis;
pub mod claims;
pub mod document;
pub mod expr;
pub mod gate;
pub mod layout;
pub mod method;
pub mod parameter_sweep;
pub mod plots;
pub mod report;
pub mod run;
pub mod scenario;
pub mod sweep;
pub mod workprec;

pub use method::load_method;
pub use run::{execute, RunResult, RunSpec, Summary};
pub use scenario::Scenario;
