//! `[initial] energy_from = "other.toml"`: the scenario whose E(0) this one's initial
//! displacement is scaled to ([`energy_source`]), read from its file, or from [`Sources`] read
//! beforehand: a sweep reads the `energy_from` files of its scenario and of its axes once, on
//! its client ([`read_sources`]), and ships them with the sweep, so that its points (a Dask
//! worker's included) read no file and a file edited while the sweep runs changes nothing.

use super::file::{self, RawInitial};
use super::{FileValues, Scenario};
use crate::error::Result;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The resolved tables (`base` chain merged) of `energy_from` files read beforehand, by the path
/// as joined (`DIR/energy_from`, `DIR` the naming file's directory); a file that could not be
/// read holds the error's text, reported when a scenario names it.
pub type Sources = BTreeMap<String, std::result::Result<toml::Table, String>>;

/// The file `rel` names from the scenario at `path`.
fn joined(path: &Path, rel: &str) -> PathBuf {
    path.parent().unwrap_or(Path::new(".")).join(rel)
}

/// Read the `energy_from` file `rel` of the scenario at `path` into `into`, and in turn the
/// files it names (at most [`file::MAX_DEPTH`] deep, a file already read not again). Nothing is
/// validated here: a scenario's validation does it, from `into` ([`Scenario::from_table_with`]).
pub fn read_sources(path: &Path, rel: &str, into: &mut Sources) {
    let (mut path, mut rel) = (path.to_path_buf(), rel.to_string());
    for _ in 0..file::MAX_DEPTH {
        let other = joined(&path, &rel);
        let key = other.display().to_string();
        if into.contains_key(&key) {
            return;
        }
        let table = file::read_table(&other, 0).map_err(|e| e.to_string());
        let next = table.as_ref().ok().and_then(|t| {
            let r = t.get("initial")?.get("energy_from")?.as_str()?;
            Some(r.to_string())
        });
        into.insert(key, table);
        match next {
            Some(r) => (path, rel) = (other, r),
            None => return,
        }
    }
}

/// The `energy_from` scenario of the scenario at `path` (reached through the files of
/// `chain`), validated; read from its file, or from `sources` when given (a file not in them is
/// an error, never read).
pub(super) fn energy_source(
    v: &FileValues,
    path: &Path,
    ini: &RawInitial,
    qdot: &[f64],
    chain: &[PathBuf],
    sources: Option<&Sources>,
) -> Result<Option<Box<Scenario>>> {
    let Some(rel) = &ini.energy_from else {
        return Ok(None);
    };
    if qdot.iter().any(|&x| x != 0.0) {
        return Err(v.err(
            "initial.energy_from",
            "the ring must start at rest (zero velocities) to match an energy",
        ));
    }
    let other = joined(path, rel);
    let mut chain = chain.to_vec();
    chain.push(path.to_path_buf());
    let same = |a: &Path, b: &Path| match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    };
    let cycle = chain.iter().any(|p| same(p, &other));
    if cycle || chain.len() > file::MAX_DEPTH {
        let mut names: Vec<String> = chain.iter().map(|p| p.display().to_string()).collect();
        names.push(other.display().to_string());
        let what = if cycle { "a cycle" } else { "too deep" };
        return Err(v.err(
            "initial.energy_from",
            format!(
                "chain of `energy_from` files is {what}: {}",
                names.join(" -> ")
            ),
        ));
    }
    let table = match sources {
        None => file::read_table(&other, 0).map_err(|e| e.to_string()),
        Some(s) => s
            .get(&other.display().to_string())
            .cloned()
            .unwrap_or_else(|| Err("not among the files read with the sweep".into())),
    };
    let src = table
        .and_then(|t| Scenario::validate(t, &other, &chain, sources).map_err(|e| e.to_string()))
        .map_err(|e| {
            v.err(
                "initial.energy_from",
                format!("cannot use {}: {e}", other.display()),
            )
        })?;
    Ok(Some(Box::new(src)))
}
