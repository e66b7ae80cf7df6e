//! What a sweep records per point: the measures (computed by the report's own analysis
//! functions), the status of the point's runs and their cost, and the `points.csv` row.
//!
//! `points.csv`: `point, <axis keys…>, status, <measures…>, steps, rhs_evals, wall_seconds,
//! message`; one line per point, in point order. Measures are written in Rust's shortest
//! round-trip scientific form (`4.5612e0`), empty for a failed point. `wall_seconds` is the only
//! column that differs between two runs of the same sweep.

use super::super::claims::measures;
use super::super::run::RunResult;
use super::super::scenario::measures::PathPoint;
use super::super::scenario::measures::{self as declared, MeasureArgs, Quantity};
use crate::error::Error;
use serde::{Deserialize, Serialize};

/// A quantity recorded at every point (units of `docs/model.md`: lengths in a, time in 1/ω_n).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Measure {
    /// Shape-driven displacement `|X_com,coupled(t_end) − X_com,locked(t_end)|`: how far the
    /// deformable ring ends up from the rigid (locked, `total` momentum mapping) ring started in
    /// the same state. Needs the coupled variant; adds one locked run per point.
    ShapeDisplacement,
    /// Net displacement `D = |P_9 − P_0|` of the smoothed centre-of-mass path (the claims'
    /// `displacement`).
    NetDisplacement,
    /// Net rotation `ε |⟨Θ̄⟩_last tenth − ⟨Θ̄⟩_first tenth|`, radians (the claims' measure).
    NetRotation,
    /// `max |E − E0| / |E0|` over every accepted step (the claims' `total_deviation` of `E`).
    MaxEnergyError,
    /// `max |h − h0|` over every accepted step (the claims' `total_deviation` of `h`).
    MaxAngularMomentumDrift,
    /// Several rings: the largest share of ring 1's initial energy that ring 2 has gained,
    /// `max_t (E_2(t) − E_2(0)) / E_1(0)` (`harness::rings_measures::energy_transfer`).
    EnergyTransfer,
    /// Several rings: the smallest gap between cylinders of rings 1 and 2 over the samples (a).
    ClosestApproach,
    /// Several rings: how far the centres of rings 1 and 2 have moved apart, `d(t_end) − d(0)`
    /// (a; negative: drawn together).
    CentreDistanceChange,
    /// `|X_com(kT) − X_com(0)|/k` of a gait (the claims' `displacement_per_cycle`).
    DisplacementPerCycle,
    /// `ε (Θ̄(kT) − Θ̄(0))/k` of a gait, signed (the claims' `rotation_per_cycle`).
    RotationPerCycle,
    /// Net actuator work per cycle of a gait (the claims' `work_per_cycle`).
    WorkPerCycle,
    /// Displacement per cycle over the work put in per cycle (the claims'
    /// `swimming_efficiency`).
    SwimmingEfficiency,
}

impl Measure {
    /// Every measure, in documentation order.
    pub const ALL: [Measure; 12] = [
        Measure::ShapeDisplacement,
        Measure::NetDisplacement,
        Measure::NetRotation,
        Measure::MaxEnergyError,
        Measure::MaxAngularMomentumDrift,
        Measure::EnergyTransfer,
        Measure::ClosestApproach,
        Measure::CentreDistanceChange,
        Measure::DisplacementPerCycle,
        Measure::RotationPerCycle,
        Measure::WorkPerCycle,
        Measure::SwimmingEfficiency,
    ];

