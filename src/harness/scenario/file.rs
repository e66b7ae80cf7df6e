//! The raw tables of a scenario file and the `base = "…"` merge: a file starts from its base's
//! tables and overrides them key by key (top-level arrays such as `check` and `panels` replace
//! the base's). Each file's own keys are checked before merging, so errors name the right file.

use super::values::{Num, NumOrList, OrderSpec};
use crate::error::{Error, Result};
use crate::harness::files::{parse_table, read_text, toml_error};
use crate::model::{LockedMomentum, Variant};
use serde::Deserialize;
use std::path::Path;

#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawScenario {
    pub name: Option<String>,
    pub title: Option<String>,
    pub claim: Option<String>,
    pub base: Option<String>,
    pub system: Option<RawSystem>,
    pub initial: Option<RawInitial>,
    pub rings: Option<Vec<RawRing>>,
    pub fluid: Option<RawFluid>,
    pub run: Option<RawRun>,
    pub compare: Option<RawCompare>,
    pub check: Option<Vec<toml::Table>>,
    pub panels: Option<Vec<String>>,
    pub gait: Option<RawGait>,
}

#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawGait {
    pub gamma: Option<Vec<Num>>,
    pub period: Option<Num>,
}

#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSystem {
    pub n: Option<Num>,
    pub epsilon: Option<Num>,
    pub radii: Option<Vec<Num>>,
    pub alpha: Option<Vec<Num>>,
    pub springs: Option<NumOrList>,
    pub ring: Option<String>,
    pub added_mass: Option<String>,
    pub order: Option<OrderSpec>,
}

/// One `[[rings]]` entry: a ring's `[system]` keys without the fluid's, its centre at t = 0
/// and its `[rings.initial]`.
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawRing {
    pub n: Option<Num>,
    pub epsilon: Option<Num>,
    pub radii: Option<Vec<Num>>,
    pub alpha: Option<Vec<Num>>,
    pub springs: Option<NumOrList>,
    pub ring: Option<String>,
    pub centre: Option<Vec<Num>>,
    pub initial: Option<RawInitial>,
}

/// `[fluid]` of a file with `[[rings]]`: the added-mass model all rings share.
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawFluid {
    pub added_mass: Option<String>,
    pub order: Option<OrderSpec>,
}

#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawInitial {
    pub theta: Option<Vec<Num>>,
    pub theta_dot: Option<Vec<Num>>,
    pub center: Option<Vec<Num>>,
    pub center_dot: Option<Vec<Num>>,
    pub gamma: Option<Vec<Num>>,
    pub gamma_dot: Option<Vec<Num>>,
    pub energy_from: Option<String>,
    pub zero_momentum: Option<bool>,
}

#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawRun {
    pub t_end: Option<Num>,
    pub samples: Option<Num>,
    pub long_t_end: Option<Num>,
    pub max_steps: Option<Num>,
}

#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawCompare {
    pub variants: Option<Vec<Variant>>,
    pub locked_momentum: Option<Vec<LockedMomentum>>,
}

/// Longest chain of `base` (and `energy_from`) files.
pub(super) const MAX_DEPTH: usize = 8;

/// The merged table of `path` and its `base` chain.
pub(super) fn read_table(path: &Path, depth: usize) -> Result<toml::Table> {
    let file = path.display().to_string();
    if depth > MAX_DEPTH {
        return Err(Error::input(
            &file,
            "base",
            "chain of `base` files is too deep (cycle?)",
        ));
    }
    merge_base(read_raw(path)?, path, depth)
}

/// The TOML table of one scenario file as written (its `base`, if any, not yet merged).
pub fn read_raw(path: &Path) -> Result<toml::Table> {
    parse_table(&read_text(path)?, &path.display().to_string())
}

/// Check `table`'s own keys, then merge it over its `base` file (relative to `path`'s
/// directory); `depth` counts the files of the chain so far.
pub(super) fn merge_base(table: toml::Table, path: &Path, depth: usize) -> Result<toml::Table> {
    let file = path.display().to_string();
    RawScenario::deserialize(toml::Value::Table(table.clone()))
        .map_err(|e| toml_error(&file, e))?;
    let Some(base) = table.get("base").and_then(|b| b.as_str()) else {
        return Ok(table);
    };
    let base_path = path.parent().unwrap_or(Path::new(".")).join(base);
    let mut merged = read_table(&base_path, depth + 1).map_err(|e| match e {
        Error::Io { path: p, reason } => {
            Error::input(&file, "base", format!("cannot read {p}: {reason}"))
        }
        e => e,
    })?;
    merged.remove("name");
    for (k, v) in table {
        match (merged.get_mut(&k), v) {
            (Some(toml::Value::Table(dst)), toml::Value::Table(src)) => {
                for (kk, vv) in src {
                    dst.insert(kk, vv);
                }
            }
            (_, v) => {
                merged.insert(k, v);
            }
        }
    }
    Ok(merged)
}
