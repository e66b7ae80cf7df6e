//! `hydroring._hydroring`: the PyO3 extension behind the Python package `hydroring`
//! (`python/hydroring/__init__.py` wraps it). Every function calls the main crate's library
//! API; errors become Python exceptions with the CLI's messages: `ValueError` for bad input,
//! `OSError` for files that cannot be read, [`RunFailed`] (carrying `t`) for a run that failed.
//! Runs release the GIL, so Python threads run them in parallel.

use hydroring::added_mass::{multipole::MAX_ORDER, Model, Order};
use hydroring::error::Error;
use hydroring::harness::limits::Cancel;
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
use pyo3::types::{PyDict, PyString};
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

mod convert;

/// A dict as a TOML table under the conversion limits ([`convert`]); `key` prefixes the paths.
fn to_table(v: &Bound<'_, PyAny>, key: &str) -> PyResult<toml::Table> {
    convert::Converter::default().table(v, key)
}

/// `e` as a Python exception (needs the GIL, which every caller holds).
fn raise(e: Error) -> PyErr {
    Python::attach(|py| py_err(py, e))
}

/// A scenario given as a path or as a dict with the scenario file's structure.
fn scenario_arg(v: &Bound<'_, PyAny>) -> PyResult<Scenario> {
    if v.is_instance_of::<PyDict>() {
        return Scenario::from_table(to_table(v, "")?, "scenario").map_err(raise);
    }
    let path: PathBuf = v.extract().map_err(|_| {
        pyo3::exceptions::PyTypeError::new_err("arguments: scenario: expected a path or a dict")
    })?;
    Scenario::load(path).map_err(raise)
}

/// A method: a built-in name (`methods/NAME.toml`), a path to a method file, or a dict of
/// method-file fields.
fn method_arg(v: &Bound<'_, PyAny>) -> PyResult<MethodConfig> {
    if v.is_instance_of::<PyDict>() {
        let t = to_table(v, "method")?;
        let stem = match t.get("integrator").and_then(|i| i.as_str()) {
            Some(i) => i.to_string(),
            None => "method".to_string(),
        };
        return method_from_table(t, "method", &stem).map_err(raise);
    }
    let name: String = v.extract().map_err(|_| {
        pyo3::exceptions::PyTypeError::new_err(
            "arguments: method: expected a name, a path or a dict",
        )
    })?;
    method_named(&name).map_err(raise)
}

/// A built-in method name or a path to a method file.
fn method_named(name: &str) -> Result<MethodConfig, Error> {
    let name = name.to_string();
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
    max_seconds: Option<f64>,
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
        let float = || match v.extract::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            Ok(x) => Err(bad(&key, format!("must be finite, got {x}"))),
            Err(_) => Err(bad(
                &key,
                format!("expected a number, got {}", v.get_type()),
            )),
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
            "max_seconds" => {
                let s = harness::limits::check_max_seconds("arguments", &key, float()?)?;
                o.max_seconds = Some(s);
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
                    "unknown keyword argument (known: rtol, atol, dt, order, t_end, samples, max_seconds)",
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
) -> PyResult<RunSpec> {
    let sc = scenario_arg(scenario)?;
    let method = method_arg(method)?;
    build_rest(sc, method, variant, added_mass, locked_momentum, overrides).map_err(raise)
}

fn build_rest(
    sc: Scenario,
    mut method: MethodConfig,
    variant: &str,
    added_mass: Option<String>,
    locked_momentum: &str,
    overrides: Option<&Bound<'_, PyDict>>,
) -> Result<RunSpec, Error> {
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
        max_seconds: None,
    };
    apply_overrides(&mut method, &mut o, overrides)?;
    let mut spec = RunSpec::new(sc, method, variant);
    spec.added_mass = model.build(o.order);
    spec.locked_momentum = locked;
    spec.t_end = o.t_end.unwrap_or(spec.t_end);
    spec.samples = o.samples.unwrap_or(spec.samples);
    spec.max_seconds = o.max_seconds;
    Ok(spec)
}

