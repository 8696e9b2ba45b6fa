//! `rotor._rotor`: the native half of the Python package `rotor`.
//!
//! A thin layer: every analysis runs as the `rotor` command line runs it
//! (`rotor_cli::capture::run`: the same option parsing, checks, analyses
//! and `--json` objects), on a thread of its own while the caller's thread
//! waits without the GIL and looks for Ctrl-C between waits. The JSON
//! objects come back as Python values whose numeric arrays are numpy
//! arrays (see `to_py`); the CSV files of the commands that write only
//! CSV are read back into columns (`read_csv`). The Python side
//! (`python/rotor/__init__.py`) names the options and shapes the results.

use std::path::PathBuf;
use std::sync::mpsc;
use std::time::Duration;

use numpy::{PyArray1, PyArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rotor_cli::capture::{self, Failure};
use serde_json::Value;

mod sources {
    include!(concat!(env!("OUT_DIR"), "/sources.rs"));
}

create_exception!(
    _rotor,
    ModelError,
    PyException,
    "A model file that does not compile: the message is the command line's \
     (`error[E…]: …` with `┌─ file:line:col` and the source line); the \
     attributes `code`, `file`, `line`, `col` give the first problem."
);

/// How often the waiting thread looks for a signal (Ctrl-C).
const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// How long an interrupted run is given to stop before it is left to end
/// on its own.
const STOP_WAIT: Duration = Duration::from_secs(5);

/// A failure as the Python exception the package documents.
fn raise(py: Python<'_>, f: Failure) -> PyErr {
    match f {
        Failure::Usage(m) | Failure::Run(m) => PyValueError::new_err(m),
        Failure::Model(m) => model_error(py, &m),
        Failure::Interrupted => pyo3::exceptions::PyKeyboardInterrupt::new_err("interrupted"),
        f @ Failure::Panic(_) => PyRuntimeError::new_err(f.to_string()),
    }
}

/// A `ModelError` with the rendered diagnostics as its message and the
/// first problem's code and place as attributes.
fn model_error(py: Python<'_>, rendered: &str) -> PyErr {
    let err = ModelError::new_err(rendered.to_string());
    let value = err.value(py);
    let first = rendered.lines().next().unwrap_or("");
    let code = first
        .strip_prefix("error[")
        .and_then(|r| r.split_once(']'))
        .map(|(c, _)| c.to_string());
    // `  ┌─ file:line:col`
    let place = rendered
        .lines()
        .find_map(|l| l.trim_start().strip_prefix("┌─ "))
        .and_then(|p| {
            let mut parts = p.rsplitn(3, ':');
            let col = parts.next()?.trim().parse::<usize>().ok()?;
            let line = parts.next()?.trim().parse::<usize>().ok()?;
            Some((parts.next()?.to_string(), line, col))
        });
    let _ = value.setattr("code", code);
    let _ = value.setattr("file", place.as_ref().map(|p| p.0.clone()));
    let _ = value.setattr("line", place.as_ref().map(|p| p.1));
    let _ = value.setattr("col", place.as_ref().map(|p| p.2));
    err
}

/// Run `work` on a thread of its own, waiting for it without the GIL and
/// looking for signals between waits: Ctrl-C asks the run to stop
/// ([`capture::interrupt`]) and raises `KeyboardInterrupt`.
fn off_thread<T: Send + 'static>(
    py: Python<'_>,
    work: impl FnOnce() -> Result<T, Failure> + Send + 'static,
) -> PyResult<T> {
    let (tx, rx) = mpsc::channel();
    std::thread::Builder::new()
        .name("rotor".into())
        // Symbolic derivations recurse; the main thread's 8 MiB is what
        // the command line has.
        .stack_size(64 << 20)
        .spawn(move || {
            let _ = tx.send(work());
        })
        .map_err(|e| PyRuntimeError::new_err(format!("cannot start a thread: {e}")))?;
    // (A receiver is not shared between threads; behind a lock it may be
    // waited on from the thread that runs without the GIL.)
    let rx = std::sync::Mutex::new(rx);
    let wait = |d: Duration| {
        let rx = rx.lock().unwrap_or_else(|e| e.into_inner());
        rx.recv_timeout(d)
    };
    loop {
        match py.detach(|| wait(SIGNAL_POLL)) {
            Ok(Ok(v)) => return Ok(v),
            Ok(Err(f)) => return Err(raise(py, f)),
            Err(mpsc::RecvTimeoutError::Timeout) => {
                if let Err(e) = py.check_signals() {
                    capture::interrupt();
                    let _ = py.detach(|| wait(STOP_WAIT));
                    return Err(e);
                }
            }
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                return Err(PyRuntimeError::new_err(
                    "internal error (a bug in rotor): the run ended without an answer",
                ));
            }
        }
    }
}

