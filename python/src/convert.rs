//! Python values → TOML, under the limits the command line has for files (docs/python.md,
//! "Limits"): nesting at most [`MAX_DEPTH`] levels and no cycle (a dict containing itself, or
//! a list nested thousands deep, crashed the interpreter with SIGSEGV), every list, tuple,
//! array or iterator at most [`MAX_ITEMS`] items checked *before* it is converted (an endless
//! iterator or a 10⁸-element array was converted element by element and aborted at ~3 GB;
//! iterators are consumed for at most `MAX_ITEMS + 1` items), every string at most
//! [`MAX_STRING`] bytes, and the whole value at most [`MAX_TOTAL`] bytes of TOML-text
//! equivalent (the 4 MiB file limit). Non-string keys, None, bytes, complex numbers, objects
//! and arrays of other dtypes are `TypeError`; NaN or infinite floats, integers beyond 64 bits,
//! and every limit are `ValueError`; each message names the key path (`system.springs[2]`).

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyBytes, PyDict, PyFloat, PyInt, PyString};

/// Deepest nesting of dicts and lists (a scenario file nests three levels).
pub const MAX_DEPTH: usize = 32;
/// Most items of one list, tuple, array or iterator (the cylinder limit is 1000).
pub const MAX_ITEMS: usize = 10_000;
/// Longest string (bytes): the expression limit.
pub const MAX_STRING: usize = hydroring::expr::MAX_LEN;
/// Largest value as a whole, in bytes of TOML text it amounts to: the 4 MiB file limit.
pub const MAX_TOTAL: usize = hydroring::harness::files::MAX_FILE_BYTES as usize;

fn type_error(key: &str, reason: impl std::fmt::Display) -> PyErr {
    PyTypeError::new_err(format!("arguments: {}: {reason}", shown(key)))
}

fn value_error(key: &str, reason: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(format!("arguments: {}: {reason}", shown(key)))
}

fn shown(key: &str) -> &str {
    if key.is_empty() {
        "scenario"
    } else {
        key
    }
}

fn type_name(v: &Bound<'_, PyAny>) -> String {
    v.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "value".into())
}

/// The state of one conversion: the containers on the current path (cycle detection) and the
/// size so far.
#[derive(Default)]
pub struct Converter {
    path: Vec<usize>,
    total: usize,
}

impl Converter {
    fn spend(&mut self, key: &str, bytes: usize) -> PyResult<()> {
        self.total += bytes;
        if self.total > MAX_TOTAL {
            return Err(value_error(
                key,
                format!("the value exceeds the limit of {MAX_TOTAL} bytes of TOML text"),
            ));
        }
        Ok(())
    }

    /// Enter the container `v` at `key`: depth and cycle checks.
    fn enter(&mut self, v: &Bound<'_, PyAny>, key: &str) -> PyResult<()> {
        let id = v.as_ptr() as usize;
        if self.path.contains(&id) {
            return Err(value_error(key, "contains itself (a cycle)"));
        }
        if self.path.len() >= MAX_DEPTH {
            return Err(value_error(
                key,
                format!("nested deeper than {MAX_DEPTH} levels"),
            ));
        }
        self.path.push(id);
        Ok(())
    }

    /// A dict as a TOML table.
    pub fn table(&mut self, v: &Bound<'_, PyAny>, key: &str) -> PyResult<toml::Table> {
        let d = v
            .cast::<PyDict>()
            .map_err(|_| type_error(key, format!("expected a dict, got a {}", type_name(v))))?;
        if d.len() > MAX_ITEMS {
            return Err(value_error(key, format!("more than {MAX_ITEMS} keys")));
        }
        self.enter(v, key)?;
        let mut t = toml::Table::new();
        for (k, val) in d.iter() {
            let k: String = k.extract().map_err(|_| {
                type_error(
                    key,
                    format!("dict keys must be strings, got a {}", type_name(&k)),
                )
            })?;
            let sub = if key.is_empty() {
                k.clone()
            } else {
                format!("{key}.{k}")
            };
            self.spend(&sub, k.len() + 4)?;
            let x = self.value(&val, &sub)?;
            t.insert(k, x);
        }
        self.path.pop();
        Ok(t)
    }

