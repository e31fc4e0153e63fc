//! Python bindings for the evaluation protocol.

use numpy::PyReadonlyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::kitti::PyGroundTruth;
use crate::eval::{evaluate, Counts, ErrorTable, GtObject, OverlapPolicy};
use crate::Error;

/// Under/over-segmentation counts of one or more frames (see the stub).
#[pyclass(name = "ErrorTable", module = "ptseg_rs", frozen)]
#[derive(Clone)]
pub struct PyErrorTable {
    inner: ErrorTable,
}

fn counts_dict<'py>(py: Python<'py>, c: &Counts) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("objects", c.objects)?;
    d.set_item("under", c.under_pct())?;
    d.set_item("over", c.over_pct())?;
    d.set_item("total", c.total_pct())?;
    Ok(d)
}

#[pymethods]
impl PyErrorTable {
    /// An empty table, to merge frames into.
    #[new]
    fn new() -> Self {
        PyErrorTable { inner: ErrorTable::default() }
    }

    /// `{"objects", "under", "over", "total"}` (percent) over all objects.
    #[getter]
    fn all<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        counts_dict(py, &self.inner.all)
    }

    /// The same for objects within 15 m.
    #[getter]
    fn near<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        counts_dict(py, &self.inner.near)
    }

    /// `{class: {"all": {...}, "near": {...}}}`.
    #[getter]
    fn per_class<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, (all, near)) in &self.inner.per_class {
            let row = PyDict::new(py);
            row.set_item("all", counts_dict(py, all)?)?;
            row.set_item("near", counts_dict(py, near)?)?;
            d.set_item(k, row)?;
        }
        Ok(d)
    }

    /// Mean total error over the classes present: `(all, near)`.
    #[getter]
    fn class_mean_total(&self) -> (f64, f64) {
        self.inner.class_mean_total()
    }

    /// A new table holding both (frames are summed, never averaged).
    fn merged(&self, other: &PyErrorTable) -> PyErrorTable {
        let mut inner = self.inner.clone();
        inner.merge(&other.inner);
        PyErrorTable { inner }
    }

    fn __repr__(&self) -> String {
        let a = &self.inner.all;
        format!(
            "ErrorTable(objects={}, under={:.1}%, over={:.1}%, total={:.1}%)",
            a.objects,
            a.under_pct(),
            a.over_pct(),
            a.total_pct()
        )
    }
}

fn segment_labels(labels: &Bound<'_, PyAny>) -> PyResult<Vec<u32>> {
    let np = labels.py().import("numpy")?;
    let arr = np.call_method1("asarray", (labels, "int64"))?;
    let arr: PyReadonlyArray1<'_, i64> =
        arr.extract().map_err(|_| Error::invalid("labels", "expected a 1-d integer array, one label per point"))?;
    arr.as_array()
        .iter()
        .map(|&l| u32::try_from(l).map_err(|_| Error::invalid("labels", format!("expected labels in 0..2^32, got {l}")).into()))
        .collect()
}

/// The paper's under/over-segmentation table of one segmentation.
#[pyfunction]
#[pyo3(signature = (truth, labels, *, ignore_shared = false))]
fn error_table(py: Python<'_>, truth: &PyGroundTruth, labels: &Bound<'_, PyAny>, ignore_shared: bool) -> PyResult<PyErrorTable> {
    let labels = segment_labels(labels)?;
    let (gt, cloud) = truth.rust();
    let policy = if ignore_shared { OverlapPolicy::IgnoreSharedPoints } else { OverlapPolicy::SkipObject };
    let inner = py.detach(|| {
        let xyz = cloud.xyz_vec();
        evaluate(&labels, &xyz, &GtObject::from_truth(gt), policy).map(|o| ErrorTable::from_outcomes(&o))
    })?;
    Ok(PyErrorTable { inner })
}

/// Per-object verdicts: a list of dicts with `object`, `class`, `range`,
/// `segment`, `intersection`, `segment_size`, `object_size`, `under`, `over`.
#[pyfunction]
#[pyo3(signature = (truth, labels, *, ignore_shared = false))]
fn evaluate_objects<'py>(
    py: Python<'py>,
    truth: &PyGroundTruth,
    labels: &Bound<'py, PyAny>,
    ignore_shared: bool,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let labels = segment_labels(labels)?;
    let (gt, cloud) = truth.rust();
    let policy = if ignore_shared { OverlapPolicy::IgnoreSharedPoints } else { OverlapPolicy::SkipObject };
    let outcomes = py.detach(|| evaluate(&labels, &cloud.xyz_vec(), &GtObject::from_truth(gt), policy))?;
    outcomes
        .into_iter()
        .map(|o| {
            let d = PyDict::new(py);
            d.set_item("object", o.object)?;
            d.set_item("class", o.class)?;
            d.set_item("range", o.range)?;
            d.set_item("segment", o.segment)?;
            d.set_item("intersection", o.intersection)?;
            d.set_item("segment_size", o.segment_size)?;
            d.set_item("object_size", o.object_size)?;
            d.set_item("under", o.under)?;
            d.set_item("over", o.over)?;
            Ok(d)
        })
        .collect()
}

/// Adds this part's classes and functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyErrorTable>()?;
    m.add_function(wrap_pyfunction!(error_table, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate_objects, m)?)?;
    Ok(())
}
