//! # apsis for Python
//!
//! PyO3 bindings of the apsis library (issue 27): every command of the `apsis` binary
//! as a function that returns what the command's `--format json` prints, as Python
//! dicts, with the bulk data (ephemeris, Monte Carlo trials) as NumPy arrays. The
//! functions call the same library entry points as `src/cli` (`commands::report_json`,
//! `commands::propagate::propagate_json`, `commands::optimize::optimize_verified`, the runners in `commands/`,
//! `target`, `campaign`, `mc`), so a result is the command line's, not a second
//! implementation of it.
//!
//! Long calls run on a worker thread while the calling thread, the GIL released,
//! waits for it in slices of [`POLL`]: between slices it hands progress to the
//! caller's callback and checks for signals (Ctrl-C). The loops that report progress
//! (Monte Carlo trials, optimizer iterations) are also where a call is cancelled:
//! their observer unwinds with [`Interrupted`] (`resume_unwind`, so no panic message),
//! which the worker catches. A call with no such loop (propagate, target, evaluate,
//! eol) returns `KeyboardInterrupt` at once and its worker finishes on its own, its
//! temporary folder removed when it ends.
//!
//! Process-wide state of the library (the data-usage record, the trial observer) is
//! per command; [`RUN_LOCK`] runs one command at a time in a process, as the command
//! line does.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyKeyboardInterrupt, PyRuntimeError, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyBytes, PyDict, PyFloat, PyInt, PyList, PyModule, PyString, PyTuple};
use pyo3::IntoPyObjectExt;

use apsis::schema::problem::Problem as RsProblem;

create_exception!(
    _apsis,
    ApsisError,
    PyException,
    "An apsis command failed; `exit_code` is the command line's exit code for it."
);
create_exception!(
    _apsis,
    InputError,
    ApsisError,
    "Bad input (exit code 2): `context` (file or table), `key` (the field) and `value` \
     name what was refused."
);
create_exception!(
    _apsis,
    ReentryError,
    ApsisError,
    "The orbit decayed to the reentry altitude during the run (exit code 1)."
);
create_exception!(
    _apsis,
    NumericalError,
    ApsisError,
    "A numerical method or model failed (exit code 3)."
);

/// How often the waiting thread wakes to deliver progress and check for signals.
const POLL: Duration = Duration::from_millis(50);

/// One apsis command at a time in this process (module docs).
static RUN_LOCK: Mutex<()> = Mutex::new(());

/// The unwinding payload of a cancelled call (module docs).
struct Interrupted;

/// The Python exception of a library error, with the command line's exit code and,
/// for bad input, the context, key and value as attributes.
fn to_py_err(e: &apsis::ApsisError) -> PyErr {
    use apsis::ApsisError as E;
    let code = apsis::cli::exit_code_for(e);
    let msg = e.to_string();
    Python::attach(|py| {
        let err = match e {
            E::Reentry { .. } => ReentryError::new_err(msg.clone()),
            _ if code == 2 => InputError::new_err(msg.clone()),
            _ if code == 3 => NumericalError::new_err(msg.clone()),
            _ => ApsisError::new_err(msg.clone()),
        };
        let value = err.value(py);
        let (context, key, val): (Option<String>, Option<String>, Option<String>) = match e {
            E::InvalidInput {
                context,
                field,
                value,
                ..
            } => (
                Some(context.clone()),
                Some(field.clone()),
                Some(value.clone()),
            ),
            E::Parse { path, message, .. } => (
                Some(path.display().to_string()),
                first_quoted(message),
                None,
            ),
            E::Io { path, .. } => (Some(path.display().to_string()), None, None),
            _ => (None, None, None),
        };
        let _ = value.setattr("exit_code", code);
        let _ = value.setattr("context", context);
        let _ = value.setattr("key", key);
        let _ = value.setattr("value", val);
        err
    })
}

/// The first `back-quoted` word of a parser message: the key it names.
fn first_quoted(message: &str) -> Option<String> {
    let start = message.find('`')? + 1;
    let len = message[start..].find('`')?;
    Some(message[start..start + len].to_string())
}

