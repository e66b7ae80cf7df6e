//! `hydroring sweep merge DIR… --out DIR`: join the shards of one sweep into the `points.csv`,
//! `summary.json` and SVGs of one unsharded run (the same rows in the same order, the same
//! bytes apart from `wall_seconds`).
//!
//! The shards must come from the same sweep (equal [`super::Description`] and header), be
//! `K/N` for one N with every K exactly once, and hold every point exactly once.

use super::{write_outputs, Row, SweepSummary};
use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

struct ShardDir {
    summary: SweepSummary,
    header: String,
    lines: Vec<String>,
    dir: PathBuf,
}

fn read(dir: &Path) -> Result<ShardDir> {
    let io = |p: PathBuf| {
        move |e: std::io::Error| Error::Io {
            path: p.display().to_string(),
            reason: e.to_string(),
        }
    };
    let sp = dir.join("summary.json");
    let text = std::fs::read_to_string(&sp).map_err(io(sp.clone()))?;
    let summary: SweepSummary = serde_json::from_str(&text).map_err(|e| {
        Error::input(
            sp.display().to_string(),
            "summary",
            format!("not a sweep summary: {e}"),
        )
    })?;
    let cp = dir.join("points.csv");
    let csv = std::fs::read_to_string(&cp).map_err(io(cp.clone()))?;
    let mut lines = csv.lines().map(String::from);
    let header = lines.next().unwrap_or_default();
    Ok(ShardDir {
        summary,
        header,
        lines: lines.collect(),
        dir: dir.to_path_buf(),
    })
}

fn check_shards(shards: &[ShardDir]) -> Result<()> {
    let first = &shards[0];
    let name = |s: &ShardDir| s.dir.display().to_string();
    let n = match first.summary.shard {
        Some(s) => s.n,
        None => {
            return Err(Error::input(
                name(first),
                "shard",
                "not a shard (no --shard)",
            ))
        }
    };
    let mut seen = vec![false; n];
    for s in shards {
        if s.summary.description != first.summary.description || s.header != first.header {
            return Err(Error::input(
                name(s),
                "description",
                format!("a shard of another sweep than {}", name(first)),
            ));
        }
        match s.summary.shard {
            Some(sh) if sh.n == n && !seen[sh.k - 1] => seen[sh.k - 1] = true,
            Some(sh) if sh.n == n => {
                return Err(Error::input(
                    name(s),
                    "shard",
                    format!("shard {sh} given twice"),
                ))
            }
            other => {
                return Err(Error::input(
                    name(s),
                    "shard",
                    format!(
                        "expected a shard of {n}, got {}",
                        other.map_or("none".into(), |x| x.to_string())
                    ),
                ))
            }
        }
    }
    let missing: Vec<String> = (1..=n)
        .filter(|&k| !seen[k - 1])
        .map(|k| format!("{k}/{n}"))
        .collect();
    if !missing.is_empty() {
        return Err(Error::input(
            "command line",
            "DIR",
            format!("missing shards {}", missing.join(", ")),
        ));
    }
    Ok(())
}

/// Merge the shard directories `dirs` into `out`.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<SweepSummary> {
    if dirs.is_empty() {
        return Err(Error::input(
            "command line",
            "DIR",
            "no shard directories given",
        ));
    }
    let shards: Vec<ShardDir> = dirs.iter().map(|d| read(d)).collect::<Result<_>>()?;
    check_shards(&shards)?;
    let d = &shards[0].summary.description;
    let (na, nm) = (d.axes.len(), d.measures.len());
    let mut rows: Vec<Option<Row>> = vec![None; d.points];
    for s in &shards {
        for (k, line) in s.lines.iter().enumerate() {
            let bad = |reason: String| {
                Error::input(
                    s.dir.join("points.csv").display().to_string(),
                    format!("line {}", k + 2),
                    reason,
                )
            };
            let row = Row::parse(line, na, nm).ok_or_else(|| bad("not a points.csv row".into()))?;
            let slot = rows
                .get_mut(row.point)
                .ok_or_else(|| bad(format!("point {} of a sweep of {}", row.point, d.points)))?;
            if slot.is_some() {
                return Err(bad(format!("point {} appears twice", row.point)));
            }
            *slot = Some(row);
        }
    }
    let missing = rows.iter().filter(|r| r.is_none()).count();
    if missing > 0 {
        return Err(Error::input(
            "command line",
            "DIR",
            format!("{missing} of {} points are in no shard", d.points),
        ));
    }
    let rows: Vec<Row> = rows.into_iter().flatten().collect();
    write_outputs(out, d, &shards[0].header, &rows, None)
}
