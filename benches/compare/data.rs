//! The matched-accuracy settings of `benches/compare.rs` (`benches/compare/settings.toml`), shared by the
//! bench and by the program that computes them (`examples/calibrate_compare.rs`).

use hydroring::harness::method::load_method;
use hydroring::harness::{execute, RunSpec, Scenario};
use hydroring::integrators::MethodConfig;
use hydroring::model::Variant;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Scenarios of the comparison (coupled, far-field, to their `run.t_end`).
pub const SCENARIOS: [&str; 2] = ["fig05", "fig07"];
/// Accuracy levels: max-norm error of the final coordinates `q` against the reference.
pub const LEVELS: [f64; 3] = [1e-6, 1e-8, 1e-10];
/// Smallest step tried (below it a run of t = 100 costs more than 10⁵ steps).
pub const DT_MIN: f64 = 1e-3;

/// The whole file.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CompareFile {
    /// How the reference solutions were computed.
    pub reference: String,
    /// One line per scenario, method and level.
    pub entry: Vec<Entry>,
}

/// The loosest setting of one method that reaches one accuracy level on one scenario.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Entry {
    pub scenario: String,
    /// Method file stem in `methods/`.
    pub method: String,
    pub level: f64,
    /// The chosen step (fixed-step methods) ...
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt: Option<f64>,
    /// ... or relative tolerance (adaptive; `atol = rtol / 100`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rtol: Option<f64>,
    /// Final-position error of that setting against the reference; absent when the level was
    /// not reached within the search range (then neither `dt` nor `rtol` is given).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<f64>,
}

/// Crate root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `benches/compare/settings.toml`.
pub fn data_path() -> PathBuf {
    root().join("benches/compare/settings.toml")
}

/// A figure scenario.
pub fn scenario(name: &str) -> Scenario {
    let p = root().join(format!("validation/figures/{name}.toml"));
    Scenario::load(&p).unwrap_or_else(|e| panic!("{e}"))
}

/// The method files, one per distinct integrator (rk45-loose and rk45-tight are rk45 at other
/// tolerances: the comparison chooses the tolerance itself).
pub fn methods() -> Vec<MethodConfig> {
    let dir = root().join("methods");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("methods/")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    let mut all: Vec<MethodConfig> = files
        .iter()
        .map(|f| load_method(Path::new(f)).unwrap_or_else(|e| panic!("{e}")))
        .collect();
    // The file named after its kind (rk45) represents the kind.
    all.sort_by_key(|m| m.name != m.integrator.name());
    let mut out: Vec<MethodConfig> = vec![];
    for m in all {
        let same = |o: &MethodConfig| {
            (&o.integrator, &o.base, &o.scheme) == (&m.integrator, &m.base, &m.scheme)
        };
        if !out.iter().any(same) {
            out.push(m);
        }
    }
    out.sort_by(|a, b| a.name.cmp(&b.name));
    out
}

/// `m` with step `dt` or tolerance `rtol` (the one that applies).
pub fn with_setting(m: &MethodConfig, dt: Option<f64>, rtol: Option<f64>) -> MethodConfig {
    let mut m = m.clone();
    if m.dt.is_some() {
        m.dt = dt;
    } else {
        m.rtol = rtol;
        m.atol = rtol.map(|r| r * 1e-2);
    }
    m
}

/// Final state of a coupled far-field run of `sc` to its `t_end` (`None` if the run failed,
/// e.g. a Newton solve at a step too large).
pub fn final_state(sc: &Scenario, m: MethodConfig) -> Option<Vec<f64>> {
    let mut spec = RunSpec::new(sc.clone(), m, Variant::Coupled);
    spec.added_mass =
        hydroring::added_mass::Model::FarField.build(hydroring::added_mass::Order::Auto);
    spec.samples = 2;
    execute(&spec).ok().map(|r| r.output.final_state)
}