// ---------------------------------------------------------------------------------
// Problems
// ---------------------------------------------------------------------------------

/// A validated apsis problem (the problem file's schema, `docs/problem-file.md`).
#[pyclass(frozen, module = "apsis._apsis")]
struct Problem {
    inner: RsProblem,
}

#[pymethods]
impl Problem {
    /// The problem's `name` (its default output folder under `results/`), if set.
    #[getter]
    fn name(&self) -> Option<String> {
        self.inner.name.clone()
    }

    /// The file the problem was read from; for a dict, the `path` it was given
    /// (relative data paths resolve from its folder).
    #[getter]
    fn source_path(&self) -> PathBuf {
        self.inner.source_path.clone()
    }

    fn __repr__(&self) -> String {
        format!(
            "apsis.Problem(name={:?}, source_path={:?})",
            self.inner.name.as_deref().unwrap_or(""),
            self.inner.source_path.display().to_string()
        )
    }
}

/// Read and validate a problem: `source` is a path (str or os.PathLike) to a TOML
/// problem file, or a dict with the file's schema (nested dicts for tables, lists for
/// arrays). A dict's relative data paths resolve from the folder of `path` (default:
/// a file `<dict>` in the current folder), which also names it in error messages.
#[pyfunction]
#[pyo3(signature = (source, *, path = None))]
fn load(source: &Bound<'_, PyAny>, path: Option<PathBuf>) -> PyResult<Problem> {
    load_rs(source, path).map(|inner| Problem { inner })
}

fn load_rs(source: &Bound<'_, PyAny>, path: Option<PathBuf>) -> PyResult<RsProblem> {
    if let Ok(p) = source.cast::<Problem>() {
        return Ok(p.get().inner.clone());
    }
    if let Ok(d) = source.cast::<PyDict>() {
        let table = to_toml_table(d, "")?;
        let text = toml::to_string(&table).map_err(|e| {
            InputError::new_err(format!("problem dict: cannot be written as TOML: {e}"))
        })?;
        let path = path.unwrap_or_else(|| PathBuf::from("<dict>"));
        return RsProblem::from_str_with_path(&text, &path).map_err(|e| to_py_err(&e));
    }
    if source.is_instance_of::<PyString>() || source.hasattr("__fspath__")? {
        let file: PathBuf = source.extract()?;
        return RsProblem::from_file(&file).map_err(|e| to_py_err(&e));
    }
    Err(PyTypeError::new_err(format!(
        "a problem is an apsis.Problem, a path to a TOML problem file or a dict, not {}",
        source.get_type().name()?
    )))
}

/// A dict as a TOML table; `at` is the key path so far, for messages.
fn to_toml_table(d: &Bound<'_, PyDict>, at: &str) -> PyResult<toml::Table> {
    let mut t = toml::Table::new();
    for (k, v) in d.iter() {
        let key: String = k.extract().map_err(|_| {
            PyTypeError::new_err(format!(
                "problem dict{}: key {} is not a string",
                if at.is_empty() {
                    String::new()
                } else {
                    format!(" at `{at}`")
                },
                k.repr().map(|r| r.to_string()).unwrap_or_default()
            ))
        })?;
        let here = if at.is_empty() {
            key.clone()
        } else {
            format!("{at}.{key}")
        };
        t.insert(key, to_toml_value(&v, &here)?);
    }
    Ok(t)
}

fn to_toml_value(v: &Bound<'_, PyAny>, at: &str) -> PyResult<toml::Value> {
    // bool before int: a Python bool is an int.
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        let i: i64 = v.extract().map_err(|_| {
            InputError::new_err(format!("problem dict: `{at}` = {v}: integer out of range"))
        })?;
        return Ok(toml::Value::Integer(i));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(v.extract()?));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        return Ok(toml::Value::Table(to_toml_table(d, at)?));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let mut out = Vec::new();
        for (i, item) in v.try_iter()?.enumerate() {
            out.push(to_toml_value(&item?, &format!("{at}[{i}]"))?);
        }
        return Ok(toml::Value::Array(out));
    }
    // NumPy scalars and arrays: their Python values (`tolist`).
    if v.hasattr("tolist")? && v.get_type().module()?.to_string().starts_with("numpy") {
        return to_toml_value(&v.call_method0("tolist")?, at);
    }
    Err(PyTypeError::new_err(format!(
        "problem dict: `{at}` is a {}; a problem value is a bool, int, float, str, list or dict",
        v.get_type().name()?
    )))
}

