//! Python bindings for scoring and search: `preprocess`, `segment` and the
//! `Segmentation` result.
//!
//! Rust work runs with the interpreter lock released; a Python scorer is
//! re-entered with `Python::attach` once per batch. When the scorer raises,
//! its own exception (type, message, traceback) is kept aside and re-raised
//! after the search unwinds, instead of being flattened into a string.

use numpy::{PyArray1, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::python::args;
use crate::python::arrays::{cloud_from_array, float_vec, int_vec, vec_to_array1};
use crate::python::errors::guard;
use crate::python::hierarchy::PyHierarchy;
use crate::python::signals::interruptible;
use crate::segment::features::{preprocess as rs_preprocess, FeatureConfig, Features};
use crate::segment::pipeline::{segment_with_heights, SegmentOptions};
use crate::segment::score::{GeometricScorer, Objectness};
use crate::segment::search::Objective;
use crate::segment::segmentation::{Segmentation, NOISE_LABEL, NOISE_POINT};
use crate::Error;

/// A Python callable `(B, P, 3) float32 -> B scores` as an [`Objectness`].
struct PyScorer {
    callable: Py<PyAny>,
    num_points: Option<usize>,
    /// The callable's own exception, re-raised once the search returns.
    raised: Option<PyErr>,
}

impl Objectness for PyScorer {
    fn score(&mut self, batch: &Features) -> crate::Result<Vec<f32>> {
        Python::attach(|py| {
            let shape = [batch.num_items(), batch.num_points, 3];
            let arr = PyArray1::from_slice(py, &batch.points)
                .reshape(shape)
                .map_err(|e| Error::Scorer(format!("cannot build the input batch: {e}")))?;
            let out = match self.callable.bind(py).call1((arr,)) {
                Ok(out) => out,
                Err(e) => {
                    let msg = format!("the scorer raised {e}");
                    self.raised = Some(e);
                    return Err(Error::Scorer(msg));
                }
            };
            scores_from_py(&out, batch.num_items())
        })
    }

    fn num_points(&self) -> Option<usize> {
        self.num_points
    }
}

/// The scorer's answer as `expected` floats: an array-like of shape `(B,)`
/// or `(B, 1)`; counts, NaN and range are checked by the pipeline.
fn scores_from_py(out: &Bound<'_, PyAny>, expected: usize) -> crate::Result<Vec<f32>> {
    let what = |detail: String| {
        Error::Scorer(format!(
            "expected the scorer to return {expected} scores, shape ({expected},) or ({expected}, 1); {detail}"
        ))
    };
    let type_name = || out.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".into());
    let np = out.py().import("numpy").map_err(|e| Error::Scorer(e.to_string()))?;
    let arr = np
        .call_method1("asarray", (out, "float32"))
        .map_err(|e| what(format!("got a {} that is not numeric ({e})", type_name())))?;
    let arr: PyReadonlyArrayDyn<'_, f32> =
        arr.extract().map_err(|_| what(format!("got a {} that numpy cannot read as float32", type_name())))?;
    let shape = arr.shape().to_vec();
    if !matches!(shape.as_slice(), [_] | [_, 1]) {
        return Err(what(format!("got shape {shape:?}")));
    }
    Ok(arr.as_array().iter().copied().collect())
}

enum Scorer {
    Geometric(GeometricScorer),
    Python(PyScorer),
}

impl Scorer {
    fn as_dyn(&mut self) -> &mut dyn Objectness {
        match self {
            Scorer::Geometric(g) => g,
            Scorer::Python(p) => p,
        }
    }
}

/// Point index arrays from a sequence of 1-d integer array-likes.
fn index_lists(obj: &Bound<'_, PyAny>) -> PyResult<Vec<Vec<u32>>> {
    let mut out = Vec::new();
    let items = obj.try_iter().map_err(|_| Error::invalid("segments", "expected a sequence of index arrays"))?;
    for (i, item) in items.enumerate() {
        let idx = int_vec(&item?, "segments", &format!("segment {i}'s point indices"))?;
        let mut v = Vec::with_capacity(idx.len());
        for x in idx {
            let x = u32::try_from(x)
                .map_err(|_| Error::invalid("segments", format!("segment {i} holds index {x}, not in 0..2^32")))?;
            v.push(x);
        }
        out.push(v);
    }
    Ok(out)
}

/// Preprocesses segments exactly as the pipeline does before scoring.
///
/// Each segment (a 1-d array of point indices) is centred on its mean,
/// rotated about z by -atan2(mean_y, mean_x) and resampled with replacement
/// to `num_points` points, `votes` times. Returns float32 of shape
/// (len(segments) * votes, num_points, 3), item i * votes + v being vote v
/// of segment i. Segment i is sampled with the stream keyed by `keys[i]`
/// (default: i; the pipeline uses the hierarchy node id), so the output
/// depends only on (seed, key, points), never on the thread count.
///
/// `num_points` is at most `MAX_NUM_POINTS`, `votes` at most `MAX_VOTES`,
/// and the whole output at most `MAX_BATCH_FLOATS` floats and the memory
/// available: a larger request is an `InvalidArgumentError`, raised
/// before anything is allocated. Indices are integers (whole-number floats
/// are accepted, 0.5 is refused).
#[pyfunction]
#[pyo3(signature = (points, segments, *, num_points = 1024, votes = 1, seed = 0, keys = None))]
fn preprocess<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    segments: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = args::num_points)] num_points: usize,
    #[pyo3(from_py_with = args::votes)] votes: usize,
    #[pyo3(from_py_with = args::seed)] seed: u64,
    #[pyo3(from_py_with = args::keys)] keys: Option<Vec<u64>>,
) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
    guard(|| {
        let xyz = cloud_from_array(points, "points")?.xyz_vec();
        let segs = index_lists(segments)?;
        let keys = keys.unwrap_or_else(|| (0..segs.len() as u64).collect());
        let config = FeatureConfig { num_points, votes, seed };
        let features = py.detach(|| {
            let refs: Vec<&[u32]> = segs.iter().map(|s| s.as_slice()).collect();
            rs_preprocess(&xyz, &refs, &keys, &config)
        })?;
        let items = features.num_items();
        vec_to_array1(py, features.points).reshape(vec![items, num_points, 3])
    })
}

