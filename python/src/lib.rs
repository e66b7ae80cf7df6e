//! `hydroring._hydroring`: the PyO3 extension behind the Python package `hydroring`
//! (`python/hydroring/__init__.py` wraps it). Every function calls the main crate's library
//! API; errors become Python exceptions with the CLI's messages: `ValueError` for bad input,
//! `OSError` for files that cannot be read, [`RunFailed`] (carrying `t`) for a run that failed.
//! Runs release the GIL, so Python threads run them in parallel.

use hydroring::added_mass::{multipole::MAX_ORDER, Model, Order};
use hydroring::error::Error;
use hydroring::harness::method::{load_method, method_from_table, parse_method};
use hydroring::harness::parameter_sweep::{self as ps, Shard, Sweep};
use hydroring::harness::{self, RunSpec, Scenario};
use hydroring::integrators::MethodConfig;
use hydroring::model::{LockedMomentum, Variant};
use numpy::ndarray::Array2;
use numpy::IntoPyArray;
use pyo3::create_exception;
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyString};
use std::path::PathBuf;

create_exception!(
    _hydroring,
    RunFailed,
    PyRuntimeError,
    "A run that failed (collision, loss of positive definiteness, failed nonlinear solve); \
     `t` is the simulation time it stopped at (None when unknown)."
);

/// `(name, text)` of method files of the repository, built in.
macro_rules! builtin_methods {
    ($($name:literal),* $(,)?) => {
        [$(($name, include_str!(concat!("../../methods/", $name, ".toml")))),*]
    };
}

/// The repository's method files (`methods/NAME.toml`, every one: a Python test compares the
/// list with the directory).
const METHODS: [(&str, &str); 20] = builtin_methods![
    "rk45",
    "rk45-tight",
    "rk45-loose",
    "dop853",
    "verner98",
    "implicit-midpoint",
    "variational",
    "variational-midpoint",
    "gauss4",
    "gauss6",
    "gauss8",
    "radau3",
    "radau5",
    "lobatto3ab",
    "triple-jump",
    "suzuki5",
    "kahan-li9",
    "discrete-gradient",
    "energy-momentum",
    "adaptive-gauss4",
];

/// The Python exception for `e`.
fn py_err(py: Python<'_>, e: Error) -> PyErr {
    let msg = e.to_string();
    match e {
        Error::Io { .. } => PyOSError::new_err(msg),
        _ if e.exit_code() == 2 => PyValueError::new_err(msg),
        _ => {
            let err = RunFailed::new_err(msg);
            if let Err(set) = err.value(py).setattr("t", e.time()) {
                return set;
            }
            err
        }
    }
}

fn bad(key: &str, reason: impl Into<String>) -> Error {
    Error::input("arguments", key, reason)
}

/// A Python value (dict, list, tuple, number, string, bool, numpy scalar or array) as TOML.
fn to_toml(v: &Bound<'_, PyAny>, key: &str) -> Result<toml::Value, Error> {
    let fail = || bad(key, format!("cannot use a {} here", type_name(v)));
    if v.is_instance_of::<PyBool>() {
        return v
            .extract::<bool>()
            .map(toml::Value::Boolean)
            .map_err(|_| fail());
    }
    if v.is_instance_of::<PyInt>() {
        return v
            .extract::<i64>()
            .map(toml::Value::Integer)
            .map_err(|_| fail());
    }
    if v.is_instance_of::<PyFloat>() {
        return v
            .extract::<f64>()
            .map(toml::Value::Float)
            .map_err(|_| fail());
    }
    if v.is_instance_of::<PyString>() {
        return v
            .extract::<String>()
            .map(toml::Value::String)
            .map_err(|_| fail());
    }
    if v.is_instance_of::<PyDict>() {
        return to_table(v, key).map(toml::Value::Table);
    }
    if let Ok(i) = v.extract::<i64>() {
        return Ok(toml::Value::Integer(i));
    }
    if let Ok(x) = v.extract::<f64>() {
        return Ok(toml::Value::Float(x));
    }
    let items = v.try_iter().map_err(|_| fail())?;
    let mut out = Vec::new();
    for (k, item) in items.enumerate() {
        let item = item.map_err(|_| fail())?;
        out.push(to_toml(&item, &format!("{key}[{}]", k + 1))?);
    }
    Ok(toml::Value::Array(out))
}