// ---------------------------------------------------------------------------------
// Running a command
// ---------------------------------------------------------------------------------

/// What the worker tells the waiting thread.
enum Progress {
    /// `done` of `total` trials of the batch `label`.
    Trials {
        label: String,
        done: u64,
        total: u64,
    },
    /// An optimizer event, as key/value pairs.
    Optimizer(serde_json::Value),
}

/// Everything a command's worker gets: where to write, the progress channel and the
/// cancel flag its observers check.
struct Job {
    out: PathBuf,
    progress: mpsc::Sender<Progress>,
    cancel: Arc<AtomicBool>,
}

impl Job {
    /// Unwind with [`Interrupted`] if the caller asked to stop.
    fn check_cancel(cancel: &AtomicBool) {
        if cancel.load(Ordering::Relaxed) {
            std::panic::resume_unwind(Box::new(Interrupted));
        }
    }

    /// The optimizer's observer: events to the channel, cancellation between them.
    fn optimizer_observer(&self) -> apsis::optimize::progress::Observer {
        use apsis::optimize::progress::Event;
        let tx = Mutex::new(self.progress.clone());
        let cancel = self.cancel.clone();
        apsis::optimize::progress::Observer::new(move |e: &Event| {
            Job::check_cancel(&cancel);
            let v = match e {
                Event::Starts { count } => serde_json::json!({"event": "starts", "count": count}),
                Event::Start {
                    index,
                    offset_orbits,
                } => {
                    serde_json::json!({"event": "start", "index": index, "offset_orbits": offset_orbits})
                }
                Event::TradePoints { count } => {
                    serde_json::json!({"event": "trade_points", "count": count})
                }
                Event::TradePoint {
                    index,
                    target_alt_km,
                } => {
                    serde_json::json!({"event": "trade_point", "index": index, "target_alt_km": target_alt_km})
                }
                Event::Iteration {
                    pass,
                    record,
                    fuel_unit_kg,
                } => serde_json::json!({
                    "event": "iteration",
                    "pass": pass,
                    "iteration": record.iteration,
                    "fuel_kg": record.objective * fuel_unit_kg,
                    "max_violation": record.max_violation,
                    "trust_radius": record.trust_radius,
                    "accepted": record.accepted,
                    "line": apsis::optimize::progress::iteration_line(*pass, record, *fuel_unit_kg),
                }),
                Event::Phase(what) => serde_json::json!({"event": "phase", "phase": what}),
            };
            if let Ok(tx) = tx.lock() {
                let _ = tx.send(Progress::Optimizer(v));
            }
        })
    }
}

/// The output folder of a call: the caller's (kept), or a temporary one removed when
/// the worker ends.
struct OutDir {
    path: PathBuf,
    temporary: bool,
}

impl OutDir {
    fn new(output: Option<PathBuf>) -> std::io::Result<Self> {
        static NEXT: AtomicU64 = AtomicU64::new(0);
        let (path, temporary) = match output {
            Some(p) => (p, false),
            None => (
                std::env::temp_dir().join(format!(
                    "apsis-py-{}-{}",
                    std::process::id(),
                    NEXT.fetch_add(1, Ordering::Relaxed)
                )),
                true,
            ),
        };
        std::fs::create_dir_all(&path)?;
        Ok(Self { path, temporary })
    }
}

impl Drop for OutDir {
    fn drop(&mut self) {
        if self.temporary {
            let _ = std::fs::remove_dir_all(&self.path);
        }
    }
}

/// What a worker hands back: the command's JSON document and any arrays.
struct Outcome {
    json: serde_json::Value,
    arrays: Arrays,
}

