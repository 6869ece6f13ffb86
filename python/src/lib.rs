//! `advobs._advobs`: the PyO3 binding of the advobs library, wrapped by the pure-Python package
//! `advobs` (`python/advobs/`).
//!
//! Thin by design: every default, method choice and certification rule is the library's
//! (`advobs::design::DesignSpec`, `DesignResult::verdict`, `Bounds::verdict`, ...). This crate
//! converts arrays, maps errors to Python exceptions and runs the work with the GIL released:
//!
//! - bad input (`ModelError`, `DesignError::is_input_error`, bad shapes) raises `InputError`
//!   (a `ValueError`) with the library's one-line message, the CLI's `error:` line without the
//!   prefix;
//! - a failed solve without a result raises `SolverError` (the CLI's exit code 1 without output);
//! - a panic is caught and raised as `InternalError` (a `RuntimeError`); it never unwinds into
//!   Python;
//! - long runs (`design`, `sweep`) run on a worker thread while the calling thread waits with the
//!   GIL released and polls for signals every 50 ms: on Ctrl-C the run's
//!   [`advobs::cancel::CancelToken`] is set (Algorithms 1 and 2 and the gradient method stop at
//!   their next check) and `KeyboardInterrupt` is raised at once.
//!
//! Sign convention: the package uses the paper's `u = K x` everywhere (`K* = -R^-1 B' P*`); the
//! pole-placement gain is returned as `K = -F` so that `eig(A + B K)` are the requested poles.

use advobs::Mat;
use advobs::adversary;
use advobs::adversary::experiment::{self, ExperimentError, ExperimentSpec, GainChoice, Setup};
use advobs::bounds::{self, Bounds};
use advobs::cancel::CancelToken;
use advobs::design::{
    self, DesignError, DesignSpec, Hooks, IterationRecord, Method, Objective,
    trace_inverse_ccp::Split,
};
use advobs::lqr::Lqr;
use advobs::model::{self, DesignDefaults, Problem};
use advobs::sweep::{self, SweepObjective, SweepSpec};
use advobs::verdict::Verdict;
use numpy::ndarray::Array2;
use numpy::{Complex64, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use pyo3::{IntoPyObjectExt, create_exception};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Duration;

create_exception!(
    _advobs,
    InputError,
    PyValueError,
    "Bad input: the message is the library's one-line error (the CLI's, without `error: `), \
     naming the argument or file key and the entry."
);
create_exception!(
    _advobs,
    SolverError,
    PyRuntimeError,
    "A solve failed without any usable result (the CLI's exit code 1 with no output)."
);
create_exception!(
    _advobs,
    InternalError,
    PyRuntimeError,
    "A bug in advobs (a Rust panic, caught before it reached Python). Please report it."
);

/// How often a waiting call polls for signals (Ctrl-C).
const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// How long a cancelled run is given to stop before the call returns anyway.
const CANCEL_GRACE: Duration = Duration::from_secs(1);

fn input_err(msg: impl std::fmt::Display) -> PyErr {
    InputError::new_err(msg.to_string())
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic payload".to_string()
    }
}

fn internal(payload: &(dyn std::any::Any + Send)) -> PyErr {
    InternalError::new_err(format!(
        "internal error in advobs (please report it): {}",
        panic_message(payload)
    ))
}

/// Run `f` with the GIL released, turning a panic into `InternalError`.
fn guarded<T: Send>(py: Python<'_>, f: impl FnOnce() -> PyResult<T> + Send) -> PyResult<T> {
    py.detach(|| catch_unwind(AssertUnwindSafe(f)))
        .unwrap_or_else(|p| Err(internal(p.as_ref())))
}

/// Run `f` on a worker thread, waiting with the GIL released and polling for signals. On a
/// signal (KeyboardInterrupt) `cancel` is set, the worker gets [`CANCEL_GRACE`] to stop, and the
/// signal's exception is returned. A panic in `f` becomes `InternalError`.
fn run_interruptible<T: Send + 'static>(
    py: Python<'_>,
    cancel: &CancelToken,
    f: impl FnOnce() -> PyResult<T> + Send + 'static,
) -> PyResult<T> {
    let (tx, rx) = mpsc::channel();
    std::thread::Builder::new()
        .name("advobs-solve".into())
        .spawn(move || {
            let out = catch_unwind(AssertUnwindSafe(f));
            let _ = tx.send(out);
        })
        .map_err(|e| SolverError::new_err(format!("cannot start a worker thread: {e}")))?;
    // The receiver is moved into each wait and back (it is `Send`, not `Sync`).
    let mut rx = rx;
    loop {
        let (got, back) = py.detach(move || (rx.recv_timeout(SIGNAL_POLL), rx));
        rx = back;
        match got {
            Ok(Ok(r)) => return r,
            Ok(Err(p)) => return Err(internal(p.as_ref())),
            Err(mpsc::RecvTimeoutError::Timeout) => {
                if let Err(e) = py.check_signals() {
                    cancel.cancel();
                    // Algorithms 1 and 2 stop within an interior-point iteration, the gradient
                    // method within an iteration; the dual search finishes in the background and
                    // its result is dropped.
                    let _ = py.detach(move || rx.recv_timeout(CANCEL_GRACE).map(drop));
                    return Err(e);
                }
            }
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                return Err(InternalError::new_err(
                    "internal error in advobs: the worker thread ended without a result",
                ));
            }
        }
    }
}

