//! Python bindings for the hierarchy part of the library.

use pyo3::prelude::*;

/// Adds this part's classes and functions to the module.
pub fn register(_m: &Bound<'_, PyModule>) -> PyResult<()> {
    Ok(())
}