    /// The column name (the name in sweep files).
    pub fn name(self) -> &'static str {
        match self {
            Measure::ShapeDisplacement => "shape_displacement",
            Measure::NetDisplacement => "net_displacement",
            Measure::NetRotation => "net_rotation",
            Measure::MaxEnergyError => "max_energy_error",
            Measure::MaxAngularMomentumDrift => "max_angular_momentum_drift",
            Measure::EnergyTransfer => "energy_transfer",
            Measure::ClosestApproach => "closest_approach",
            Measure::CentreDistanceChange => "centre_distance_change",
            Measure::DisplacementPerCycle => "displacement_per_cycle",
            Measure::RotationPerCycle => "rotation_per_cycle",
            Measure::WorkPerCycle => "work_per_cycle",
            Measure::SwimmingEfficiency => "swimming_efficiency",
        }
    }

    /// Axis label of its plots.
    pub fn label(self) -> &'static str {
        match self {
            Measure::ShapeDisplacement => "shape-driven displacement |X_c − X_locked| (a)",
            Measure::NetDisplacement => "net displacement D (a)",
            Measure::NetRotation => "net rotation (rad)",
            Measure::MaxEnergyError => "max |ΔE|/E0",
            Measure::MaxAngularMomentumDrift => "max |Δh|",
            Measure::EnergyTransfer => "energy passed from ring 1 to ring 2 (fraction)",
            Measure::ClosestApproach => "closest gap between rings 1 and 2 (a)",
            Measure::CentreDistanceChange => "change of the centre distance d(t_end) − d(0) (a)",
            Measure::DisplacementPerCycle => "displacement per cycle (a)",
            Measure::RotationPerCycle => "rotation per cycle (rad)",
            Measure::WorkPerCycle => "net work per cycle",
            Measure::SwimmingEfficiency => "displacement per cycle / work put in per cycle",
        }
    }

    /// The measure named `s` in sweep files.
    pub fn parse(s: &str) -> Option<Measure> {
        Measure::ALL.into_iter().find(|m| m.name() == s)
    }

    /// Whether it needs the locked run of the point.
    pub fn needs_locked(self) -> bool {
        self == Measure::ShapeDisplacement
    }

    /// The claims' measure computing it (all but the shape-driven displacement).
    fn claim(self) -> Option<(declared::Measure, MeasureArgs)> {
        let args = |quantity| MeasureArgs {
            point: PathPoint::CentreOfMass,
            mode: 1,
            window: None,
            quantity,
            against: None,
            rings: [0, 1],
        };
        use declared::Measure as C;
        match self {
            Measure::ShapeDisplacement => None,
            Measure::EnergyTransfer => Some((C::EnergyTransfer, args(None))),
            Measure::ClosestApproach => Some((C::ClosestApproach, args(None))),
            Measure::CentreDistanceChange => Some((C::CentreDistanceChange, args(None))),
            Measure::NetDisplacement => Some((C::Displacement, args(None))),
            Measure::NetRotation => Some((C::NetRotation, args(None))),
            Measure::MaxEnergyError => Some((C::TotalDeviation, args(Some(Quantity::Energy)))),
            Measure::MaxAngularMomentumDrift => Some((C::TotalDeviation, args(Some(Quantity::H)))),
            Measure::DisplacementPerCycle => Some((C::DisplacementPerCycle, args(None))),
            Measure::RotationPerCycle => Some((C::RotationPerCycle, args(None))),
            Measure::WorkPerCycle => Some((C::WorkPerCycle, args(None))),
            Measure::SwimmingEfficiency => Some((C::SwimmingEfficiency, args(None))),
        }
    }

    /// The value on a point's run (and its locked run, when [`Measure::needs_locked`]); NaN
    /// when it cannot be computed.
    pub fn value(self, run: &RunResult, locked: Option<&RunResult>) -> f64 {
        // The claims' net rotation reads one ring's Θ.
        if self == Measure::NetRotation && run.spec.scenario.has_rings() {
            return f64::NAN;
        }
        let Some((m, args)) = self.claim() else {
            return locked.map_or(f64::NAN, |l| {
                super::super::analysis::shape_driven_displacement(run, l)
            });
        };
        let no_split = |_: &RunResult| Err("no angular-momentum split in a sweep".to_string());
        measures::evaluate(m, &args, run, None, &no_split).unwrap_or(f64::NAN)
    }
}