fn to_mat(name: &str, a: &PyReadonlyArray2<'_, f64>) -> PyResult<Mat> {
    let v = a.as_array();
    let (r, c) = v.dim();
    if r == 0 || c == 0 {
        return Err(input_err(format!(
            "{name}: empty matrix (it needs at least one row and one column)"
        )));
    }
    Ok(Mat::from_fn(r, c, |i, j| v[(i, j)]))
}

fn to_py_mat<'py>(py: Python<'py>, m: &Mat) -> Bound<'py, PyArray2<f64>> {
    let a = Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]);
    PyArray2::from_owned_array(py, a)
}

fn to_py_complex<'py>(py: Python<'py>, v: &[(f64, f64)]) -> Bound<'py, PyArray1<Complex64>> {
    PyArray1::from_iter(py, v.iter().map(|&(re, im)| Complex64::new(re, im)))
}

/// A `serde_json::Value` as the Python object `json.loads` would give.
fn json_to_py(py: Python<'_>, v: &serde_json::Value) -> PyResult<Py<PyAny>> {
    use serde_json::Value;
    Ok(match v {
        Value::Null => py.None(),
        Value::Bool(b) => b.into_py_any(py)?,
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                i.into_py_any(py)?
            } else if let Some(u) = n.as_u64() {
                u.into_py_any(py)?
            } else {
                n.as_f64().unwrap_or(f64::NAN).into_py_any(py)?
            }
        }
        Value::String(s) => s.into_py_any(py)?,
        Value::Array(a) => {
            let items = a
                .iter()
                .map(|x| json_to_py(py, x))
                .collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_any().unbind()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, json_to_py(py, x)?)?;
            }
            d.into_any().unbind()
        }
    })
}

fn to_value<T: serde::Serialize>(v: &T) -> PyResult<serde_json::Value> {
    serde_json::to_value(v)
        .map_err(|e| InternalError::new_err(format!("cannot serialise a result: {e}")))
}

/// A verdict as `(certified, certification word, reasons)`.
fn verdict_parts(v: &Verdict) -> (bool, &'static str, Vec<String>) {
    (
        v.is_certified(),
        v.certification().as_str(),
        v.reasons().iter().map(|r| r.to_string()).collect(),
    )
}

/// A design error as Python sees it: bad parameters are `InputError` with the library's
/// message, failures of the solve `SolverError` (the CLI's `design failed: ...`).
fn design_err(e: DesignError) -> PyErr {
    if e.is_input_error() {
        input_err(e)
    } else {
        SolverError::new_err(format!("design failed: {e}"))
    }
}

fn nominal_of(problem: &Problem) -> PyResult<Lqr> {
    advobs::lqr::lqr_for(problem).map_err(|e| input_err(format!("{}: {e}", problem.origin)))
}

/// A validated problem (the paper's Section II set-up): plant `(A, B)`, the adversary's `C`,
/// the weights `(Q, R, V)` and the optional `[design]` defaults.
#[pyclass(name = "Problem", module = "advobs._advobs", frozen)]
struct PyProblem {
    inner: Arc<Problem>,
}

