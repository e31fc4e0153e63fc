//! Python bindings for the evaluation protocol.

use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::arrays::vec_to_array1;
use super::arrays::{cloud_from_array, labels_vec};
use super::hierarchy::PyHierarchy;
use super::kitti::{PyCalib, PyGroundTruth, PyLabel};
use super::search::PySegmentation;
use crate::eval::{
    detection_labels as rs_detection_labels, evaluate, node_objectness as rs_node_objectness, oracle_outcomes,
    worst_case_iou as rs_worst_case_iou, ApAccumulator, ApParts, Counts, ErrorTable, GtObject, Leftovers,
    OverlapPolicy,
};
use crate::python::errors::guard;
use crate::segment::search::{search_with_cost, Objective};
use crate::segment::segmentation::Segmentation;
use crate::Error;

/// Under/over-segmentation counts (the paper's Table I) of one or more frames.
///
/// An object is under-segmented when its best-matching segment C* has
/// |C* & G| / |C*| < 2/3 and over-segmented when |C* & G| / |G| < 1; the
/// match is the segment with the largest intersection (ties: the smaller).
/// Percentages are of the objects judged; "near" means the object's point
/// centroid lies within 15 m of the sensor.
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

/// (objects, under, over) of one `Counts`.
type CountsTuple = (usize, usize, usize);
/// A pickled `ErrorTable`: all, near, and per class (name, all, near).
type ErrorTableState = (CountsTuple, CountsTuple, Vec<(String, CountsTuple, CountsTuple)>);

fn counts_tuple(c: &Counts) -> CountsTuple {
    (c.objects, c.under, c.over)
}

fn counts_from((objects, under, over): CountsTuple) -> Counts {
    Counts { objects, under, over }
}

impl PyErrorTable {
    /// Wraps a computed table (for the other evaluation bindings).
    pub(crate) fn from_rust(inner: ErrorTable) -> Self {
        PyErrorTable { inner }
    }
}

#[pymethods]
impl PyErrorTable {
    /// An empty table, to merge frames into.
    #[new]
    fn new() -> PyResult<Self> {
        guard(|| Ok(PyErrorTable { inner: ErrorTable::default() }))
    }

    /// Counts and percentages over all objects.
    #[getter]
    fn all<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        guard(|| counts_dict(py, &self.inner.all))
    }

    /// Counts and percentages over objects within 15 m.
    #[getter]
    fn near<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        guard(|| counts_dict(py, &self.inner.near))
    }

    /// The same per class name.
    #[getter]
    fn per_class<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        guard(|| {
            let d = PyDict::new(py);
            for (k, (all, near)) in &self.inner.per_class {
                let row = PyDict::new(py);
                row.set_item("all", counts_dict(py, all)?)?;
                row.set_item("near", counts_dict(py, near)?)?;
                d.set_item(k, row)?;
            }
            Ok(d)
        })
    }

    /// Mean total error over the classes present, (all, near).
    #[getter]
    fn class_mean_total(&self) -> PyResult<(f64, f64)> {
        guard(|| Ok(self.inner.class_mean_total()))
    }

    /// A new table with both tables' objects (frames are summed, not averaged).
    fn merged(&self, other: &PyErrorTable) -> PyResult<PyErrorTable> {
        guard(|| {
            Ok({
                let mut inner = self.inner.clone();
                inner.merge(&other.inner);
                PyErrorTable { inner }
            })
        })
    }

    /// Pickling: the table is frozen, so it is rebuilt from its counts by
    /// `_from_state` rather than mutated by `__setstate__`.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (ErrorTableState,))> {
        guard(|| {
            let ctor = py.get_type::<PyErrorTable>().getattr("_from_state")?;
            let t = &self.inner;
            let per_class =
                t.per_class.iter().map(|(c, (a, n))| (c.clone(), counts_tuple(a), counts_tuple(n))).collect();
            Ok((ctor, ((counts_tuple(&t.all), counts_tuple(&t.near), per_class),)))
        })
    }

    /// The inverse of `__reduce__`.
    #[classmethod]
    fn _from_state(_cls: &Bound<'_, pyo3::types::PyType>, state: ErrorTableState) -> PyResult<PyErrorTable> {
        guard(|| {
            Ok({
                let (all, near, per_class) = state;
                let per_class = per_class.into_iter().map(|(c, a, n)| (c, (counts_from(a), counts_from(n)))).collect();
                PyErrorTable { inner: ErrorTable { all: counts_from(all), near: counts_from(near), per_class } }
            })
        })
    }

    fn __repr__(&self) -> PyResult<String> {
        guard(|| {
            Ok({
                let a = &self.inner.all;
                format!(
                    "ErrorTable(objects={}, under={:.1}%, over={:.1}%, total={:.1}%)",
                    a.objects,
                    a.under_pct(),
                    a.over_pct(),
                    a.total_pct()
                )
            })
        })
    }
}

