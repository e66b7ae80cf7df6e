//! Method files (`methods/*.toml`, `docs/interface.md`): which integrator with which parameters.

use crate::error::{Error, Result};
use crate::harness::files::toml_error;
use crate::integrators::MethodConfig;
use serde::Deserialize;
use std::path::Path;

/// Read a method file; `name` defaults to the file stem. Unknown keys, unknown kinds and
/// parameters the kind does not read (e.g. `rtol` of a fixed-step method) are errors.
pub fn load_method(path: &Path) -> Result<MethodConfig> {
    let file = path.display().to_string();
    let text = crate::harness::files::read_text(path)?;
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    parse_method(&text, &file, &stem)
}

/// A method file's text, checked as [`load_method`] checks a file: `file` names it in errors,
/// `stem` is the default `name` (built-in methods).
pub fn parse_method(text: &str, file: &str, stem: &str) -> Result<MethodConfig> {
    let table = crate::harness::files::parse_table(text, file)?;
    method_from_table(table, file, stem)
}

/// A table of method-file fields (a sweep point's `[method]`, a Python dict), checked as a
/// file: `file` names it in errors, `stem` is the default `name`.
pub fn method_from_table(table: toml::Table, file: &str, stem: &str) -> Result<MethodConfig> {
    let mut m =
        MethodConfig::deserialize(toml::Value::Table(table)).map_err(|e| toml_error(file, e))?;
    if m.name.is_empty() {
        m.name = stem.to_string();
    }
    crate::harness::files::check_name(file, "name", &m.name)?;
    // Validate now, so the error names the file.
    let named = |e: Error| match e {
        Error::Input { key, reason, .. } => Error::input(file, key, reason),
        e => e,
    };
    // Tableau entries given as expressions, in double precision (docs/methods.md).
    crate::integrators::tableau_file::evaluate(&mut m, &crate::expr::eval).map_err(named)?;
    m.check_applicable().map_err(named)?;
    m.integrator().map_err(named)?;
    Ok(m)
}

/// Whether a `--method` (or a gate's `method`) names a file by its path rather than by its name
/// in the methods directory: it ends in `.toml` or contains a path separator.
pub fn is_path(name: &str) -> bool {
    name.ends_with(".toml") || name.contains('/') || name.contains(std::path::MAIN_SEPARATOR)
}

/// `NAME.toml` under `dir`, or the file `name` itself if it is a path ([`is_path`]; relative
/// to the working directory).
pub fn find_method(dir: &Path, name: &str) -> Result<MethodConfig> {
    if is_path(name) {
        let path = Path::new(name);
        if !path.is_file() {
            return Err(Error::input(
                "command line",
                "--method",
                format!("no method file {name:?}"),
            ));
        }
        return load_method(path);
    }
    crate::harness::files::check_name("command line", "--method", name)?;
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