#[pymethods]
impl PyProblem {
    /// Build and validate a problem from matrices (the checks and messages of a problem file;
    /// messages start with `origin`).
    #[new]
    #[pyo3(signature = (a, b, c, q, r, v=None, *, name=None, lam=None, epsilon=None, delta=None,
                        max_iterations=None, origin="advobs.Problem()"))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        a: PyReadonlyArray2<'_, f64>,
        b: PyReadonlyArray2<'_, f64>,
        c: PyReadonlyArray2<'_, f64>,
        q: PyReadonlyArray2<'_, f64>,
        r: PyReadonlyArray2<'_, f64>,
        v: Option<PyReadonlyArray2<'_, f64>>,
        name: Option<String>,
        lam: Option<f64>,
        epsilon: Option<f64>,
        delta: Option<f64>,
        max_iterations: Option<usize>,
        origin: &str,
    ) -> PyResult<Self> {
        let key = |k: &str| format!("{origin}: {k}");
        let (a, b, c, q, r) = (
            to_mat(&key("plant.A"), &a)?,
            to_mat(&key("plant.B"), &b)?,
            to_mat(&key("adversary.C"), &c)?,
            to_mat(&key("weights.Q"), &q)?,
            to_mat(&key("weights.R"), &r)?,
        );
        let v = match v {
            Some(v) => to_mat(&key("weights.V"), &v)?,
            None => model::default_covariance(a.nrows()),
        };
        let design = DesignDefaults {
            lambda: lam,
            epsilon,
            delta,
            max_iterations,
        };
        let origin = origin.to_string();
        let p = guarded(py, move || {
            Problem::new_in(&origin, name, a, b, c, q, r, v, design).map_err(input_err)
        })?;
        Ok(PyProblem { inner: Arc::new(p) })
    }

    /// Load and validate a problem file (TOML).
    #[staticmethod]
    fn load(py: Python<'_>, path: std::path::PathBuf) -> PyResult<Self> {
        let p = guarded(py, move || Problem::load(&path).map_err(input_err))?;
        Ok(PyProblem { inner: Arc::new(p) })
    }

    /// Parse and validate problem-file text; `origin` names it in messages.
    #[staticmethod]
    #[pyo3(signature = (text, origin="<string>"))]
    fn from_toml(py: Python<'_>, text: String, origin: &str) -> PyResult<Self> {
        let origin = origin.to_string();
        let p = guarded(py, move || {
            Problem::from_toml_str(&text, &origin).map_err(input_err)
        })?;
        Ok(PyProblem { inner: Arc::new(p) })
    }

    /// The problem as problem-file text (reads back to the same problem bit for bit).
    fn to_toml(&self) -> String {
        self.inner.to_toml_string()
    }

    #[getter(A)]
    fn a<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_py_mat(py, &self.inner.a)
    }
    #[getter(B)]
    fn b<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_py_mat(py, &self.inner.b)
    }
    #[getter(C)]
    fn c<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_py_mat(py, &self.inner.c)
    }
    #[getter(Q)]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_py_mat(py, &self.inner.q)
    }
    #[getter(R)]
    fn r<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_py_mat(py, &self.inner.r)
    }
    #[getter(V)]
    fn v<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_py_mat(py, &self.inner.v)
    }
    #[getter]
    fn name(&self) -> Option<String> {
        self.inner.name.clone()
    }
    #[getter]
    fn origin(&self) -> String {
        self.inner.origin.clone()
    }
    #[getter]
    fn n(&self) -> usize {
        self.inner.n()
    }
    #[getter]
    fn m(&self) -> usize {
        self.inner.m()
    }
    #[getter]
    fn p(&self) -> usize {
        self.inner.p()
    }
    /// `True` when `(A, B)` is controllable (the paper's Assumption 1).
    #[getter]
    fn controllable(&self) -> bool {
        self.inner.is_controllable()
    }
    /// The `[design]` defaults: a dict with `lambda`, `epsilon`, `delta`, `max_iterations`
    /// (`None` when absent).
    #[getter]
    fn design_defaults<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = &self.inner.design;
        let out = PyDict::new(py);
        out.set_item("lambda", d.lambda)?;
        out.set_item("epsilon", d.epsilon)?;
        out.set_item("delta", d.delta)?;
        out.set_item("max_iterations", d.max_iterations)?;
        Ok(out)
    }
}

type LqrArrays<'py> = (
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<Complex64>>,
);

/// The LQR design for `(A, B, Q, R)` (eq. (6)): `(K, P, E)` with `K = -R^-1 B' P` (u = K x),
/// `P` the stabilizing ARE solution, `E` the eigenvalues of `A + B K`.
#[pyfunction]
#[pyo3(signature = (a, b, q, r, origin="advobs.lqr()"))]
fn lqr<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    b: PyReadonlyArray2<'py, f64>,
    q: PyReadonlyArray2<'py, f64>,
    r: PyReadonlyArray2<'py, f64>,
    origin: &str,
) -> PyResult<LqrArrays<'py>> {
    let key = |k: &str| format!("{origin}: {k}");
    let (a, b, q, r) = (
        to_mat(&key("plant.A"), &a)?,
        to_mat(&key("plant.B"), &b)?,
        to_mat(&key("weights.Q"), &q)?,
        to_mat(&key("weights.R"), &r)?,
    );
    let (k, p, e) = guarded(py, || lqr_core(origin, &a, &b, q, r))?;
    Ok((to_py_mat(py, &k), to_py_mat(py, &p), to_py_complex(py, &e)))
}

/// `lqr`'s result: `K` (u = K x), `P`, the eigenvalues `(re, im)` of `A + BK`.
type LqrParts = (Mat, Mat, Vec<(f64, f64)>);

/// What `lqr` computes, without Python: validation, CARE, eigenvalues of `A + BK`.
fn lqr_core(origin: &str, a: &Mat, b: &Mat, q: Mat, r: Mat) -> PyResult<LqrParts> {
    let (q, r) = model::validate_lqr_data(origin, a, b, q, r).map_err(input_err)?;
    let sol =
        advobs::linalg::care(a, b, &q, &r).map_err(|e| input_err(format!("{origin}: {e}")))?;
    let k = -&sol.gain;
    let e = advobs::linalg::closed_loop_eigenvalues(&(a + b * &k))
        .ok_or_else(|| SolverError::new_err("eigenvalues of A + BK did not converge"))?;
    Ok((k, sol.x, e))
}

