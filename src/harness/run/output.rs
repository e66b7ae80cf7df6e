//! The files of `hydroring run`: `DIR/trajectory.csv` (one row per output sample) and
//! `DIR/summary.json`, written whole or not at all (columns: `docs/interface.md`).

use super::RunResult;
use crate::error::Result;
use crate::harness::files::{io_error, stage};
use crate::model::{Observation, RingKind};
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

fn csv_row(t: f64, o: &Observation, out: &mut String) {
    super::csv::push_row(out, observation_row(t, o));
}

/// The values of one `trajectory.csv` row, in the order of [`csv_columns`].
pub fn observation_row(t: f64, o: &Observation) -> Vec<f64> {
    let mut vals = vec![t];
    vals.extend(&o.q);
    vals.extend(&o.qdot);
    for inv in [&o.total, &o.body] {
        vals.push(inv.energy);
        vals.push(inv.h);
        vals.extend(inv.px);
        vals.extend(inv.py);
    }
    vals.extend(o.centre_of_mass);
    vals.extend(o.ring_centre);
    vals
}

/// The trajectory as CSV text (header row, one row per sample).
pub fn trajectory_csv(r: &RunResult) -> String {
    let ring = &r.spec.scenario.ring;
    let mut s = csv_columns(ring.kind, ring.n).join(",");
    s.push('\n');
    for smp in &r.output.samples {
        csv_row(smp.t, &smp.obs, &mut s);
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
