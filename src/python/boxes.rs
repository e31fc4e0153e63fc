//! Python bindings for per-segment geometry: `segment_geometry` and the
//! `SegmentGeometry` result.

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use super::arrays::{labels_vec, raw_from_array, vec_to_array1, vec_to_array2};
use super::scan::origin_of;
use crate::python::errors::guard;
use crate::scan::boxes::{describe_segments, BoxMethod, SegmentGeometry};
use crate::Error;

/// Per-segment geometry, in the input frame; S segments, one per
/// distinct non-negative label, in ascending order of label.
#[pyclass(name = "SegmentGeometry", module = "ptseg_rs", frozen)]
pub struct PySegmentGeometry {
    /// (S,) the label of each segment.
    #[pyo3(get)]
    labels: Py<PyArray1<i64>>,
    /// (S,) points per segment.
    #[pyo3(get)]
    num_points: Py<PyArray1<i64>>,
    /// (S, 3) mean of the points.
    #[pyo3(get)]
    centroid: Py<PyArray2<f64>>,
    /// (S,) distance of the centroid from the sensor (origin), 3D.
    #[pyo3(get)]
    range: Py<PyArray1<f64>>,
    /// (S, 3) smallest x, y, z.
    #[pyo3(get)]
    aabb_min: Py<PyArray2<f64>>,
    /// (S, 3) largest x, y, z.
    #[pyo3(get)]
    aabb_max: Py<PyArray2<f64>>,
    /// (S, 3) centre of the oriented box.
    #[pyo3(get)]
    box_center: Py<PyArray2<f64>>,
    /// (S, 3) length (along yaw) >= width, and height.
    #[pyo3(get)]
    box_size: Py<PyArray2<f64>>,
    /// (S,) heading of the length axis about z, in [-pi/2, pi/2).
    #[pyo3(get)]
    box_yaw: Py<PyArray1<f64>>,
    /// Per segment, the (K, 2) convex hull of the xy projection,
    /// counter-clockwise (K is 1 or 2 for degenerate segments, 0 if empty).
    #[pyo3(get)]
    footprints: Vec<Py<PyArray2<f64>>>,
}

#[pymethods]
impl PySegmentGeometry {
    fn __len__(&self) -> PyResult<usize> {
        guard(|| Ok(self.footprints.len()))
    }

    fn __repr__(&self) -> PyResult<String> {
        guard(|| Ok(format!("SegmentGeometry(segments={})", self.footprints.len())))
    }
}

/// Builds the Python object from per-segment geometry (input frame), the
/// segments labelled `labels`.
fn geometry_to_py(py: Python<'_>, labels: Vec<i64>, geo: Vec<SegmentGeometry>) -> PyResult<PySegmentGeometry> {
    let flat3 = |f: &dyn Fn(&SegmentGeometry) -> [f64; 3]| geo.iter().flat_map(f).collect::<Vec<f64>>();
    Ok(PySegmentGeometry {
        labels: vec_to_array1(py, labels).unbind(),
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

/// Segments from per-point labels: one per distinct non-negative label, in
/// ascending order of label, with its points in index order; negative
/// labels (ground, cropped) belong to no segment. Sorted, not indexed by
/// label: a labelling `[0, 10**8]` is two segments, not 10^8 rows.
fn segments_from_labels(labels: &[i64]) -> (Vec<i64>, Vec<Vec<u32>>) {
    let mut order: Vec<u32> = (0..labels.len() as u32).filter(|&i| labels[i as usize] >= 0).collect();
    order.sort_by_key(|&i| labels[i as usize]);
    let (mut ids, mut segments) = (Vec::new(), Vec::<Vec<u32>>::new());
    for i in order {
        let l = labels[i as usize];
        if ids.last() != Some(&l) {
            ids.push(l);
            segments.push(Vec::new());
        }
        segments.last_mut().expect("pushed").push(i);
    }
    (ids, segments)
}

/// Boxes, footprints, centroids and ranges of the segments of `labels`:
/// one per distinct non-negative label (its points), in ascending order of
/// label, the labels themselves in `.labels`; negative labels belong to
/// none. Labels are integers (a float array of whole numbers is accepted;
/// 0.5 is an `InvalidArgumentError`).
///
/// `method` "lshape" fits oriented boxes by L-shape fitting (Zhang et al.
/// 2017, closeness criterion over headings in 1 degree steps; what a LiDAR
/// sees of a vehicle), "min_area" takes the minimum-area rectangle around
/// the convex hull. Degenerate segments (1-3 points, duplicates, collinear)
/// give zero-size, finite boxes. Geometry is computed after subtracting
/// `origin` (see `remove_ground`) and reported in the input frame, shifted
/// further by `offset` when given.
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
    guard(|| {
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
        let o = origin_of(origin, &raw)?;
        let (ids, geo) = py.detach(|| -> crate::Result<(Vec<i64>, Vec<SegmentGeometry>)> {
            let cloud = raw.recentred(o)?;
            let (ids, segs) = segments_from_labels(&labels);
            let shift = offset.map_or(o, |d| [o[0] + d[0], o[1] + d[1], o[2] + d[2]]);
            let geo = describe_segments(&cloud.xyz_vec(), &segs, method).into_iter().map(|g| g.translated(shift));
            Ok((ids, geo.collect()))
        })?;
        geometry_to_py(py, ids, geo)
    })
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySegmentGeometry>()?;
    m.add_function(wrap_pyfunction!(segment_geometry, m)?)?;
    Ok(())
}