/// Seconds per call of [`lqr_core`] over `reps` calls (the Rust side of the overhead benchmark in
/// `python/bench/`).
#[pyfunction]
fn _lqr_rust_seconds(
    py: Python<'_>,
    a: PyReadonlyArray2<'_, f64>,
    b: PyReadonlyArray2<'_, f64>,
    q: PyReadonlyArray2<'_, f64>,
    r: PyReadonlyArray2<'_, f64>,
    reps: usize,
) -> PyResult<f64> {
    let (a, b, q, r) = (
        to_mat("A", &a)?,
        to_mat("B", &b)?,
        to_mat("Q", &q)?,
        to_mat("R", &r)?,
    );
    guarded(py, || {
        let reps = reps.max(1);
        let start = std::time::Instant::now();
        for _ in 0..reps {
            std::hint::black_box(lqr_core("bench", &a, &b, q.clone(), r.clone())?);
        }
        Ok(start.elapsed().as_secs_f64() / reps as f64)
    })
}

/// The nominal design `K*` of a problem with its metrics: the dict of `advobs lqr --json`, and
/// the verdict `(certified, word, reasons)`.
#[pyfunction]
#[pyo3(signature = (problem, epsilon=None))]
fn nominal(
    py: Python<'_>,
    problem: &PyProblem,
    epsilon: Option<f64>,
) -> PyResult<(Py<PyAny>, bool, &'static str, Vec<String>)> {
    let p = problem.inner.clone();
    let (value, verdict) = guarded(py, move || {
        let epsilon = match epsilon.or(p.design.epsilon) {
            Some(e) => Some(design::check_positive("epsilon", e).map_err(design_err)?),
            None => None,
        };
        let nominal = nominal_of(&p)?;
        let m = advobs::metrics::evaluate(&p, &nominal, &nominal.k, epsilon)
            .map_err(|e| SolverError::new_err(format!("evaluating K*: {e}")))?;
        let verdict = m.evidence.verdict();
        let mut value = to_value(&m)?;
        if let serde_json::Value::Object(o) = &mut value {
            o.insert("name".into(), to_value(&p.name)?);
            o.insert(
                "status".into(),
                verdict.certification().as_str().to_string().into(),
            );
        }
        Ok((value, verdict))
    })?;
    let (c, w, reasons) = verdict_parts(&verdict);
    Ok((json_to_py(py, &value)?, c, w, reasons))
}

fn parse<T: std::str::FromStr>(s: &str) -> PyResult<T>
where
    T::Err: std::fmt::Display,
{
    s.parse::<T>().map_err(input_err)
}

/// The spec of a design: the problem's `[design]` defaults with the given arguments on top (the
/// CLI's rule: an argument overrides the file, the library fills the rest).
#[allow(clippy::too_many_arguments)]
fn design_spec(
    problem: &Problem,
    objective: &str,
    method: Option<&str>,
    lam: Option<f64>,
    relative: bool,
    epsilon: Option<f64>,
    delta: Option<f64>,
    max_iterations: Option<i64>,
    time_limit: Option<f64>,
    split: Option<&str>,
    force: bool,
) -> PyResult<DesignSpec> {
    let base = DesignSpec::for_problem(problem);
    let max_iterations = match max_iterations {
        Some(i) if i < 0 => {
            return Err(design_err(DesignError::BadParameter {
                name: "max-iterations",
                value: i as f64,
            }));
        }
        Some(i) => Some(i as usize),
        None => base.max_iterations,
    };
    let time_limit = match time_limit {
        Some(t) => {
            let t = design::check_positive("time-limit", t).map_err(design_err)?;
            Some(
                Duration::try_from_secs_f64(t)
                    .map_err(|e| input_err(format!("time-limit {t}: {e}")))?,
            )
        }
        None => None,
    };
    let spec = DesignSpec {
        objective: parse::<Objective>(objective)?,
        method: method.map(parse::<Method>).transpose()?,
        lambda: lam.or(base.lambda),
        relative,
        epsilon: epsilon.unwrap_or(base.epsilon),
        delta: delta.unwrap_or(base.delta),
        max_iterations,
        time_limit,
        split: split.map(parse::<Split>).transpose()?.unwrap_or(base.split),
        force,
    };
    spec.validate().map_err(design_err)?;
    Ok(spec)
}

fn record_value(rec: &IterationRecord) -> serde_json::Value {
    serde_json::to_value(rec).unwrap_or(serde_json::Value::Null)
}

/// Solve Problem 1 or 2 through the library's front door (`design::solve_with`). Returns the
/// result as the dict of `advobs design --json` and the verdict `(certified, word, reasons)`.
#[pyfunction(name = "design")]
#[pyo3(signature = (problem, objective="trace", method=None, lam=None, relative=false,
                    epsilon=None, delta=None, max_iterations=None, time_limit=None, split=None,
                    progress=None, force=false))]