fn segment_labels(labels: &Bound<'_, PyAny>) -> PyResult<Vec<u32>> {
    labels_vec(labels, "labels")?
        .into_iter()
        .map(|l| {
            u32::try_from(l)
                .map_err(|_| Error::invalid("labels", format!("expected labels in 0..2^32, got {l}")).into())
        })
        .collect()
}

/// The error table of a segmentation of the cloud `truth` describes.
///
/// `labels` holds one non-negative segment id per point. Objects without
/// points are skipped, and so are objects whose box shares points with
/// another box, unless `ignore_shared` is true: then only the shared points
/// are left out (of the objects and of the segments).
#[pyfunction]
#[pyo3(signature = (truth, labels, *, ignore_shared = false))]
fn error_table(
    py: Python<'_>,
    truth: &PyGroundTruth,
    labels: &Bound<'_, PyAny>,
    ignore_shared: bool,
) -> PyResult<PyErrorTable> {
    guard(|| {
        let labels = segment_labels(labels)?;
        let (gt, cloud) = truth.rust();
        let policy = if ignore_shared { OverlapPolicy::IgnoreSharedPoints } else { OverlapPolicy::SkipObject };
        let inner = py.detach(|| {
            let xyz = cloud.xyz_vec();
            evaluate(&labels, &xyz, &GtObject::from_truth(gt), policy).map(|o| ErrorTable::from_outcomes(&o))
        })?;
        Ok(PyErrorTable { inner })
    })
}

/// Per-object verdicts: dicts with keys object, class, range, segment,
/// intersection, segment_size, object_size, under, over.
#[pyfunction]
#[pyo3(signature = (truth, labels, *, ignore_shared = false))]
fn evaluate_objects<'py>(
    py: Python<'py>,
    truth: &PyGroundTruth,
    labels: &Bound<'py, PyAny>,
    ignore_shared: bool,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    guard(|| {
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
    })
}

fn policy(ignore_shared: bool) -> OverlapPolicy {
    if ignore_shared {
        OverlapPolicy::IgnoreSharedPoints
    } else {
        OverlapPolicy::SkipObject
    }
}

fn check_same_cloud(h: &PyHierarchy, truth: &PyGroundTruth) -> PyResult<()> {
    let (n, m) = (h.rust().tree().num_points(), truth.rust().1.len());
    if n != m {
        return Err(Error::invalid("hierarchy", format!("built over {n} points, but the ground truth has {m}")).into());
    }
    Ok(())
}

/// Ground-truth objectness of every node of `hierarchy` (built on the cloud
/// `truth` describes): the node's best IoU with an object, each point weighted
/// by its squared range x^T x when `weighted` (the paper's Eq. 9), else counted
/// (Eq. 8). The training target of objectness models; as scores, the ceiling
/// of any model ("GT objectness").
#[pyfunction]
#[pyo3(signature = (hierarchy, truth, *, weighted = true))]
fn node_objectness<'py>(
    py: Python<'py>,
    hierarchy: &PyHierarchy,
    truth: &PyGroundTruth,
    weighted: bool,
) -> PyResult<Bound<'py, PyArray1<f32>>> {
    guard(|| {
        check_same_cloud(hierarchy, truth)?;
        let (gt, cloud) = truth.rust();
        let scores = py.detach(|| {
            rs_node_objectness(hierarchy.rust().tree(), &cloud.xyz_vec(), &GtObject::from_truth(gt), weighted)
        })?;
        Ok(vec_to_array1(py, scores))
    })
}

