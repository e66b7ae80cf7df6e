//! `hydroring sweep merge DIR… --out DIR`: join the shards of one sweep into the `points.csv`,
//! `summary.json` and SVGs of one unsharded run (the same rows in the same order, the same
//! bytes apart from `wall_seconds`).
//!
//! Every file is read through the bounded, regular-file-only reader of every input
//! ([`crate::harness::files::read_bytes`]: `summary.json` at most [`MAX_SUMMARY_BYTES`],
//! `points.csv` at most [`MAX_POINTS_BYTES`]), and every shard is validated against its sweep
//! before anything is allocated for the merged table: its description is the first shard's
//! (the same sweep, hence the same hash of its inputs), its `points` is the product of its
//! axes' lengths (at most [`super::MAX_POINTS`]), `K/N` has one N ≤ `points` for all, every K
//! exactly once, its `rows` is the number of points of shard K and its `points.csv` holds
//! exactly those points, once each, under the sweep's header. A disagreement is exit 2 naming
//! the directory (or its file) and what disagrees.

use super::points::{header_fields, records, Row};
use super::{write_outputs, Description, Shard, SweepSummary, MAX_POINTS};
use crate::error::{Error, Result};
use crate::harness::files::read_bytes;
use std::path::{Path, PathBuf};

/// Largest shard `summary.json` read (bytes).
pub const MAX_SUMMARY_BYTES: u64 = 64 << 20;
/// Largest shard `points.csv` read (bytes; about 10⁷ rows of a small sweep).
pub const MAX_POINTS_BYTES: u64 = 1 << 30;

struct ShardDir {
    summary: SweepSummary,
    shard: Shard,
    rows: Vec<Row>,
    dir: PathBuf,
}

fn text(path: &Path, limit: u64) -> Result<String> {
    String::from_utf8(read_bytes(path, limit)?).map_err(|e| Error::Io {
        path: path.display().to_string(),
        reason: format!("not UTF-8 text: {e}"),
    })
}

/// Check a description read from `file`: its point count is its axes' product.
fn check_description(d: &Description, file: &str) -> Result<()> {
    let product = d
        .axes
        .iter()
        .try_fold(1usize, |n, a| n.checked_mul(a.cells.len()))
        .filter(|&n| n <= MAX_POINTS);
    if product != Some(d.points) || d.points == 0 {
        return Err(Error::input(
            file,
            "description.points",
            format!(
                "{} points, but its axes make {} (at most {MAX_POINTS})",
                d.points,
                product.map_or("more".into(), |n| n.to_string())
            ),
        ));
    }
    Ok(())
}

fn read(dir: &Path) -> Result<ShardDir> {
    let sp = dir.join("summary.json");
    let sfile = sp.display().to_string();
    let summary: SweepSummary = serde_json::from_str(&text(&sp, MAX_SUMMARY_BYTES)?)
        .map_err(|e| Error::input(&sfile, "summary", format!("not a sweep summary: {e}")))?;
    let d = &summary.description;
    check_description(d, &sfile)?;
    let shard = summary
        .shard
        .ok_or_else(|| Error::input(&sfile, "shard", "not a shard (no --shard)"))?;
    shard.check(d.points, &sfile, "shard")?;
    if summary.rows != shard.count(d.points) {
        return Err(Error::input(
            &sfile,
            "rows",
            format!(
                "{} rows, but shard {shard} of {} points has {}",
                summary.rows,
                d.points,
                shard.count(d.points)
            ),
        ));
    }
    let cp = dir.join("points.csv");
    let rows = read_points(&cp, d, shard)?;
    Ok(ShardDir {
        summary,
        shard,
        rows,
        dir: dir.to_path_buf(),
    })
}

/// The rows of a shard's `points.csv`: the sweep's header, then exactly the points of `shard`.
fn read_points(cp: &Path, d: &Description, shard: Shard) -> Result<Vec<Row>> {
    let cfile = cp.display().to_string();
    let recs = records(&text(cp, MAX_POINTS_BYTES)?)
        .map_err(|e| Error::input(&cfile, "csv", format!("not CSV: {e}")))?;
    let keys: Vec<String> = d.axes.iter().map(|a| a.key.clone()).collect();
    if recs.first() != Some(&header_fields(&keys, &d.measures)) {
        return Err(Error::input(
            &cfile,
            "header",
            "not the header of the sweep its summary.json describes",
        ));
    }
    let (na, nm) = (d.axes.len(), d.measures.len());
    let expected = Shard::select(Some(shard), d.points);
    if recs.len() - 1 != expected.len() {
        return Err(Error::input(
            &cfile,
            "rows",
            format!(
                "{} rows, but shard {shard} of {} points has {}",
                recs.len() - 1,
                d.points,
                expected.len()
            ),
        ));
    }
    recs[1..]
        .iter()
        .zip(expected)
        .enumerate()
        .map(|(k, (f, want))| {
            let bad = |reason: String| Error::input(&cfile, format!("record {}", k + 2), reason);
            let row =
                Row::from_fields(f, na, nm).ok_or_else(|| bad("not a points.csv row".into()))?;
            if row.point != want {
                return Err(bad(format!(
                    "point {}, expected point {want} (shard {shard}: points i with i mod {} = {})",
                    row.point,
                    shard.n,
                    shard.k - 1
                )));
            }
            Ok(row)
        })
        .collect()
}

fn check_shards(shards: &[ShardDir]) -> Result<()> {
    let first = &shards[0];
    let name = |s: &ShardDir| s.dir.display().to_string();
    let n = first.shard.n;
    let mut seen: Vec<Option<&Path>> = vec![None; n];
    for s in shards {
        let (a, b) = (&first.summary.description, &s.summary.description);
        if a.inputs != b.inputs {
            return Err(Error::input(
                name(s),
                "description.inputs",
                format!(
                    "inputs hash {} differs from {}'s {}: the sweep file, its scenario or its \
                     method changed between the shards",
                    b.inputs,
                    name(first),
                    a.inputs
                ),
            ));
        }
        if a != b {
            return Err(Error::input(
                name(s),
                "description",
                format!("a shard of another sweep than {}", name(first)),
            ));
        }
        if s.shard.n != n {
            return Err(Error::input(
                name(s),
                "shard",
                format!("shard {}, but {} is a shard of {n}", s.shard, name(first)),
            ));
        }
        if let Some(other) = seen[s.shard.k - 1] {
            return Err(Error::input(
                name(s),
                "shard",
                format!("shard {} given twice (also {})", s.shard, other.display()),
            ));
        }
        seen[s.shard.k - 1] = Some(&s.dir);
    }
    let missing: Vec<String> = (1..=n)
        .filter(|&k| seen[k - 1].is_none())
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
    super::check_out(out)?;
    let shards: Vec<ShardDir> = dirs.iter().map(|d| read(d)).collect::<Result<_>>()?;
    check_shards(&shards)?;
    let d = shards[0].summary.description.clone();
    let keys: Vec<String> = d.axes.iter().map(|a| a.key.clone()).collect();
    let header = super::points::header(&keys, &d.measures);
    // Every shard holds exactly its points, every shard is there once: the union is 0..points.
    let mut rows: Vec<Row> = shards.into_iter().flat_map(|s| s.rows).collect();
    rows.sort_by_key(|r| r.point);
    write_outputs(out, &d, &header, &rows, None)
}
