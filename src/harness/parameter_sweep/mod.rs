//! Parameter sweeps (`hydroring sweep SWEEP.toml`): one base scenario and method, axes over any
//! of their keys, measures recorded per point, points run in parallel on all cores.
//!
//! A sweep file (paths relative to it):
//! ```toml
//! title = "Shape-driven displacement of the fig. 5 ring"
//! scenario = "../figures/fig05.toml"
//! variant = "coupled"                      # default coupled
//! measures = ["shape_displacement", "max_energy_error"]
//! [method]                                 # method-file fields; `file` loads one first
//! file = "../../methods/rk45.toml"
//! rtol = 1e-8
//! [axes]                                   # first axis varies slowest; see [`axes`]
//! system.epsilon = { from = 0.3, to = 0.6, steps = 7 }
//! "system.springs[2]" = [10, 30, 100]
//! ```
//! Output ([`write_outputs`]): `points.csv` (see [`points`]), `summary.json` ([`SweepSummary`])
//! and, for one or two axes of more than one value, `MEASURE.svg` per measure (a line or a heat
//! map, [`plot`]). A point whose runs fail is a row with its [`Status`]; a sweep all of whose
//! points are invalid is bad input. `--shard K/N` ([`Shard`]) runs every N-th point; [`merge`]
//! joins the shards into the same `points.csv` as one unsharded run.

pub mod axes;
pub mod merge;
pub mod plot;
pub mod points;
pub mod shard;

pub use axes::{Axis, AxisInfo, Target};
pub use points::{Cost, Measure, Row, Status};
pub use shard::Shard;

use super::method::method_from_table;
use super::publish::Staging;
use super::run::progress::BatchProgress;
use super::run::{execute, RunResult, RunSpec};
use super::scenario::Scenario;
use crate::error::{Error, Result};
use crate::integrators::MethodConfig;
use crate::model::{LockedMomentum, Variant};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Largest number of points of one sweep.
pub const MAX_POINTS: usize = 10_000_000;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSweep {
    title: Option<String>,
    scenario: String,
    variant: Option<Variant>,
    measures: Vec<String>,
    method: Option<toml::Table>,
    axes: toml::Table,
}

/// What a sweep is, as recorded in its `summary.json` (shards of one sweep have equal ones).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Description {
    /// Title of the plots (default the base scenario's name).
    pub title: String,
    /// The sweep file as given.
    pub sweep: String,
    /// The base scenario file.
    pub scenario: String,
    /// Variant of every point's run.
    pub variant: Variant,
    /// The base method (before method axes).
    pub method: MethodConfig,
    /// Measures recorded per point, in column order.
    pub measures: Vec<Measure>,
    /// The axes, first varying slowest.
    pub axes: Vec<AxisInfo>,
    /// Number of points of the whole sweep (all shards).
    pub points: usize,
}

/// A loaded sweep file.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The sweep file.
    pub path: PathBuf,
    /// What the sweep is (its `summary.json` description).
    pub description: Description,
    /// Variant of every point's run.
    pub variant: Variant,
    /// The axes, first varying slowest.
    pub axes: Vec<Axis>,
    scenario_path: PathBuf,
    /// The base scenario's table with its `base` chain merged.
    scenario: toml::Table,
    method: toml::Table,
}

fn relative(to: &Path, p: &str) -> PathBuf {
    to.parent().unwrap_or(Path::new(".")).join(p)
}

/// The method of a point: `table` holds method-file fields (`name` defaults to the integrator);
/// errors name the sweep file and the key under `method.`.
fn method_of(table: toml::Table, file: &str) -> Result<MethodConfig> {
    let name = match table.get("integrator").and_then(|v| v.as_str()) {
        Some(k) => k.to_string(),
        None => String::new(),
    };
    method_from_table(table, file, &name).map_err(|e| match e {
        Error::Input { file, key, reason } if key != "toml" => {
            Error::input(file, format!("method.{key}"), reason)
        }
        e => e,
    })
}

