//! Python bindings for SemanticKITTI's per-point `.label` files.

use std::path::PathBuf;

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::arrays::{int_vec, vec_to_array1};
use crate::io::semantic as rs;
use crate::python::errors::guard;
use crate::Error;

/// A SemanticKITTI .label file (one little-endian uint32 per point:
/// class in the lower 16 bits, instance id in the upper 16) for a scan of
/// `num_points` points. FileNotFoundError for a missing file; ParseError
/// naming the file for a size other than 4 * num_points bytes, or for class
/// ids SemanticKITTI does not define (it lists them, the first's point and
/// the known ids).
#[pyfunction]
fn read_semantic_label<'py>(
    py: Python<'py>,
    path: PathBuf,
    #[pyo3(from_py_with = super::args::num_points)] num_points: usize,
) -> PyResult<Bound<'py, PyArray1<u32>>> {
    guard(|| {
        let labels = py.detach(|| rs::read_semantic_labels(&path, num_points))?;
        Ok(vec_to_array1(py, labels))
    })
}

/// Writes per-point labels (each in 0..2^32) as a .label file, atomically.
#[pyfunction]
fn write_semantic_label(py: Python<'_>, path: PathBuf, labels: &Bound<'_, PyAny>) -> PyResult<()> {
    guard(|| {
        let labels = packed_labels(labels)?;
        py.detach(|| rs::write_semantic_labels(&path, &labels))?;
        Ok(())
    })
}

/// Per-point packed labels from a 1-d integer array-like, each in `0..2^32`.
pub(crate) fn packed_labels(obj: &Bound<'_, PyAny>) -> PyResult<Vec<u32>> {
    int_vec(obj, "labels", "one uint32 label per point (class | instance << 16)")?
        .into_iter()
        .enumerate()
        .map(|(k, v)| {
            u32::try_from(v).map_err(|_| Error::invalid("labels", format!("label {k} is {v}, not in 0..2^32")).into())
        })
        .collect()
}

/// The thing class (learning-map name) of a raw SemanticKITTI class id:
/// 10 and 252 car, 11 bicycle, 15 motorcycle, 18 and 258 truck, 13, 16, 20,
/// 256, 257 and 259 other-vehicle, 30 and 254 person, 31 and 253 bicyclist,
/// 32 and 255 motorcyclist; None for stuff and unknown ids.
#[pyfunction]
fn thing_class(#[pyo3(from_py_with = super::args::class_id)] class_id: u32) -> PyResult<Option<&'static str>> {
    guard(|| Ok(u16::try_from(class_id).ok().and_then(rs::thing_class)))
}

/// Adds this part's functions and constants to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(read_semantic_label, m)?)?;
    m.add_function(wrap_pyfunction!(write_semantic_label, m)?)?;
    m.add_function(wrap_pyfunction!(thing_class, m)?)?;
    let classes = PyDict::new(m.py());
    for (id, name) in rs::SEMANTIC_KITTI_CLASSES {
        classes.set_item(id, name)?;
    }
    m.add("SEMANTIC_KITTI_CLASSES", classes)?;
    m.add("THING_CLASSES", pyo3::types::PyTuple::new(m.py(), rs::THING_CLASSES)?)?;
    Ok(())
}
