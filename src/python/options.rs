//! Keyword options passed as `**options`: typed extraction and errors that
//! name the option.

use pyo3::prelude::*;

use crate::Error;

/// The value of option `key`, or an `InvalidArgumentError` naming it.
pub fn extract<'py, T: for<'a> FromPyObject<'a, 'py>>(key: &str, value: &Bound<'py, PyAny>) -> PyResult<T> {
    value.extract().map_err(|_| {
        let t = value.get_type().name().map(|n| n.to_string()).unwrap_or_default();
        Error::invalid(key, format!("unexpected value of type {t}")).into()
    })
}

/// The error for an option nobody knows.
pub fn unknown(key: &str, what: &str, known: &[&str]) -> PyErr {
    Error::invalid(key, format!("unknown {what} option; expected one of {}", known.join(", "))).into()
}