#[allow(clippy::too_many_arguments)]
fn py_design(
    py: Python<'_>,
    problem: &PyProblem,
    objective: &str,
    method: Option<&str>,
    lam: Option<f64>,
    relative: bool,
    epsilon: Option<f64>,
    delta: Option<f64>,
    max_iterations: Option<i64>,
    time_limit: Option<f64>,
    split: Option<&str>,
    progress: Option<Py<PyAny>>,
    force: bool,
) -> PyResult<(Py<PyAny>, bool, &'static str, Vec<String>)> {
    let p = problem.inner.clone();
    let spec = design_spec(
        &p,
        objective,
        method,
        lam,
        relative,
        epsilon,
        delta,
        max_iterations,
        time_limit,
        split,
        force,
    )?;
    let cancel = CancelToken::new();
    let token = cancel.clone();
    let (value, verdict) = run_interruptible(py, &cancel, move || {
        let nominal = nominal_of(&p)?;
        let mut callback_error: Option<PyErr> = None;
        let mut on_iteration = |rec: &IterationRecord| {
            let Some(cb) = &progress else { return };
            if callback_error.is_some() {
                return;
            }
            let v = record_value(rec);
            let r = Python::attach(|py| -> PyResult<()> {
                cb.call1(py, (json_to_py(py, &v)?,))?;
                Ok(())
            });
            if let Err(e) = r {
                callback_error = Some(e);
                token.cancel();
            }
        };
        let hooks = Hooks {
            on_iteration: Some(&mut on_iteration),
            cancel: Some(token.clone()),
            ..Hooks::default()
        };
        let r = design::solve_with(&p, &nominal, &spec, hooks);
        if let Some(e) = callback_error {
            return Err(e);
        }
        let r = r.map_err(design_err)?;
        Ok((to_value(&r)?, r.verdict()))
    })?;
    let (c, w, reasons) = verdict_parts(&verdict);
    Ok((json_to_py(py, &value)?, c, w, reasons))
}

/// The constants and bounds of Section III (Lemma 1, Theorem 2, Proposition 1) for a problem.
#[pyclass(name = "Bounds", module = "advobs._advobs", frozen)]
struct PyBounds {
    bounds: Bounds,
    riccati_residual: f64,
    verdict: Verdict,
}

#[pymethods]
impl PyBounds {
    /// The bounds at one `lambda`: a dict with `lambda`, `f`, `trace_lower_bound`,
    /// `trace_inverse_upper_bound` (`None` when not finite), `proposition1_bound`,
    /// `theorem2_a`, `theorem2_b`.
    fn at(&self, py: Python<'_>, lam: f64) -> PyResult<Py<PyAny>> {
        design::check_positive("lambda", lam).map_err(design_err)?;
        json_to_py(py, &to_value(&self.bounds.at(lam))?)
    }
    /// The `lambda`-independent constants (`norm_Zstar`, `T0`, `lambda_star`, ...), as in the
    /// JSON of `advobs bounds`.
    #[getter]
    fn constants(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        json_to_py(py, &to_value(&self.bounds)?)
    }
    /// Scaled residual of the nominal ARE solution `P*`.
    #[getter]
    fn riccati_residual(&self) -> f64 {
        self.riccati_residual
    }
    /// `(certified, word, reasons)` of the constants (`Bounds::verdict`).
    #[getter]
    fn verdict(&self) -> (bool, &'static str, Vec<String>) {
        verdict_parts(&self.verdict)
    }
}

/// The bounds' constants for `problem` and Problem 2's `epsilon` (default: the problem's, else
/// the library's).
#[pyfunction(name = "bounds")]
#[pyo3(signature = (problem, epsilon=None))]
fn py_bounds(py: Python<'_>, problem: &PyProblem, epsilon: Option<f64>) -> PyResult<PyBounds> {
    let p = problem.inner.clone();
    guarded(py, move || {
        let epsilon = epsilon.unwrap_or(DesignSpec::for_problem(&p).epsilon);
        design::check_positive("epsilon", epsilon).map_err(design_err)?;
        let nominal = nominal_of(&p)?;
        let b = Bounds::new(&p, &nominal, epsilon)
            .map_err(|e| SolverError::new_err(format!("computing the bounds' constants: {e}")))?;
        let verdict = b.verdict(&nominal);
        Ok(PyBounds {
            bounds: b,
            riccati_residual: nominal.riccati_residual,
            verdict,
        })
    })
}