/// Bulk results, converted to NumPy on the calling thread.
#[derive(Default)]
enum Arrays {
    #[default]
    None,
    /// The ephemeris of `propagate`.
    Ephemeris(Vec<apsis::SpacecraftState>),
    /// A trials CSV (header, then columns of numbers; empty cells NaN).
    Trials {
        columns: Vec<String>,
        values: Vec<Vec<f64>>,
    },
}

/// Run `work` on a worker thread (module docs): the GIL released, progress to
/// `callback`, Ctrl-C and callback errors cancelling the call. A `cancellable` call
/// reports progress from its loops and stops at the next report; any other returns
/// at once and leaves its worker to finish.
fn run_command(
    py: Python<'_>,
    output: Option<PathBuf>,
    callback: Option<Py<PyAny>>,
    cancellable: bool,
    work: impl FnOnce(&Job) -> apsis::Result<Outcome> + Send + 'static,
) -> PyResult<Py<PyAny>> {
    let out = OutDir::new(output.clone()).map_err(|e| {
        InputError::new_err(format!(
            "output folder {}: {e}",
            output
                .as_deref()
                .unwrap_or(Path::new("(temporary)"))
                .display()
        ))
    })?;
    let (ptx, prx) = mpsc::channel::<Progress>();
    let (dtx, mut drx) = mpsc::channel::<std::thread::Result<apsis::Result<Outcome>>>();
    let cancel = Arc::new(AtomicBool::new(false));
    let job = Job {
        out: out.path.clone(),
        progress: ptx,
        cancel: cancel.clone(),
    };
    std::thread::Builder::new()
        .name("apsis".into())
        .spawn(move || {
            let _lock = RUN_LOCK.lock().unwrap_or_else(|p| p.into_inner());
            apsis::data::usage::reset();
            let tx = job.progress.clone();
            let cancel = job.cancel.clone();
            apsis::mc::driver::set_trial_observer(Some(Arc::new(
                move |label: &str, done: u64, total: u64| {
                    Job::check_cancel(&cancel);
                    let _ = tx.send(Progress::Trials {
                        label: label.to_string(),
                        done,
                        total,
                    });
                },
            )));
            let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| work(&job)));
            apsis::mc::driver::set_trial_observer(None);
            // The folder goes (if temporary) before the caller hears the result.
            drop(out);
            let _ = dtx.send(result);
        })
        .map_err(|e| PyRuntimeError::new_err(format!("cannot start the apsis thread: {e}")))?;

    let mut pending: Option<PyErr> = None;
    loop {
        // The receiver goes into the GIL-free closure and back (it is not `Sync`).
        let (r, back) = py.detach(move || {
            let r = drx.recv_timeout(POLL);
            (r, drx)
        });
        drx = back;
        for p in prx.try_iter() {
            if pending.is_some() {
                continue;
            }
            if let Some(cb) = &callback {
                if let Err(e) = call_progress(py, cb, p) {
                    cancel.store(true, Ordering::Relaxed);
                    pending = Some(e);
                }
            }
        }
        if pending.is_none() {
            if let Err(e) = py.check_signals() {
                cancel.store(true, Ordering::Relaxed);
                pending = Some(e);
            }
        }
        match r {
            Ok(result) => {
                if let Some(e) = pending {
                    return Err(e);
                }
                return match result {
                    Ok(Ok(outcome)) => outcome_to_py(py, outcome),
                    Ok(Err(e)) => Err(to_py_err(&e)),
                    Err(payload) if payload.is::<Interrupted>() => {
                        Err(PyKeyboardInterrupt::new_err("apsis call interrupted"))
                    }
                    Err(payload) => Err(PyRuntimeError::new_err(format!(
                        "apsis failed internally (a bug; please report it): {}",
                        payload
                            .downcast_ref::<String>()
                            .cloned()
                            .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                            .unwrap_or_default()
                    ))),
                };
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {
                // A call whose loops report progress stops at its next report; the
                // others are left to finish on their own (module docs).
                if !cancellable {
                    if let Some(e) = pending.take() {
                        return Err(e);
                    }
                }
            }
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                return Err(pending.unwrap_or_else(|| {
                    PyRuntimeError::new_err("the apsis thread ended without a result")
                }));
            }
        }
    }
}

