//! `OUT/report.json`: every number of the report (settings, methods, runs with their summaries,
//! assessments, work–precision points, the coasting and shape-driven displacements under
//! `locomotion`, the long-time study, notes). Wall times sit under keys containing `wall`.

use super::long_time::LongTimeResults;
use super::settings::ReportSettings;
use super::workprec::PointResult;
use super::ReportData;
use crate::error::{Error, Result};
use crate::harness::claims::Assessment;
use crate::harness::run::Summary;
use crate::integrators::MethodRecord;
use crate::model::{LockedMomentum, Variant};
use serde::Serialize;
use std::path::Path;

#[derive(Serialize)]
struct JsonRun<'a> {
    scenario: &'a str,
    method: &'a str,
    added_mass: &'a str,
    variant: Variant,
    locked_momentum: Option<LockedMomentum>,
    t_end: f64,
    samples: usize,
    note: Option<&'a str>,
    reused_from: Option<String>,
    summary: Option<&'a Summary>,
    error: Option<&'a str>,
}

#[derive(Serialize)]
struct JsonReport<'a> {
    quick: bool,
    settings: &'a ReportSettings,
    settings_source: &'a str,
    methods: Vec<MethodRecord>,
    added_mass_models: Vec<&'a str>,
    runs: Vec<JsonRun<'a>>,
    assessments: &'a [Assessment],
    work_precision: &'a [PointResult],
    /// Coupled, coasting and shape-driven displacements (reference method).
    locomotion: &'a [super::locomotion::Locomotion],
    long_time: &'a LongTimeResults,
    /// The gait study (section "Swimming by shape change").
    gaits: &'a super::gaits::GaitResults,
    /// The study of several rings in one fluid (section "Several rings in one fluid").
    rings: &'a super::rings::RingsResults,
    notes: &'a [String],
    wall_seconds_total: f64,
}

/// Write the JSON report of `d` to `path`.
pub fn write(path: &Path, d: &ReportData, wall_total: f64) -> Result<()> {
    let runs = d
        .outcomes
        .iter()
        .map(|o| JsonRun {
            scenario: &o.key.scenario,
            method: &o.key.method,
            added_mass: &o.key.added_mass,
            variant: o.key.variant,
            locked_momentum: o.key.locked,
            t_end: o.spec.t_end,
            samples: o.spec.samples,
            note: o.note.as_deref(),
            reused_from: o.reused_from.as_ref().map(|k| k.label()),
            summary: o.result.as_ref().ok().map(|r| &r.summary),
            error: o.result.as_ref().err().map(|e| e.as_str()),
        })
        .collect();
    let json = JsonReport {
        quick: d.inputs.quick,
        settings: &d.settings,
        settings_source: &d.settings_source,
        methods: d.methods.iter().map(|m| m.record()).collect(),
        added_mass_models: d.models.iter().map(|m| m.name()).collect(),
        runs,
        assessments: &d.assessments,
        work_precision: &d.wp,
        locomotion: &d.locomotion,
        long_time: &d.long_time,
        gaits: &d.gaits,
        rings: &d.rings,
        notes: &d.notes,
        wall_seconds_total: wall_total,
    };
    let text = serde_json::to_string_pretty(&json).expect("report serialises") + "\n";
    std::fs::write(path, text.as_bytes()).map_err(|e| Error::io(path, e))
}