/// How a point ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Status {
    /// Every run of the point finished.
    Ok,
    /// The point's scenario or method is not acceptable (e.g. cylinders overlap at t = 0).
    Invalid,
    /// Two cylinders touched during a run.
    Collision,
    /// The added-mass matrix lost positive definiteness during a run.
    NotPositiveDefinite,
    /// Any other failed run (nonlinear solve, integrator, non-finite value, model limits).
    Failed,
}

impl Status {
    /// Every status.
    pub const ALL: [Status; 5] = [
        Status::Ok,
        Status::Invalid,
        Status::Collision,
        Status::NotPositiveDefinite,
        Status::Failed,
    ];

    /// The name in `points.csv`.
    pub fn name(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Invalid => "invalid",
            Status::Collision => "collision",
            Status::NotPositiveDefinite => "not-positive-definite",
            Status::Failed => "failed",
        }
    }

    /// The status named `s`.
    pub fn parse(s: &str) -> Option<Status> {
        Status::ALL.into_iter().find(|x| x.name() == s)
    }

    /// The status of a point that ended with `e`.
    pub fn of(e: &Error) -> Status {
        match e {
            _ if e.exit_code() == 2 => Status::Invalid,
            Error::Overlap { .. } | Error::Contact { .. } => Status::Collision,
            Error::NotPositiveDefinite { .. } => Status::NotPositiveDefinite,
            _ => Status::Failed,
        }
    }
}

/// Work done at a point, summed over its runs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Cost {
    /// Accepted steps.
    pub steps: usize,
    /// Right-hand-side evaluations.
    pub rhs_evals: usize,
    /// Wall-clock time of the runs, seconds (the only cost that varies between runs).
    pub wall_seconds: f64,
}

impl Cost {
    /// Add the work of run `r`.
    pub fn add(&mut self, r: &RunResult) {
        self.steps += r.summary.stats.steps;
        self.rhs_evals += r.summary.stats.rhs_evals;
        self.wall_seconds += r.summary.stats.wall_seconds;
    }
}

/// One row of `points.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Index of the point in the whole sweep.
    pub point: usize,
    /// The axis values as cells.
    pub cells: Vec<String>,
    /// How it ended.
    pub status: Status,
    /// One per measure of the sweep; `None` for a failed point.
    pub measures: Vec<Option<f64>>,
    /// Work done.
    pub cost: Cost,
    /// The error message of a failed point (empty when ok).
    pub message: String,
}

/// The header fields of `points.csv`.
pub fn header_fields(axis_keys: &[String], measures: &[Measure]) -> Vec<String> {
    let mut h = vec!["point".to_string()];
    h.extend(axis_keys.iter().cloned());
    h.push("status".into());
    h.extend(measures.iter().map(|m| m.name().to_string()));
    h.extend(["steps", "rhs_evals", "wall_seconds", "message"].map(String::from));
    h
}

/// The header line of `points.csv` (no line break).
pub fn header(axis_keys: &[String], measures: &[Measure]) -> String {
    record(&header_fields(axis_keys, measures))
}

/// One CSV record of `fields` (no line break) as the `csv` crate writes it: a field holding a
/// comma, a quote or a line break is quoted (quotes doubled), so any cell round-trips.
pub fn record(fields: &[String]) -> String {
    let mut w = csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new());
    // Writing into a Vec cannot fail; the bytes are the UTF-8 of the fields and quotes.
    let _ = w.write_record(fields);
    let mut bytes = w.into_inner().unwrap_or_default();
    bytes.pop();
    String::from_utf8(bytes).unwrap_or_default()
}

/// The records of a CSV text (quoted fields may hold commas, doubled quotes and line breaks);
/// `Err` names the 1-based line of the first malformed record.
pub fn records(text: &str) -> std::result::Result<Vec<Vec<String>>, String> {
    let mut r = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(text.as_bytes());
    r.records()
        .map(|rec| {
            let rec = rec.map_err(|e| e.to_string())?;
            Ok(rec.iter().map(String::from).collect())
        })
        .collect()
}