/// Proposition 3: certify the gain `k` (u = K x) against subsets of the rows of `C` (1-based
/// lists; default: every proper subset with at most `max_size` rows, all of them when `None`).
#[pyfunction]
#[pyo3(signature = (problem, k, subsets=None, max_size=None, epsilon=None))]
fn certify(
    py: Python<'_>,
    problem: &PyProblem,
    k: PyReadonlyArray2<'_, f64>,
    subsets: Option<Vec<Vec<usize>>>,
    max_size: Option<usize>,
    epsilon: Option<f64>,
) -> PyResult<(Py<PyAny>, bool, &'static str, Vec<String>)> {
    let p = problem.inner.clone();
    let k = to_mat("K", &k)?;
    let (value, verdict) = guarded(py, move || {
        let epsilon = epsilon.unwrap_or(DesignSpec::for_problem(&p).epsilon);
        design::check_positive("epsilon", epsilon).map_err(design_err)?;
        let rows = p.p();
        let subsets = match subsets {
            Some(list) => {
                let mut out = Vec::with_capacity(list.len());
                for (i, s) in list.iter().enumerate() {
                    if s.is_empty() {
                        return Err(input_err(format!("subsets: subset {} is empty", i + 1)));
                    }
                    let mut z = Vec::with_capacity(s.len());
                    for &r in s {
                        if r == 0 || r > rows {
                            return Err(input_err(format!(
                                "subsets: row {r} in subset {} is out of range 1..={rows} (C has \
                                 {rows} rows; rows are 1-based)",
                                i + 1
                            )));
                        }
                        if z.contains(&(r - 1)) {
                            return Err(input_err(format!(
                                "subsets: row {r} repeated in subset {}",
                                i + 1
                            )));
                        }
                        z.push(r - 1);
                    }
                    z.sort_unstable();
                    out.push(z);
                }
                out
            }
            None => {
                if max_size == Some(0) {
                    return Err(input_err("max_size must be at least 1"));
                }
                bounds::nonempty_subsets(rows, max_size.unwrap_or(usize::MAX), bounds::MAX_SUBSETS)
                    .ok_or_else(|| {
                        input_err(format!(
                            "C has {rows} rows: more than {} subsets; lower max_size or list \
                             subsets",
                            bounds::MAX_SUBSETS
                        ))
                    })?
            }
        };
        let nominal = nominal_of(&p)?;
        let cert = bounds::certify(
            &p,
            &nominal,
            &k,
            &subsets,
            epsilon,
            bounds::CERTIFY_TOLERANCE,
        )
        .map_err(|e| match e {
            bounds::BoundsError::Analysis(a) => input_err(format!("K: {a}")),
            e => SolverError::new_err(format!("certificate: {e}")),
        })?;
        let verdict = cert.verdict(&nominal);
        let mut value = to_value(&cert)?;
        if let serde_json::Value::Object(o) = &mut value {
            o.insert("K".into(), to_value(&advobs::linalg::to_rows(&k))?);
            o.insert("riccati_residual".into(), nominal.riccati_residual.into());
            o.insert(
                "status".into(),
                verdict.certification().as_str().to_string().into(),
            );
        }
        Ok((value, verdict))
    })?;
    let (c, w, reasons) = verdict_parts(&verdict);
    Ok((json_to_py(py, &value)?, c, w, reasons))
}

fn poles_of(p: &PyReadonlyArray1<'_, Complex64>) -> Vec<(f64, f64)> {
    p.as_array().iter().map(|z| (z.re, z.im)).collect()
}

type PlaceOut<'py> = (
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<Complex64>>,
    f64,
    usize,
    f64,
);

fn place_out<'py>(py: Python<'py>, gain: Mat, pl: &adversary::Placement) -> PlaceOut<'py> {
    (
        to_py_mat(py, &gain),
        to_py_complex(py, &pl.achieved_poles),
        pl.max_pole_error,
        pl.iterations,
        pl.eigenvector_condition,
    )
}

/// State-feedback pole placement (KNV / Tits–Yang): `K` with `eig(A + B K) = poles` (u = K x;
/// the library's `F` with `u = -F x` negated), the achieved poles, the largest relative pole
/// error, the sweeps and the eigenvector condition number.
#[pyfunction]
fn place<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    b: PyReadonlyArray2<'py, f64>,
    poles: PyReadonlyArray1<'py, Complex64>,
) -> PyResult<PlaceOut<'py>> {
    let (a, b, poles) = (to_mat("A", &a)?, to_mat("B", &b)?, poles_of(&poles));
    let pl = guarded(py, move || {
        adversary::place(&a, &b, &poles).map_err(|e| input_err(format!("place: {e}")))
    })?;
    Ok(place_out(py, -&pl.gain, &pl))
}

/// Observer pole placement: `L` with `eig(A - L C) = poles`, with the same evidence as `place`.
#[pyfunction]
fn place_observer<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    c: PyReadonlyArray2<'py, f64>,
    poles: PyReadonlyArray1<'py, Complex64>,
) -> PyResult<PlaceOut<'py>> {
    let (a, c, poles) = (to_mat("A", &a)?, to_mat("C", &c)?, poles_of(&poles));
    let pl = guarded(py, move || {
        adversary::place_observer(&a, &c, &poles)
            .map_err(|e| input_err(format!("place_observer: {e}")))
    })?;
    let gain = pl.gain.clone();
    Ok(place_out(py, gain, &pl))
}

