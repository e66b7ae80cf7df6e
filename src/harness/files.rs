//! File input and output shared by every harness file format: one TOML reader that names the
//! file in its errors, directory listings, and atomic writes (whole files or nothing).

use crate::error::{Error, Result};
use serde::de::DeserializeOwned;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The TOML error of `file` as an input error under key `toml`.
pub fn toml_error(file: &str, e: impl std::fmt::Display) -> Error {
    Error::input(file, "toml", e.to_string().trim_end().to_string())
}

/// Largest input file read (bytes): scenario, layout, method, gate, baseline, settings and
/// sweep files are small; anything larger is refused before it is read.
pub const MAX_FILE_BYTES: u64 = 4 << 20;

/// The text of the input file `path`: [`read_bytes`] with the limit [`MAX_FILE_BYTES`], in
/// UTF-8.
pub fn read_text(path: &Path) -> Result<String> {
    let bytes = read_bytes(path, MAX_FILE_BYTES)?;
    String::from_utf8(bytes).map_err(|e| Error::Io {
        path: path.display().to_string(),
        reason: format!("not UTF-8 text: {e}"),
    })
}

/// Open `path` for reading without blocking: `O_NONBLOCK` on Unix, so that opening a FIFO with
/// no writer returns at once instead of waiting (for a regular file the flag changes nothing).
fn open_nonblocking(path: &Path) -> std::io::Result<std::fs::File> {
    let mut o = std::fs::OpenOptions::new();
    o.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        o.custom_flags(libc::O_NONBLOCK | libc::O_NOCTTY);
    }
    o.open(path)
}

/// The bytes of the input file `path`, at most `limit` of them. The one reader of every input
/// (scenario, method, layout, gate, settings, sweep files and a shard's `summary.json` and
/// `points.csv`): the file is opened first (non-blocking), then the *opened descriptor* is
/// checked to be a regular file (not a FIFO, a device or a directory, which could block or
/// never end) of at most `limit` bytes, then at most `limit + 1` bytes are read. There is no
/// check-then-open race: a path swapped after the check is not read, the checked file is.
pub fn read_bytes(path: &Path, limit: u64) -> Result<Vec<u8>> {
    use std::io::Read;
    let refuse = |reason: String| Error::Io {
        path: path.display().to_string(),
        reason,
    };
    let f = open_nonblocking(path).map_err(|e| Error::io(path, e))?;
    let meta = f.metadata().map_err(|e| Error::io(path, e))?;
    if !meta.is_file() {
        return Err(refuse("not a regular file".into()));
    }
    if meta.len() > limit {
        return Err(refuse(format!(
            "file of {} bytes exceeds the limit of {limit} bytes",
            meta.len()
        )));
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    // The file may grow between the check and the read: never take more than the limit.
    f.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| Error::io(path, e))?;
    if bytes.len() as u64 > limit {
        return Err(refuse(format!("file exceeds the limit of {limit} bytes")));
    }
    Ok(bytes)
}

/// Parse `text` (of `file`) as a TOML table, refusing dates and datetimes anywhere: no value
/// of a hydroring file is a date, and serde would take one for a string (`"1979-05-27"`,
/// an expression).
pub fn parse_table(text: &str, file: &str) -> Result<toml::Table> {
    let table: toml::Table = toml::from_str(text).map_err(|e| toml_error(file, e))?;
    if let Some(key) = find_datetime(&table, "") {
        return Err(Error::input(
            file,
            key,
            "a TOML date or datetime is not a number, a name or a path",
        ));
    }
    Ok(table)
}

/// The dotted key of the first date or datetime in `t` (`prefix` leads every key).
fn find_datetime(t: &toml::Table, prefix: &str) -> Option<String> {
    t.iter()
        .find_map(|(k, v)| datetime_in(v, &format!("{prefix}{k}")))
}

fn datetime_in(v: &toml::Value, key: &str) -> Option<String> {
    match v {
        toml::Value::Datetime(_) => Some(key.to_string()),
        toml::Value::Table(t) => find_datetime(t, &format!("{key}.")),
        toml::Value::Array(a) => a
            .iter()
            .enumerate()
            .find_map(|(i, x)| datetime_in(x, &format!("{key}[{}]", i + 1))),
        _ => None,
    }
}

/// Read `path` ([`read_text`], [`parse_table`]) and deserialize it as `T` (unknown keys are
/// errors when `T` denies them).
pub fn read_toml<T: DeserializeOwned>(path: &Path) -> Result<T> {
    let file = path.display().to_string();
    let text = read_text(path)?;
    parse_table(&text, &file)?;
    toml::from_str(&text).map_err(|e| toml_error(&file, e))
}

/// Longest name of a scenario or a method (characters).
pub const MAX_NAME_CHARS: usize = 100;

/// Check that `name` (a scenario's or a method's, which output paths are made of) is one
/// plain path component: non-empty, at most [`MAX_NAME_CHARS`], no `/`, `\\`, control
/// characters or leading `.` (so neither `..` nor a hidden or absolute path).
pub fn check_name(file: &str, key: &str, name: &str) -> Result<()> {
    let bad = name.is_empty()
        || name.chars().count() > MAX_NAME_CHARS
        || name.starts_with('.')
        || name
            .chars()
            .any(|c| c == '/' || c == '\\' || c.is_control());
    if bad {
        return Err(Error::input(
            file,
            key,
            format!(
                "{name:?} is not a plain file name (1 to {MAX_NAME_CHARS} characters, no '/', \
                 '\\', control characters or leading '.')"
            ),
        ));
    }
    Ok(())
}

/// The `.toml` files of `dir`, sorted by name; an empty directory is an input error.
pub fn toml_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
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
    stage(path, contents, true)?.rename_to(path)
}

/// Write `contents` to a fresh temporary sibling `.NAME.PID-K.tmp` of `path` (fsync'd if
/// `sync`; removed again on error, and on SIGINT/SIGTERM while it exists) and return it, for
/// the caller to rename into place.
pub fn stage(path: &Path, contents: &[u8], sync: bool) -> Result<super::publish::Temp> {
    let io = |e| Error::io(path, e);
    let tmp = super::publish::Temp::sibling(path, "tmp");
    let mut f = std::fs::File::create_new(tmp.path()).map_err(io)?;
    f.write_all(contents).map_err(io)?;
    if sync {
        f.sync_all().map_err(io)?;
    }
    Ok(tmp)
}
