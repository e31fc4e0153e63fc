//! Python bindings for per-segment geometry: `segment_geometry` and the
//! `SegmentGeometry` result.

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use super::arrays::{labels_vec, raw_from_array, vec_to_array1, vec_to_array2};
use super::scan::origin_of;
use crate::scan::boxes::{describe_segments, BoxMethod, SegmentGeometry};
use crate::Error;

/// Per-segment geometry as arrays (see the stub).
#[pyclass(name = "SegmentGeometry", module = "ptseg_rs", frozen)]
pub struct PySegmentGeometry {
    #[pyo3(get)]
    num_points: Py<PyArray1<i64>>,
    #[pyo3(get)]
    centroid: Py<PyArray2<f64>>,
    #[pyo3(get)]
    range: Py<PyArray1<f64>>,
    #[pyo3(get)]
    aabb_min: Py<PyArray2<f64>>,
    #[pyo3(get)]
    aabb_max: Py<PyArray2<f64>>,
    #[pyo3(get)]
    box_center: Py<PyArray2<f64>>,
    #[pyo3(get)]
    box_size: Py<PyArray2<f64>>,
    #[pyo3(get)]
    box_yaw: Py<PyArray1<f64>>,
    #[pyo3(get)]
    footprints: Vec<Py<PyArray2<f64>>>,
}

#[pymethods]
impl PySegmentGeometry {
    fn __len__(&self) -> usize {
        self.footprints.len()
    }

    fn __repr__(&self) -> String {
        format!("SegmentGeometry(segments={})", self.footprints.len())
    }
}

/// Builds the Python object from per-segment geometry (input frame).
pub fn geometry_to_py(py: Python<'_>, geo: Vec<SegmentGeometry>) -> PyResult<PySegmentGeometry> {
    let flat3 = |f: &dyn Fn(&SegmentGeometry) -> [f64; 3]| geo.iter().flat_map(f).collect::<Vec<f64>>();
    Ok(PySegmentGeometry {
        num_points: vec_to_array1(py, geo.iter().map(|g| g.num_points as i64).collect()).unbind(),
        centroid: vec_to_array2(py, flat3(&|g| g.centroid), 3)?.unbind(),
        range: vec_to_array1(py, geo.iter().map(|g| g.range).collect()).unbind(),
        aabb_min: vec_to_array2(py, flat3(&|g| g.aabb.min), 3)?.unbind(),
        aabb_max: vec_to_array2(py, flat3(&|g| g.aabb.max), 3)?.unbind(),
        box_center: vec_to_array2(py, flat3(&|g| g.obb.center), 3)?.unbind(),
        box_size: vec_to_array2(py, flat3(&|g| g.obb.size), 3)?.unbind(),
        box_yaw: vec_to_array1(py, geo.iter().map(|g| g.obb.yaw).collect()).unbind(),
        footprints: geo
            .iter()
            .map(|g| vec_to_array2(py, g.footprint.iter().flatten().copied().collect(), 2).map(Bound::unbind))
            .collect::<PyResult<_>>()?,
    })
}

/// Segments from per-point labels: segment k holds the points labelled k;
/// negative labels (ground, cropped) belong to no segment.
pub fn segments_from_labels(labels: &[i64]) -> Vec<Vec<u32>> {
    let s = labels.iter().copied().max().map_or(0, |m| (m + 1).max(0) as usize);
    let mut out = vec![Vec::new(); s];
    for (i, &l) in labels.iter().enumerate() {
        if l >= 0 {
            out[l as usize].push(i as u32);
        }
    }
    out
}

/// Geometry of every segment of a labelling (see the stub).
#[pyfunction]
#[pyo3(signature = (points, labels, *, method = "lshape", origin = None, offset = None))]
fn segment_geometry(
    py: Python<'_>,
    points: &Bound<'_, PyAny>,
    labels: &Bound<'_, PyAny>,
    method: &str,
    origin: Option<[f64; 3]>,
    offset: Option<[f64; 3]>,
) -> PyResult<PySegmentGeometry> {
    let raw = raw_from_array(points, "points")?;
    let method = BoxMethod::from_name(method)?;
    let labels = labels_vec(labels, "labels")?;
    if labels.len() != raw.len() {
        return Err(Error::invalid(
            "labels",
            format!("expected one label per point ({}), got {}", raw.len(), labels.len()),
        )
        .into());
    }
    if labels.iter().any(|&l| l > u32::MAX as i64) {
        return Err(Error::invalid("labels", "labels above 2^32 are not supported").into());
    }
    let o = origin_of(origin, &raw)?;
    let geo = py.detach(|| -> crate::Result<Vec<SegmentGeometry>> {
        let cloud = raw.recentred(o)?;
        let segs = segments_from_labels(&labels);
        let shift = offset.map_or(o, |d| [o[0] + d[0], o[1] + d[1], o[2] + d[2]]);
        Ok(describe_segments(&cloud.xyz_vec(), &segs, method).into_iter().map(|g| g.translated(shift)).collect())
    })?;
    geometry_to_py(py, geo)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySegmentGeometry>()?;
    m.add_function(wrap_pyfunction!(segment_geometry, m)?)?;
    Ok(())
}
