//! Layout files for `hydroring added-mass --cylinders FILE`: arbitrary arrays of circles,
//! `cylinders = [{x = .., y = .., r = ..}, …]` (numbers or expressions; `r` defaults to 1),
//! lengths in units of the reference radius a.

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
    pub centres: Vec<[f64; 2]>,
    pub radii: Vec<f64>,
}

impl Layout {
    pub fn load(path: &Path) -> Result<Layout> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| Error::Io {
            path: file.clone(),
            reason: e.to_string(),
        })?;
        let raw: RawLayout = toml::from_str(&text)
            .map_err(|e| Error::input(&file, "toml", e.to_string().trim_end().to_string()))?;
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

    /// A layout from `(x, y, r)` rows, validated as a file's (`file` names it in errors).
    pub fn new(cylinders: &[[f64; 3]], file: &str) -> Result<Layout> {
        if cylinders.is_empty() {
            return Err(Error::input(
                file,
                "cylinders",
                "need at least one cylinder",
            ));
        }
        for (i, c) in cylinders.iter().enumerate() {
            let key = |k: &str| format!("cylinders[{}].{k}", i + 1);
            for (k, v) in ["x", "y", "r"].iter().zip(c) {
                if !v.is_finite() {
                    return Err(Error::input(
                        file,
                        key(k),
                        format!("value is not finite ({v})"),
                    ));
                }
            }
            if c[2] <= 0.0 {
                return Err(Error::input(
                    file,
                    key("r"),
                    format!("must be > 0, got {}", c[2]),
                ));
            }
        }
        let centres: Vec<[f64; 2]> = cylinders.iter().map(|c| [c[0], c[1]]).collect();
        let radii: Vec<f64> = cylinders.iter().map(|c| c[2]).collect();
        check_overlap(&centres, &radii)
            .map_err(|e| Error::input(file, "cylinders", e.to_string()))?;
        Ok(Layout { centres, radii })
    }
}