/// The pipeline behind `ptseg_rs.segment` (which documents the options);
/// `scorer` must be a callable or None (geometric scorer).
#[pyfunction]
#[pyo3(signature = (
    points, scorer = None, *, eps = None, objective = "avg", min_points = 10, small_score = 0.0,
    num_points = 1024, votes = 1, seed = 0, clip_scores = false, compare_exact = true,
    batch_size = None, prune = true, scorer_num_points = None, keep_hierarchy = false, min_segment_points = 0,
    z_scale = 1.0, max_extent = f32::INFINITY, max_height = f32::INFINITY, share_ratio = 0.0,
    segment_cost = 0.0, fragment_radius = 0.0, heights = None, base_height = 0.0, base_radius = 0.0, base_glue = 0.0
))]
#[allow(clippy::too_many_arguments)]
fn segment(
    py: Python<'_>,
    points: &Bound<'_, PyAny>,
    scorer: Option<Py<PyAny>>,
    eps: Option<Vec<f32>>,
    objective: &str,
    #[pyo3(from_py_with = args::min_points)] min_points: usize,
    small_score: f32,
    #[pyo3(from_py_with = args::num_points)] num_points: usize,
    #[pyo3(from_py_with = args::votes)] votes: usize,
    #[pyo3(from_py_with = args::seed)] seed: u64,
    clip_scores: bool,
    compare_exact: bool,
    #[pyo3(from_py_with = args::batch_size)] batch_size: Option<usize>,
    prune: bool,
    #[pyo3(from_py_with = args::scorer_num_points)] scorer_num_points: Option<usize>,
    keep_hierarchy: bool,
    #[pyo3(from_py_with = args::min_segment_points)] min_segment_points: usize,
    z_scale: f32,
    max_extent: f32,
    max_height: f32,
    share_ratio: f32,
    segment_cost: f32,
    fragment_radius: f32,
    heights: Option<&Bound<'_, PyAny>>,
    base_height: f32,
    base_radius: f32,
    base_glue: f32,
) -> PyResult<PySegmentation> {
    guard(|| {
        let objective: Objective = objective.parse()?;
        let xyz = super::arrays::foreground_cloud(points, "points")?.xyz_vec();
        let heights = heights.map(|h| float_vec(h, "heights", "one height above the ground per point")).transpose()?;
        let mut options = SegmentOptions {
            objective,
            min_points,
            small_score,
            features: FeatureConfig { num_points, votes, seed },
            clip_scores,
            compare_exact,
            batch_size,
            prune,
            min_segment_points,
            z_scale,
            max_extent,
            max_height,
            share_ratio,
            segment_cost,
            fragment_radius,
            base_height,
            base_radius,
            base_glue,
            ..SegmentOptions::default()
        };
        if let Some(eps) = eps {
            options.eps = eps;
        }
        let mut scorer = match scorer {
            None => Scorer::Geometric(GeometricScorer::default()),
            Some(callable) => {
                if !callable.bind(py).is_callable() {
                    let t = callable.bind(py).get_type().name()?.to_string();
                    return Err(Error::invalid("model", format!("expected a callable scorer, got {t}")).into());
                }
                Scorer::Python(PyScorer { callable, num_points: scorer_num_points, raised: None })
            }
        };
        let result =
            py.detach(|| interruptible(|| segment_with_heights(&xyz, heights.as_deref(), scorer.as_dyn(), &options)));
        match result {
            Ok((seg, hierarchy)) => {
                let hierarchy = match keep_hierarchy {
                    true => Some(Py::new(py, PyHierarchy::new(py, hierarchy)?)?),
                    false => None,
                };
                Ok(PySegmentation { inner: seg, hierarchy, points: Some(xyz) })
            }
            Err(e) => {
                if let Scorer::Python(PyScorer { raised: Some(raised), .. }) = scorer {
                    return Err(raised);
                }
                Err(e.into())
            }
        }
    })
}