/// Integrate one scenario. Returns `{"columns", "data", "summary"}`: the `trajectory.csv`
/// column names, its values as a (samples × columns) array (with a gait, the last column is the
/// work `W`), and `summary.json` as JSON text (with a gait, its `gait` object).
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
    let mut spec = build_spec(
        scenario,
        method,
        variant,
        added_mass,
        locked_momentum,
        overrides,
    )?;
    let cancel = Cancel::default();
    spec.cancel = Some(cancel.clone());
    let result =
        interruptible(py, &cancel, || harness::execute(&spec))?.map_err(|e| py_err(py, e))?;
    let ring = &result.spec.scenario.ring;
    let mut columns = harness::run::csv_columns(ring.kind, ring.n);
    // A run with a gait: the actuators' work W at each sample, the last column of
    // trajectory.csv.
    let work = result.gait.as_ref().map(|g| &g.work);
    if work.is_some() {
        columns.push("W".into());
    }
    let samples = &result.output.samples;
    let flat: Vec<f64> = samples
        .iter()
        .enumerate()
        .flat_map(|(k, s)| {
            let mut row = harness::run::observation_row(s.t, &s.obs);
            row.extend(work.map(|w| w[k.min(w.len() - 1)]));
            row
        })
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
    let sc = scenario_arg(scenario)?;
    let compute = || {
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

/// `(header, points, text)`: a sweep file read once ([`Sweep::ship`]: its description,
/// scenario, method and axes as one text) for workers that must not read the files again.
#[pyfunction]
fn sweep_ship(py: Python<'_>, sweep: PathBuf) -> PyResult<(String, usize, String)> {
    let s = Sweep::load(&sweep).map_err(|e| py_err(py, e))?;
    Ok((s.header(), s.len(), s.ship()))
}

/// The `points.csv` records of points `start..end` of a shipped sweep (runs them, one after
/// the other; Ctrl-C stops them).
#[pyfunction]
fn sweep_points_shipped(
    py: Python<'_>,
    text: &str,
    start: usize,
    end: usize,
) -> PyResult<Vec<String>> {
    let mut s = Sweep::unship(text).map_err(|e| py_err(py, e))?;
    if start >= end || end > s.len() {
        let e = bad(
            "points",
            format!("{start}..{end} is not a range of the {} points", s.len()),
        );
        return Err(py_err(py, e));
    }
    let cancel = Cancel::default();
    s.cancel = Some(cancel.clone());
    let lines = interruptible(py, &cancel, || {
        (start..end)
            .map(|i| s.run_point(i).csv_line())
            .collect::<Vec<_>>()
    })?;
    Ok(lines)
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
    let load = || -> Result<(Sweep, Option<Shard>), Error> {
        let s = Sweep::load(&sweep)?;
        let shard = shard
            .as_deref()
            .map(|k| Shard::parse(k, "arguments", "shard"))
            .transpose()?;
        if let Some(k) = shard {
            k.check(s.len(), "arguments", "shard")?;
        }
        if let Some(dir) = &out {
            ps::check_out(dir)?;
        }
        Ok((s, shard))
    };
    let (mut s, shard) = load().map_err(|e| py_err(py, e))?;
    let cancel = Cancel::default();
    s.cancel = Some(cancel.clone());
    let work = || -> Result<String, Error> {
        let rows = s.run(shard, false)?;
        if let Some(dir) = &out {
            ps::write_outputs(dir, &s.description, &s.header(), &rows, shard)?;
        }
        Ok(ps::points_csv(&s.header(), &rows))
    };
    interruptible(py, &cancel, work)?.map_err(|e| py_err(py, e))
}

/// Run `work` on a thread of its own while this thread, without the GIL, checks for Python
/// signals every 20 ms: on one (Ctrl-C), `cancel` is set, the work stops after its current step
/// ([`Cancel`], an observer of every run) and the signal's exception (KeyboardInterrupt) is
/// raised once the work has stopped.
fn interruptible<T: Send>(
    py: Python<'_>,
    cancel: &Cancel,
    work: impl FnOnce() -> T + Send,
) -> PyResult<T> {
    let (out, signal) = py.detach(|| {
        std::thread::scope(|scope| {
            let h = std::thread::Builder::new()
                .stack_size(8 << 20)
                .spawn_scoped(scope, work)
                .map_err(|e| PyRuntimeError::new_err(format!("cannot start a thread: {e}")));
            let h = match h {
                Ok(h) => h,
                Err(e) => return (Err(e), None),
            };
            let mut signal = None;
            while !h.is_finished() {
                std::thread::sleep(std::time::Duration::from_millis(20));
                if signal.is_none() {
                    if let Err(e) = Python::attach(|py| py.check_signals()) {
                        cancel.cancel();
                        signal = Some(e);
                    }
                }
            }
            let out = h
                .join()
                .map_err(|_| PyRuntimeError::new_err("the computation panicked"));
            (out, signal)
        })
    });
    match signal {
        Some(e) => Err(e),
        None => out,
    }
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
    m.add_function(wrap_pyfunction!(sweep_ship, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_points_shipped, m)?)?;
    m.add("MAX_DEPTH", convert::MAX_DEPTH)?;
    m.add("MAX_ITEMS", convert::MAX_ITEMS)?;
    Ok(())
}