/// Run `rotor ARGS` (without the program name) and return the JSON objects
/// it prints with `--json`, as Python values (numeric arrays as numpy
/// arrays, lists of like objects as columns). Raises ValueError for a bad
/// option or value, ModelError for a model file that does not compile,
/// KeyboardInterrupt on Ctrl-C, RuntimeError for a bug.
#[pyfunction]
fn run(py: Python<'_>, args: Vec<String>) -> PyResult<Py<PyList>> {
    let values = off_thread(py, move || capture::run(&args))?;
    let list = PyList::empty(py);
    for v in &values {
        list.append(to_py(py, v)?)?;
    }
    Ok(list.unbind())
}

/// What `rotor symbolic ARGS` prints (`args` after `symbolic`), as text.
#[pyfunction]
fn symbolic_text(py: Python<'_>, args: Vec<String>) -> PyResult<String> {
    off_thread(py, move || {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        rotor_cli::symbolic(&args).map_err(|e| {
            let msg = format!("{e:#}");
            if msg.starts_with("error[") {
                Failure::Model(msg)
            } else {
                let msg = msg.trim().trim_start_matches("error: ");
                let cut = ["\n\nUsage:", "\n\nFor more information"]
                    .iter()
                    .filter_map(|m| msg.find(m))
                    .min()
                    .unwrap_or(msg.len());
                Failure::Run(msg[..cut].trim_end().to_string())
            }
        })
    })
}

/// `rotor response --freq …` (the input fixed in the model's frame) with its
/// numbers handed back as arrays, not JSON (`capture::response`: the same
/// checks and computation): `(components, H)`, H complex, frequencies ×
/// components. For many frequencies the JSON would cost more than the
/// analysis.
#[pyfunction]
#[pyo3(signature = (model, model_file, set, spin, input, output, freqs))]
#[allow(clippy::too_many_arguments)]
fn response_h<'py>(
    py: Python<'py>,
    model: String,
    model_file: Option<PathBuf>,
    set: Vec<String>,
    spin: f64,
    input: String,
    output: String,
    freqs: numpy::PyReadonlyArray1<'py, f64>,
) -> PyResult<(
    Vec<&'static str>,
    Bound<'py, numpy::PyArray2<numpy::Complex64>>,
)> {
    let freqs = freqs.as_slice()?.to_vec();
    let (comps, h) = off_thread(py, move || {
        capture::response(
            &model,
            model_file.as_deref(),
            &set,
            spin,
            &input,
            &output,
            freqs,
        )
    })?;
    let width = comps.len();
    let flat: Vec<numpy::Complex64> = h
        .as_slice()
        .iter()
        .map(|z| numpy::Complex64::new(z.re, z.im))
        .collect();
    let array = PyArray1::from_vec(py, flat).reshape([h.len(), width])?;
    Ok((comps, array))
}

/// `rotor campbell` (`capture::campbell`: the same checks and tracked sweep)
/// with the sweep handed back as arrays instead of CSV files: a dict of
/// `spins` (Hz) and, spins × tracked modes, `freq_hz`, `growth` (Re s),
/// `weight` (the lab weight), and the `whirl` and `label` words (lists of
/// rows, None where absent).
#[pyfunction]
#[pyo3(signature = (model, model_file, set, from, to, points, spins, strict))]
#[allow(clippy::too_many_arguments)]
fn campbell_sweep<'py>(
    py: Python<'py>,
    model: String,
    model_file: Option<PathBuf>,
    set: Vec<String>,
    from: f64,
    to: f64,
    points: String,
    spins: Option<Vec<f64>>,
    strict: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let c = off_thread(py, move || {
        capture::campbell(
            &model,
            model_file.as_deref(),
            &set,
            (from, to, &points),
            spins,
            strict,
        )
    })?;
    let (n, m) = (c.spins_hz.len(), c.modes.len());
    let grid = |get: &dyn Fn(&rotor_sim::TrackedMode, usize) -> f64| {
        let flat: Vec<f64> = (0..n)
            .flat_map(|i| c.modes.iter().map(move |md| (i, md)))
            .map(|(i, md)| get(md, i))
            .collect();
        PyArray1::from_vec(py, flat).reshape([n, m])
    };
    let d = PyDict::new(py);
    d.set_item("spins", PyArray1::from_slice(py, &c.spins_hz))?;
    d.set_item("freq_hz", grid(&|md, i| md.freq_hz[i])?)?;
    d.set_item("growth", grid(&|md, i| md.re[i])?)?;
    d.set_item("weight", grid(&|md, i| md.weight[i])?)?;
    let words = |get: &dyn Fn(&rotor_sim::TrackedMode, usize) -> Option<&'static str>| {
        (0..n)
            .map(|i| c.modes.iter().map(|md| get(md, i)).collect::<Vec<_>>())
            .collect::<Vec<_>>()
    };
    d.set_item(
        "whirl",
        words(&|md, i| md.whirl[i].map(rotor_sim::Whirl::as_str)),
    )?;
    d.set_item("label", words(&|md, i| md.label[i].map(|l| l.as_str())))?;
    Ok(d)
}