/// The result of `segment`: every point in exactly one segment, or noise
/// (`min_segment_points`).
#[pyclass(name = "Segmentation", module = "ptseg_rs", frozen)]
pub struct PySegmentation {
    inner: Segmentation,
    /// The hierarchy searched, when `segment` was asked to keep it.
    hierarchy: Option<Py<PyHierarchy>>,
    /// The points segmented (`segment` keeps them for `to_dict`); `None`
    /// for a search over given scores.
    points: Option<Vec<[f32; 3]>>,
}

// For the evaluation bindings, which search nodes scored outside a model.
impl PySegmentation {
    pub(crate) fn from_rust(inner: Segmentation) -> Self {
        PySegmentation { inner, hierarchy: None, points: None }
    }
}

/// `ptseg_rs.export.<function>(seg, *args, **kwargs)`: the exports are
/// written once, in Python, for `Segmentation` and `ScanSegmentation` alike.
fn export<'py>(
    slf: &Bound<'py, PySegmentation>,
    function: &str,
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let module = slf.py().import("ptseg_rs.export")?;
    module.getattr(function)?.call((slf,), kwargs)
}

#[pymethods]
impl PySegmentation {
    /// Per-point segment index, shape (N,); segment k is `segments[k]`;
    /// NOISE_LABEL (-4) for points of segments under `min_segment_points`.
    #[getter]
    fn labels<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<i64>>> {
        guard(|| {
            let labels = self.inner.labels.iter().map(|&l| if l == NOISE_POINT { NOISE_LABEL } else { l as i64 });
            Ok(vec_to_array1(py, labels.collect()))
        })
    }

    /// The (N, 3) points segmented (a copy); None for a search over given
    /// scores (`search_scores`).
    #[getter]
    fn points<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, numpy::PyArray2<f32>>>> {
        guard(|| {
            self.points
                .as_ref()
                .map(|p| super::arrays::vec_to_array2(py, p.iter().flatten().copied().collect(), 3))
                .transpose()
        })
    }

    /// The result as `ptseg segment` writes it per cloud: mode, objective,
    /// counts and timings, and per segment its label, score, points,
    /// centroid, range, bounds, oriented box and footprint
    /// (`ptseg_rs.export.to_dict`; schema `ptseg_rs/schemas/segments.schema.json`).
    /// The geometry is computed from the points segmented, or from `points`
    /// (needed for a `search_scores` result).
    #[pyo3(signature = (**kwargs))]
    fn to_dict<'py>(slf: &Bound<'py, Self>, kwargs: Option<&Bound<'py, PyDict>>) -> PyResult<Bound<'py, PyAny>> {
        guard(|| export(slf, "to_dict", kwargs))
    }

    /// One row per segment of `to_dict`'s document as a pandas DataFrame
    /// (`ptseg_rs.export.COLUMNS`); ImportError naming the ``pandas`` extra
    /// without pandas.
    #[pyo3(signature = (**kwargs))]
    fn to_dataframe<'py>(slf: &Bound<'py, Self>, kwargs: Option<&Bound<'py, PyDict>>) -> PyResult<Bound<'py, PyAny>> {
        guard(|| export(slf, "to_dataframe", kwargs))
    }