fn type_name(v: &Bound<'_, PyAny>) -> String {
    v.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "value".into())
}

fn to_table(v: &Bound<'_, PyAny>, key: &str) -> Result<toml::Table, Error> {
    let d: Bound<'_, PyDict> = v.extract().map_err(|_| bad(key, "expected a dict"))?;
    let mut t = toml::Table::new();
    for (k, val) in d.iter() {
        let k: String = k
            .extract()
            .map_err(|_| bad(key, "dict keys must be strings"))?;
        let sub = if key.is_empty() {
            k.clone()
        } else {
            format!("{key}.{k}")
        };
        t.insert(k, to_toml(&val, &sub)?);
    }
    Ok(t)
}

/// A scenario given as a path or as a dict with the scenario file's structure.
fn scenario_arg(v: &Bound<'_, PyAny>) -> Result<Scenario, Error> {
    if v.is_instance_of::<PyDict>() {
        return Scenario::from_table(to_table(v, "")?, "scenario");
    }
    let path: PathBuf = v
        .extract()
        .map_err(|_| bad("scenario", "expected a path or a dict"))?;
    Scenario::load(path)
}

/// A method: a built-in name (`methods/NAME.toml`), a path to a method file, or a dict of
/// method-file fields.
fn method_arg(v: &Bound<'_, PyAny>) -> Result<MethodConfig, Error> {
    if v.is_instance_of::<PyDict>() {
        let t = to_table(v, "method")?;
        let stem = match t.get("integrator").and_then(|i| i.as_str()) {
            Some(i) => i.to_string(),
            None => "method".to_string(),
        };
        return method_from_table(t, "method", &stem);
    }
    let name: String = v
        .extract()
        .map_err(|_| bad("method", "expected a name, a path or a dict"))?;
    if let Some((n, text)) = METHODS.iter().find(|m| m.0 == name) {
        return parse_method(text, &format!("methods/{n}.toml"), n);
    }
    let path = PathBuf::from(&name);
    if path.extension().is_some_and(|e| e == "toml") {
        return load_method(&path);
    }
    Err(bad(
        "method",
        format!(
            "no built-in method named {name:?} (known: {}; or give a path or a dict)",
            methods().join(", ")
        ),
    ))
}

fn parse_order(v: &Bound<'_, PyAny>) -> Result<Order, Error> {
    let expected = |got: String| {
        bad(
            "order",
            format!("expected an integer in 1..={MAX_ORDER} or \"auto\", got {got}"),
        )
    };
    if let Ok(s) = v.extract::<String>() {
        return if s == "auto" {
            Ok(Order::Auto)
        } else {
            Err(expected(format!("{s:?}")))
        };
    }
    match v.extract::<usize>() {
        Ok(n) if (1..=MAX_ORDER).contains(&n) => Ok(Order::Fixed(n)),
        _ => Err(expected(v.to_string())),
    }
}

/// The added-mass model named `name` (the CLI's names: `far-field`, `decoupled`, `multipole`).
fn parse_model(name: &str, key: &str) -> Result<Model, Error> {
    Model::parse(name).ok_or_else(|| {
        bad(
            key,
            format!("unknown model {name:?} (known: {})", Model::known()),
        )
    })
}

/// The model given by name, else the scenario's.
fn model_arg(sc: &Scenario, model: Option<String>) -> Result<Model, Error> {
    model.map_or(Ok(sc.added_mass), |m| parse_model(&m, "added_mass"))
}

/// The overrides of a run besides the method's: truncation order, final time, samples.
struct Overrides {
    order: Order,
    t_end: Option<f64>,
    samples: Option<usize>,
}