/// The names of the bundled models.
#[pyfunction]
fn models() -> Vec<&'static str> {
    rotor::bundled_names()
}

/// The model named by `model` (or the file `model_file`) with the
/// overrides `set` (`NAME=VALUE`), loaded and checked as every command
/// loads it: a dict with its description, `values` (every parameter's
/// value) and `derived` (the derived parameters' values).
#[pyfunction]
#[pyo3(signature = (model, model_file=None, set=Vec::new()))]
fn load(
    py: Python<'_>,
    model: String,
    model_file: Option<PathBuf>,
    set: Vec<String>,
) -> PyResult<Py<PyDict>> {
    let (info, values, derived) = off_thread(py, move || {
        capture::load(&model, model_file.as_deref(), &set)
    })?;
    let d = PyDict::new(py);
    d.set_item("name", &info.name)?;
    d.set_item("title", &info.title)?;
    d.set_item("frame", info.frame.as_str())?;
    d.set_item("units", info.units.map(|u| u.as_str()))?;
    d.set_item("coordinates", &info.coordinates)?;
    d.set_item("rates", &info.rates)?;
    d.set_item("spin", &info.spin)?;
    d.set_item("inputs", &info.inputs)?;
    d.set_item("damping", &info.damping)?;
    d.set_item("initial_guess", &info.initial_guess)?;
    let reports = PyList::empty(py);
    for r in &info.reports {
        reports.append((r.name.as_str(), r.dim))?;
    }
    d.set_item("reports", reports)?;
    let params = PyList::empty(py);
    for (p, v) in info.params.iter().zip(&values) {
        let e = PyDict::new(py);
        e.set_item("name", &p.name)?;
        e.set_item("value", *v)?;
        e.set_item("default", p.default)?;
        e.set_item("unit", &p.unit)?;
        match &p.range {
            Some(r) => {
                e.set_item("range", (r.lo, r.hi, r.lo_closed, r.hi_closed))?;
                e.set_item("range_text", r.to_string())?;
            }
            None => {
                e.set_item("range", py.None())?;
                e.set_item("range_text", py.None())?;
            }
        }
        params.append(e)?;
    }
    d.set_item("params", params)?;
    let der = PyList::empty(py);
    for ((name, formula), (_, v)) in info.derived.iter().zip(&derived) {
        der.append((name.as_str(), formula.as_str(), *v))?;
    }
    d.set_item("derived", der)?;
    Ok(d.unbind())
}

/// A CSV text (as the commands write it: `#` comments, a header, then rows) as columns
/// by header name: a numpy float array where every non-empty field is a
/// number (an empty one is NaN), a list of strings otherwise.
#[pyfunction]
fn read_csv(py: Python<'_>, text: &str) -> PyResult<Py<PyDict>> {
    // (`#` lines are comments: a scan's fingerprint and shard.)
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let mut cols: Vec<Vec<&str>> = vec![Vec::new(); header.len()];
    for (k, line) in lines.enumerate() {
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != header.len() {
            return Err(PyValueError::new_err(format!(
                "CSV line {}: {} fields, the header has {}",
                k + 2,
                fields.len(),
                header.len()
            )));
        }
        for (c, f) in cols.iter_mut().zip(fields) {
            c.push(f);
        }
    }
    let d = PyDict::new(py);
    for (name, col) in header.iter().zip(&cols) {
        let numbers: Option<Vec<f64>> = col
            .iter()
            .map(|f| {
                if f.is_empty() {
                    Some(f64::NAN)
                } else {
                    f.parse::<f64>().ok()
                }
            })
            .collect();
        let any = col.iter().any(|f| !f.is_empty());
        match numbers {
            Some(v) if any || col.is_empty() => d.set_item(*name, PyArray1::from_vec(py, v))?,
            _ => d.set_item(*name, col.clone())?,
        }
    }
    Ok(d.unbind())
}

/// Write the bundled models' files into `dir` (for `rotor symbolic` of a
/// bundled model, which reads its source) and return their names.
fn write_sources(dir: &std::path::Path) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    for (name, text) in sources::SOURCES {
        let path = dir.join(name);
        if std::fs::read_to_string(&path).is_ok_and(|t| t == *text) {
            continue;
        }
        let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
        std::fs::write(&tmp, text)?;
        std::fs::rename(&tmp, &path)?;
    }
    Ok(())
}

