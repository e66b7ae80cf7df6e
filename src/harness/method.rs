//! Method files (`methods/*.toml`, INTERFACE.md): which integrator with which tolerances.

use crate::error::{Error, Result};
use crate::integrators::MethodConfig;
use std::path::Path;

/// Read a method file; `name` defaults to the file stem. Unknown keys are errors.
pub fn load_method(path: &Path) -> Result<MethodConfig> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| Error::Io {
        path: file.clone(),
        reason: e.to_string(),
    })?;
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    parse_method(&text, &file, &stem)
}

/// A method file's text; `file` names it in errors, `stem` is the default `name`.
pub fn parse_method(text: &str, file: &str, stem: &str) -> Result<MethodConfig> {
    let mut m: MethodConfig = toml::from_str(text)
        .map_err(|e| Error::input(file, "toml", e.to_string().trim_end().to_string()))?;
    if m.name.is_empty() {
        m.name = stem.to_string();
    }
    // Validate now, so the error names the file.
    m.integrator().map_err(|e| match e {
        Error::Input { key, reason, .. } => Error::input(file, key, reason),
        e => e,
    })?;
    Ok(m)
}

/// `methods/NAME.toml` under `dir`.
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
