//! The Python exception tree and the conversion from [`crate::Error`].
//!
//! `PtsegError` is the base of everything the library raises on purpose.
//! Errors about a value the caller passed (an argument, a file's content)
//! are also `ValueError`s, as Python users expect, so `except ValueError`
//! keeps working and the Python layer raises the same classes:
//!
//! ```text
//! Exception
//!  └─ PtsegError
//!      ├─ ParseError            (also ValueError): a file's content is malformed
//!      ├─ InvalidArgumentError  (also ValueError): an argument is out of range
//!      │   └─ NonFiniteError:   a NaN or infinite coordinate
//!      ├─ ScorerError:          a scorer failed or broke its contract
//!      ├─ ModelError:           a model could not be loaded or has the wrong shape
//!      └─ InternalError:        a bug in ptseg_rs (a Rust panic caught at the boundary)
//! ```
//!
//! A missing file is a `FileNotFoundError`, other I/O failures `OSError`,
//! and a Python scorer's own exception is re-raised unchanged. The classes
//! are made with `type()` because PyO3's static exception types take a
//! single base.

use pyo3::exceptions::{PyException, PyFileNotFoundError, PyMemoryError, PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};

use crate::Error;

/// The exception classes, made once per interpreter.
struct Classes {
    base: Py<PyType>,
    parse: Py<PyType>,
    invalid: Py<PyType>,
    non_finite: Py<PyType>,
    scorer: Py<PyType>,
    model: Py<PyType>,
    internal: Py<PyType>,
}

static CLASSES: PyOnceLock<Classes> = PyOnceLock::new();

fn class(py: Python<'_>, name: &str, bases: &[&Bound<'_, PyType>], doc: &str) -> PyResult<Py<PyType>> {
    let namespace = PyDict::new(py);
    namespace.set_item("__doc__", doc)?;
    namespace.set_item("__module__", "ptseg_rs")?;
    let made = py.get_type::<PyType>().call1((name, PyTuple::new(py, bases)?, namespace))?;
    Ok(made.cast_into::<PyType>()?.unbind())
}

fn classes(py: Python<'_>) -> PyResult<&Classes> {
    CLASSES.get_or_try_init(py, || {
        let exception = py.get_type::<PyException>();
        let value_error = py.get_type::<PyValueError>();
        let base = class(py, "PtsegError", &[&exception], "Base class of the errors ptseg_rs raises.")?;
        let b = base.bind(py);
        let invalid = class(
            py,
            "InvalidArgumentError",
            &[b, &value_error],
            "An argument is outside what the function accepts (also a ValueError).",
        )?;
        Ok(Classes {
            parse: class(
                py,
                "ParseError",
                &[b, &value_error],
                "A file's content is malformed; file and line are in the message (also a ValueError).",
            )?,
            non_finite: class(
                py,
                "NonFiniteError",
                &[invalid.bind(py)],
                "A point cloud holds a NaN or infinite coordinate.",
            )?,
            scorer: class(py, "ScorerError", &[b], "An objectness scorer failed or broke its contract.")?,
            model: class(py, "ModelError", &[b], "An objectness model could not be loaded or has the wrong shape.")?,
            internal: class(
                py,
                "InternalError",
                &[b],
                "A bug in ptseg_rs: a Rust panic caught at the boundary. Please report it with the message.",
            )?,
            invalid,
            base,
        })
    })
}

/// A `PtsegError` subclass instance of `pick`'s choice carrying `msg`.
fn raise(py: Python<'_>, pick: impl Fn(&Classes) -> &Py<PyType>, msg: String) -> PyErr {
    match classes(py) {
        Ok(c) => PyErr::from_type(pick(c).bind(py).clone(), msg),
        Err(e) => e,
    }
}

/// Whether `err` is a `NonFiniteError`.
pub fn is_non_finite(py: Python<'_>, err: &PyErr) -> bool {
    classes(py).is_ok_and(|c| err.get_type(py).is_subclass(c.non_finite.bind(py)).unwrap_or(false))
}

/// A `NonFiniteError` with `msg`.
pub fn non_finite(py: Python<'_>, msg: String) -> PyErr {
    raise(py, |c| &c.non_finite, msg)
}

impl From<Error> for PyErr {
    fn from(err: Error) -> PyErr {
        let msg = err.to_string();
        // Exhaustive on purpose: a new variant must choose its Python class.
        Python::attach(|py| match err {
            Error::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => {
                PyFileNotFoundError::new_err(msg)
            }
            // A file too large for memory, found before allocating for it.
            Error::Io { source, .. } if source.kind() == std::io::ErrorKind::OutOfMemory => PyMemoryError::new_err(msg),
            Error::Io { .. } => PyOSError::new_err(msg),
            Error::Parse { .. } => raise(py, |c| &c.parse, msg),
            Error::InvalidArgument { .. } => raise(py, |c| &c.invalid, msg),
            Error::NonFinite { .. } => raise(py, |c| &c.non_finite, msg),
            Error::Scorer(_) => raise(py, |c| &c.scorer, msg),
            Error::Model(_) => raise(py, |c| &c.model, msg),
            // What the signal handler raised, as Python would have raised it.
            Error::Interrupted => {
                super::signals::take_raised().unwrap_or_else(|| pyo3::exceptions::PyKeyboardInterrupt::new_err(msg))
            }
        })
    }
}

/// Adds the exception classes to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let c = classes(m.py())?;
    m.add("PtsegError", &c.base)?;
    m.add("ParseError", &c.parse)?;
    m.add("InvalidArgumentError", &c.invalid)?;
    m.add("NonFiniteError", &c.non_finite)?;
    m.add("ScorerError", &c.scorer)?;
    m.add("ModelError", &c.model)?;
    m.add("InternalError", &c.internal)?;
    Ok(())
}

/// Runs a binding's body, a Rust panic in it (on this thread, inside
/// `py.detach`, or in a pool thread, which re-raises it here) becoming an
/// `InternalError`. Without it PyO3 raises `PanicException`, a
/// `BaseException` that escapes `except Exception`. The last line of
/// defence: every `#[pyfunction]` and `#[pymethods]` body is
/// `guard(|| ...)` (checked by `tests/python/test_hardening.py`), and no
/// panic is expected to reach it.
pub fn guard<T>(body: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(body)).unwrap_or_else(|payload| {
        let what = payload
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| payload.downcast_ref::<&str>().copied())
            .unwrap_or("a panic without a message");
        let msg = format!("ptseg_rs panicked, a bug: please report it with this message: {what}");
        Err(Python::attach(|py| raise(py, |c| &c.internal, msg)))
    })
}