/// The `[method]` table: the fields of `file` (if given) overridden by the others.
fn method_table(raw: Option<toml::Table>, path: &Path, file: &str) -> Result<toml::Table> {
    let mut t = raw.unwrap_or_default();
    let Some(f) = t.remove("file") else {
        if !t.contains_key("integrator") {
            t.insert("integrator".into(), "rk45".into());
        }
        return Ok(t);
    };
    let f = f
        .as_str()
        .ok_or_else(|| Error::input(file, "method.file", "expected a path"))?;
    let base = super::method::load_method(&relative(path, f))?;
    let mut merged =
        toml::Table::try_from(&base).map_err(|e| Error::input(file, "method", e.to_string()))?;
    merged.extend(t);
    Ok(merged)
}

impl Sweep {
    /// Read and check a sweep file: its scenario, method, measures and axis keys.
    pub fn load(path: impl AsRef<Path>) -> Result<Sweep> {
        let path = path.as_ref();
        let file = path.display().to_string();
        let raw: RawSweep = super::files::read_toml(path)?;
        let scenario_path = relative(path, &raw.scenario);
        let base = Scenario::load(&scenario_path)
            .map_err(|e| Error::input(&file, "scenario", e.to_string()))?;
        let mut scenario = super::scenario::read_resolved(&scenario_path)?;
        scenario.remove("base");
        let method = method_table(raw.method, path, &file)?;
        let base_method = method_of(method.clone(), &file)?;
        let variant = raw.variant.unwrap_or(Variant::Coupled);
        let measures = parse_measures(&raw.measures, variant, &file)?;
        let axes = Axis::parse_all(&raw.axes, &file)?;
        let points = axes
            .iter()
            .try_fold(1usize, |n, a| n.checked_mul(a.values.len()))
            .filter(|&n| n <= MAX_POINTS)
            .ok_or_else(|| Error::input(&file, "axes", format!("more than {MAX_POINTS} points")))?;
        let description = Description {
            title: raw.title.unwrap_or_else(|| base.name.clone()),
            sweep: file,
            scenario: scenario_path.display().to_string(),
            variant,
            method: base_method,
            measures,
            axes: axes.iter().map(Axis::info).collect(),
            points,
        };
        Ok(Sweep {
            path: path.to_path_buf(),
            description,
            variant,
            axes,
            scenario_path,
            scenario,
            method,
        })
    }

    /// Number of points (all shards).
    pub fn len(&self) -> usize {
        self.description.points
    }

    /// Whether it has no points.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The header line of `points.csv`.
    pub fn header(&self) -> String {
        let keys: Vec<String> = self.axes.iter().map(|a| a.key.text.clone()).collect();
        points::header(&keys, &self.description.measures)
    }

    /// The run of point `i`: the base scenario and method with every axis set to its value.
    pub fn spec(&self, i: usize) -> Result<RunSpec> {
        let lens: Vec<usize> = self.axes.iter().map(|a| a.values.len()).collect();
        let mut sc = self.scenario.clone();
        let mut me = self.method.clone();
        let sfile = self.scenario_path.display().to_string();
        for (a, k) in self.axes.iter().zip(axes::coordinates(&lens, i)) {
            let v = a.values[k].clone();
            match a.key.target {
                Target::Scenario => a.key.set(&mut sc, v, &sfile)?,
                Target::Method => a.key.set(&mut me, v, &self.description.sweep)?,
            }
        }
        let scenario = Scenario::from_table(sc, &self.scenario_path)?;
        let method = method_of(me, &self.description.sweep)?;
        Ok(RunSpec::new(scenario, method, self.variant))
    }

    /// The cells of point `i`'s axis values.
    fn cells(&self, i: usize) -> Vec<String> {
        let lens: Vec<usize> = self.axes.iter().map(|a| a.values.len()).collect();
        let info = &self.description.axes;
        axes::coordinates(&lens, i)
            .into_iter()
            .zip(info)
            .map(|(k, a)| a.cells[k].clone())
            .collect()
    }