/// Hand one progress report to the callback, as a dict.
fn call_progress(py: Python<'_>, cb: &Py<PyAny>, p: Progress) -> PyResult<()> {
    let d = PyDict::new(py);
    match p {
        Progress::Trials { label, done, total } => {
            d.set_item("kind", "trials")?;
            d.set_item("label", label)?;
            d.set_item("done", done)?;
            d.set_item("total", total)?;
        }
        Progress::Optimizer(v) => {
            d.set_item("kind", "optimizer")?;
            if let Some(map) = v.as_object() {
                for (k, v) in map {
                    d.set_item(k, json_to_py(py, v)?)?;
                }
            }
        }
    }
    cb.call1(py, (d,))?;
    Ok(())
}

/// A JSON value as Python objects (objects to dicts, arrays to lists).
fn json_to_py(py: Python<'_>, v: &serde_json::Value) -> PyResult<Py<PyAny>> {
    use serde_json::Value as V;
    Ok(match v {
        V::Null => py.None(),
        V::Bool(b) => b.into_py_any(py)?,
        V::Number(n) => match (n.as_i64(), n.as_u64()) {
            (Some(i), _) => i.into_py_any(py)?,
            (None, Some(u)) => u.into_py_any(py)?,
            _ => n.as_f64().unwrap_or(f64::NAN).into_py_any(py)?,
        },
        V::String(s) => s.into_py_any(py)?,
        V::Array(a) => {
            let items = a
                .iter()
                .map(|x| json_to_py(py, x))
                .collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_py_any(py)?
        }
        V::Object(m) => {
            let d = PyDict::new(py);
            for (k, x) in m {
                d.set_item(k, json_to_py(py, x)?)?;
            }
            d.into_py_any(py)?
        }
    })
}

/// Nanoseconds of a UTC epoch since 1970-01-01 UTC, without leap seconds (NumPy's
/// `datetime64[ns]`, which has none): the civil date and time, counted in days.
fn unix_ns_utc(e: hifitime::Epoch) -> i64 {
    let (y, mo, d, h, mi, s, ns) = e.to_gregorian_utc();
    // Days from 1970-01-01 to y-mo-d (H. Hinnant, `days_from_civil`).
    let y = i64::from(y) - i64::from(mo <= 2);
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let m = i64::from(mo);
    let doy = (153 * (if m > 2 { m - 3 } else { m + 9 }) + 2) / 5 + i64::from(d) - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    let days = era * 146_097 + doe - 719_468;
    let secs = days * 86_400 + i64::from(h) * 3600 + i64::from(mi) * 60 + i64::from(s);
    secs * 1_000_000_000 + i64::from(ns)
}

/// A NumPy array of `values` (little-endian machine numbers), through
/// `numpy.frombuffer`: the bindings need no Rust NumPy crate, whose dependencies
/// would build the library a second time with other features (`python/Cargo.toml`).
fn np_array<'py>(
    np: &Bound<'py, PyModule>,
    bytes: Vec<u8>,
    dtype: &str,
    rows_of: Option<usize>,
) -> PyResult<Bound<'py, PyAny>> {
    let b = PyBytes::new(np.py(), &bytes);
    let a = np
        .call_method1("frombuffer", (b, dtype))?
        .call_method0("copy")?;
    match rows_of {
        Some(m) => a.call_method1("reshape", ((-1i64, m as i64),)),
        None => Ok(a),
    }
}

fn f64_bytes(v: impl IntoIterator<Item = f64>) -> Vec<u8> {
    v.into_iter().flat_map(f64::to_le_bytes).collect()
}

