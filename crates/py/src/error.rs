//! The one mapping from hooke-core's errors ([`to_py`]) and hooke-record's
//! ([`record_to_py`]) to Python exceptions.

use hooke_core::Error;
use pyo3::exceptions::{PyFileNotFoundError, PyMemoryError, PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyType;

static DIVERGENCE: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static INVALID_INDEX: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static SOLVER: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static INTERNAL: PyOnceLock<Py<PyType>> = PyOnceLock::new();

fn class<'py>(
    py: Python<'py>,
    cell: &'static PyOnceLock<Py<PyType>>,
    name: &str,
) -> PyResult<Bound<'py, PyType>> {
    cell.import(py, "hooke._errors", name).cloned()
}

/// Converts a core error into the Python exception the API promises: out-of-range indices
/// raise `hooke.InvalidIndexError` (an `IndexError` and a `ValueError`), divergence raises
/// `hooke.DivergenceError` (an `ArithmeticError`), a failed implicit solve `hooke.SolverError`
/// (an `ArithmeticError`), a missing file `FileNotFoundError`, another file system failure
/// `OSError`, a request larger than the machine's memory `MemoryError`, everything else (malformed files included) `ValueError`.
pub fn to_py(err: Error) -> PyErr {
    let msg = err.to_string();
    Python::attach(|py| {
        let cls = match &err {
            Error::IndexOutOfRange { .. } => class(py, &INVALID_INDEX, "InvalidIndexError"),
            Error::Divergence { .. } => class(py, &DIVERGENCE, "DivergenceError"),
            Error::NotPositiveDefinite { .. } | Error::Solver(_) => class(py, &SOLVER, "SolverError"),
            Error::Io { not_found: true, .. } => return PyFileNotFoundError::new_err(msg),
            Error::Io { .. } => return PyOSError::new_err(msg),
            Error::OutOfMemory { .. } => return PyMemoryError::new_err(msg),
            _ => return PyValueError::new_err(msg),
        };
        match cls {
            Ok(cls) => PyErr::from_type(cls, msg),
            Err(e) => PyOSError::new_err(format!("{msg} (and hooke._errors could not be imported: {e})")),
        }
    })
}

/// Converts a recording error into the Python exception the API promises: an I/O failure
/// `OSError(errno, message, filename)` (Python picks the subclass: `FileNotFoundError`, ...),
/// or a bare `OSError` without an errno; a malformed file, a refused request or a bad option
/// `ValueError`.
pub fn record_to_py(err: hooke_record::Error) -> PyErr {
    use hooke_record::Error as E;
    match &err {
        E::Io { path, source } if source.raw_os_error().is_some() => PyOSError::new_err((
            source.raw_os_error().unwrap_or_default(),
            err.to_string(),
            path.display().to_string(),
        )),
        E::Io { .. } => PyOSError::new_err(err.to_string()),
        E::Invalid { .. } | E::Argument(_) => PyValueError::new_err(err.to_string()),
    }
}

/// A `hooke.InvalidIndexError` with this message.
pub fn invalid_index(msg: String) -> PyErr {
    Python::attach(|py| match class(py, &INVALID_INDEX, "InvalidIndexError") {
        Ok(cls) => PyErr::from_type(cls, msg),
        Err(_) => pyo3::exceptions::PyIndexError::new_err(msg),
    })
}

/// A count argument (`int`) as the unsigned type the core takes: `ValueError` naming it when it
/// is negative or too large, where pyo3's own conversion raises a bare `OverflowError`.
pub fn count<T: TryFrom<V>, V: Copy + std::fmt::Display>(name: &str, value: V) -> PyResult<T> {
    T::try_from(value).map_err(|_| {
        pyo3::exceptions::PyValueError::new_err(format!(
            "{name} must be a non-negative integer in range, got {value}"
        ))
    })
}

/// `.py()?` turns a core `Result` into a `PyResult`.
pub trait IntoPyResult<T> {
    /// Maps the error with [`to_py`].
    fn py(self) -> PyResult<T>;
}

impl<T> IntoPyResult<T> for Result<T, Error> {
    fn py(self) -> PyResult<T> {
        self.map_err(to_py)
    }
}

/// Runs `f`, turning a panic inside it into `hooke.InternalError` (an `Exception`) instead of
/// pyo3's `PanicException` (a `BaseException`): for the closures the entry points run without
/// the GIL, where the work (and so any bug) is.
pub fn guard<T>(what: &str, f: impl FnOnce() -> T) -> PyResult<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).map_err(|payload| {
        let detail = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "no message".into());
        let msg = format!("hooke panicked in {what} (a bug; please report it): {detail}");
        Python::attach(|py| match class(py, &INTERNAL, "InternalError") {
            Ok(cls) => PyErr::from_type(cls, msg),
            Err(_) => pyo3::exceptions::PyRuntimeError::new_err(msg),
        })
    })
}

/// Panics inside [`guard`], so that tests can check that a panic becomes `hooke.InternalError`.
#[pyfunction]
pub fn _panic_for_tests() -> PyResult<()> {
    guard("_panic_for_tests", || panic!("deliberate panic"))
}

/// [`guard`] around an entry point's whole body (conversions and core calls alike): a panic
/// becomes `hooke.InternalError`, an error it returns stays that error.
pub fn guarded<T>(what: &str, f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    guard(what, f)?
}