/// Split one CSV record into fields (the first record of `line`; empty for none).
pub fn split(line: &str) -> Vec<String> {
    records(line)
        .ok()
        .and_then(|r| r.into_iter().next())
        .unwrap_or_default()
}

impl Row {
    /// The fields of its `points.csv` record.
    pub fn fields(&self) -> Vec<String> {
        let mut f = vec![self.point.to_string()];
        f.extend(self.cells.iter().cloned());
        f.push(self.status.name().into());
        f.extend(
            self.measures
                .iter()
                .map(|m| m.map(|v| format!("{v:e}")).unwrap_or_default()),
        );
        f.push(self.cost.steps.to_string());
        f.push(self.cost.rhs_evals.to_string());
        f.push(format!("{:.4}", self.cost.wall_seconds));
        f.push(self.message.replace(['\n', '\r'], " "));
        f
    }

    /// The `points.csv` record (no line break; quoted cells may hold line breaks).
    pub fn csv_line(&self) -> String {
        record(&self.fields())
    }

    /// Read a line written by [`Row::csv_line`] for `n_axes` axes and `n_measures` measures.
    pub fn parse(line: &str, n_axes: usize, n_measures: usize) -> Option<Row> {
        Row::from_fields(&split(line), n_axes, n_measures)
    }

    /// The row of the fields `f` of a record ([`Row::fields`]).
    pub fn from_fields(f: &[String], n_axes: usize, n_measures: usize) -> Option<Row> {
        if f.len() != n_axes + n_measures + 6 {
            return None;
        }
        let m0 = n_axes + 2;
        let c0 = m0 + n_measures;
        let measures = f[m0..c0]
            .iter()
            .map(|s| match s.as_str() {
                "" => Some(None),
                s => s.parse::<f64>().ok().filter(|v| v.is_finite()).map(Some),
            })
            .collect::<Option<Vec<_>>>()?;
        Some(Row {
            point: f[0].parse().ok()?,
            cells: f[1..=n_axes].to_vec(),
            status: Status::parse(&f[n_axes + 1])?,
            measures,
            cost: Cost {
                steps: f[c0].parse().ok()?,
                rhs_evals: f[c0 + 1].parse().ok()?,
                wall_seconds: f[c0 + 2].parse().ok().filter(|w: &f64| w.is_finite())?,
            },
            message: f[c0 + 3].clone(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_round_trip_through_their_csv_line() {
        let r = Row {
            point: 3,
            cells: vec!["0.35".into(), "[0, 1, -1]".into()],
            status: Status::Collision,
            measures: vec![None, Some(0.1 + 0.2)],
            cost: Cost {
                steps: 10,
                rhs_evals: 70,
                wall_seconds: 0.5,
            },
            message: "at t = 1.000000: cylinders 1 and 2 overlap, \"really\"".into(),
        };
        let line = r.csv_line();
        assert_eq!(Row::parse(&line, 2, 2), Some(r.clone()));
        assert_eq!(split("a,\"b,c\",\"d\"\"e\""), vec!["a", "b,c", "d\"e"]);
        // A cell with a line break (an expression may hold one) is one quoted field.
        let mut r = r;
        r.cells[0] = "1 +\n2, \"3\"".into();
        let line = r.csv_line();
        assert!(line.contains('\n'));
        assert_eq!(records(&format!("{line}\n{line}\n")).unwrap().len(), 2);
        assert_eq!(Row::parse(&line, 2, 2), Some(r));
    }

    #[test]
    fn measure_names_parse_back() {
        for m in Measure::ALL {
            assert_eq!(Measure::parse(m.name()), Some(m));
        }
        for s in Status::ALL {
            assert_eq!(Status::parse(s.name()), Some(s));
        }
    }
}