/// The EC(all)* oracle: the protocol's matching against the pool of every
/// hierarchy node, so each object takes the smallest node holding most of it.
/// The chosen nodes may overlap: an unreachable bound, not a segmentation.
#[pyfunction]
#[pyo3(signature = (hierarchy, truth, *, ignore_shared = false))]
fn oracle_table(
    py: Python<'_>,
    hierarchy: &PyHierarchy,
    truth: &PyGroundTruth,
    ignore_shared: bool,
) -> PyResult<PyErrorTable> {
    guard(|| {
        check_same_cloud(hierarchy, truth)?;
        let (gt, cloud) = truth.rust();
        let out = py.detach(|| {
            oracle_outcomes(hierarchy.rust().tree(), &cloud.xyz_vec(), &GtObject::from_truth(gt), policy(ignore_shared))
        })?;
        Ok(PyErrorTable { inner: ErrorTable::from_outcomes(&out) })
    })
}

/// The worst-case IoU of one frame (Eq. 11 before the mean over frames):
/// the smallest, over segments, of the segment's best IoU with an object.
/// None when there is no segment.
#[pyfunction]
fn worst_case_iou(truth: &PyGroundTruth, labels: &Bound<'_, PyAny>) -> PyResult<Option<f64>> {
    guard(|| {
        let labels = segment_labels(labels)?;
        let (gt, cloud) = truth.rust();
        if labels.len() != cloud.len() {
            return Err(Error::invalid(
                "labels",
                format!("expected one label per point ({}), got {}", cloud.len(), labels.len()),
            )
            .into());
        }
        Ok(rs_worst_case_iou(&labels, &GtObject::from_truth(gt))?)
    })
}

/// Searches `hierarchy` with given per-node scores in [0, 1] (one per node,
/// e.g. from `node_objectness`) as `segment` does with a model's;
/// `segment_cost` as for `segment` (the sum objective only).
#[pyfunction]
#[pyo3(signature = (hierarchy, scores, objective = "avg", *, segment_cost = 0.0))]
fn search_scores(
    py: Python<'_>,
    hierarchy: &PyHierarchy,
    scores: PyReadonlyArray1<'_, f32>,
    objective: &str,
    segment_cost: f32,
) -> PyResult<PySegmentation> {
    guard(|| {
        let objective: Objective = objective.parse()?;
        let scores = scores.as_array().to_vec();
        if let Some(s) = scores.iter().find(|s| !(0.0..=1.0).contains(*s)) {
            return Err(Error::invalid("scores", format!("expected scores in [0, 1], got {s}")).into());
        }
        let tree = hierarchy.rust().tree();
        let seg = py.detach(|| {
            search_with_cost(tree, &scores, objective, segment_cost)
                .map(|cut| Segmentation::from_cut(tree, &cut, &scores, objective))
        })?;
        Ok(PySegmentation::from_rust(seg))
    })
}

/// Instance-segmentation AP over IoU 0.5:0.05:0.95, frame by frame.
///
/// Predictions of all frames are ranked by score. At each threshold a
/// prediction is a true positive when it matches a still unmatched object
/// with IoU >= the threshold, ignored when it instead matches an object the
/// protocol skips (empty, or sharing points with another box), a false
/// positive otherwise. AP is the 101-point interpolated area under the
/// precision-recall curve (COCO), averaged over thresholds, in percent. Per
/// class, a prediction belongs to the class of the object it shares most
/// points with.
#[pyclass(name = "APAccumulator", module = "ptseg_rs")]
pub struct PyApAccumulator {
    inner: ApAccumulator,
    ignore_shared: bool,
}

#[pymethods]
impl PyApAccumulator {
    #[new]
    #[pyo3(signature = (*, ignore_shared = false))]
    fn new(ignore_shared: bool) -> PyResult<Self> {
        guard(|| Ok(PyApAccumulator { inner: ApAccumulator::new(), ignore_shared }))
    }

