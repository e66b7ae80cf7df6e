//! The files of `hydroring run`: `DIR/trajectory.csv` (one row per output sample) and
//! `DIR/summary.json`, written whole or not at all (columns: `docs/interface.md`).

use super::RunResult;
use crate::error::Result;
use crate::harness::files::{io_error, stage};
use crate::model::{Invariants, Observation, RingKind};
use std::path::Path;

/// Column names of `trajectory.csv` for a ring.
pub fn csv_columns(kind: RingKind, n: usize) -> Vec<String> {
    let mut q: Vec<String> = Vec::new();
    if kind == RingKind::Free {
        q.push("x0".into());
        q.push("y0".into());
    }
    q.extend((1..=n).map(|i| format!("theta{i}")));
    let mut cols = vec!["t".to_string()];
    cols.extend(q.iter().cloned());
    cols.extend(q.iter().map(|c| format!("{c}_dot")));
    let inv = |pre: &str| -> Vec<String> {
        let mut v = vec![format!("E{pre}"), format!("h{pre}")];
        if kind == RingKind::Free {
            v.push(format!("px{pre}"));
            v.push(format!("py{pre}"));
        }
        v
    };
    cols.extend(inv(""));
    cols.extend(inv("_body"));
    cols.extend(["com_x", "com_y", "ring_x", "ring_y"].map(String::from));
    cols
}

/// The values of one `trajectory.csv` row, in the order of [`csv_columns`].
pub fn observation_row(t: f64, o: &Observation) -> Vec<f64> {
    observation_values(t, o).collect()
}

/// [`observation_row`] without collecting it (the CSV writer formats straight from it).
fn observation_values(t: f64, o: &Observation) -> impl Iterator<Item = f64> + '_ {
    let inv = |i: &Invariants| [i.energy, i.h].into_iter().chain(i.px).chain(i.py);
    std::iter::once(t)
        .chain(o.q.iter().copied())
        .chain(o.qdot.iter().copied())
        .chain(inv(&o.total))
        .chain(inv(&o.body))
        .chain(o.centre_of_mass)
        .chain(o.ring_centre)
}

/// The trajectory as CSV text (header row, one row per sample).
pub fn trajectory_csv(r: &RunResult) -> String {
    let ring = &r.spec.scenario.ring;
    let header = csv_columns(ring.kind, ring.n);
    // At most 24 bytes a field (shortest round-trip form, sign, exponent, comma): one allocation.
    let mut s = String::with_capacity((r.output.samples.len() + 1) * header.len() * 24);
    s.push_str(&header.join(","));
    s.push('\n');
    for smp in &r.output.samples {
        super::csv::push_row(&mut s, observation_values(smp.t, &smp.obs));
    }
    s
}

/// Write `DIR/trajectory.csv` and `DIR/summary.json`, both or neither: both are written whole
/// to temporary files first (one fsync, of the trajectory), then renamed into place; if the
/// second rename fails the first file is removed again.
pub fn write_outputs(dir: &Path, r: &RunResult) -> Result<()> {
    let io = |e| io_error(dir, e);
    std::fs::create_dir_all(dir).map_err(io)?;
    let csv = trajectory_csv(r);
    let json = serde_json::to_string_pretty(&r.summary).expect("summary serialises") + "\n";
    let (a, b) = (dir.join("trajectory.csv"), dir.join("summary.json"));
    let ta = stage(&a, csv.as_bytes(), true)?;
    let tb = match stage(&b, json.as_bytes(), false) {
        Ok(t) => t,
        Err(e) => {
            let _ = std::fs::remove_file(&ta);
            return Err(e);
        }
    };
    std::fs::rename(&ta, &a).map_err(io)?;
    if let Err(e) = std::fs::rename(&tb, &b) {
        let _ = std::fs::remove_file(&a);
        let _ = std::fs::remove_file(&tb);
        return Err(io(e));
    }
    Ok(())
}