    /// Any accepted value as TOML.
    pub fn value(&mut self, v: &Bound<'_, PyAny>, key: &str) -> PyResult<toml::Value> {
        if let Some(x) = self.scalar(v, key)? {
            return Ok(x);
        }
        if v.is_instance_of::<PyDict>() {
            return self.table(v, key).map(toml::Value::Table);
        }
        if v.is_instance_of::<PyBytes>() || v.is_none() {
            return Err(type_error(
                key,
                format!("cannot use a {} here", type_name(v)),
            ));
        }
        if v.hasattr("dtype")? && v.hasattr("shape")? {
            return self.array(v, key);
        }
        self.sequence(v, key)
    }

    /// Booleans, integers, floats and strings (`None` for anything else).
    fn scalar(&mut self, v: &Bound<'_, PyAny>, key: &str) -> PyResult<Option<toml::Value>> {
        if v.is_instance_of::<PyBool>() {
            self.spend(key, 5)?;
            return Ok(Some(toml::Value::Boolean(v.extract()?)));
        }
        if v.is_instance_of::<PyInt>() {
            let i: i64 = v
                .extract()
                .map_err(|_| value_error(key, format!("integer {v} is beyond 64 bits")))?;
            self.spend(key, 20)?;
            return Ok(Some(toml::Value::Integer(i)));
        }
        if v.is_instance_of::<PyFloat>() {
            let x: f64 = v.extract()?;
            if !x.is_finite() {
                return Err(value_error(key, format!("must be finite, got {x}")));
            }
            self.spend(key, 24)?;
            return Ok(Some(toml::Value::Float(x)));
        }
        if v.is_instance_of::<PyString>() {
            let s: String = v.extract()?;
            if s.len() > MAX_STRING {
                return Err(value_error(
                    key,
                    format!(
                        "a string of {} bytes exceeds the limit of {MAX_STRING}",
                        s.len()
                    ),
                ));
            }
            self.spend(key, s.len() + 2)?;
            return Ok(Some(toml::Value::String(s)));
        }
        Ok(None)
    }

    /// A numpy array or scalar: dtype and shape checked before anything is converted.
    fn array(&mut self, v: &Bound<'_, PyAny>, key: &str) -> PyResult<toml::Value> {
        let kind: String = v.getattr("dtype")?.getattr("kind")?.extract()?;
        if !["b", "i", "u", "f"].contains(&kind.as_str()) {
            let dt = v.getattr("dtype")?.str()?.to_string();
            return Err(type_error(
                key,
                format!("an array of dtype {dt} (need bool, integer or float)"),
            ));
        }
        let shape: Vec<usize> = v.getattr("shape")?.extract()?;
        if shape.len() > MAX_DEPTH.saturating_sub(self.path.len()) {
            return Err(value_error(
                key,
                format!("nested deeper than {MAX_DEPTH} levels"),
            ));
        }
        let size = shape.iter().try_fold(1usize, |n, &d| n.checked_mul(d));
        if size.is_none_or(|n| n > MAX_ITEMS) {
            return Err(value_error(
                key,
                format!("an array of shape {shape:?} has more than {MAX_ITEMS} items"),
            ));
        }
        // Bounded now: the plain Python value (a scalar for shape ()).
        let plain = v.call_method0("tolist")?;
        if shape.is_empty() {
            return self
                .scalar(&plain, key)?
                .ok_or_else(|| type_error(key, format!("cannot use a {} here", type_name(v))));
        }
        self.value(&plain, key)
    }

    /// A list, tuple, or any other iterable (at most `MAX_ITEMS + 1` items taken).
    fn sequence(&mut self, v: &Bound<'_, PyAny>, key: &str) -> PyResult<toml::Value> {
        let fail = || type_error(key, format!("cannot use a {} here", type_name(v)));
        if let Ok(n) = v.len() {
            if n > MAX_ITEMS {
                return Err(value_error(
                    key,
                    format!("{n} items, more than {MAX_ITEMS}"),
                ));
            }
        }
        let items = v.try_iter().map_err(|_| fail())?;
        self.enter(v, key)?;
        let mut out = Vec::new();
        for (k, item) in items.enumerate() {
            if k == MAX_ITEMS {
                return Err(value_error(key, format!("more than {MAX_ITEMS} items")));
            }
            let item = item?;
            out.push(self.value(&item, &format!("{key}[{}]", k + 1))?);
        }
        self.path.pop();
        Ok(toml::Value::Array(out))
    }
}
