//! File input and output shared by every harness file format: one TOML reader that names the
//! file in its errors, directory listings, and atomic writes (whole files or nothing).

use crate::error::{Error, Result};
use serde::de::DeserializeOwned;
use std::io::Write;
use std::path::{Path, PathBuf};

/// An I/O error naming `path`.
pub fn io_error(path: &Path, e: std::io::Error) -> Error {
    Error::Io {
        path: path.display().to_string(),
        reason: e.to_string(),
    }
}

/// The TOML error of `file` as an input error under key `toml`.
pub fn toml_error(file: &str, e: impl std::fmt::Display) -> Error {
    Error::input(file, "toml", e.to_string().trim_end().to_string())
}

/// Read `path` and deserialize it as `T` (unknown keys are errors when `T` denies them).
pub fn read_toml<T: DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|e| io_error(path, e))?;
    toml::from_str(&text).map_err(|e| toml_error(&path.display().to_string(), e))
}

/// The `.toml` files of `dir`, sorted by name; an empty directory is an input error.
pub fn toml_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| io_error(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    v.sort();
    if v.is_empty() {
        return Err(Error::input(
            dir.display().to_string(),
            "directory",
            "holds no .toml files",
        ));
    }
    Ok(v)
}

/// Write `contents` to `path` atomically (temporary file in the same directory, then rename).
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<()> {
    let tmp = stage(path, contents, true)?;
    std::fs::rename(&tmp, path).map_err(|e| io_error(path, e))
}

/// Write `contents` to the temporary sibling `path.EXT.tmp` (fsync'd if `sync`) and return
/// its path, for the caller to rename into place.
pub fn stage(path: &Path, contents: &[u8], sync: bool) -> Result<PathBuf> {
    let io = |e| io_error(path, e);
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
    let mut f = std::fs::File::create(&tmp).map_err(io)?;
    f.write_all(contents).map_err(io)?;
    if sync {
        f.sync_all().ok();
    }
    Ok(tmp)
}