/// Simulate the closed loop under `k` (u = K x) with the adversary's Luenberger observer on
/// noisy sensors (Section V-B, Figure 4) through the library's experiment
/// (`adversary::experiment::{Setup::resolve, simulate_gain}`): `None` settings take the problem's
/// `[simulation]` values, else the library's defaults (`ExperimentSpec::default`). The dict holds
/// the trajectories as arrays and `record`, the run's record as in the CLI's `simulation.json`
/// (observer, summary, evidence, status, notes).
#[pyfunction]
#[pyo3(signature = (problem, k, observer_poles=None, x0=None, t_end=None, dt=None, seed=None,
                    noise_sinusoids=None, noise_magnitude=None, noise_max_freq=None))]
#[allow(clippy::too_many_arguments)]
fn simulate(
    py: Python<'_>,
    problem: &PyProblem,
    k: PyReadonlyArray2<'_, f64>,
    observer_poles: Option<PyReadonlyArray1<'_, Complex64>>,
    x0: Option<PyReadonlyArray1<'_, f64>>,
    t_end: Option<f64>,
    dt: Option<f64>,
    seed: Option<u64>,
    noise_sinusoids: Option<usize>,
    noise_magnitude: Option<f64>,
    noise_max_freq: Option<f64>,
) -> PyResult<Py<PyAny>> {
    let p = problem.inner.clone();
    let k = to_mat("K", &k)?;
    let poles = observer_poles.as_ref().map(poles_of);
    let x0: Option<Vec<f64>> = x0.map(|x| x.as_array().to_vec());
    let (record, run, setup) = guarded(py, move || {
        let nominal = nominal_of(&p)?;
        let mut spec = ExperimentSpec {
            observer_poles: poles,
            t_end,
            seed,
            x0,
            ..ExperimentSpec::default()
        };
        if let Some(dt) = dt {
            spec.dt = dt;
        }
        if let Some(c) = noise_sinusoids {
            spec.noise.count = c;
        }
        if let Some(m) = noise_magnitude {
            spec.noise.magnitude = m;
        }
        if let Some(f) = noise_max_freq {
            spec.noise.max_freq_hz = f;
        }
        let setup = Setup::resolve(&p, &nominal, &spec).map_err(experiment_err)?;
        let gain = GainChoice {
            k,
            source: "given K".into(),
            design: None,
            user_supplied: true,
        };
        let (record, run) =
            experiment::simulate_gain(&p, &setup, "K", &gain).map_err(experiment_err)?;
        Ok((to_value(&record)?, run, setup))
    })?;
    let tr = &run.trajectory;
    let rows = |v: &[Vec<f64>]| -> Bound<'_, PyArray2<f64>> {
        let cols = v.first().map_or(0, |r| r.len());
        let a = Array2::from_shape_fn((v.len(), cols), |(i, j)| v[i][j]);
        PyArray2::from_owned_array(py, a)
    };
    let d = PyDict::new(py);
    d.set_item("t", PyArray1::from_slice(py, &tr.t))?;
    d.set_item("x", rows(&tr.x))?;
    d.set_item("x_hat", rows(&tr.x_hat))?;
    d.set_item("error", rows(&tr.error))?;
    d.set_item("noise", rows(&tr.noise))?;
    d.set_item("cost", PyArray1::from_slice(py, &tr.cost))?;
    d.set_item("step", tr.step)?;
    d.set_item("L", to_py_mat(py, &run.observer.gain))?;
    d.set_item("observer_poles", to_py_complex(py, &setup.poles))?;
    d.set_item("poles_source", &setup.poles_source)?;
    d.set_item(
        "achieved_poles",
        to_py_complex(py, &run.observer.achieved_poles),
    )?;
    d.set_item("max_pole_error", run.observer.max_pole_error)?;
    d.set_item("x0", PyArray1::from_iter(py, setup.x0.iter().copied()))?;
    d.set_item("x0_source", &setup.x0_source)?;
    d.set_item("seed", setup.settings.seed)?;
    let s = &run.summary;
    d.set_item(
        "rms_error",
        PyArray1::from_slice(py, &s.rms_error_per_state),
    )?;
    d.set_item(
        "peak_error",
        PyArray1::from_slice(py, &s.peak_error_per_state),
    )?;
    d.set_item(
        "rms_error_second_half",
        PyArray1::from_slice(py, &s.rms_error_second_half_per_state),
    )?;
    d.set_item("final_cost", s.final_cost)?;
    let certified = record.get("status").and_then(|v| v.as_str()) == Some("certified");
    d.set_item("certified", certified)?;
    d.set_item("record", json_to_py(py, &record)?)?;
    Ok(d.into_any().unbind())
}

fn experiment_err(e: ExperimentError) -> PyErr {
    if e.is_input_error() {
        input_err(format!("simulate: {e}"))
    } else {
        SolverError::new_err(format!("simulate: {e}"))
    }
}

