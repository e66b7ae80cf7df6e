//! What a sweep writes into its output directory: `points.csv`, `summary.json` ([`SweepSummary`])
//! and, for a whole sweep of one or two varying axes, `MEASURE.svg` per measure (with
//! `MEASURE.csv`, the chart's data, beside a line chart).
//!
//! The directory is checked before the first point runs ([`check_out`]): it may be missing,
//! empty, or hold a sweep's own earlier output (those files only, which the new output
//! replaces); anything else is refused before any work, so that nothing is computed for an
//! output that cannot be published and nothing the sweep did not write is deleted.

use super::points::{Measure, Row};
use super::{Description, Shard};
use crate::error::{Error, Result};
use crate::harness::publish::Staging;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Range of one measure over the points that succeeded.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeasureRange {
    /// The measure.
    pub measure: Measure,
    /// Smallest value.
    pub min: Option<f64>,
    /// Largest value.
    pub max: Option<f64>,
    /// The points where they are reached.
    pub min_point: Option<usize>,
    /// The point of the largest value.
    pub max_point: Option<usize>,
}

/// `summary.json` of a sweep or a shard.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSummary {
    /// The sweep.
    pub description: Description,
    /// `"K/N"` for a shard, absent for a whole sweep.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<Shard>,
    /// Rows in this `points.csv`.
    pub rows: usize,
    /// Rows per status (`ok`, `collision`, …; zero counts omitted).
    pub status: std::collections::BTreeMap<String, usize>,
    /// Range of each measure.
    pub ranges: Vec<MeasureRange>,
    /// Summed over the points' runs (a cost, not a result).
    pub wall_seconds: f64,
    /// SVG files written beside it.
    pub svgs: Vec<String>,
}

fn ranges(d: &Description, rows: &[Row]) -> Vec<MeasureRange> {
    d.measures
        .iter()
        .enumerate()
        .map(|(k, &m)| {
            let vals = rows.iter().filter_map(|r| Some((r.point, r.measures[k]?)));
            let lo = vals.clone().min_by(|a, b| a.1.total_cmp(&b.1));
            let hi = vals.max_by(|a, b| a.1.total_cmp(&b.1));
            MeasureRange {
                measure: m,
                min: lo.map(|x| x.1),
                max: hi.map(|x| x.1),
                min_point: lo.map(|x| x.0),
                max_point: hi.map(|x| x.0),
            }
        })
        .collect()
}

/// The text of `points.csv`: `header` and one record per row, each ended by a line break.
pub fn points_csv(header: &str, rows: &[Row]) -> String {
    let mut csv = String::from(header);
    csv.push('\n');
    for r in rows {
        csv.push_str(&r.csv_line());
        csv.push('\n');
    }
    csv
}

/// Whether `name` is a file a sweep writes into its output directory.
pub fn is_sweep_output(name: &str) -> bool {
    if name == "points.csv" || name == "summary.json" {
        return true;
    }
    let stem = name
        .strip_suffix(".svg")
        .or_else(|| name.strip_suffix(".csv"));
    stem.is_some_and(|s| Measure::parse(s).is_some())
}

/// Check, before any work, that `dir` can receive a sweep's output: missing, or a directory
/// holding only files a sweep writes ([`is_sweep_output`]); else exit 2 naming the entry.
pub fn check_out(dir: &Path) -> Result<()> {
    let refuse = |reason: String| Error::Io {
        path: dir.display().to_string(),
        reason,
    };
    if dir.file_name().is_none() {
        return Err(refuse(
            "an output directory needs a name of its own (not `.`, `..` or `/`)".into(),
        ));
    }
    let meta = match std::fs::symlink_metadata(dir) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(Error::io(dir, e)),
    };
    if !meta.is_dir() {
        return Err(refuse("exists and is not a directory".into()));
    }
    for e in std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
        let e = e.map_err(|e| Error::io(dir, e))?;
        let name = e.file_name().to_string_lossy().into_owned();
        let file = e.file_type().is_ok_and(|t| t.is_file());
        if !(file && is_sweep_output(&name)) {
            return Err(refuse(format!(
                "holds {name:?}, which a sweep does not write; choose an empty or dedicated \
                 output directory (nothing was run or changed)"
            )));
        }
    }
    Ok(())
}

/// Write `DIR/points.csv`, `DIR/summary.json` and (for a whole sweep) the SVGs of `rows`,
/// published together ([`Staging`]: a reader sees the old set or the new one; `DIR` may hold
/// nothing else but the files of an earlier sweep, [`check_out`]).
pub fn write_outputs(
    dir: &Path,
    d: &Description,
    header: &str,
    rows: &[Row],
    shard: Option<Shard>,
) -> Result<SweepSummary> {
    check_out(dir)?;
    let staging = Staging::new(dir)?;
    let svgs = match shard {
        Some(_) => Vec::new(),
        None => super::plot::write_all(staging.path(), d, rows)?,
    };
    let mut status = std::collections::BTreeMap::new();
    for r in rows {
        *status.entry(r.status.name().to_string()).or_insert(0) += 1;
    }
    let summary = SweepSummary {
        description: d.clone(),
        shard,
        rows: rows.len(),
        status,
        ranges: ranges(d, rows),
        wall_seconds: rows.iter().map(|r| r.cost.wall_seconds).sum(),
        svgs,
    };
    staging.write("points.csv", points_csv(header, rows).as_bytes(), true)?;
    let json = serde_json::to_string_pretty(&summary).expect("summary serialises") + "\n";
    staging.write("summary.json", json.as_bytes(), false)?;
    let own = |p: &Path| {
        p.is_file()
            && p.file_name()
                .is_some_and(|n| is_sweep_output(&n.to_string_lossy()))
    };
    staging.publish(&own)?;
    Ok(summary)
}
