//! Python bindings for the whole-sweep protocol (`crate::eval::SweepTruth`).

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use super::arrays::{cloud_from_array, int_vec, labels_vec, vec_to_array1};
use super::eval::PyErrorTable;
use super::hierarchy::PyHierarchy;
use super::kitti::{PyCalib, PyLabel};
use super::semantic::packed_labels;
use crate::eval::{
    CeilingCounts, CeilingOutcome, SweepMode, SweepOptions, SweepTruth, FLOOR_HEIGHT, MIN_TRIMMED_POINTS,
};
use crate::python::errors::guard;
use crate::Error;

fn mode(strict: bool) -> SweepMode {
    if strict {
        SweepMode::Strict
    } else {
        SweepMode::Trimmed
    }
}

/// The objects of one sweep under the whole-sweep protocol (see the stub).
#[pyclass(name = "SweepTruth", module = "ptseg_rs", frozen)]
pub struct PySweepTruth {
    inner: SweepTruth,
}

#[pymethods]
impl PySweepTruth {
    /// Number of points of the sweep.
    #[getter]
    fn num_points(&self) -> PyResult<usize> {
        guard(|| Ok(self.inner.num_points()))
    }

    /// Each object's class, in object order.
    #[getter]
    fn classes(&self) -> PyResult<Vec<String>> {
        guard(|| Ok(self.inner.objects().iter().map(|o| o.class.clone()).collect()))
    }

    /// Each object's point indices (uint32, ascending).
    #[getter]
    fn object_points<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        guard(|| PyList::new(py, self.inner.objects().iter().map(|o| vec_to_array1(py, o.points.clone()))))
    }

    /// Each object's point heights above its floor (float64, m).
    #[getter]
    fn heights<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        guard(|| PyList::new(py, self.inner.objects().iter().map(|o| vec_to_array1(py, o.heights.clone()))))
    }

    /// The floor trim (m).
    #[getter]
    fn floor(&self) -> PyResult<f64> {
        guard(|| Ok(self.inner.options().floor))
    }

    /// Points an object needs after the trim.
    #[getter]
    fn min_points(&self) -> PyResult<usize> {
        guard(|| Ok(self.inner.options().min_points))
    }

    /// The judged objects: `(object index, points, range)` each.
    #[pyo3(signature = (*, strict = false))]
    fn judged<'py>(&self, py: Python<'py>, strict: bool) -> PyResult<Bound<'py, PyList>> {
        guard(|| {
            let items = self.inner.set(mode(strict)).judged.iter().map(|j| {
                let t: (usize, Bound<'py, PyArray1<u32>>, f32) =
                    (j.object, vec_to_array1(py, j.points.clone()), j.range);
                t
            });
            PyList::new(py, items)
        })
    }

    /// Per point: whether it is in the evaluation cloud.
    #[pyo3(signature = (*, strict = false))]
    fn in_cloud<'py>(&self, py: Python<'py>, strict: bool) -> PyResult<Bound<'py, PyArray1<bool>>> {
        guard(|| Ok(vec_to_array1(py, self.inner.set(mode(strict)).in_cloud.clone())))
    }

    /// `{"judged", "too_small", "overlapping"}` object counts.
    #[pyo3(signature = (*, strict = false))]
    fn counts<'py>(&self, py: Python<'py>, strict: bool) -> PyResult<Bound<'py, PyDict>> {
        guard(|| {
            let set = self.inner.set(mode(strict));
            let d = PyDict::new(py);
            d.set_item("judged", set.judged.len())?;
            d.set_item("too_small", set.too_small)?;
            d.set_item("overlapping", set.overlapping)?;
            Ok(d)
        })
    }

    fn __len__(&self) -> PyResult<usize> {
        guard(|| Ok(self.inner.objects().len()))
    }

    fn __repr__(&self) -> PyResult<String> {
        guard(|| {
            Ok(format!(
                "SweepTruth(num_points={}, objects={}, judged trimmed={}, strict={})",
                self.inner.num_points(),
                self.inner.objects().len(),
                self.inner.set(SweepMode::Trimmed).judged.len(),
                self.inner.set(SweepMode::Strict).judged.len()
            ))
        })
    }
}

// The signature's defaults are literals (so Python sees them): the protocol's.
const _: () = assert!(FLOOR_HEIGHT == 0.2 && MIN_TRIMMED_POINTS == 10);

/// The objects of a sweep, from KITTI boxes or per-point instances.
#[pyfunction]
#[pyo3(signature = (points, *, boxes = None, calib = None, instances = None, floor = 0.2, min_points = 10))]
fn sweep_truth(
    py: Python<'_>,
    points: &Bound<'_, PyAny>,
    boxes: Option<Vec<PyRef<'_, PyLabel>>>,
    calib: Option<PyRef<'_, PyCalib>>,
    instances: Option<&Bound<'_, PyAny>>,
    floor: f64,
    #[pyo3(from_py_with = super::args::min_points)] min_points: usize,
) -> PyResult<PySweepTruth> {
    guard(|| {
        let cloud = cloud_from_array(points, "points")?;
        let options = SweepOptions { floor, min_points };
        let inner = match (boxes, calib, instances) {
            (Some(boxes), Some(calib), None) => {
                let labels: Vec<_> = boxes.iter().map(|l| l.rust().clone()).collect();
                let calib = calib.rust().clone();
                py.detach(|| SweepTruth::from_boxes(&cloud, &labels, &calib, &options))?
            }
            (None, None, Some(instances)) => {
                let packed = packed_labels(instances)?;
                py.detach(|| SweepTruth::from_instances(&cloud.xyz_vec(), &packed, &options))?
            }
            _ => {
                return Err(Error::invalid(
                    "sweep_truth",
                    "expected boxes= and calib= (KITTI boxes) or instances= (per-point SemanticKITTI labels)",
                )
                .into())
            }
        };
        Ok(PySweepTruth { inner })
    })
}

