//! The files of `hydroring run`: `DIR/trajectory.csv` (one row per output sample) and
//! `DIR/summary.json`, written whole or not at all (columns: `docs/interface.md`).

use super::RunResult;
use crate::error::{Error, Result};
use crate::harness::publish::Staging;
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

/// Column names of `trajectory.csv` for a scenario: [`csv_columns`] for one ring, the
/// per-ring columns of [`super::rings_output`] for `[[rings]]`.
pub fn scenario_columns(sc: &crate::harness::Scenario) -> Vec<String> {
    match sc.has_rings() {
        false => csv_columns(sc.ring.kind, sc.ring.n),
        true => super::rings_output::columns(&sc.rings),
    }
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
    let mut header = scenario_columns(&r.spec.scenario);
    let work = r.gait.as_ref().map(|g| &g.work);
    if work.is_some() {
        header.push("W".into());
    }
    // At most 24 bytes a field (shortest round-trip form, sign, exponent, comma): one allocation.
    let mut s = String::with_capacity((r.output.samples.len() + 1) * header.len() * 24);
    s.push_str(&header.join(","));
    s.push('\n');
    for (k, smp) in r.output.samples.iter().enumerate() {
        let w = work.map(|w| w[k.min(w.len() - 1)]);
        match smp.obs.rings.is_empty() {
            true => super::csv::push_row(&mut s, observation_values(smp.t, &smp.obs).chain(w)),
            false => super::csv::push_row(&mut s, super::rings_output::row(smp.t, &smp.obs)),
        }
    }
    s
}

/// `summary.json` as written by `run` (and printed by `run --json`): the summary with the
/// method's properties under `method.properties` ([`crate::integrators::properties`]; omitted
/// for a method written in Rust, which states none, and if they cannot be computed).
pub fn summary_json(s: &super::Summary) -> serde_json::Value {
    let mut v = serde_json::to_value(s).expect("summary serialises");
    let properties = match &s.method {
        crate::integrators::MethodRecord::File(m) => m.properties().ok(),
        crate::integrators::MethodRecord::Code { .. } => None,
    };
    if let (Some(m), Some(p)) = (v.get_mut("method"), properties) {
        if let Some(m) = m.as_object_mut() {
            m.insert(
                "properties".into(),
                serde_json::to_value(p).expect("serialises"),
            );
        }
    }
    v
}

/// Write `DIR/trajectory.csv` and `DIR/summary.json`, both or neither, published together
/// ([`Staging`]: a reader sees the old pair or the new pair; one fsync, of the trajectory).
/// `DIR` may hold nothing else.
pub fn write_outputs(dir: &Path, r: &RunResult) -> Result<()> {
    let csv = trajectory_csv(r);
    let json = serde_json::to_string_pretty(&summary_json(&r.summary)).map_err(|e| Error::Io {
        path: dir.join("summary.json").display().to_string(),
        reason: e.to_string(),
    })? + "\n";
    let staging = Staging::new(dir)?;
    staging.write("trajectory.csv", csv.as_bytes(), true)?;
    staging.write("summary.json", json.as_bytes(), false)?;
    staging.publish(&|_| false)
}
