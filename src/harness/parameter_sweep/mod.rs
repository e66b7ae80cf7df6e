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
pub mod journal;
pub mod merge;
pub mod output;
pub mod plot;
pub mod points;
pub mod shard;
pub mod ship;
pub mod sources;

pub use axes::{Axis, AxisInfo, Target};
pub use output::{check_out, points_csv, write_outputs, MeasureRange, SweepSummary};
pub use points::{Cost, Measure, Row, Status};
pub use shard::Shard;

use super::method::method_from_table;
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
    /// FNV-1a 64 hash (16 hex digits) of the sweep file's bytes, the base scenario's table
    /// (its `base` chain merged), the method table and, if any, the `energy_from` files'
    /// tables ([`sources`]): shards and journals of one sweep have equal ones, an edit of any of
    /// those files between them changes it.
    pub inputs: String,
}

/// The FNV-1a 64 hash of `parts` (each followed by a zero byte), as 16 hex digits.
pub fn fnv1a(parts: &[&[u8]]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in parts.iter().flat_map(|p| p.iter().chain(&[0u8])) {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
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
    /// The `energy_from` files of the scenario and the axes, read once ([`sources`]).
    energy_sources: super::scenario::Sources,
    /// Stops every point's runs when set ([`crate::harness::limits::Cancel`]).
    pub cancel: Option<crate::harness::limits::Cancel>,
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
        let text = super::files::read_text(path)?;
        super::files::parse_table(&text, &file)?;
        let raw: RawSweep =
            toml::from_str(&text).map_err(|e| super::files::toml_error(&file, e))?;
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
        let energy_sources = sources::energy_sources(&scenario, &scenario_path, &axes, &file)?;
        let (scenario_text, method_text) = (scenario.to_string(), method.to_string());
        let mut parts = vec![
            text.as_bytes(),
            scenario_text.as_bytes(),
            method_text.as_bytes(),
        ];
        let energy_text = sources::sources_text(&energy_sources);
        if !energy_text.is_empty() {
            parts.push(energy_text.as_bytes());
        }
        let inputs = fnv1a(&parts);
        let description = Description {
            title: raw.title.unwrap_or_else(|| base.name.clone()),
            sweep: file,
            scenario: scenario_path.display().to_string(),
            variant,
            method: base_method,
            measures,
            axes: axes.iter().map(Axis::info).collect(),
            points,
            inputs,
        };
        Ok(Sweep {
            path: path.to_path_buf(),
            description,
            variant,
            axes,
            scenario_path,
            scenario,
            method,
            energy_sources,
            cancel: None,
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
        let scenario = Scenario::from_table_with(sc, &self.scenario_path, &self.energy_sources)?;
        let method = method_of(me, &self.description.sweep)?;
        let mut spec = RunSpec::new(scenario, method, self.variant);
        spec.cancel = self.cancel.clone();
        Ok(spec)
    }

    /// The cells of point `i`'s axis values.
    pub fn cells(&self, i: usize) -> Vec<String> {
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
        if self.cancel.as_ref().is_some_and(|c| c.is_cancelled()) {
            return Err(Error::Stopped {
                t: 0.0,
                t_end: f64::NAN,
                reason: "interrupted before the point started".into(),
            });
        }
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
        self.run_rows(shard, Default::default(), progress, &|_| {})
    }

    /// Run `shard` of the sweep into the output directory `out` and publish it, resumably
    /// ([`journal`]): `out` is checked before any work ([`check_out`]), the rows of an earlier,
    /// interrupted run of the same command are reused and only the missing points run.
    pub fn run_into(
        &self,
        out: &Path,
        shard: Option<Shard>,
        progress: bool,
    ) -> Result<SweepSummary> {
        check_out(out)?;
        if let Some(s) = shard {
            s.check(self.len(), "command line", "--shard")?;
        }
        let (j, done) = journal::Journal::open(out, self, shard)?;
        let rows = match self.run_rows(shard, done, progress, &|r| j.append(r)) {
            Ok(rows) => rows,
            Err(e) => {
                j.remove();
                return Err(e);
            }
        };
        j.finish()?;
        let summary = write_outputs(out, &self.description, &self.header(), &rows, shard)?;
        j.remove();
        Ok(summary)
    }

    /// Run the points of `shard` that `done` lacks, calling `finished` on each new row; the
    /// rows of `done` and the new ones in point order.
    fn run_rows(
        &self,
        shard: Option<Shard>,
        mut done: std::collections::BTreeMap<usize, Row>,
        progress: bool,
        finished: &(dyn Fn(&Row) + Sync),
    ) -> Result<Vec<Row>> {
        if let Some(s) = shard {
            s.check(self.len(), &self.description.sweep, "shard")?;
        }
        let todo: Vec<usize> = Shard::select(shard, self.len())
            .into_iter()
            .filter(|i| !done.contains_key(i))
            .collect();
        let pb = BatchProgress::named("sweep", "points", todo.len() as u64, progress);
        let new: Vec<Row> = todo
            .par_iter()
            .with_max_len(1)
            .map(|&i| {
                let r = self.run_point(i);
                finished(&r);
                pb.done(r.status.name());
                r
            })
            .collect();
        pb.finish();
        done.extend(new.into_iter().map(|r| (r.point, r)));
        let rows: Vec<Row> = done.into_values().collect();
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