/// The whole-sweep error table of per-point labels (negative: no segment).
#[pyfunction]
#[pyo3(signature = (truth, labels, *, strict = false))]
fn sweep_error_table(
    py: Python<'_>,
    truth: &PySweepTruth,
    labels: &Bound<'_, PyAny>,
    strict: bool,
) -> PyResult<PyErrorTable> {
    guard(|| {
        let labels = labels_vec(labels, "labels")?;
        let table = py.detach(|| truth.inner.error_table(&labels, mode(strict)))?;
        Ok(PyErrorTable::from_rust(table))
    })
}

/// Per-object verdicts of the whole-sweep protocol, as dicts.
#[pyfunction]
#[pyo3(signature = (truth, labels, *, strict = false))]
fn sweep_outcomes<'py>(
    py: Python<'py>,
    truth: &PySweepTruth,
    labels: &Bound<'py, PyAny>,
    strict: bool,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    guard(|| {
        let labels = labels_vec(labels, "labels")?;
        let outcomes = py.detach(|| truth.inner.evaluate(&labels, mode(strict)))?;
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
                d.set_item("lost", o.lost)?;
                d.set_item("under", o.under)?;
                d.set_item("over", o.over)?;
                Ok(d)
            })
            .collect()
    })
}

/// The ceiling of a candidate set on one sweep (see the stub).
#[pyclass(name = "SweepCeiling", module = "ptseg_rs", frozen)]
pub struct PySweepCeiling {
    outcomes: Vec<CeilingOutcome>,
}

fn ceiling_counts<'py>(py: Python<'py>, c: &CeilingCounts) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("objects", c.objects)?;
    d.set_item("lost", c.lost)?;
    d.set_item("split", c.split)?;
    d.set_item("impure", c.impure)?;
    Ok(d)
}

#[pymethods]
impl PySweepCeiling {
    /// The ceiling as an error table: under = no node pure enough, over = no
    /// node holding the object; total = the ceiling.
    #[getter]
    fn table(&self) -> PyResult<PyErrorTable> {
        guard(|| Ok(PyErrorTable::from_rust(CeilingOutcome::table(&self.outcomes))))
    }

    /// `{"all": counts, "near": counts}`, counts `{"objects", "lost",
    /// "split", "impure"}`.
    #[getter]
    fn counts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        guard(|| {
            let (all, near) = CeilingOutcome::counts(&self.outcomes);
            let d = PyDict::new(py);
            d.set_item("all", ceiling_counts(py, &all)?)?;
            d.set_item("near", ceiling_counts(py, &near)?)?;
            Ok(d)
        })
    }

    /// Per judged object: `object`, `class`, `range`, `object_size`,
    /// `lost`, `node`, `node_size`, `reachable`, `miss`.
    #[getter]
    fn outcomes<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        guard(|| {
            self.outcomes
                .iter()
                .map(|o| {
                    let d = PyDict::new(py);
                    d.set_item("object", o.object)?;
                    d.set_item("class", &o.class)?;
                    d.set_item("range", o.range)?;
                    d.set_item("object_size", o.object_size)?;
                    d.set_item("lost", o.lost)?;
                    d.set_item("node", o.node.map(|n| n.0))?;
                    d.set_item("node_size", o.node_size)?;
                    d.set_item("reachable", o.reachable())?;
                    d.set_item("miss", o.miss.map(|m| m.name()))?;
                    Ok(d)
                })
                .collect()
        })
    }

    fn __len__(&self) -> PyResult<usize> {
        guard(|| Ok(self.outcomes.len()))
    }

    fn __repr__(&self) -> PyResult<String> {
        guard(|| {
            let (all, _) = CeilingOutcome::counts(&self.outcomes);
            Ok(format!(
                "SweepCeiling(objects={}, ceiling={:.1}%, lost={}, split={}, impure={})",
                all.objects,
                all.ceiling_pct(),
                all.lost,
                all.split,
                all.impure
            ))
        })
    }
}

/// Which objects a hierarchy over the sweep points `indices` can reach.
#[pyfunction]
#[pyo3(signature = (truth, hierarchy, indices, *, strict = false))]
fn sweep_ceiling(
    py: Python<'_>,
    truth: &PySweepTruth,
    hierarchy: &PyHierarchy,
    indices: &Bound<'_, PyAny>,
    strict: bool,
) -> PyResult<PySweepCeiling> {
    guard(|| {
        let idx: Vec<u32> = int_vec(indices, "indices", "the sweep index of each hierarchy point")?
            .into_iter()
            .map(|i| {
                u32::try_from(i).map_err(|_| Error::invalid("indices", format!("index {i} is not in 0..2^32")).into())
            })
            .collect::<PyResult<_>>()?;
        let outcomes = py.detach(|| truth.inner.ceiling(hierarchy.rust().tree(), &idx, mode(strict)))?;
        Ok(PySweepCeiling { outcomes })
    })
}

/// Adds this part's classes, functions and constants to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySweepTruth>()?;
    m.add_class::<PySweepCeiling>()?;
    m.add_function(wrap_pyfunction!(sweep_truth, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_error_table, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_outcomes, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_ceiling, m)?)?;
    m.add("FLOOR_HEIGHT", FLOOR_HEIGHT)?;
    m.add("MIN_TRIMMED_POINTS", MIN_TRIMMED_POINTS)?;
    Ok(())
}