/// Apply `rtol`, `atol`, `dt` to `method` and `order`, `t_end`, `samples` to `o`.
fn apply_overrides(
    method: &mut MethodConfig,
    o: &mut Overrides,
    kw: Option<&Bound<'_, PyDict>>,
) -> Result<(), Error> {
    let Some(kw) = kw else { return Ok(()) };
    for (k, v) in kw.iter() {
        let key: String = k
            .extract()
            .map_err(|_| bad("overrides", "non-string key"))?;
        let float = || {
            v.extract::<f64>()
                .map_err(|_| bad(&key, format!("expected a number, got {v}")))
        };
        match key.as_str() {
            "rtol" => method.rtol = Some(float()?),
            "atol" => method.atol = Some(float()?),
            "dt" => method.dt = Some(float()?),
            "order" => o.order = parse_order(&v)?,
            "t_end" => {
                let t = float()?;
                if !(t.is_finite() && t > 0.0) {
                    return Err(bad(&key, format!("must be finite and > 0, got {t}")));
                }
                o.t_end = Some(t);
            }
            "samples" => {
                let max = harness::scenario::MAX_SAMPLES;
                match v.extract::<usize>() {
                    Ok(s) if (2..=max).contains(&s) => o.samples = Some(s),
                    _ => return Err(bad(&key, format!("need 2 to {max}, got {v}"))),
                }
            }
            _ => {
                return Err(bad(
                    &key,
                    "unknown keyword argument (known: rtol, atol, dt, order, t_end, samples)",
                ))
            }
        }
    }
    let named = |e: Error| match e {
        Error::Input { key, reason, .. } => bad(&key, reason),
        e => e,
    };
    method.check_applicable().map_err(named)?;
    method.integrator().map(|_| ()).map_err(named)
}

fn build_spec(
    scenario: &Bound<'_, PyAny>,
    method: &Bound<'_, PyAny>,
    variant: &str,
    added_mass: Option<String>,
    locked_momentum: &str,
    overrides: Option<&Bound<'_, PyDict>>,
) -> Result<RunSpec, Error> {
    let sc = scenario_arg(scenario)?;
    let mut method = method_arg(method)?;
    let model = model_arg(&sc, added_mass)?;
    let variant = Variant::parse(variant).ok_or_else(|| {
        bad(
            "variant",
            format!("expected coupled, decoupled or locked, got {variant:?}"),
        )
    })?;
    let locked = LockedMomentum::parse(locked_momentum).ok_or_else(|| {
        bad(
            "locked_momentum",
            format!("expected total or bodies, got {locked_momentum:?}"),
        )
    })?;
    let mut o = Overrides {
        order: sc.order,
        t_end: None,
        samples: None,
    };
    apply_overrides(&mut method, &mut o, overrides)?;
    let mut spec = RunSpec::new(sc, method, variant);
    spec.added_mass = model.build(o.order);
    spec.locked_momentum = locked;
    spec.t_end = o.t_end.unwrap_or(spec.t_end);
    spec.samples = o.samples.unwrap_or(spec.samples);
    Ok(spec)
}

/// Integrate one scenario. Returns `{"columns", "data", "summary"}`: the `trajectory.csv`
/// column names, its values as a (samples × columns) array, and `summary.json` as JSON text.
#[pyfunction]
#[pyo3(signature = (scenario, *, method=None, variant="coupled", added_mass=None, locked_momentum="total", **overrides))]
fn run<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    method: Option<&Bound<'py, PyAny>>,
    variant: &str,
    added_mass: Option<String>,
    locked_momentum: &str,
    overrides: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let default = PyString::new(py, "rk45").into_any();
    let method = method.unwrap_or(&default);
    let spec = build_spec(
        scenario,
        method,
        variant,
        added_mass,
        locked_momentum,
        overrides,
    )
    .map_err(|e| py_err(py, e))?;
    let result = py
        .detach(|| harness::execute(&spec))
        .map_err(|e| py_err(py, e))?;
    let ring = &result.spec.scenario.ring;
    let columns = harness::run::csv_columns(ring.kind, ring.n);
    let samples = &result.output.samples;
    let flat: Vec<f64> = samples
        .iter()
        .flat_map(|s| harness::run::observation_row(s.t, &s.obs))
        .collect();
    let data = Array2::from_shape_vec((samples.len(), columns.len()), flat)
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    let summary = serde_json::to_string(&harness::run::summary_json(&result.summary))
        .expect("summary serialises");
    let out = PyDict::new(py);
    out.set_item("columns", columns)?;
    out.set_item("data", data.into_pyarray(py))?;
    out.set_item("summary", summary)?;
    Ok(out)
}

fn matrix<'py>(py: Python<'py>, m: &nalgebra::DMatrix<f64>) -> Bound<'py, PyAny> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)])
        .into_pyarray(py)
        .into_any()
}

