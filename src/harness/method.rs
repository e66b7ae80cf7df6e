//! Method files (`methods/*.toml`, `docs/interface.md`): which integrator with which parameters.

use crate::error::{Error, Result};
use crate::harness::files::read_toml;
use crate::integrators::MethodConfig;
use std::path::Path;

/// Read a method file; `name` defaults to the file stem. Unknown keys, unknown kinds and
/// parameters the kind does not read (e.g. `rtol` of a fixed-step method) are errors.
pub fn load_method(path: &Path) -> Result<MethodConfig> {
    let file = path.display().to_string();
    let mut m: MethodConfig = read_toml(path)?;
    if m.name.is_empty() {
        m.name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
    }
    // Validate now, so the error names the file.
    let named = |e: Error| match e {
        Error::Input { key, reason, .. } => Error::input(&file, key, reason),
        e => e,
    };
    m.check_applicable().map_err(named)?;
    m.integrator().map_err(named)?;
    Ok(m)
}

/// `NAME.toml` under `dir`.
pub fn find_method(dir: &Path, name: &str) -> Result<MethodConfig> {
    let path = dir.join(format!("{name}.toml"));
    if !path.exists() {
        return Err(Error::input(
            path.display().to_string(),
            "--method",
            format!("no method file named {name:?} in {}", dir.display()),
        ));
    }
    load_method(&path)
}
