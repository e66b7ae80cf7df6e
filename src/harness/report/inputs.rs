//! The report's scenarios are keyed by name (runs, verdicts, chart directories `NAME/…`), so the
//! names must be unique and must not be a name the report itself writes. Checked before any run:
//! two scenarios named alike, or a scenario named like an output file or directory, exit 2
//! naming both files (or the file and the output).

use crate::error::{Error, Result};
use crate::harness::scenario::Scenario;

/// The files and directories a report writes at the top of its output directory, besides one
/// chart directory per scenario.
pub const OUTPUTS: [&str; 7] = [
    "index.md",
    "index.html",
    "report.json",
    "plots.json",
    "conservation",
    "long_time",
    "work-precision",
];

/// Check that the names of `scenarios` are unique and none is one of [`OUTPUTS`].
pub fn check_names(scenarios: &[Scenario]) -> Result<()> {
    let file = |s: &Scenario| s.path.display().to_string();
    for (j, b) in scenarios.iter().enumerate() {
        if let Some(a) = scenarios[..j].iter().find(|a| a.name == b.name) {
            return Err(Error::input(
                file(b),
                "name",
                format!(
                    "{:?} is also the name of {}: the report keys runs, verdicts and charts by \
                     name, so one would take the other's place (rename one)",
                    b.name,
                    file(a)
                ),
            ));
        }
        if OUTPUTS.contains(&b.name.as_str()) {
            return Err(Error::input(
                file(b),
                "name",
                format!(
                    "{:?} is the name of a report output ({}): rename the scenario",
                    b.name,
                    OUTPUTS.join(", ")
                ),
            ));
        }
    }
    Ok(())
}