/// The 2n × 2n added-mass matrix (units ρπa²) of cylinders given as `(x, y, r)` rows.
#[pyfunction]
#[pyo3(signature = (cylinders, order=None, model="multipole"))]
fn added_mass_matrix<'py>(
    py: Python<'py>,
    cylinders: Vec<[f64; 3]>,
    order: Option<&Bound<'py, PyAny>>,
    model: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let compute = || -> Result<nalgebra::DMatrix<f64>, Error> {
        let layout = harness::layout::Layout::new(&cylinders, "cylinders")?;
        let order = order.map(parse_order).transpose()?.unwrap_or_default();
        let m_model = parse_model(model, "model")?.build(order);
        let mut m = nalgebra::DMatrix::zeros(0, 0);
        m_model.matrix(&layout.centres, &layout.radii, &mut m)?;
        Ok(m)
    };
    let m = compute().map_err(|e| py_err(py, e))?;
    Ok(matrix(py, &m))
}

/// `{"centres", "added_mass", "mass"}` at the scenario's initial configuration.
#[pyfunction]
#[pyo3(signature = (scenario, added_mass=None, order=None))]
fn mass<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    added_mass: Option<String>,
    order: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let compute = || {
        let sc = scenario_arg(scenario)?;
        let model = model_arg(&sc, added_mass)?;
        let order = order.map(parse_order).transpose()?.unwrap_or(sc.order);
        harness::run::initial_matrices(&sc, &model.build(order))
    };
    let m = compute().map_err(|e| py_err(py, e))?;
    let c: Vec<f64> = m.centres.iter().flatten().copied().collect();
    let c = Array2::from_shape_vec((m.centres.len(), 2), c).expect("n × 2");
    let out = PyDict::new(py);
    out.set_item("centres", c.into_pyarray(py))?;
    out.set_item("added_mass", matrix(py, &m.added_mass))?;
    out.set_item("mass", matrix(py, &m.mass))?;
    Ok(out)
}

/// Names of the built-in method files.
#[pyfunction]
fn methods() -> Vec<&'static str> {
    METHODS.iter().map(|m| m.0).collect()
}

/// Names of the added-mass models.
#[pyfunction]
fn models() -> Vec<&'static str> {
    Model::ALL.map(Model::name).to_vec()
}

/// `(header, points)`: the `points.csv` header of a sweep file and its number of points.
#[pyfunction]
fn sweep_plan(py: Python<'_>, sweep: PathBuf) -> PyResult<(String, usize)> {
    let s = Sweep::load(&sweep).map_err(|e| py_err(py, e))?;
    Ok((s.header(), s.len()))
}

/// The `points.csv` line of point `i` of a sweep file (runs it).
#[pyfunction]
fn sweep_point(py: Python<'_>, sweep: PathBuf, i: usize) -> PyResult<String> {
    let s = Sweep::load(&sweep).map_err(|e| py_err(py, e))?;
    if i >= s.len() {
        let e = bad("i", format!("point {i} of a sweep of {}", s.len()));
        return Err(py_err(py, e));
    }
    Ok(py.detach(|| s.run_point(i).csv_line()))
}

/// Run a sweep on all local cores (`shard` = "K/N" for a slice); write its outputs to `out` if
/// given; returns the `points.csv` text.
#[pyfunction]
#[pyo3(signature = (sweep, out=None, shard=None))]
fn sweep_local(
    py: Python<'_>,
    sweep: PathBuf,
    out: Option<PathBuf>,
    shard: Option<String>,
) -> PyResult<String> {
    let work = || -> Result<String, Error> {
        let shard = shard
            .as_deref()
            .map(|s| Shard::parse(s, "arguments", "shard"))
            .transpose()?;
        let s = Sweep::load(&sweep)?;
        let rows = s.run(shard, false)?;
        if let Some(dir) = &out {
            ps::write_outputs(dir, &s.description, &s.header(), &rows, shard)?;
        }
        Ok(ps::points_csv(&s.header(), &rows))
    };
    py.detach(work).map_err(|e| py_err(py, e))
}

#[pymodule]
fn _hydroring(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("RunFailed", m.py().get_type::<RunFailed>())?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(added_mass_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(mass, m)?)?;
    m.add_function(wrap_pyfunction!(methods, m)?)?;
    m.add_function(wrap_pyfunction!(models, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_plan, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_point, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_local, m)?)?;
    Ok(())
}
