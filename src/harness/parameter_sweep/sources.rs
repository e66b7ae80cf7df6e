//! The `energy_from` files of a sweep, read once when it loads ([`energy_sources`]): the one its
//! base scenario names and those of every value of an axis that sets `initial.energy_from`
//! (directly or as part of `initial`), each with the files it names in turn. Every point takes
//! them from there ([`crate::harness::Scenario::from_table_with`]) instead of reading them, and
//! [`super::Sweep::ship`] ships them, so that a Dask worker reads no file and a file edited while
//! the sweep runs changes nothing.

use super::axes::{Axis, KeyPath};
use crate::error::Result;
use crate::harness::scenario::energy::read_sources;
use crate::harness::scenario::Sources;
use std::path::Path;

/// The `energy_from` value of a scenario table, if it has one.
fn named(table: &toml::Table) -> Option<&str> {
    table.get("initial")?.get("energy_from")?.as_str()
}

/// The `energy_from` files of the base scenario `scenario` (of the file `path`) and of the axis
/// values of `axes`, read; `file` names the sweep file.
pub fn energy_sources(
    scenario: &toml::Table,
    path: &Path,
    axes: &[Axis],
    file: &str,
) -> Result<Sources> {
    let mut into = Sources::new();
    if let Some(rel) = named(scenario) {
        read_sources(path, rel, &mut into);
    }
    let key = KeyPath::parse("initial.energy_from", file)?;
    for a in axes.iter().filter(|a| a.key.overlaps(&key)) {
        for v in &a.values {
            // The value set into an empty table: what it makes `initial.energy_from`.
            let mut t = toml::Table::new();
            if a.key.set(&mut t, v.clone(), file).is_ok() {
                if let Some(rel) = named(&t) {
                    read_sources(path, rel, &mut into);
                }
            }
        }
    }
    Ok(into)
}

/// The sources as one text for the sweep's input hash (empty without any).
pub fn sources_text(sources: &Sources) -> String {
    sources
        .iter()
        .map(|(k, v)| match v {
            Ok(t) => format!("{k}\n{t}\n"),
            Err(e) => format!("{k}\nunreadable: {e}\n"),
        })
        .collect()
}
