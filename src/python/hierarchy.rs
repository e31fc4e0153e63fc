//! Python bindings for the Euclidean-clustering hierarchy: `Hierarchy`,
//! `build_hierarchy` and `euclidean_clusters`.

use numpy::PyArray1;
use pyo3::exceptions::PyIndexError;
use pyo3::prelude::*;
use pyo3::types::{PySlice, PyTuple};

use super::arrays::{cloud_from_array, vec_to_array1};
use crate::defaults::{DEFAULT_EPS, DEFAULT_Z_SCALE};
use crate::python::errors::guard;
use crate::segment::cluster::{euclidean_clusters_with, ClusterMethod};
use crate::segment::hierarchy::{Hierarchy, HierarchyBuilder};
use crate::segment::tree::NodeId;
use crate::Error;

/// Adds this part's classes and functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyHierarchy>()?;
    m.add_function(wrap_pyfunction!(build_hierarchy, m)?)?;
    m.add_function(wrap_pyfunction!(euclidean_clusters, m)?)?;
    Ok(())
}

fn parse_method(method: &str) -> PyResult<ClusterMethod> {
    match method {
        "grid" => Ok(ClusterMethod::Grid),
        "parry-bvh" => Ok(ClusterMethod::ParryBvh),
        other => Err(Error::invalid("method", format!("expected \"grid\" or \"parry-bvh\", got {other:?}")).into()),
    }
}

fn xyz_of(points: &Bound<'_, PyAny>) -> PyResult<Vec<[f32; 3]>> {
    Ok(cloud_from_array(points, "points")?.xyz_vec())
}

/// A Euclidean-clustering hierarchy over a point cloud: a forest of nested
/// segments, one level per threshold in ``eps``.
///
/// Node ``k`` covers the points ``order[starts[k]:ends[k]]``; its children
/// split that range into consecutive sub-ranges, so every vertex cut of the
/// forest is a partition of the cloud. A node whose point set does not change
/// over several levels is one node spanning ``first_levels[k]`` to
/// ``last_levels[k]``. Parents come before their children. Built by
/// :func:`build_hierarchy`; immutable.
#[pyclass(name = "Hierarchy", module = "ptseg_rs", frozen)]
pub struct PyHierarchy {
    inner: Hierarchy,
    /// A read-only numpy copy of the tree's order: `points()` returns views
    /// into it, which keep it alive on their own.
    order: Py<PyArray1<u32>>,
}

impl PyHierarchy {
    /// Wraps a built hierarchy (for other binding modules, e.g. the search).
    pub(crate) fn new(py: Python<'_>, inner: Hierarchy) -> PyResult<Self> {
        let order = vec_to_array1(py, inner.tree().order().to_vec());
        order.getattr("flags")?.setattr("writeable", false)?;
        Ok(PyHierarchy { inner, order: order.unbind() })
    }

    fn node_id(&self, node: i64) -> PyResult<NodeId> {
        let n = self.inner.tree().len();
        if node < 0 || node as u64 >= n as u64 {
            return Err(PyIndexError::new_err(format!("node {node} out of range for a hierarchy of {n} nodes")));
        }
        Ok(NodeId(node as u32))
    }

    fn node_field<T: numpy::Element>(
        &self,
        py: Python<'_>,
        f: impl Fn(&crate::segment::tree::Node) -> T,
    ) -> Py<PyArray1<T>> {
        let v: Vec<T> = self.inner.tree().nodes().iter().map(f).collect();
        vec_to_array1(py, v).unbind()
    }
}

// Access for the evaluation bindings, which score and search its nodes.
impl PyHierarchy {
    pub(crate) fn rust(&self) -> &Hierarchy {
        &self.inner
    }
}

#[pymethods]
impl PyHierarchy {
    /// Number of nodes (segment candidates).
    #[getter]
    fn num_nodes(&self) -> PyResult<usize> {
        guard(|| Ok(self.inner.tree().len()))
    }

    /// Number of points of the cloud.
    #[getter]
    fn num_points(&self) -> PyResult<usize> {
        guard(|| Ok(self.inner.tree().num_points()))
    }