/// The folder of the bundled models' files: a folder per content under the
/// system's temporary folder, written at import.
fn sources_dir() -> PathBuf {
    let all: String = sources::SOURCES
        .iter()
        .map(|(n, t)| format!("{n}\0{t}\0"))
        .collect();
    let hash = rotor_gen::fnv1a(all.as_bytes());
    std::env::temp_dir().join(format!("rotor-py-models-{hash:016x}"))
}

/// A JSON value as a Python value. Numbers in arrays become numpy float
/// arrays: an array of numbers (null: NaN) is 1-D, an array of equal-shape
/// arrays of numbers is N-D. A non-empty array of objects with the same
/// keys becomes a dict of columns, each converted the same way (so a list
/// of modes becomes arrays over the modes). Anything else keeps its JSON
/// shape: objects as dicts, other arrays as lists.
fn to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => match n.as_i64() {
            Some(i) => i.into_pyobject(py)?.into_any(),
            None => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Object(map) => {
            let d = PyDict::new(py);
            for (k, x) in map {
                d.set_item(k, to_py(py, x)?)?;
            }
            d.into_any()
        }
        Value::Array(items) => {
            let refs: Vec<&Value> = items.iter().collect();
            list_to_py(py, &refs)?
        }
    })
}

/// [`to_py`] of an array given as its elements.
fn list_to_py<'py>(py: Python<'py>, items: &[&Value]) -> PyResult<Bound<'py, PyAny>> {
    if let Some((shape, true)) = numeric_shape(items) {
        let mut flat = Vec::with_capacity(shape.iter().product());
        for x in items {
            flatten(x, &mut flat);
        }
        let a = PyArray1::from_vec(py, flat);
        return Ok(if shape.len() == 1 {
            a.into_any()
        } else {
            a.reshape(shape)?.into_any()
        });
    }
    if let Some(Value::Object(first)) = items.first() {
        let same_keys = items.iter().all(|x| {
            matches!(x, Value::Object(m) if m.len() == first.len()
                && m.keys().zip(first.keys()).all(|(a, b)| a == b))
        });
        if same_keys {
            let d = PyDict::new(py);
            for k in first.keys() {
                let col: Vec<&Value> = items.iter().map(|x| &x[k.as_str()]).collect();
                d.set_item(k, list_to_py(py, &col)?)?;
            }
            return Ok(d.into_any());
        }
    }
    let list = PyList::empty(py);
    for x in items {
        list.append(to_py(py, x)?)?;
    }
    Ok(list.into_any())
}

/// The shape of an array (given by its elements) whose leaves are all
/// numbers or null, with whether any leaf is a number; `None` when it is
/// ragged or holds anything else.
fn numeric_shape(items: &[&Value]) -> Option<(Vec<usize>, bool)> {
    let mut inner: Option<(Vec<usize>, bool)> = None;
    let mut any = false;
    for x in items {
        let s = match x {
            Value::Number(_) => (Vec::new(), true),
            Value::Null => (Vec::new(), false),
            Value::Array(a) => {
                let refs: Vec<&Value> = a.iter().collect();
                numeric_shape(&refs)?
            }
            _ => return None,
        };
        any |= s.1;
        match &inner {
            None => inner = Some(s),
            Some(i) if i.0 == s.0 => {}
            Some(_) => return None,
        }
    }
    let mut shape = vec![items.len()];
    if let Some((i, _)) = inner {
        shape.extend(i);
    }
    Some((shape, any))
}

/// Append the leaves of a numeric array to `out` (null as NaN).
fn flatten(v: &Value, out: &mut Vec<f64>) {
    match v {
        Value::Number(n) => out.push(n.as_f64().unwrap_or(f64::NAN)),
        Value::Array(a) => a.iter().for_each(|x| flatten(x, out)),
        _ => out.push(f64::NAN),
    }
}

/// The native module: the bundled models are handed to the command line
/// at import.
#[pymodule]
fn _rotor(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let dir = sources_dir();
    // Without the folder only `rotor.symbolic` of a bundled model fails,
    // with the command line's message naming the missing file.
    let _ = write_sources(&dir);
    let dir: &'static str = Box::leak(dir.display().to_string().into_boxed_str());
    capture::set_bundled(rotor::models::bundled(), dir);
    m.add("ModelError", m.py().get_type::<ModelError>())?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(models, m)?)?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(read_csv, m)?)?;
    m.add_function(wrap_pyfunction!(symbolic_text, m)?)?;
    m.add_function(wrap_pyfunction!(response_h, m)?)?;
    m.add_function(wrap_pyfunction!(campbell_sweep, m)?)?;
    Ok(())
}