fn outcome_to_py(py: Python<'_>, outcome: Outcome) -> PyResult<Py<PyAny>> {
    let obj = json_to_py(py, &outcome.json)?;
    let d = obj.bind(py).cast::<PyDict>()?.clone();
    match outcome.arrays {
        Arrays::None => {}
        Arrays::Ephemeris(samples) => {
            let np = py.import("numpy")?;
            let e = PyDict::new(py);
            let t0 = samples.first().map(|s| s.epoch);
            let epochs: Vec<u8> = samples
                .iter()
                .flat_map(|s| unix_ns_utc(s.epoch).to_le_bytes())
                .collect();
            let elapsed = samples
                .iter()
                .map(|s| t0.map(|t| (s.epoch - t).to_seconds()).unwrap_or(0.0));
            e.set_item(
                "epoch",
                np_array(&np, epochs, "<i8", None)?.call_method1("view", ("datetime64[ns]",))?,
            )?;
            e.set_item("elapsed_s", np_array(&np, f64_bytes(elapsed), "<f8", None)?)?;
            e.set_item("time_scale_of_elapsed", "TAI seconds since the first epoch")?;
            e.set_item("frame", "EME2000")?;
            let pos = samples
                .iter()
                .flat_map(|s| s.position_km.iter().copied().collect::<Vec<_>>());
            let vel = samples
                .iter()
                .flat_map(|s| s.velocity_kms.iter().copied().collect::<Vec<_>>());
            e.set_item(
                "position_km",
                np_array(&np, f64_bytes(pos), "<f8", Some(3))?,
            )?;
            e.set_item(
                "velocity_kms",
                np_array(&np, f64_bytes(vel), "<f8", Some(3))?,
            )?;
            e.set_item(
                "mass_kg",
                np_array(
                    &np,
                    f64_bytes(samples.iter().map(|s| s.mass_kg)),
                    "<f8",
                    None,
                )?,
            )?;
            d.set_item("ephemeris", e)?;
        }
        Arrays::Trials { columns, values } => {
            let np = py.import("numpy")?;
            let t = PyDict::new(py);
            for (name, col) in columns.into_iter().zip(values) {
                t.set_item(name, np_array(&np, f64_bytes(col), "<f8", None)?)?;
            }
            d.set_item("trial_table", t)?;
        }
    }
    Ok(d.into_any().unbind())
}

// ---------------------------------------------------------------------------------
// The commands
// ---------------------------------------------------------------------------------

/// A trials CSV (`# ` header lines, then a header row and rows; Rust's shortest
/// round-trip floats, so the numbers are the study's bits) as columns.
fn read_trials(path: &Path) -> apsis::Result<Arrays> {
    let text = std::fs::read_to_string(path).map_err(|e| apsis::ApsisError::io(path, e))?;
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let columns: Vec<String> = lines
        .next()
        .unwrap_or_default()
        .split(',')
        .map(str::to_string)
        .collect();
    let mut values = vec![Vec::new(); columns.len()];
    for (i, line) in lines.enumerate() {
        for (j, cell) in line.split(',').enumerate().take(columns.len()) {
            let x = if cell.is_empty() {
                f64::NAN
            } else {
                cell.parse::<f64>().map_err(|_| apsis::ApsisError::Parse {
                    path: path.to_path_buf(),
                    line: 0,
                    message: format!(
                        "row {}, column `{}`: `{cell}` is not a number",
                        i + 1,
                        columns[j]
                    ),
                })?
            };
            values[j].push(x);
        }
    }
    Ok(Arrays::Trials { columns, values })
}

/// Propagate the problem's initial state to its `[propagate]` end (`apsis propagate`).
///
/// Returns the command's JSON document as a dict, with `ephemeris`: `epoch`
/// (`datetime64[ns]`, UTC), `elapsed_s` (TAI seconds since the first sample),
/// `position_km` and `velocity_kms` (n x 3, EME2000), `mass_kg`.
#[pyfunction]
#[pyo3(signature = (problem, *, output = None, progress = None))]
fn propagate(
    py: Python<'_>,
    problem: &Bound<'_, PyAny>,
    output: Option<PathBuf>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Py<PyAny>> {
    let p = load_rs(problem, None)?;
    run_command(py, output, progress, false, move |job| {
        let (report, samples) = apsis::commands::propagate::propagate_with_samples(
            &p,
            &job.out,
            apsis::frames::convert::StateFrame::Eme2000,
        )?;
        Ok(Outcome {
            json: apsis::commands::propagate::propagate_json(&report)?,
            arrays: Arrays::Ephemeris(samples),
        })
    })
}

/// A command of one library call that writes into its folder and returns its report
/// (`target`, `evaluate`, `eol`): the report's JSON document.
fn run_report<R: serde::Serialize + 'static>(
    py: Python<'_>,
    problem: &Bound<'_, PyAny>,
    output: Option<PathBuf>,
    progress: Option<Py<PyAny>>,
    runner: fn(&RsProblem, &Path) -> apsis::Result<R>,
) -> PyResult<Py<PyAny>> {
    let p = load_rs(problem, None)?;
    run_command(py, output, progress, false, move |job| {
        Ok(Outcome {
            json: apsis::commands::report_json(&runner(&p, &job.out)?)?,
            arrays: Arrays::None,
        })
    })
}

