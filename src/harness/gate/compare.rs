//! Comparison of a gated metric with its theory threshold and its baseline, the baselines file
//! (`validation/baselines.toml`, read and `--bless`-written), and the gate table.

use super::config::Regression;
use super::metrics::Metric;
use crate::error::{Error, Result};
use crate::harness::files::{read_toml, stage};
use crate::harness::publish::lock;
use std::collections::BTreeMap;
use std::path::Path;

/// Gate id → metric name → baseline value.
pub type Baselines = BTreeMap<String, BTreeMap<String, f64>>;

/// One row of the gate table.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Gate id.
    pub gate: String,
    /// Metric name (`run` for a failed run).
    pub metric: String,
    /// The measured value.
    pub value: Option<f64>,
    /// Theory threshold.
    pub threshold: Option<f64>,
    /// Committed baseline.
    pub baseline: Option<f64>,
    /// `factor · baseline + floor` (or `cost_factor · baseline`).
    pub limit: Option<f64>,
    /// Whether the row passes.
    pub ok: bool,
    /// `ok`, `VIOLATION: …`, `REGRESSION: …`, `NO BASELINE …`.
    pub verdict: String,
}

/// The baselines of `path` (none when the file does not exist).
pub fn read_baselines(path: &Path) -> Result<Baselines> {
    if !path.exists() {
        return Ok(Baselines::new());
    }
    let b: Baselines = read_toml(path)?;
    for (id, metrics) in &b {
        if let Some((m, v)) = metrics.iter().find(|(_, v)| !v.is_finite()) {
            return Err(Error::input(
                path.display().to_string(),
                format!("{id}.{m}"),
                format!("a baseline must be finite, got {v}"),
            ));
        }
    }
    Ok(b)
}

/// Judge `value` of metric `m`: `(ok, verdict, note)`.
pub fn judge(
    m: Metric,
    threshold: Option<f64>,
    value: Option<f64>,
    baseline: Option<f64>,
    reg: &Regression,
    bless: bool,
) -> (bool, String, Option<String>) {
    let limit = limit(m, baseline, reg);
    let v = match value {
        None => {
            return (
                false,
                "VIOLATION: metric undefined for this run".into(),
                None,
            )
        }
        Some(v) if !v.is_finite() => return (false, "VIOLATION: not finite".into(), None),
        Some(v) => v,
    };
    if threshold.is_some_and(|t| v > t) {
        return (false, "VIOLATION: above threshold".into(), None);
    }
    if !bless && limit.is_some_and(|l| v > l) {
        return (false, "REGRESSION: above baseline limit".into(), None);
    }
    if !bless && baseline.is_none() {
        return (false, "NO BASELINE (run --bless)".into(), None);
    }
    let note = baseline
        .filter(|&b| !bless && !m.is_cost() && v * reg.factor + reg.floor < b)
        .map(|b| {
            format!(
                "{m}: {v:.3e} is more than {}× better than the baseline {b:.3e} (consider --bless)",
                reg.factor
            )
        });
    (
        true,
        if bless {
            "ok (blessed)".into()
        } else {
            "ok".into()
        },
        note,
    )
}

/// The regression limit of a baseline.
pub fn limit(m: Metric, baseline: Option<f64>, reg: &Regression) -> Option<f64> {
    baseline.map(|b| {
        if m.is_cost() {
            reg.cost_factor * b
        } else {
            reg.factor * b + reg.floor
        }
    })
}

/// A TOML table key: bare when it can be, quoted otherwise.
fn toml_key(k: &str) -> String {
    if !k.is_empty()
        && k.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        k.to_string()
    } else {
        format!("{k:?}")
    }
}

/// Write `baselines` to `path`.
pub fn write_baselines(path: &Path, baselines: &Baselines) -> Result<()> {
    let mut text = String::from(
        "# Baselines of `hydroring gate`: the gated metrics as the code computed them when blessed.\n\
         # Written by `hydroring gate --bless`; do not edit by hand (thresholds live in gates.toml).\n\n",
    );
    for (id, metrics) in baselines {
        text.push_str(&format!("[{}]\n", toml_key(id)));
        for (m, v) in metrics {
            let num = if v.fract() == 0.0 && v.abs() < 1e15 {
                format!("{v:.1}")
            } else {
                format!("{v:e}")
            };
            text.push_str(&format!("{m} = {num}\n"));
        }
        text.push('\n');
    }
    // Read what was staged back before it replaces the old file: it must parse and hold
    // exactly these values.
    let tmp = stage(path, text.as_bytes(), true)?;
    let back = read_baselines(tmp.path())?;
    if &back != baselines {
        return Err(Error::Io {
            path: path.display().to_string(),
            reason: "the baselines written do not read back as blessed (nothing replaced)".into(),
        });
    }
    let _lock = if path.exists() {
        Some(lock(path)?)
    } else {
        None
    };
    tmp.rename_to(path)
}

fn fmt(x: Option<f64>) -> String {
    match x {
        None => "—".into(),
        Some(v) if v.fract() == 0.0 && v.abs() < 1e9 => format!("{v:.0}"),
        Some(v) => format!("{v:.3e}"),
    }
}

/// The gate table as text (one row per gate × metric).
pub fn table(rows: &[Row]) -> String {
    let head = [
        "gate",
        "metric",
        "value",
        "threshold",
        "baseline",
        "limit",
        "verdict",
    ];
    let cells: Vec<[String; 7]> = rows
        .iter()
        .map(|r| {
            [
                r.gate.clone(),
                r.metric.clone(),
                fmt(r.value),
                fmt(r.threshold),
                fmt(r.baseline),
                fmt(r.limit),
                r.verdict.clone(),
            ]
        })
        .collect();
    let mut w = head.map(|h| h.chars().count());
    for r in &cells {
        for (k, c) in r.iter().enumerate() {
            w[k] = w[k].max(c.chars().count());
        }
    }
    let line = |cells: &[String]| -> String {
        cells
            .iter()
            .enumerate()
            .map(|(k, c)| {
                if k == cells.len() - 1 {
                    c.clone()
                } else {
                    format!("{c}{}", " ".repeat(w[k] - c.chars().count()))
                }
            })
            .collect::<Vec<_>>()
            .join("  ")
    };
    let mut s = line(&head.map(String::from));
    s.push('\n');
    s.push_str(&"-".repeat(w.iter().sum::<usize>() + 2 * (w.len() - 1)));
    s.push('\n');
    for r in &cells {
        s.push_str(&line(r));
        s.push('\n');
    }
    s
}
