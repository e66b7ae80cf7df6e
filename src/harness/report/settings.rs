//! The settings file of `hydroring report` (`validation/report.toml`): reference method, quick
//! mode, budget caps, conservation plots, the work–precision grids and the long-time study. Every key is optional;
//! the defaults are documented on the fields.

use super::long_time::LongTimeSettings;
use super::matrix::{Cap, QuickSettings};
use super::workprec::WorkPrecisionSettings;
use crate::error::{Error, Result};
use crate::harness::files::read_toml;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The settings file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReportSettings {
    /// Method whose runs give the headline verdicts and the figure panels (default `rk45`).
    #[serde(default = "ReportSettings::default_reference")]
    pub reference_method: String,
    /// `--quick`.
    #[serde(default)]
    pub quick: QuickSettings,
    /// Budget caps for slow combinations.
    #[serde(default)]
    pub cap: Vec<Cap>,
    /// Scenarios whose coupled runs get |ΔE|/E₀ and |Δh| against time per method
    /// (default `fig04a`, `fig07`).
    #[serde(default = "ReportSettings::default_conservation")]
    pub conservation_plots: Vec<String>,
    /// The work–precision study.
    #[serde(default)]
    pub work_precision: WorkPrecisionSettings,
    /// The long-time study ([`super::long_time`]).
    #[serde(default)]
    pub long_time: LongTimeSettings,
    /// The gait study ([`super::gaits`]).
    #[serde(default)]
    pub gaits: super::gaits::GaitSettings,
    /// The study of several rings in one fluid ([`super::rings`]).
    #[serde(default)]
    pub rings: super::rings::RingsSettings,
}

impl ReportSettings {
    fn default_reference() -> String {
        "rk45".into()
    }
    fn default_conservation() -> Vec<String> {
        vec!["fig04a".into(), "fig07".into()]
    }

    /// Read a settings file (unknown keys are errors naming the file).
    pub fn load(path: &Path) -> Result<ReportSettings> {
        let file = path.display().to_string();
        let s: ReportSettings = read_toml(path)?;
        for (k, c) in s.cap.iter().enumerate() {
            if !(c.t_end.is_finite() && c.t_end > 0.0) {
                return Err(Error::input(
                    &file,
                    format!("cap[{}].t_end", k + 1),
                    "must be > 0",
                ));
            }
        }
        let q = &s.quick;
        let wp = &s.work_precision;
        let lists: [(&str, Vec<f64>); 8] = [
            ("quick.t_end", vec![q.t_end]),
            ("quick.rtol_min", vec![q.rtol_min]),
            ("quick.atol_min", vec![q.atol_min]),
            ("work_precision.rtol", wp.rtol.clone()),
            ("work_precision.atol_per_rtol", vec![wp.atol_per_rtol]),
            ("work_precision.dt_factors", wp.dt_factors.clone()),
            ("work_precision.quick.rtol", wp.quick.rtol.clone()),
            (
                "work_precision.quick.dt_factors",
                wp.quick.dt_factors.clone(),
            ),
        ];
        for (key, v) in &lists {
            positive_list(&file, key, v)?;
        }
        s.long_time.check(&file)?;
        s.gaits.check(&file)?;
        s.rings.check(&file)?;
        Ok(s)
    }

    /// The settings of `path`, else of `validation/report.toml` if it exists, else the defaults;
    /// with where they came from.
    pub fn resolve(path: Option<&Path>) -> Result<(ReportSettings, String)> {
        let p = path.unwrap_or(Path::new("validation/report.toml"));
        if path.is_some() || p.exists() {
            Ok((ReportSettings::load(p)?, p.display().to_string()))
        } else {
            Ok((ReportSettings::default(), "built-in defaults".to_string()))
        }
    }
}

impl Default for ReportSettings {
    fn default() -> Self {
        ReportSettings {
            reference_method: Self::default_reference(),
            quick: QuickSettings::default(),
            cap: Vec::new(),
            conservation_plots: Self::default_conservation(),
            work_precision: WorkPrecisionSettings::default(),
            long_time: LongTimeSettings::default(),
            gaits: Default::default(),
            rings: Default::default(),
        }
    }
}

/// Longest list of a settings file (each entry is a run per method and scenario).
pub const MAX_LIST: usize = 64;

/// `v` holds at most [`MAX_LIST`] finite numbers > 0.
fn positive_list(file: &str, key: &str, v: &[f64]) -> Result<()> {
    if v.len() > MAX_LIST {
        let reason = format!("at most {MAX_LIST} values, got {}", v.len());
        return Err(Error::input(file, key, reason));
    }
    match v.iter().position(|x| !(x.is_finite() && *x > 0.0)) {
        Some(i) => Err(Error::input(
            file,
            key,
            format!("value {} must be finite and > 0, got {}", i + 1, v[i]),
        )),
        None => Ok(()),
    }
}