/// Design the problem's `[target]` burn (`apsis target`); the command's JSON as a dict.
#[pyfunction]
#[pyo3(signature = (problem, *, output = None, progress = None))]
fn target(
    py: Python<'_>,
    problem: &Bound<'_, PyAny>,
    output: Option<PathBuf>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Py<PyAny>> {
    run_report(py, problem, output, progress, |p, out| {
        let report = apsis::targeter::run_target(p, out)?;
        apsis::report::target::write_summaries(&report, out)?;
        Ok(report)
    })
}

/// Fly the problem's `[campaign]` with its end of life (`apsis evaluate`); the
/// command's JSON as a dict.
#[pyfunction]
#[pyo3(signature = (problem, *, output = None, progress = None))]
fn evaluate(
    py: Python<'_>,
    problem: &Bound<'_, PyAny>,
    output: Option<PathBuf>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Py<PyAny>> {
    run_report(py, problem, output, progress, |p, out| {
        let report = apsis::campaign::run_evaluate(p, out)?;
        apsis::report::campaign::write_products(&report, out)?;
        Ok(report)
    })
}

/// The end-of-life reentry budget and the 9 kg reserve (`apsis eol`); the command's
/// JSON as a dict.
#[pyfunction]
#[pyo3(signature = (problem, *, output = None, progress = None))]
fn eol(
    py: Python<'_>,
    problem: &Bound<'_, PyAny>,
    output: Option<PathBuf>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Py<PyAny>> {
    run_report(py, problem, output, progress, apsis::commands::eol::run_eol)
}

/// Optimize the campaign (`apsis optimize`, `--trade`, `--calibration-trade`); the
/// command's JSON as a dict. `progress` receives the optimizer's events (`kind =
/// "optimizer"`: starts, iterations with fuel and trust radius, phases) and, for a
/// chance-constrained reserve, the verification's trials.
#[pyfunction]
#[pyo3(signature = (problem, *, trade = false, calibration_trade = false, output = None, progress = None))]
fn optimize(
    py: Python<'_>,
    problem: &Bound<'_, PyAny>,
    trade: bool,
    calibration_trade: bool,
    output: Option<PathBuf>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Py<PyAny>> {
    if trade && calibration_trade {
        return Err(InputError::new_err(
            "optimize: give trade or calibration_trade, not both (as the command line)",
        ));
    }
    let p = load_rs(problem, None)?;
    run_command(py, output, progress, true, move |job| {
        let observer = job.optimizer_observer();
        let json = if calibration_trade {
            let t = apsis::optimize::calibration::run_calibration_trade_observed(
                &p, &job.out, observer,
            )?;
            apsis::report::optimize::write_calibration_trade(&t, &job.out)?;
            apsis::commands::report_json(&t)?
        } else if trade {
            let t = apsis::optimize::trade::run_trade_observed(&p, &job.out, observer)?;
            apsis::report::optimize::write_trade(&t, &job.out)?;
            apsis::commands::report_json(&t)?
        } else {
            apsis::commands::report_json(&apsis::commands::optimize::optimize_verified(
                &p, &job.out, observer, true, None,
            )?)?
        };
        Ok(Outcome {
            json,
            arrays: Arrays::None,
        })
    })
}

/// The Monte Carlo study (`apsis montecarlo`): the single-burn study of `[target]`
/// and `[montecarlo]`, or with `campaign=True` the campaign study (`plans`, `compare`
/// as `--plan`, `--compare`). `trials`, `seed` and `shard` ("K/N") override the file
/// as the flags do. Returns the command's JSON as a dict (its `trials` is the count)
/// with `trial_table`, the trials CSV as NumPy arrays by column (empty cells NaN).
#[pyfunction]
#[pyo3(signature = (problem, *, trials = None, seed = None, shard = None, campaign = false, plans = Vec::new(), compare = false, output = None, progress = None))]
#[allow(clippy::too_many_arguments)]
fn montecarlo(
    py: Python<'_>,
    problem: &Bound<'_, PyAny>,
    trials: Option<u64>,
    seed: Option<u64>,
    shard: Option<String>,
    campaign: bool,
    plans: Vec<PathBuf>,
    compare: bool,
    output: Option<PathBuf>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Py<PyAny>> {
    if !campaign && (!plans.is_empty() || compare) {
        return Err(InputError::new_err(
            "montecarlo: plans and compare only with campaign=True (the single-burn study flies its [target] burn)",
        ));
    }
    let shard = shard
        .map(|s| s.parse::<apsis::mc::Shard>())
        .transpose()
        .map_err(|e| to_py_err(&e))?;
    let p = load_rs(problem, None)?;
    run_command(py, output, progress, true, move |job| {
        let overrides = apsis::mc::flow::McOverrides {
            trials,
            seed,
            shard,
            quiet: true,
        };
        if campaign {
            let outcome =
                apsis::commands::campaign_mc::run(&p, &plans, compare, &job.out, &overrides)?;
            let csv = job.out.join("campaign_trials.csv");
            return Ok(Outcome {
                json: apsis::commands::report_json(&outcome)?,
                arrays: if csv.is_file() {
                    read_trials(&csv)?
                } else {
                    Arrays::None
                },
            });
        }
        let report = apsis::report::montecarlo::write_products(apsis::mc::flow::run_montecarlo(
            &p, &job.out, &overrides,
        )?)?;
        let csv = match shard {
            Some(s) if s != apsis::mc::Shard::WHOLE => {
                format!("trials-shard-{}-of-{}.csv", s.index, s.count)
            }
            _ => "trials.csv".to_string(),
        };
        Ok(Outcome {
            json: apsis::commands::report_json(&report)?,
            arrays: read_trials(&job.out.join(csv))?,
        })
    })
}

/// Merge shard CSV files of one study (`apsis montecarlo-merge`); with the study's
/// `problem` the summary is an unsharded run's. A set with a missing or repeated shard
/// is refused, naming it. Returns the JSON as a dict with the merged `trial_table`.
#[pyfunction]
#[pyo3(signature = (files, *, problem = None, output = None))]
fn montecarlo_merge(
    py: Python<'_>,
    files: Vec<PathBuf>,
    problem: Option<&Bound<'_, PyAny>>,
    output: Option<PathBuf>,
) -> PyResult<Py<PyAny>> {
    let p = problem.map(|p| load_rs(p, None)).transpose()?;
    run_command(py, output, None, false, move |job| {
        let report = apsis::report::montecarlo::write_products(
            apsis::mc::flow::run_montecarlo_merge(&files, &job.out, p.as_ref())?,
        )?;
        Ok(Outcome {
            json: apsis::commands::report_json(&report)?,
            arrays: read_trials(&job.out.join("trials.csv"))?,
        })
    })
}

#[pymodule]
fn _apsis(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ApsisError", py.get_type::<ApsisError>())?;
    m.add("InputError", py.get_type::<InputError>())?;
    m.add("ReentryError", py.get_type::<ReentryError>())?;
    m.add("NumericalError", py.get_type::<NumericalError>())?;
    m.add_class::<Problem>()?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(propagate, m)?)?;
    m.add_function(wrap_pyfunction!(target, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(eol, m)?)?;
    m.add_function(wrap_pyfunction!(optimize, m)?)?;
    m.add_function(wrap_pyfunction!(montecarlo, m)?)?;
    m.add_function(wrap_pyfunction!(montecarlo_merge, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
