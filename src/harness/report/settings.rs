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
        if !(s.quick.t_end.is_finite() && s.quick.t_end > 0.0) {
            return Err(Error::input(&file, "quick.t_end", "must be > 0"));
        }
        s.long_time.check(&file)?;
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
        }
    }
}
