//! Resumable sweeps: every finished point is appended to a journal beside the output directory,
//! `.OUT.sweep-journal` (in OUT's parent), as it finishes. A sweep killed before it published
//! (SIGKILL included) leaves the journal; rerunning the same command reads it back, runs only
//! the points it lacks and publishes the whole table, equal to an uninterrupted run (apart from
//! `wall_seconds`, the one column that differs between any two runs). The journal is removed once
//! the output is published.
//!
//! Format: line 1 a JSON object naming the sweep (`inputs`: the hash of the sweep file, its
//! resolved scenario and method, [`super::Description::inputs`]; the shard; the header); then one
//! line per point, the JSON array of its `points.csv` fields. Only lines ended by a line break
//! count (a write cut by a kill is dropped and its point run again); a journal of other inputs,
//! another shard or another header is discarded whole, so rows of two sweeps are never mixed.
//! The journal is locked (`flock`) while the sweep runs: a second sweep into the same output
//! stops with exit 1.

use super::points::Row;
use super::{Shard, Sweep};
use crate::error::{Error, Result};
use crate::harness::files::read_bytes;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Largest journal read back (bytes); a larger one is refused, naming it.
pub const MAX_JOURNAL_BYTES: u64 = 1 << 30;

#[derive(Debug, Serialize, Deserialize, PartialEq)]
struct Head {
    journal: String,
    inputs: String,
    shard: Option<Shard>,
    header: String,
}

/// An open journal, locked for this process.
#[derive(Debug)]
pub struct Journal {
    path: PathBuf,
    file: Mutex<std::fs::File>,
    failed: Mutex<Option<Error>>,
}

/// Where the journal of output directory `out` is.
pub fn path_for(out: &Path) -> PathBuf {
    let name = out.file_name().unwrap_or_default().to_string_lossy();
    out.with_file_name(format!(".{name}.sweep-journal"))
}

impl Journal {
    /// Open (or create) the journal of `out` for `sweep` and `shard`; returns it with the rows
    /// of an earlier, interrupted run of the same sweep (point → row).
    pub fn open(
        out: &Path,
        sweep: &Sweep,
        shard: Option<Shard>,
    ) -> Result<(Journal, BTreeMap<usize, Row>)> {
        let path = path_for(out);
        if let Some(p) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(p).map_err(|e| Error::io(p, e))?;
        }
        let io = |e| Error::io(&path, e);
        let file = std::fs::OpenOptions::new()
            .read(true)
            .append(true)
            .create(true)
            .custom_flags(libc::O_NONBLOCK | libc::O_NOFOLLOW)
            .open(&path)
            .map_err(io)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                return Err(Error::Busy {
                    path: out.display().to_string(),
                })
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(io(e)),
        }
        let head = Head {
            journal: "hydroring sweep".into(),
            inputs: sweep.description.inputs.clone(),
            shard,
            header: sweep.header(),
        };
        let rows = read_rows(&path, &head, sweep, shard)?;
        if rows.is_none() {
            file.set_len(0).map_err(io)?;
            let line = serde_json::to_string(&head).expect("head serialises") + "\n";
            (&file).write_all(line.as_bytes()).map_err(io)?;
        }
        let j = Journal {
            path,
            file: Mutex::new(file),
            failed: Mutex::new(None),
        };
        Ok((j, rows.unwrap_or_default()))
    }

    /// Append `row` (one `write` of one line). A failed write is kept and returned by
    /// [`Journal::finish`].
    pub fn append(&self, row: &Row) {
        let line = serde_json::to_string(&row.fields()).expect("fields serialise") + "\n";
        let mut f = self.file.lock().unwrap_or_else(|e| e.into_inner());
        if let Err(e) = f.write_all(line.as_bytes()) {
            let mut failed = self.failed.lock().unwrap_or_else(|e| e.into_inner());
            failed.get_or_insert(Error::io(&self.path, e));
        }
    }

    /// The first failed append, if any.
    pub fn finish(&self) -> Result<()> {
        match self.failed.lock().unwrap_or_else(|e| e.into_inner()).take() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// Remove the journal (the output is published, or the sweep failed as bad input).
    pub fn remove(self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// The rows of the journal at `path` when it belongs to `head` (`None`: empty, or another
/// sweep's, to be started afresh).
fn read_rows(
    path: &Path,
    head: &Head,
    sweep: &Sweep,
    shard: Option<Shard>,
) -> Result<Option<BTreeMap<usize, Row>>> {
    let bytes = read_bytes(path, MAX_JOURNAL_BYTES)?;
    let text = String::from_utf8_lossy(&bytes);
    // Only lines ended by a line break: the last one may have been cut by a kill.
    let mut lines = text.split_inclusive('\n').filter(|l| l.ends_with('\n'));
    let Some(first) = lines.next() else {
        return Ok(None);
    };
    if serde_json::from_str::<Head>(first).ok().as_ref() != Some(head) {
        return Ok(None);
    }
    let (na, nm) = (sweep.axes.len(), sweep.description.measures.len());
    let wanted = |p: usize| p < sweep.len() && shard.is_none_or(|s| p % s.n == s.k - 1);
    let mut rows = BTreeMap::new();
    for l in lines {
        let Ok(fields) = serde_json::from_str::<Vec<String>>(l) else {
            continue;
        };
        let Some(row) = Row::from_fields(&fields, na, nm) else {
            continue;
        };
        // The cells must be the sweep's own (the inputs hash already says so).
        if wanted(row.point) && row.cells == sweep.cells(row.point) {
            rows.entry(row.point).or_insert(row);
        }
    }
    Ok(Some(rows))
}
