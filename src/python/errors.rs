//! The Python exception tree and the conversion from [`crate::Error`].
//!
//! `PtsegError` is the base of everything the library raises on purpose;
//! a missing file is a `FileNotFoundError` (what Python users catch for it),
//! and a Python scorer's own exception is re-raised unchanged.

use pyo3::exceptions::{PyException, PyFileNotFoundError, PyMemoryError, PyOSError};
use pyo3::prelude::*;

use crate::Error;

pyo3::create_exception!(_ptseg_rs, PtsegError, PyException, "Base class of the errors ptseg_rs raises.");
pyo3::create_exception!(
    _ptseg_rs,
    ParseError,
    PtsegError,
    "A file's content is malformed (file and line are in the message)."
);
pyo3::create_exception!(
    _ptseg_rs,
    InvalidArgumentError,
    PtsegError,
    "An argument is outside what the function accepts."
);
pyo3::create_exception!(
    _ptseg_rs,
    NonFiniteError,
    InvalidArgumentError,
    "A point cloud holds a NaN or infinite coordinate."
);
pyo3::create_exception!(_ptseg_rs, ScorerError, PtsegError, "An objectness scorer failed or broke its contract.");
pyo3::create_exception!(
    _ptseg_rs,
    ModelError,
    PtsegError,
    "An objectness model could not be loaded or has the wrong shape."
);

impl From<Error> for PyErr {
    fn from(err: Error) -> PyErr {
        let msg = err.to_string();
        match err {
            Error::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => {
                PyFileNotFoundError::new_err(msg)
            }
            // A file too large for memory, found before allocating for it.
            Error::Io { source, .. } if source.kind() == std::io::ErrorKind::OutOfMemory => PyMemoryError::new_err(msg),
            Error::Io { .. } => PyOSError::new_err(msg),
            Error::Parse { .. } => ParseError::new_err(msg),
            Error::InvalidArgument { .. } => InvalidArgumentError::new_err(msg),
            Error::NonFinite { .. } => NonFiniteError::new_err(msg),
            Error::Scorer(_) => ScorerError::new_err(msg),
            Error::Model(_) => ModelError::new_err(msg),
            #[allow(unreachable_patterns)]
            _ => PtsegError::new_err(msg),
        }
    }
}

/// Adds the exception classes to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("PtsegError", py.get_type::<PtsegError>())?;
    m.add("ParseError", py.get_type::<ParseError>())?;
    m.add("InvalidArgumentError", py.get_type::<InvalidArgumentError>())?;
    m.add("NonFiniteError", py.get_type::<NonFiniteError>())?;
    m.add("ScorerError", py.get_type::<ScorerError>())?;
    m.add("ModelError", py.get_type::<ModelError>())?;
    Ok(())
}
