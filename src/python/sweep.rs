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

/// The objects of one whole sweep under the whole-sweep protocol
/// (DESIGN.md), built by `sweep_truth`.
///
/// Two modes: floor-trimmed (the main figure; ``strict=False``): every
/// object point at most `floor` above its box's bottom face (or its
/// instance's lowest point) leaves the evaluation, on both sides (it is in
/// no object and counts in no segment's size), and an object needs
/// `min_points` points left; strict (``strict=True``): every point, objects
/// with at least one. Objects with a judged point inside another object
/// are skipped. The range of an object is that of its judged points'
/// centroid.
#[pyclass(name = "SweepTruth", module = "ptseg_rs", frozen)]
pub struct PySweepTruth {
    inner: SweepTruth,
}

#[pymethods]
impl PySweepTruth {
    /// Points of the sweep.
    #[getter]
    fn num_points(&self) -> PyResult<usize> {
        guard(|| Ok(self.inner.num_points()))
    }

    /// Each object's class: KITTI's name for boxes, the learning map's
    /// thing class (car, bicycle, motorcycle, truck, other-vehicle, person,
    /// bicyclist, motorcyclist) for instances.
    #[getter]
    fn classes(&self) -> PyResult<Vec<String>> {
        guard(|| Ok(self.inner.objects().iter().map(|o| o.class.clone()).collect()))
    }

    /// Each object's point indices, ascending.
    #[getter]
    fn object_points<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        guard(|| PyList::new(py, self.inner.objects().iter().map(|o| vec_to_array1(py, o.points.clone()))))
    }

    /// Each object's point heights above its floor (m).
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

    /// The objects a mode judges: (object index, judged points, range).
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

    /// (N,) whether each point is in the mode's evaluation cloud.
    #[pyo3(signature = (*, strict = false))]
    fn in_cloud<'py>(&self, py: Python<'py>, strict: bool) -> PyResult<Bound<'py, PyArray1<bool>>> {
        guard(|| Ok(vec_to_array1(py, self.inner.set(mode(strict)).in_cloud.clone())))
    }

    /// Objects judged and skipped: {"judged", "too_small", "overlapping"}.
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

/// The objects of a whole sweep: KITTI `boxes` (with `calib`; each box
/// that is not DontCare, its points on the full sweep, heights above its
/// bottom face), or `instances`, per-point labels in the SemanticKITTI
/// layout (uint32 ``class | instance << 16``; every instance id above 0 of
/// a thing class, moving variants with their static class; heights above
/// the instance's lowest point). InvalidArgumentError for labels not one
/// per point or with class ids SemanticKITTI does not define.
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

/// The under/over-segmentation table of a labelling of the whole sweep:
/// one label per point, ``k >= 0`` segment k, any negative label (ground -1,
/// cropped -2, invalid -3, unassigned) no segment: never an object's match,
/// never a merge, and an object losing a point to it is over-segmented.
/// Matching as `error_table`: C* has the largest intersection (ties: the
/// smaller segment, then the lower label); under when |C* & G| / |C*| < 2/3,
/// over when |C* & G| / |G| < 1; floor-trimmed unless `strict`.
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

/// Per-object verdicts of `sweep_error_table`: dicts with keys object,
/// class, range, segment (None when no judged point is in a segment),
/// intersection, segment_size, object_size, lost (judged points labelled
/// negative), under, over.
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

/// The ceiling of a candidate set on one sweep (`sweep_ceiling`).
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
    /// The ceiling as an error table, to sit beside the methods: "under"
    /// counts the objects whose smallest holding node is less than 2/3
    /// theirs, "over" those no node holds (lost or split); the total is the
    /// ceiling.
    #[getter]
    fn table(&self) -> PyResult<PyErrorTable> {
        guard(|| Ok(PyErrorTable::from_rust(CeilingOutcome::table(&self.outcomes))))
    }

    /// Objects out of reach by cause, all and within 15 m: lost (points
    /// outside every node: ground, crop), split (under several roots),
    /// impure (no node pure enough).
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

    /// Per judged object: object, class, range, object_size, lost, node
    /// (the smallest node holding it, or None), node_size (its points in the
    /// evaluation cloud), reachable, miss (None, "lost", "split", "impure").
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

/// Which objects a candidate set can reach. `hierarchy` is built over the
/// sweep points `indices` (hierarchy point j is sweep point indices[j]; the
/// rest, such as the ground, is in no node). An object is reachable when
/// some node holds all its judged points and at least 2/3 of the node's
/// points in the evaluation cloud are its own; the share of objects out of
/// reach bounds any scorer and any search on that hierarchy.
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
