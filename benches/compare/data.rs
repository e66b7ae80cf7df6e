//! The matched-accuracy settings of `benches/compare.rs` (`benches/compare/settings.toml`), shared by the
//! bench and by the program that computes them (`examples/calibrate_compare.rs`).

use hydroring::harness::method::load_method;
use hydroring::harness::Scenario;
use hydroring::integrators::{Method, MethodConfig};
use std::path::{Path, PathBuf};
use std::sync::Arc;

// Shared by the bench and the calibration; each uses part of it.
#[allow(unused_imports)]
pub use hydroring::harness::compare::{
    final_state, with_setting, CompareFile, Entry, DT_MIN, LEVELS,
};

/// Scenarios of the comparison (coupled, far-field, to their `run.t_end`).
pub const SCENARIOS: [&str; 2] = ["fig05", "fig07"];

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
/// tolerances: the comparison chooses the tolerance itself), and the method files listed in
/// `HYDRORING_EXTRA_METHODS` (paths separated by `:`, e.g. a tableau file
/// `examples/methods/rk4.toml`; calibrate them first with `calibrate_compare`).
pub fn methods() -> Vec<Arc<dyn Method>> {
    let dir = root().join("methods");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("methods/")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    if let Ok(extra) = std::env::var("HYDRORING_EXTRA_METHODS") {
        files.extend(
            extra
                .split(':')
                .filter(|f| !f.is_empty())
                .map(PathBuf::from),
        );
    }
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
                && (&o.a, &o.b, &o.b_hat) == (&m.a, &m.b, &m.b_hat)
        };
        if !out.iter().any(same) {
            out.push(m);
        }
    }
    out.sort_by(|a, b| a.name.cmp(&b.name));
    out.into_iter().map(Arc::from).collect()
}

/// The far-field model of the comparison.
pub fn far_field() -> Arc<dyn hydroring::added_mass::AddedMass> {
    Arc::new(hydroring::added_mass::FarField)
}
