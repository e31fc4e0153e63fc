//! Python bindings for the point-cloud formats: `read_points` and
//! `write_points`.

use std::path::PathBuf;

use numpy::PyArray2;
use pyo3::prelude::*;

use super::arrays::{raw_from_array, vec_to_array2};
use crate::io::formats::{self, WriteOptions};
use crate::python::errors::guard;

/// Reads a point cloud (.bin, .npy, .pcd, .ply) as float64 (N, 3) or (N, 4).
#[pyfunction]
fn read_points<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyArray2<f64>>> {
    guard(|| {
        let raw = py.detach(|| formats::read_points(&path))?;
        if raw.skipped > 0 {
            let warn = py.get_type::<pyo3::exceptions::PyRuntimeWarning>();
            let msg = format!("{}: skipped {} points with NaN or infinite coordinates", path.display(), raw.skipped);
            PyErr::warn(py, &warn, &std::ffi::CString::new(msg).unwrap_or_default(), 1)?;
        }
        let cols = if raw.intensity.is_some() { 4 } else { 3 };
        let mut flat = Vec::with_capacity(raw.len() * cols);
        for (k, p) in raw.xyz.iter().enumerate() {
            flat.extend_from_slice(p);
            if let Some(i) = &raw.intensity {
                flat.push(i[k] as f64);
            }
        }
        vec_to_array2(py, flat, cols)
    })
}

/// Writes a point cloud; the format follows the extension.
#[pyfunction]
#[pyo3(signature = (path, points, *, binary = true, double = false, intensity = true, compressed = false))]
fn write_points(
    py: Python<'_>,
    path: PathBuf,
    points: &Bound<'_, PyAny>,
    binary: bool,
    double: bool,
    intensity: bool,
    compressed: bool,
) -> PyResult<()> {
    guard(|| {
        let raw = raw_from_array(points, "points")?;
        py.detach(|| formats::write_points(&path, &raw, WriteOptions { binary, double, intensity, compressed }))?;
        Ok(())
    })
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(read_points, m)?)?;
    m.add_function(wrap_pyfunction!(write_points, m)?)?;
    Ok(())
}