    /// Adds one frame: its segments (point-index arrays) and their scores.
    fn add_frame(
        &mut self,
        truth: &PyGroundTruth,
        segments: Vec<PyReadonlyArray1<'_, i64>>,
        scores: Vec<f32>,
    ) -> PyResult<()> {
        guard(|| {
            if segments.len() != scores.len() {
                return Err(Error::invalid(
                    "scores",
                    format!("expected one score per segment ({}), got {}", segments.len(), scores.len()),
                )
                .into());
            }
            let mut segs = Vec::with_capacity(segments.len());
            for (s, score) in segments.iter().zip(scores) {
                let idx: Result<Vec<u32>, _> = s.as_array().iter().map(|&p| u32::try_from(p)).collect();
                let idx = idx.map_err(|_| Error::invalid("segments", "expected non-negative point indices"))?;
                segs.push((idx, score));
            }
            let (gt, cloud) = truth.rust();
            self.inner.add_frame(&segs, &GtObject::from_truth(gt), cloud.len(), policy(self.ignore_shared))?;
            Ok(())
        })
    }

    /// Appends `other`'s frames after this one's: the same as having added
    /// them here in that order, so frames evaluated in other processes merge
    /// into the AP of the whole set. `InvalidArgumentError` when the two
    /// differ in ``ignore_shared``.
    fn merge(&mut self, other: &PyApAccumulator) -> PyResult<()> {
        guard(|| {
            if other.ignore_shared != self.ignore_shared {
                return Err(Error::invalid("other", "expected an accumulator with the same ignore_shared").into());
            }
            self.inner.merge(&other.inner);
            Ok(())
        })
    }

    fn __getstate__(&self) -> PyResult<(bool, ApParts)> {
        guard(|| Ok((self.ignore_shared, self.inner.to_parts())))
    }

    fn __setstate__(&mut self, state: (bool, ApParts)) -> PyResult<()> {
        guard(|| {
            let (ignore_shared, parts) = state;
            self.inner = ApAccumulator::from_parts(parts)?;
            self.ignore_shared = ignore_shared;
            Ok(())
        })
    }

    /// AP overall, per threshold and per class, in percent.
    fn result<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        guard(|| {
            let r = self.inner.result();
            let d = PyDict::new(py);
            d.set_item("ap", r.ap)?;
            let per = PyDict::new(py);
            for (t, ap) in r.per_threshold {
                per.set_item((t * 100.0).round() / 100.0, ap)?;
            }
            d.set_item("per_threshold", per)?;
            let per_class = PyDict::new(py);
            for (class, ap) in r.per_class {
                per_class.set_item(class, ap)?;
            }
            d.set_item("per_class", per_class)?;
            Ok(d)
        })
    }
}

/// Per-point segment labels from 3D detections (KITTI result labels; the
/// 16th field is the score; DontCare is ignored), the paper's "Detector"
/// baseline: boxes claim their points in descending score order, and every
/// leftover point goes to one more segment. With `plus` ("Detector++"), the
/// leftovers are clustered by Euclidean clustering at `eps` and each cluster
/// within `eps` of detected points joins the nearest detection; the others
/// stay segments of their own. Labels are dense, detections first.
#[pyfunction]
#[pyo3(signature = (points, detections, calib, *, plus = false, eps = 1.0))]
fn detection_labels<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    detections: Vec<PyLabel>,
    calib: PyCalib,
    plus: bool,
    eps: f32,
) -> PyResult<Bound<'py, PyArray1<i64>>> {
    guard(|| {
        let cloud = cloud_from_array(points, "points")?;
        let dets: Vec<_> = detections.iter().map(|d| d.rust().clone()).collect();
        let leftovers = if plus { Leftovers::Cluster { eps } } else { Leftovers::OneSegment };
        let labels = py.detach(|| rs_detection_labels(&cloud, &dets, calib.rust(), leftovers))?;
        Ok(vec_to_array1(py, labels.into_iter().map(i64::from).collect()))
    })
}

/// Adds this part's classes and functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(detection_labels, m)?)?;
    m.add_class::<PyErrorTable>()?;
    m.add_class::<PyApAccumulator>()?;
    m.add_function(wrap_pyfunction!(node_objectness, m)?)?;
    m.add_function(wrap_pyfunction!(oracle_table, m)?)?;
    m.add_function(wrap_pyfunction!(worst_case_iou, m)?)?;
    m.add_function(wrap_pyfunction!(search_scores, m)?)?;
    m.add_function(wrap_pyfunction!(error_table, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate_objects, m)?)?;
    Ok(())
}