    /// The point indices of each segment, in label order.
    #[getter]
    fn segments<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyArray1<i64>>>> {
        guard(|| {
            Ok({
                (0..self.inner.len())
                    .map(|k| vec_to_array1(py, self.inner.segment(k).iter().map(|&p| p as i64).collect()))
                    .collect()
            })
        })
    }

    /// The hierarchy the search ran on (the candidate set), when
    /// `segment` was called with ``keep_hierarchy=True``; else None.
    #[getter]
    fn hierarchy(&self, py: Python<'_>) -> PyResult<Option<Py<PyHierarchy>>> {
        guard(|| Ok(self.hierarchy.as_ref().map(|h| h.clone_ref(py))))
    }

    /// The hierarchy node id of each segment, shape (S,).
    #[getter]
    fn node_ids<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<i64>>> {
        guard(|| Ok(vec_to_array1(py, self.inner.nodes.iter().map(|n| n.0 as i64).collect())))
    }

    /// The objectness of each segment, shape (S,).
    #[getter]
    fn scores<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f32>>> {
        guard(|| Ok(vec_to_array1(py, self.inner.scores.clone())))
    }

    /// The objective that was optimised.
    #[getter]
    fn objective(&self) -> PyResult<&'static str> {
        guard(|| Ok(self.inner.objective.name()))
    }

    /// Its value on this segmentation (0.0 for an empty cloud).
    #[getter]
    fn objective_value(&self) -> PyResult<f64> {
        guard(|| Ok(self.inner.objective_value))
    }

    /// For avg/avg-exact with compare_exact: the exact optimum of the mean.
    #[getter]
    fn exact_value(&self) -> PyResult<Option<f64>> {
        guard(|| Ok(self.inner.exact_value))
    }

    /// For avg/avg-exact with compare_exact: whether the greedy reached the optimum.
    #[getter]
    fn greedy_optimal(&self) -> PyResult<Option<bool>> {
        guard(|| Ok(self.inner.greedy_optimal))
    }

    /// Counters (nodes, nodes_searched, nodes_scored, nodes_pruned, nodes_small,
    /// scorer_calls, scorer_items, noise_segments, noise_points,
    /// fragments_absorbed, fragment_points) and timings in seconds
    /// (hierarchy_s, preprocess_s, scoring_s, search_s, total_s).
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        guard(|| {
            let s = &self.inner.stats;
            let d = PyDict::new(py);
            d.set_item("nodes", s.nodes)?;
            d.set_item("nodes_searched", s.nodes_searched)?;
            d.set_item("nodes_scored", s.nodes_scored)?;
            d.set_item("nodes_pruned", s.nodes_pruned)?;
            d.set_item("nodes_small", s.nodes_small)?;
            d.set_item("nodes_gated", s.nodes_gated)?;
            d.set_item("nodes_shared", s.nodes_shared)?;
            d.set_item("scorer_calls", s.scorer_calls)?;
            d.set_item("scorer_items", s.scorer_items)?;
            d.set_item("hierarchy_s", s.hierarchy_s)?;
            d.set_item("preprocess_s", s.preprocess_s)?;
            d.set_item("scoring_s", s.scoring_s)?;
            d.set_item("search_s", s.search_s)?;
            d.set_item("total_s", s.total_s)?;
            d.set_item("noise_segments", s.noise_segments)?;
            d.set_item("noise_points", s.noise_points)?;
            d.set_item("fragments_absorbed", s.fragments_absorbed)?;
            d.set_item("fragment_points", s.fragment_points)?;
            Ok(d)
        })
    }

    fn __len__(&self) -> PyResult<usize> {
        guard(|| Ok(self.inner.len()))
    }

    fn __repr__(&self) -> PyResult<String> {
        guard(|| {
            Ok({
                format!(
                    "Segmentation(objective='{}', segments={}, points={}, objective_value={:.4})",
                    self.inner.objective,
                    self.inner.len(),
                    self.inner.labels.len(),
                    self.inner.objective_value
                )
            })
        })
    }
}

/// Adds this part's classes and functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySegmentation>()?;
    m.add_function(wrap_pyfunction!(preprocess, m)?)?;
    m.add_function(wrap_pyfunction!(segment, m)?)?;
    m.add("OBJECTIVES", Objective::ALL.iter().map(|o| o.name()).collect::<Vec<_>>())?;
    Ok(())
}