/// Sweep `lambdas` (absolute) with the library's sweep engine (`advobs::sweep::sweep`): the dict
/// of `sweep.json`. `progress(done, total)` is called after each design.
#[pyfunction]
#[pyo3(signature = (problem, lambdas, objective="both", methods=Vec::new(), epsilon=None,
                    delta=None, max_iterations=None, time_limit=None, split=None, threads=None,
                    progress=None, force=false))]
#[allow(clippy::too_many_arguments)]
fn sweep_lambdas(
    py: Python<'_>,
    problem: &PyProblem,
    lambdas: Vec<f64>,
    objective: &str,
    methods: Vec<String>,
    epsilon: Option<f64>,
    delta: Option<f64>,
    max_iterations: Option<i64>,
    time_limit: Option<f64>,
    split: Option<&str>,
    threads: Option<usize>,
    progress: Option<Py<PyAny>>,
    force: bool,
) -> PyResult<Py<PyAny>> {
    let p = problem.inner.clone();
    let sweep_objective = parse::<SweepObjective>(objective)?;
    let methods = methods
        .iter()
        .map(|m| parse::<Method>(m))
        .collect::<PyResult<Vec<_>>>()?;
    if lambdas.is_empty() {
        return Err(input_err("no lambda values to sweep"));
    }
    // The per-point spec (objective, method and lambda are set per point by the engine).
    let design = design_spec(
        &p,
        "trace",
        None,
        lambdas.first().copied(),
        false,
        epsilon,
        delta,
        max_iterations,
        time_limit,
        split,
        force,
    )?;
    let spec = SweepSpec {
        objective: sweep_objective,
        ..SweepSpec::new(lambdas, design)
    }
    .with_methods(&methods)
    .map_err(sweep_err)?;
    if threads == Some(0) {
        return Err(input_err("threads must be at least 1"));
    }
    let cancel = CancelToken::new();
    let value = run_interruptible(py, &cancel, move || {
        let total = spec.lambdas.len() * spec.objective.objectives().len();
        let done = AtomicUsize::new(0);
        let on_done = || {
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            if let Some(cb) = &progress {
                // A raising callback is reported on stderr by Python; it does not stop the sweep.
                Python::attach(|py| {
                    if let Err(e) = cb.call1(py, (d, total)) {
                        e.print(py);
                    }
                });
            }
        };
        let go = || sweep::sweep(&p, &spec, &on_done);
        let report = match threads {
            Some(n) => rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| SolverError::new_err(format!("cannot build a thread pool: {e}")))?
                .install(go),
            None => go(),
        }
        .map_err(sweep_err)?;
        to_value(&report)
    })?;
    json_to_py(py, &value)
}

fn sweep_err(e: sweep::SweepError) -> PyErr {
    match e {
        sweep::SweepError::Parameter(m) => input_err(m),
        sweep::SweepError::Design(e) => design_err(e),
        e => SolverError::new_err(e.to_string()),
    }
}

/// Panic on purpose (tests check that a panic reaches Python as `InternalError`).
#[pyfunction]
fn _panic_for_tests(py: Python<'_>) -> PyResult<()> {
    guarded(py, || -> PyResult<()> {
        panic!("deliberate panic (advobs test hook)")
    })
}

/// The library's defaults and names, for the Python layer's docs and checks.
#[pyfunction]
fn _library_info(py: Python<'_>) -> PyResult<Py<PyAny>> {
    let d = DesignSpec::default();
    let v = serde_json::json!({
        "version": env!("CARGO_PKG_VERSION"),
        "epsilon": d.epsilon,
        "delta": d.delta,
        "split": d.split.name(),
        "objectives": Objective::ALL.map(Objective::name),
        "methods": Method::ALL.map(Method::name),
        "splits": Split::ALL.map(Split::name),
        "default_method": {
            "trace": Method::default_for(Objective::Trace).name(),
            "trace-inverse": Method::default_for(Objective::TraceInverse).name(),
        },
        "residual_limit": advobs::verdict::RESIDUAL_LIMIT,
    });
    json_to_py(py, &v)
}

#[pymodule]
fn _advobs(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("InputError", py.get_type::<InputError>())?;
    m.add("SolverError", py.get_type::<SolverError>())?;
    m.add("InternalError", py.get_type::<InternalError>())?;
    m.add_class::<PyProblem>()?;
    m.add_class::<PyBounds>()?;
    m.add_function(wrap_pyfunction!(lqr, m)?)?;
    m.add_function(wrap_pyfunction!(_lqr_rust_seconds, m)?)?;
    m.add_function(wrap_pyfunction!(nominal, m)?)?;
    m.add_function(wrap_pyfunction!(py_design, m)?)?;
    m.add_function(wrap_pyfunction!(py_bounds, m)?)?;
    m.add_function(wrap_pyfunction!(certify, m)?)?;
    m.add_function(wrap_pyfunction!(place, m)?)?;
    m.add_function(wrap_pyfunction!(place_observer, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_lambdas, m)?)?;
    m.add_function(wrap_pyfunction!(_panic_for_tests, m)?)?;
    m.add_function(wrap_pyfunction!(_library_info, m)?)?;
    Ok(())
}
