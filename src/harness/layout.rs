//! Layout files for `hydroring added-mass --cylinders FILE`: arbitrary arrays of circles,
//! `cylinders = [{x = .., y = .., r = ..}, …]` (numbers or expressions; `r` defaults to 1),
//! lengths in units of the reference radius a.

use super::files::read_toml;
use super::scenario::Num;
use crate::added_mass::check_overlap;
use crate::error::{Error, Result};
use serde::Deserialize;
use std::path::Path;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLayout {
    cylinders: Vec<RawCylinder>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCylinder {
    x: Num,
    y: Num,
    r: Option<Num>,
}

/// Centres and radii of a layout, validated (finite, r > 0, no overlap).
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// Centres (units a).
    pub centres: Vec<[f64; 2]>,
    /// Radii (units a).
    pub radii: Vec<f64>,
}

impl Layout {
    /// Read and validate a layout file.
    pub fn load(path: &Path) -> Result<Layout> {
        let file = path.display().to_string();
        let raw: RawLayout = read_toml(path)?;
        let mut cylinders = Vec::new();
        for (i, c) in raw.cylinders.iter().enumerate() {
            let key = |k: &str| format!("cylinders[{}].{k}", i + 1);
            let x = c.x.value(&file, &key("x"))?;
            let y = c.y.value(&file, &key("y"))?;
            let r = match &c.r {
                Some(r) => r.value(&file, &key("r"))?,
                None => 1.0,
            };
            cylinders.push([x, y, r]);
        }
        Layout::new(&cylinders, &file)
    }

    /// A layout from `(x, y, r)` rows (a Python array), validated as a file's; `file` names
    /// the source in errors.
    pub fn new(cylinders: &[[f64; 3]], file: &str) -> Result<Layout> {
        if cylinders.is_empty() {
            return Err(Error::input(
                file,
                "cylinders",
                "need at least one cylinder",
            ));
        }
        let max = crate::harness::scenario::MAX_CYLINDERS;
        if cylinders.len() > max {
            let reason = format!("at most {max} cylinders (Limits), got {}", cylinders.len());
            return Err(Error::input(file, "cylinders", reason));
        }
        for (i, c) in cylinders.iter().enumerate() {
            let key = |k: &str| format!("cylinders[{}].{k}", i + 1);
            for (k, v) in ["x", "y", "r"].iter().zip(c) {
                if !v.is_finite() {
                    let reason = format!("value is not finite ({v})");
                    return Err(Error::input(file, key(k), reason));
                }
            }
            if c[2] <= 0.0 {
                let reason = format!("must be > 0, got {}", c[2]);
                return Err(Error::input(file, key("r"), reason));
            }
        }
        let centres: Vec<[f64; 2]> = cylinders.iter().map(|c| [c[0], c[1]]).collect();
        let radii: Vec<f64> = cylinders.iter().map(|c| c[2]).collect();
        check_overlap(&centres, &radii)
            .map_err(|e| Error::input(file, "cylinders", e.to_string()))?;
        Ok(Layout { centres, radii })
    }
}