    /// The thresholds, one per level, in metres (descending).
    #[getter]
    fn eps<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        guard(|| PyTuple::new(py, self.inner.eps().iter().map(|&e| e as f64)))
    }

    /// The permutation of point indices (read-only, shape (N,)) in which
    /// every node is the contiguous range ``starts[k]:ends[k]``.
    #[getter]
    fn order(&self, py: Python<'_>) -> PyResult<Py<PyArray1<u32>>> {
        guard(|| Ok(self.order.clone_ref(py)))
    }

    /// First position of each node's points in ``order``, shape (num_nodes,).
    #[getter]
    fn starts(&self, py: Python<'_>) -> PyResult<Py<PyArray1<u32>>> {
        guard(|| Ok(self.node_field(py, |n| n.start)))
    }

    /// One past the last position of each node's points.
    #[getter]
    fn ends(&self, py: Python<'_>) -> PyResult<Py<PyArray1<u32>>> {
        guard(|| Ok(self.node_field(py, |n| n.end)))
    }

    /// Number of points of each node, ``ends - starts``.
    #[getter]
    fn sizes(&self, py: Python<'_>) -> PyResult<Py<PyArray1<u32>>> {
        guard(|| Ok(self.node_field(py, |n| n.end - n.start)))
    }

    /// Parent of each node, -1 for a root.
    #[getter]
    fn parents(&self, py: Python<'_>) -> PyResult<Py<PyArray1<i64>>> {
        guard(|| Ok(self.node_field(py, |n| n.parent.map_or(-1, |p| p.0 as i64))))
    }

    /// First level (index into ``eps``) at which each node is a component.
    #[getter]
    fn first_levels(&self, py: Python<'_>) -> PyResult<Py<PyArray1<u8>>> {
        guard(|| Ok(self.node_field(py, |n| n.first_level)))
    }

    /// Last level at which each node's point set is still a component.
    #[getter]
    fn last_levels(&self, py: Python<'_>) -> PyResult<Py<PyArray1<u8>>> {
        guard(|| Ok(self.node_field(py, |n| n.last_level)))
    }

    /// The root nodes, in order of position.
    #[getter]
    fn roots(&self, py: Python<'_>) -> PyResult<Py<PyArray1<u32>>> {
        guard(|| {
            Ok({
                let v: Vec<u32> = self.inner.tree().roots().iter().map(|r| r.0).collect();
                vec_to_array1(py, v).unbind()
            })
        })
    }

    /// The children of ``node``, in order of position (empty for a leaf).
    ///
    /// Raises IndexError for a node out of range.
    fn children(&self, py: Python<'_>, node: i64) -> PyResult<Py<PyArray1<u32>>> {
        guard(|| {
            let id = self.node_id(node)?;
            let v: Vec<u32> = self.inner.tree().children(id).iter().map(|c| c.0).collect();
            Ok(vec_to_array1(py, v).unbind())
        })
    }

    /// The point indices of ``node``: a read-only view into ``order`` (no copy).
    ///
    /// Raises IndexError for a node out of range.
    fn points<'py>(&self, py: Python<'py>, node: i64) -> PyResult<Bound<'py, PyAny>> {
        guard(|| {
            let id = self.node_id(node)?;
            let n = self.inner.tree().node(id);
            let slice = PySlice::new(py, n.start as isize, n.end as isize, 1);
            self.order.bind(py).get_item(slice)
        })
    }

    /// Per-point labels at ``level``, shape (N,): each point gets the id of
    /// the node that is its component at that level. Points of a leaf that
    /// ends above ``level`` keep that leaf.
    ///
    /// Raises IndexError for a level outside ``0..len(eps)``.
    fn labels(&self, py: Python<'_>, level: i64) -> PyResult<Py<PyArray1<u32>>> {
        guard(|| {
            let levels = self.inner.eps().len();
            if level < 0 || level as u64 >= levels as u64 {
                return Err(PyIndexError::new_err(format!("level {level} out of range for {levels} levels")));
            }
            let tree = self.inner.tree();
            let labels = py.detach(|| tree.labels_at_level(level as u8));
            Ok(vec_to_array1(py, labels).unbind())
        })
    }

    fn __len__(&self) -> PyResult<usize> {
        guard(|| Ok(self.inner.tree().len()))
    }

    fn __repr__(&self) -> PyResult<String> {
        guard(|| {
            Ok({
                let eps: Vec<String> = self.inner.eps().iter().map(|e| format!("{e}")).collect();
                format!(
                    "Hierarchy(num_points={}, num_nodes={}, eps=({}{}))",
                    self.inner.tree().num_points(),
                    self.inner.tree().len(),
                    eps.join(", "),
                    if eps.len() == 1 { "," } else { "" }
                )
            })
        })
    }
}

/// Builds the Euclidean-clustering hierarchy of a point cloud.
///
/// ``points`` is an (N, 3) or (N, 4+) float array (float32 or float64; only
/// x, y, z are used; float64 is rounded to float32). ``eps`` is the list of
/// thresholds in metres, positive, finite and strictly descending; level
/// ``k`` holds the connected components of the graph "distance <= eps[k]",
/// nested inside level ``k - 1``. ``method`` is ``"grid"`` (default, fastest)
/// or ``"parry-bvh"``; both give the same hierarchy. ``z_scale`` (positive,
/// finite) scales z for the connectivity only: the levels are the Euclidean
/// clusterings of ``(x, y, z_scale * z)`` (each scaled z rounded to
/// float32), the single-linkage dendrogram of ``sqrt(dx² + dy² + (z_scale
/// dz)²)``; 1 is plain Euclidean distance, `segment_scan` uses
/// ``SWEEP_Z_SCALE``. Runs without the GIL.
///
/// Raises InvalidArgumentError for a bad ``eps``, ``z_scale``, ``method`` or
/// array shape, NonFiniteError for a NaN or infinite coordinate. An empty
/// cloud gives an empty hierarchy.
#[pyfunction]
#[pyo3(signature = (points, eps = DEFAULT_EPS.to_vec(), *, method = "grid", z_scale = DEFAULT_Z_SCALE))]
fn build_hierarchy(
    py: Python<'_>,
    points: &Bound<'_, PyAny>,
    eps: Vec<f32>,
    method: &str,
    z_scale: f32,
) -> PyResult<PyHierarchy> {
    guard(|| {
        let method = parse_method(method)?;
        let xyz = xyz_of(points)?;
        let builder = HierarchyBuilder::new().eps(&eps).method(method).z_scale(z_scale);
        let h = py.detach(|| builder.build(&xyz))?;
        PyHierarchy::new(py, h)
    })
}

/// Euclidean clustering at one threshold: the connected components of the
/// graph "distance <= eps", as labels of shape (N,), numbered in order of
/// each component's first point.
///
/// ``points`` as for :func:`build_hierarchy`; ``eps`` must be positive and
/// finite. Runs without the GIL.
#[pyfunction]
#[pyo3(signature = (points, eps, *, method = "grid"))]
fn euclidean_clusters<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    eps: f32,
    method: &str,
) -> PyResult<Bound<'py, PyArray1<u32>>> {
    guard(|| {
        let method = parse_method(method)?;
        let xyz = xyz_of(points)?;
        let labels = py.detach(|| euclidean_clusters_with(&xyz, eps, method))?;
        Ok(vec_to_array1(py, labels))
    })
}