    /// Run point `i` (its run, plus the locked run when a measure needs it) into its row.
    pub fn run_point(&self, i: usize) -> Row {
        let mut cost = Cost::default();
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            self.measure_point(i, &mut cost)
        }))
        .unwrap_or_else(|p| {
            let what = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown".into());
            Err(Error::NonFinite {
                t: f64::NAN,
                what: format!("panic: {what}"),
            })
        });
        let n = self.description.measures.len();
        let (status, measures, message) = match outcome {
            Ok(v) => (Status::Ok, v.into_iter().map(Some).collect(), String::new()),
            Err(e) => (Status::of(&e), vec![None; n], e.to_string()),
        };
        Row {
            point: i,
            cells: self.cells(i),
            status,
            measures,
            cost,
            message,
        }
    }

    fn measure_point(&self, i: usize, cost: &mut Cost) -> Result<Vec<f64>> {
        let spec = self.spec(i)?;
        let run = execute(&spec)?;
        cost.add(&run);
        let measures = &self.description.measures;
        let locked: Option<RunResult> = if measures.iter().any(|m| m.needs_locked()) {
            let mut s = spec.clone();
            s.variant = Variant::Locked;
            s.locked_momentum = LockedMomentum::Total;
            let l = execute(&s)?;
            cost.add(&l);
            Some(l)
        } else {
            None
        };
        measures
            .iter()
            .map(|m| {
                let v = m.value(&run, locked.as_ref());
                if v.is_finite() {
                    Ok(v)
                } else {
                    Err(Error::NonFinite {
                        t: spec.t_end,
                        what: format!("measure {}", m.name()),
                    })
                }
            })
            .collect()
    }

    /// Run the points of `shard` (all when `None`) in parallel, in point order; a progress bar
    /// on standard error when it is a terminal and `progress` is set.
    pub fn run(&self, shard: Option<Shard>, progress: bool) -> Result<Vec<Row>> {
        let indices = Shard::select(shard, self.len());
        let pb = BatchProgress::named("sweep", "points", indices.len() as u64, progress);
        let rows: Vec<Row> = indices
            .par_iter()
            .with_max_len(1)
            .map(|&i| {
                let r = self.run_point(i);
                pb.done(r.status.name());
                r
            })
            .collect();
        pb.finish();
        if let Some(first) = rows.first() {
            if rows.iter().all(|r| r.status == Status::Invalid) {
                return Err(Error::input(
                    &self.description.sweep,
                    "axes",
                    format!(
                        "every point is invalid; point {}: {}",
                        first.point, first.message
                    ),
                ));
            }
        }
        Ok(rows)
    }
}

fn parse_measures(names: &[String], variant: Variant, file: &str) -> Result<Vec<Measure>> {
    if names.is_empty() {
        return Err(Error::input(file, "measures", "need at least one measure"));
    }
    let known: Vec<&str> = Measure::ALL.iter().map(|m| m.name()).collect();
    names
        .iter()
        .map(|s| {
            let m = Measure::parse(s).ok_or_else(|| {
                Error::input(
                    file,
                    "measures",
                    format!("unknown measure {s:?} (known: {})", known.join(", ")),
                )
            })?;
            if m.needs_locked() && variant != Variant::Coupled {
                return Err(Error::input(
                    file,
                    "measures",
                    format!("{s} compares the coupled ring with the locked one: needs variant = \"coupled\""),
                ));
            }
            Ok(m)
        })
        .collect()
}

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

/// The text of `points.csv`: `header` and one line per row.
pub fn points_csv(header: &str, rows: &[Row]) -> String {
    let mut csv = String::from(header);
    csv.push('\n');
    for r in rows {
        csv.push_str(&r.csv_line());
        csv.push('\n');
    }
    csv
}

/// Write `DIR/points.csv`, `DIR/summary.json` and (for a whole sweep) the SVGs of `rows`,
/// published together ([`Staging`]: a reader sees the old set or the new one; `DIR` may hold
/// nothing else but SVGs of an earlier sweep).
pub fn write_outputs(
    dir: &Path,
    d: &Description,
    header: &str,
    rows: &[Row],
    shard: Option<Shard>,
) -> Result<SweepSummary> {
    let staging = Staging::new(dir)?;
    let svgs = match shard {
        Some(_) => Vec::new(),
        None => plot::write_all(staging.path(), d, rows)?,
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
    let old_svg = |p: &Path| p.is_file() && p.extension().is_some_and(|x| x == "svg");
    staging.publish(&old_svg)?;
    Ok(summary)
}
