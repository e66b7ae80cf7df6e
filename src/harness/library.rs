//! The harness as a library: scenarios, methods and added-mass models as values, run through the
//! report, the gate and the matched-accuracy comparison exactly as the command line runs its
//! files (the command line builds a [`Harness`] from its directories and flags and calls the same
//! entries). docs/interface.md, "Extending".
//!
//! ```no_run
//! # fn main() -> hydroring::error::Result<()> {
//! use hydroring::harness::Harness;
//! let summary = Harness::new()
//!     .scenarios("validation/figures")?
//!     .methods("methods")?
//!     .builtin_models()
//!     .report("my-report")?;
//! for line in summary.lines() {
//!     println!("{line}");
//! }
//! # Ok(())
//! # }
//! ```

use super::compare::{self, CompareFile};
pub use super::gate::GateRun;
pub use super::report::Harness;

use super::gate::{self, GateOutcome};
use super::report::matrix::coupled_models;
use super::report::settings::ReportSettings;
use super::report::{self, load_methods, load_ring_scenarios, load_scenarios, ReportSummary};
use super::scenario::Scenario;
use crate::added_mass::{AddedMass, FarField};
use crate::error::Result;
use crate::integrators::Method;
use std::path::Path;
use std::sync::Arc;

impl Harness {
    /// No scenarios, methods or models yet; no progress bar.
    pub fn new() -> Harness {
        Harness::default()
    }

    /// Add every scenario file of `dir` (by file name).
    pub fn scenarios(mut self, dir: impl AsRef<Path>) -> Result<Harness> {
        self.scenarios.extend(load_scenarios(dir.as_ref())?);
        self.scenarios_source
            .push(dir.as_ref().display().to_string());
        Ok(self)
    }

    /// Add every gait scenario of `dir` for the section "Swimming by shape change"
    /// ([`report::gaits`]); `None`, a directory that does not exist or one without `.toml`
    /// files adds none.
    pub fn gaits(mut self, dir: Option<&Path>) -> Result<Harness> {
        if let Some(dir) = dir.filter(|d| has_toml(d)) {
            self.gait_scenarios.extend(load_scenarios(dir)?);
            self.gaits_source.push(dir.display().to_string());
        }
        Ok(self)
    }

    /// Add every `[[rings]]` scenario of `dir` for the section "Several rings in one fluid"
    /// ([`report::rings`]); `None`, a directory that does not exist or one without `.toml`
    /// files adds none; a scenario of one ring there is bad input.
    pub fn rings(mut self, dir: Option<&Path>) -> Result<Harness> {
        if let Some(dir) = dir.filter(|d| has_toml(d)) {
            self.ring_scenarios.extend(load_ring_scenarios(dir)?);
            self.rings_source.push(dir.display().to_string());
        }
        Ok(self)
    }

    /// Add one scenario.
    pub fn scenario(mut self, sc: Scenario) -> Harness {
        self.scenarios_source.push(sc.path.display().to_string());
        self.scenarios.push(sc);
        self
    }

    /// Add every method file of `dir` (by file name).
    pub fn methods(mut self, dir: impl AsRef<Path>) -> Result<Harness> {
        let files = load_methods(dir.as_ref())?;
        self.methods.extend(files.into_iter().map(Arc::from));
        self.methods_source.push(dir.as_ref().display().to_string());
        Ok(self)
    }

    /// Add one method (a [`crate::integrators::MethodConfig`] or a method of one's own).
    pub fn method(mut self, m: impl Into<Arc<dyn Method>>) -> Harness {
        let m = m.into();
        self.methods_source.push(format!("{} (Rust)", m.name()));
        self.methods.push(m);
        self
    }

    /// Add one coupled added-mass model (named by [`AddedMass::name`]).
    pub fn model(mut self, m: Arc<dyn AddedMass>) -> Harness {
        self.models.push(m);
        self
    }

    /// Add the built-in coupled models: the far field and the multipole series.
    pub fn builtin_models(mut self) -> Harness {
        self.models.extend(coupled_models());
        self
    }

    /// The report settings of `path` (`None`: `validation/report.toml` if it exists, else the
    /// defaults).
    pub fn settings_file(mut self, path: Option<&Path>) -> Result<Harness> {
        self.settings = Some(ReportSettings::resolve(path)?);
        Ok(self)
    }

    /// Report settings as a value; `source` names them in the report.
    pub fn settings(mut self, settings: ReportSettings, source: &str) -> Harness {
        self.settings = Some((settings, source.to_string()));
        self
    }

    /// Short runs and coarse tolerances (`--quick`, the settings' `[quick]` table).
    pub fn quick(mut self, quick: bool) -> Harness {
        self.quick = quick;
        self
    }

    /// Show the progress bar.
    pub fn progress(mut self, progress: bool) -> Harness {
        self.progress = progress;
        self
    }

    /// Keep the report's runs in the run cache at `dir` (`None`: compute every run): a run whose
    /// inputs and binary are unchanged is read back bit for bit ([`crate::harness::cache`]).
    pub fn cache(mut self, dir: Option<impl Into<std::path::PathBuf>>) -> Harness {
        self.cache = dir.map(Into::into);
        self
    }

    /// Run the whole report (matrix, verdicts, panels, work–precision and long-time studies)
    /// and write it into `out` (`index.md`, `index.html`, `report.json`, `plots.json`, SVGs).
    pub fn report(&self, out: impl AsRef<Path>) -> Result<ReportSummary> {
        report::generate_from(self, out.as_ref())
    }

    /// Run the regression gate of `gates` (a `gates.toml`): method names resolve to this
    /// harness' methods first, then to the files of `methods_dir`; model names to its models
    /// first, then to the built-in ones.
    pub fn gate(&self, gates: &Path, opts: &GateRun) -> Result<GateOutcome> {
        gate::run_with(self, gates, opts)
    }
}

impl Harness {
    /// The models the comparison runs: the given ones, else the far field.
    fn compare_models(&self) -> Vec<Arc<dyn AddedMass>> {
        if self.models.is_empty() {
            vec![Arc::new(FarField)]
        } else {
            self.models.clone()
        }
    }

    /// The matched-accuracy settings of every scenario × model (default far field) × method ×
    /// level ([`compare::calibrate`]); `reference(dt)` is the reference method at step `dt`.
    /// `None` when a reference run fails.
    pub fn compare(
        &self,
        levels: &[f64],
        reference: &dyn Fn(f64) -> Arc<dyn Method>,
        dt: f64,
    ) -> Option<CompareFile> {
        let models = self.compare_models();
        compare::calibrate(
            &self.scenarios,
            &self.methods,
            &models,
            levels,
            reference,
            dt,
        )
    }

    /// Median wall time of `repeats` runs of each reached entry of `file` ([`compare::time`]).
    pub fn bench(&self, file: &CompareFile, repeats: usize) -> Vec<(compare::Entry, f64)> {
        let models = self.compare_models();
        compare::time(file, &self.scenarios, &self.methods, &models, repeats)
    }
}

/// Whether `d` is a directory with a `.toml` file.
fn has_toml(d: &Path) -> bool {
    std::fs::read_dir(d).is_ok_and(|rd| {
        rd.flatten()
            .any(|e| e.path().extension().is_some_and(|x| x == "toml"))
    })
}
