//! Python bindings for KITTI I/O and ground truth.
//!
//! File reading and ground-truth computation run with the GIL released; the
//! numpy arrays handed back own Rust's buffers, so a scan is never copied on
//! its way to Python.

use std::path::PathBuf;

use nalgebra::{Matrix, RawStorage};
use numpy::{PyArray1, PyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyList, PyTuple};

use super::arrays::{cloud_from_array, cloud_to_array, points_array, vec_to_array1, vec_to_array2};
use crate::eval::GroundTruth;
use crate::io::kitti::{self, Calib, CalibLayout, KittiDataset, KittiTrackingDataset, Label};
use crate::python::errors::guard;
use crate::{Error, PointCloud};

fn finite(argument: &str, values: &[f64]) -> PyResult<()> {
    match values.iter().find(|v| !v.is_finite()) {
        Some(v) => Err(Error::invalid(argument, format!("expected finite numbers, got {v}")).into()),
        None => Ok(()),
    }
}

/// One object of a KITTI label file.
///
/// Geometry is in rectified camera coordinates (x right, y down, z forward):
/// ``location`` is the bottom centre of the 3D box, ``dimensions`` are
/// (height, width, length) in metres, ``rotation_y`` the yaw about the camera
/// y axis. Setting a non-finite value raises `InvalidArgumentError`.
/// Labels compare equal when every field is equal.
#[pyclass(name = "Label", module = "ptseg_rs", from_py_object, eq)]
#[derive(Clone, PartialEq)]
pub struct PyLabel {
    inner: Label,
}

#[pymethods]
impl PyLabel {
    #[new]
    #[pyo3(signature = (
        r#type, truncated = 0.0, occluded = 0, alpha = 0.0, bbox = [0.0; 4], dimensions = [0.0; 3],
        location = [0.0; 3], rotation_y = 0.0, score = None, track_id = None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        r#type: String,
        truncated: f64,
        occluded: i32,
        alpha: f64,
        bbox: [f64; 4],
        dimensions: [f64; 3],
        location: [f64; 3],
        rotation_y: f64,
        score: Option<f64>,
        track_id: Option<i64>,
    ) -> PyResult<Self> {
        guard(|| {
            if r#type.is_empty() || r#type.contains(char::is_whitespace) {
                return Err(Error::invalid("type", format!("expected one word, got {type:?}")).into());
            }
            finite("truncated", &[truncated])?;
            finite("alpha", &[alpha])?;
            finite("bbox", &bbox)?;
            finite("dimensions", &dimensions)?;
            finite("location", &location)?;
            finite("rotation_y", &[rotation_y])?;
            finite("score", score.as_slice())?;
            let inner = Label {
                class: r#type,
                truncated,
                occluded,
                alpha,
                bbox,
                dimensions,
                location,
                rotation_y,
                score,
                track_id,
            };
            Ok(PyLabel { inner })
        })
    }

    #[getter(r#type)]
    fn get_type(&self) -> PyResult<&str> {
        guard(|| Ok(self.inner.class.as_str()))
    }
    #[setter(r#type)]
    fn set_type(&mut self, v: String) -> PyResult<()> {
        guard(|| {
            if v.is_empty() || v.contains(char::is_whitespace) {
                return Err(Error::invalid("type", format!("expected one word, got {v:?}")).into());
            }
            self.inner.class = v;
            Ok(())
        })
    }
    #[getter]
    fn truncated(&self) -> PyResult<f64> {
        guard(|| Ok(self.inner.truncated))
    }
    #[setter]
    fn set_truncated(&mut self, v: f64) -> PyResult<()> {
        guard(|| {
            finite("truncated", &[v])?;
            self.inner.truncated = v;
            Ok(())
        })
    }
    #[getter]
    fn occluded(&self) -> PyResult<i32> {
        guard(|| Ok(self.inner.occluded))
    }
    #[setter]
    fn set_occluded(&mut self, v: i32) -> PyResult<()> {
        guard(|| {
            self.inner.occluded = v;
            Ok(())
        })
    }
    #[getter]
    fn alpha(&self) -> PyResult<f64> {
        guard(|| Ok(self.inner.alpha))
    }
    #[setter]
    fn set_alpha(&mut self, v: f64) -> PyResult<()> {
        guard(|| {
            finite("alpha", &[v])?;
            self.inner.alpha = v;
            Ok(())
        })
    }
    #[getter]
    fn bbox(&self) -> PyResult<(f64, f64, f64, f64)> {
        guard(|| {
            Ok({
                let b = self.inner.bbox;
                (b[0], b[1], b[2], b[3])
            })
        })
    }
    #[setter]
    fn set_bbox(&mut self, v: [f64; 4]) -> PyResult<()> {
        guard(|| {
            finite("bbox", &v)?;
            self.inner.bbox = v;
            Ok(())
        })
    }
    #[getter]
    fn dimensions(&self) -> PyResult<(f64, f64, f64)> {
        guard(|| {
            Ok({
                let d = self.inner.dimensions;
                (d[0], d[1], d[2])
            })
        })
    }
    #[setter]
    fn set_dimensions(&mut self, v: [f64; 3]) -> PyResult<()> {
        guard(|| {
            finite("dimensions", &v)?;
            self.inner.dimensions = v;
            Ok(())
        })
    }
    #[getter]
    fn location(&self) -> PyResult<(f64, f64, f64)> {
        guard(|| {
            Ok({
                let l = self.inner.location;
                (l[0], l[1], l[2])
            })
        })
    }
    #[setter]
    fn set_location(&mut self, v: [f64; 3]) -> PyResult<()> {
        guard(|| {
            finite("location", &v)?;
            self.inner.location = v;
            Ok(())
        })
    }
    #[getter]
    fn rotation_y(&self) -> PyResult<f64> {
        guard(|| Ok(self.inner.rotation_y))
    }
    #[setter]
    fn set_rotation_y(&mut self, v: f64) -> PyResult<()> {
        guard(|| {
            finite("rotation_y", &[v])?;
            self.inner.rotation_y = v;
            Ok(())
        })
    }
    #[getter]
    fn score(&self) -> PyResult<Option<f64>> {
        guard(|| Ok(self.inner.score))
    }
    #[setter]
    fn set_score(&mut self, v: Option<f64>) -> PyResult<()> {
        guard(|| {
            finite("score", v.as_slice())?;
            self.inner.score = v;
            Ok(())
        })
    }
    #[getter]
    fn track_id(&self) -> PyResult<Option<i64>> {
        guard(|| Ok(self.inner.track_id))
    }
    #[setter]
    fn set_track_id(&mut self, v: Option<i64>) -> PyResult<()> {
        guard(|| {
            self.inner.track_id = v;
            Ok(())
        })
    }
    /// True for DontCare regions: no 3D box, not an object; ground truth skips them.
    #[getter]
    fn is_dontcare(&self) -> PyResult<bool> {
        guard(|| Ok(self.inner.is_dontcare()))
    }

    /// The label as one line of a `label_2` file (no newline), in KITTI's formatting.
    fn to_line(&self) -> PyResult<String> {
        guard(|| Ok(kitti::format_label(&self.inner)))
    }

    fn __repr__(&self) -> PyResult<String> {
        guard(|| {
            Ok({
                let l = &self.inner;
                let mut s = format!(
                    "Label(type={:?}, dimensions={:?}, location={:?}, rotation_y={}",
                    l.class, l.dimensions, l.location, l.rotation_y
                );
                if let Some(score) = l.score {
                    s.push_str(&format!(", score={score}"));
                }
                if let Some(t) = l.track_id {
                    s.push_str(&format!(", track_id={t}"));
                }
                s + ")"
            })
        })
    }
}

fn wrap_labels(labels: Vec<Label>) -> Vec<PyLabel> {
    labels.into_iter().map(|inner| PyLabel { inner }).collect()
}

fn unwrap_labels(labels: Vec<PyLabel>) -> Vec<Label> {
    labels.into_iter().map(|l| l.inner).collect()
}

// Access for the other binding modules (simulator, evaluation, pictures),
// which hand these classes back and forth without copying them field by field.
impl PyLabel {
    pub(crate) fn from_rust(inner: Label) -> Self {
        PyLabel { inner }
    }
    pub(crate) fn rust(&self) -> &Label {
        &self.inner
    }
}

impl PyCalib {
    pub(crate) fn from_rust(inner: Calib) -> Self {
        PyCalib { inner }
    }
    pub(crate) fn rust(&self) -> &Calib {
        &self.inner
    }
}

impl PyGroundTruth {
    pub(crate) fn rust(&self) -> (&GroundTruth, &PointCloud) {
        (&self.inner, &self.cloud)
    }
}

/// A frame's (or tracking sequence's) calibration; matrices are float64 copies.
#[pyclass(name = "Calib", module = "ptseg_rs", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyCalib {
    inner: Calib,
}

fn matrix_array<'py, R: nalgebra::Dim, C: nalgebra::Dim, S: RawStorage<f64, R, C>>(
    py: Python<'py>,
    m: &Matrix<f64, R, C, S>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (rows, cols) = m.shape();
    let data: Vec<f64> = (0..rows).flat_map(|r| (0..cols).map(move |c| m[(r, c)])).collect();
    vec_to_array2(py, data, cols)
}

/// `(N, >=3)` float64 coordinates, copied out of any float array.
fn xyz_from_array(obj: &Bound<'_, PyAny>, argument: &str) -> PyResult<Vec<[f64; 3]>> {
    let arr = points_array::<f64>(obj, argument, "float64")?;
    Ok(arr.as_array().rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect())
}

#[pymethods]
impl PyCalib {
    /// Camera 0 projection, (3, 4).
    #[getter(P0)]
    fn p0<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        guard(|| matrix_array(py, &self.inner.p[0]))
    }
    /// Camera 1 projection, (3, 4).
    #[getter(P1)]
    fn p1<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        guard(|| matrix_array(py, &self.inner.p[1]))
    }
    /// Camera 2 (left colour) projection, (3, 4).
    #[getter(P2)]
    fn p2<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        guard(|| matrix_array(py, &self.inner.p[2]))
    }
    /// Camera 3 projection, (3, 4).
    #[getter(P3)]
    fn p3<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        guard(|| matrix_array(py, &self.inner.p[3]))
    }
    /// Rectifying rotation, (3, 3) (``R_rect`` in tracking files).
    #[getter(R0_rect)]
    fn r0_rect<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        guard(|| matrix_array(py, &self.inner.r0_rect))
    }
    /// Velodyne to camera 0, (3, 4) (``Tr_velo_cam`` in tracking files).
    #[getter(Tr_velo_to_cam)]
    fn tr_velo_to_cam<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        guard(|| matrix_array(py, &self.inner.tr_velo_to_cam))
    }
    /// IMU to velodyne, (3, 4) (``Tr_imu_velo`` in tracking files).
    #[getter(Tr_imu_to_velo)]
    fn tr_imu_to_velo<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        guard(|| matrix_array(py, &self.inner.tr_imu_to_velo))
    }
    /// Which key names the file used; `write_calib` writes the same.
    #[getter]
    fn layout(&self) -> PyResult<&'static str> {
        guard(|| {
            Ok({
                match self.inner.layout {
                    CalibLayout::Object => "object",
                    CalibLayout::Tracking => "tracking",
                }
            })
        })
    }
    /// ``R0_rect @ Tr_velo_to_cam`` as a homogeneous (4, 4) matrix.
    #[getter]
    fn velo_to_rect_matrix<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        guard(|| matrix_array(py, &self.inner.velo_to_rect_matrix()))
    }

    /// Velodyne points ``(N, 3)`` or ``(N, 4+)`` to rectified camera
    /// coordinates, ``(N, 3)`` float64, computed in float64.
    fn velo_to_rect<'py>(&self, py: Python<'py>, points: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        guard(|| {
            let xyz = xyz_from_array(points, "points")?;
            let m = self.inner.velo_to_rect_matrix();
            let out: Vec<f64> = py.detach(|| xyz.iter().flat_map(|&p| kitti::apply_transform(&m, p)).collect());
            vec_to_array2(py, out, 3)
        })
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> PyResult<bool> {
        guard(|| Ok(other.cast::<PyCalib>().is_ok_and(|o| o.get().inner == self.inner)))
    }

    fn __repr__(&self) -> PyResult<String> {
        guard(|| Ok(format!("Calib(layout={:?})", self.layout())))
    }
}

/// Points inside each 3D box, as the paper evaluates.
///
/// Points are moved into rectified camera coordinates with ``R0_rect @
/// Tr_velo_to_cam`` and into each box's frame (translate by ``location``,
/// rotate by ``-rotation_y`` about y); a point is inside when
/// ``|x| <= l/2``, ``|z| <= w/2`` and ``-h <= y <= 0``, all in float64.
/// Boxes are the labels that are not DontCare, in label order. Array
/// attributes are new arrays on every access.
#[pyclass(name = "GroundTruth", module = "ptseg_rs", frozen)]
pub struct PyGroundTruth {
    inner: GroundTruth,
    /// The cloud it describes, kept so that `foreground()` needs no argument.
    cloud: PointCloud,
}

#[pymethods]
impl PyGroundTruth {
    /// The boxes (DontCare removed), in label order.
    #[getter]
    fn boxes(&self) -> PyResult<Vec<PyLabel>> {
        guard(|| Ok(wrap_labels(self.inner.boxes.clone())))
    }
    /// For each box, its position in the labels passed in.
    #[getter]
    fn label_index<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<u32>>> {
        guard(|| Ok(vec_to_array1(py, self.inner.label_index.clone())))
    }
    /// For each box, the ascending indices of the points inside it.
    #[getter]
    fn box_points<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        guard(|| PyList::new(py, self.inner.box_points.iter().map(|p| vec_to_array1(py, p.clone()))))
    }
    /// For each point, its box index or -1 for background; a point inside
    /// several boxes gets the lowest box index (see `shared`).
    #[getter]
    fn point_instance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<i32>>> {
        guard(|| Ok(vec_to_array1(py, self.inner.point_instance.clone())))
    }
    /// Ascending indices of the points inside two or more boxes.
    #[getter]
    fn shared<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<u32>>> {
        guard(|| Ok(vec_to_array1(py, self.inner.shared.clone())))
    }
    /// For each box, whether it shares points with another box.
    #[getter]
    fn overlapping<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<bool>>> {
        guard(|| Ok(vec_to_array1(py, self.inner.overlapping.clone())))
    }
    /// For each box, whether it holds no point.
    #[getter]
    fn empty<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<bool>>> {
        guard(|| Ok(vec_to_array1(py, self.inner.empty.clone())))
    }
    /// Boxes the paper protocol evaluates: not empty and not overlapping.
    #[getter]
    fn evaluable(&self) -> PyResult<Vec<usize>> {
        guard(|| Ok(self.inner.evaluable()))
    }
    /// Points in the cloud this ground truth describes.
    #[getter]
    fn num_points(&self) -> PyResult<usize> {
        guard(|| Ok(self.inner.num_points()))
    }
    /// Number of boxes (also ``len()``).
    #[getter]
    fn num_boxes(&self) -> PyResult<usize> {
        guard(|| Ok(self.inner.num_boxes()))
    }
    /// Points inside at least one box.
    #[getter]
    fn num_foreground(&self) -> PyResult<usize> {
        guard(|| Ok(self.inner.num_foreground()))
    }
    /// The ``(N, 4)`` cloud this ground truth describes (a copy).
    #[getter]
    fn points<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        guard(|| cloud_to_array(py, self.cloud.clone()))
    }

    /// The points inside any box (original order), their ground truth
    /// (box indices into the foreground cloud) and, per foreground point,
    /// its index in the original cloud.
    fn foreground<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        guard(|| {
            let fg = py.detach(|| self.inner.foreground(&self.cloud))?;
            let points = cloud_to_array(py, fg.cloud.clone())?;
            let truth = Py::new(py, PyGroundTruth { inner: fg.truth, cloud: fg.cloud })?;
            let indices = vec_to_array1(py, fg.indices);
            PyTuple::new(py, [points.into_any(), truth.into_bound(py).into_any(), indices.into_any()])
        })
    }

    fn __len__(&self) -> PyResult<usize> {
        guard(|| Ok(self.inner.num_boxes()))
    }

    fn __repr__(&self) -> PyResult<String> {
        guard(|| {
            Ok({
                format!(
                    "GroundTruth(num_points={}, num_boxes={}, num_foreground={}, evaluable={})",
                    self.inner.num_points(),
                    self.inner.num_boxes(),
                    self.inner.num_foreground(),
                    self.inner.evaluable().len()
                )
            })
        })
    }
}

/// One frame of a `KittiDataset` or `KittiTrackingDataset`.
#[pyclass(name = "Frame", module = "ptseg_rs", frozen)]
pub struct PyFrame {
    /// Frame id as in the file name, e.g. ``"000001"``.
    #[pyo3(get)]
    id: String,
    /// The ``(N, 4)`` float32 scan.
    #[pyo3(get)]
    points: Py<PyArray2<f32>>,
    /// The labels (with track ids in tracking data); None without labels.
    #[pyo3(get)]
    labels: Option<Py<PyList>>,
    /// The calibration.
    #[pyo3(get)]
    calib: Py<PyCalib>,
}

#[pymethods]
impl PyFrame {
    /// `ground_truth` of this frame; `InvalidArgumentError` without labels.
    fn ground_truth(&self, py: Python<'_>) -> PyResult<PyGroundTruth> {
        guard(|| {
            let Some(labels) = &self.labels else {
                return Err(Error::invalid("frame", format!("frame {} has no labels", self.id)).into());
            };
            let labels: Vec<PyLabel> = labels.bind(py).extract()?;
            let cloud = cloud_from_array(self.points.bind(py).as_any(), "points")?;
            compute_gt(py, cloud, unwrap_labels(labels), self.calib.get().inner.clone())
        })
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        guard(|| {
            Ok({
                let n = self.points.bind(py).shape()[0];
                let labels = self.labels.as_ref().map_or("None".to_string(), |l| l.bind(py).len().to_string());
                format!("Frame(id={:?}, points={n}, labels={labels})", self.id)
            })
        })
    }
}

fn to_py_frame(py: Python<'_>, frame: kitti::Frame) -> PyResult<PyFrame> {
    let labels = match frame.labels {
        Some(l) => Some(PyList::new(py, wrap_labels(l))?.unbind()),
        None => None,
    };
    Ok(PyFrame {
        id: frame.id,
        points: cloud_to_array(py, frame.points)?.unbind(),
        labels,
        calib: Py::new(py, PyCalib { inner: frame.calib })?,
    })
}

/// An object-detection folder (``training/`` or ``testing/``):
/// ``velodyne/NNNNNN.bin``, ``calib/NNNNNN.txt`` and, when labelled,
/// ``label_2/NNNNNN.txt``. Frames are read when asked for.
///
/// ``split`` is a split file (one id per line, e.g. ``val.txt``) or a list
/// of ids; without it, every scan in ``velodyne/`` in id order. Ids without
/// a scan are rejected here (`ParseError` naming the split file and line,
/// or `InvalidArgumentError` for a list). Indexing takes a frame id (str)
/// or a position (int, negative from the end).
#[pyclass(name = "KittiDataset", module = "ptseg_rs", frozen)]
pub struct PyKittiDataset {
    inner: KittiDataset,
}

#[pymethods]
impl PyKittiDataset {
    #[new]
    #[pyo3(signature = (root, split = None))]
    fn new(py: Python<'_>, root: PathBuf, split: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        guard(|| {
            let inner = match split {
                None => py.detach(|| KittiDataset::open(root))?,
                Some(s) if s.is_instance_of::<PyList>() || s.is_instance_of::<PyTuple>() => {
                    let ids: Vec<String> = s.extract()?;
                    py.detach(|| KittiDataset::with_ids(root, ids))?
                }
                Some(s) => {
                    let path: PathBuf = s
                        .extract()
                        .map_err(|_| Error::invalid("split", "expected a split file path or a list of frame ids"))?;
                    py.detach(|| KittiDataset::with_split(root, path))?
                }
            };
            Ok(PyKittiDataset { inner })
        })
    }

    /// The folder.
    #[getter]
    fn root(&self) -> PyResult<PathBuf> {
        guard(|| Ok(self.inner.root().to_path_buf()))
    }
    /// Frame ids in iteration order.
    #[getter]
    fn ids(&self) -> PyResult<Vec<String>> {
        guard(|| Ok(self.inner.ids().to_vec()))
    }
    /// True when the folder has ``label_2/``.
    #[getter]
    fn labelled(&self) -> PyResult<bool> {
        guard(|| Ok(self.inner.is_labelled()))
    }

    fn __len__(&self) -> PyResult<usize> {
        guard(|| Ok(self.inner.len()))
    }

    fn __contains__(&self, id: &str) -> PyResult<bool> {
        guard(|| Ok(self.inner.ids().iter().any(|i| i == id)))
    }

    fn __getitem__(&self, py: Python<'_>, key: &Bound<'_, PyAny>) -> PyResult<PyFrame> {
        guard(|| {
            let id = if let Ok(i) = key.extract::<isize>() {
                let n = self.inner.len() as isize;
                let pos = if i < 0 { i + n } else { i };
                if !(0..n).contains(&pos) {
                    return Err(pyo3::exceptions::PyIndexError::new_err(format!(
                        "frame index {i} out of range for {n}"
                    )));
                }
                self.inner.ids()[pos as usize].clone()
            } else {
                key.extract::<String>()
                    .map_err(|_| Error::invalid("key", "expected a frame id (str) or a position (int)"))?
            };
            let frame = py.detach(|| self.inner.frame(&id))?;
            to_py_frame(py, frame)
        })
    }

    fn __iter__(slf: Bound<'_, Self>) -> PyResult<FrameIter> {
        guard(|| Ok(FrameIter { source: Source::Object(slf.unbind()), pos: std::sync::atomic::AtomicUsize::new(0) }))
    }

    fn __repr__(&self) -> PyResult<String> {
        guard(|| Ok(format!("KittiDataset(root={:?}, frames={})", self.inner.root(), self.inner.len())))
    }
}

/// One sequence of a tracking folder: ``velodyne/SSSS/NNNNNN.bin``,
/// ``label_02/SSSS.txt`` (optional) and ``calib/SSSS.txt`` (tracking key
/// names). Calib and labels are read on opening, scans per frame.
/// Indexing takes a frame number; a frame without objects has ``[]`` labels.
#[pyclass(name = "KittiTrackingDataset", module = "ptseg_rs", frozen)]
pub struct PyKittiTrackingDataset {
    inner: KittiTrackingDataset,
}

#[pymethods]
impl PyKittiTrackingDataset {
    #[new]
    fn new(py: Python<'_>, root: PathBuf, sequence: &Bound<'_, PyAny>) -> PyResult<Self> {
        guard(|| {
            let sequence = match sequence.extract::<u32>() {
                Ok(n) => format!("{n:04}"),
                Err(_) => sequence
                    .extract::<String>()
                    .map_err(|_| Error::invalid("sequence", "expected a sequence id such as \"0001\" or 1"))?,
            };
            let inner = py.detach(|| KittiTrackingDataset::open(root, &sequence))?;
            Ok(PyKittiTrackingDataset { inner })
        })
    }

    /// The folder.
    #[getter]
    fn root(&self) -> PyResult<PathBuf> {
        guard(|| Ok(self.inner.root().to_path_buf()))
    }
    /// The sequence id, e.g. ``"0001"``.
    #[getter]
    fn sequence(&self) -> PyResult<&str> {
        guard(|| Ok(self.inner.sequence()))
    }
    /// Frame numbers with a scan, ascending.
    #[getter]
    fn frames(&self) -> PyResult<Vec<u32>> {
        guard(|| Ok(self.inner.frames().to_vec()))
    }
    /// The sequence's calibration.
    #[getter]
    fn calib(&self) -> PyResult<PyCalib> {
        guard(|| Ok(PyCalib { inner: self.inner.calib().clone() }))
    }
    /// True when the sequence has a label file.
    #[getter]
    fn labelled(&self) -> PyResult<bool> {
        guard(|| Ok(self.inner.is_labelled()))
    }

    fn __len__(&self) -> PyResult<usize> {
        guard(|| Ok(self.inner.len()))
    }

    fn __getitem__(&self, py: Python<'_>, frame: i64) -> PyResult<PyFrame> {
        guard(|| {
            let Ok(f) = u32::try_from(frame) else {
                return Err(pyo3::exceptions::PyIndexError::new_err(format!("no frame {frame}")));
            };
            if self.inner.frames().binary_search(&f).is_err() {
                return Err(pyo3::exceptions::PyIndexError::new_err(format!(
                    "sequence {} has no frame {frame}",
                    self.inner.sequence()
                )));
            }
            let frame = py.detach(|| self.inner.frame(f))?;
            to_py_frame(py, frame)
        })
    }

    fn __iter__(slf: Bound<'_, Self>) -> PyResult<FrameIter> {
        guard(|| Ok(FrameIter { source: Source::Tracking(slf.unbind()), pos: std::sync::atomic::AtomicUsize::new(0) }))
    }

    fn __repr__(&self) -> PyResult<String> {
        guard(|| Ok(format!("KittiTrackingDataset(sequence={:?}, frames={})", self.inner.sequence(), self.inner.len())))
    }
}

enum Source {
    Object(Py<PyKittiDataset>),
    Tracking(Py<PyKittiTrackingDataset>),
}

/// Iterator over a dataset's frames, each read when reached.
#[pyclass(module = "ptseg_rs", frozen)]
pub struct FrameIter {
    source: Source,
    pos: std::sync::atomic::AtomicUsize,
}

#[pymethods]
impl FrameIter {
    fn __iter__(slf: Bound<'_, Self>) -> PyResult<Bound<'_, Self>> {
        guard(|| Ok(slf))
    }

    fn __next__(&self, py: Python<'_>) -> PyResult<Option<PyFrame>> {
        guard(|| {
            let pos = self.pos.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            let frame = match &self.source {
                Source::Object(ds) => {
                    let ds = &ds.get().inner;
                    let Some(id) = ds.ids().get(pos) else { return Ok(None) };
                    py.detach(|| ds.frame(id))?
                }
                Source::Tracking(ds) => {
                    let ds = &ds.get().inner;
                    let Some(&f) = ds.frames().get(pos) else { return Ok(None) };
                    py.detach(|| ds.frame(f))?
                }
            };
            to_py_frame(py, frame).map(Some)
        })
    }
}

fn compute_gt(py: Python<'_>, cloud: PointCloud, labels: Vec<Label>, calib: Calib) -> PyResult<PyGroundTruth> {
    let inner = py.detach(|| GroundTruth::compute(&cloud, &labels, &calib));
    Ok(PyGroundTruth { inner, cloud })
}

/// Read a velodyne `.bin` scan (little-endian float32 x, y, z, reflectance).
///
/// Returns an ``(N, 4)`` float32, C-contiguous array that owns the buffer the
/// file was read into (no copy is made). The GIL is released while reading.
///
/// Raises:
///     FileNotFoundError: the file does not exist.
///     ParseError: the size is not a multiple of 16 bytes (the message gives
///         the file and the size); a cloud is never silently truncated.
///     NonFiniteError: a value is NaN or infinite (file and point index in
///         the message).
#[pyfunction]
fn read_bin<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyArray2<f32>>> {
    guard(|| {
        let cloud = py.detach(|| kitti::read_bin(&path))?;
        cloud_to_array(py, cloud)
    })
}

/// Read a scan from the bytes of a `.bin` file; errors as `read_bin`,
/// with ``<buffer>`` in place of the file name.
#[pyfunction]
fn read_bin_bytes<'py>(py: Python<'py>, data: &[u8]) -> PyResult<Bound<'py, PyArray2<f32>>> {
    guard(|| {
        let cloud = py.detach(|| kitti::read_bin_bytes(data, "<buffer>"))?;
        cloud_to_array(py, cloud)
    })
}

/// Write an ``(N, 3)`` or ``(N, 4+)`` array as a `.bin` scan.
///
/// Values are stored as float32 (reflectance 0 for ``(N, 3)``); a scan read
/// with `read_bin` is written back byte-identically. The file is written to
/// a temporary name and renamed, so it is never half-written.
///
/// Raises:
///     InvalidArgumentError: wrong shape or not a float array.
///     NonFiniteError: a NaN or infinite value.
///     OSError: the file cannot be written.
#[pyfunction]
fn write_bin(py: Python<'_>, path: PathBuf, points: &Bound<'_, PyAny>) -> PyResult<()> {
    guard(|| {
        let cloud = cloud_from_array(points, "points")?;
        Ok(py.detach(|| kitti::write_bin(&path, &cloud))?)
    })
}

/// Read a `label_2` file: 15 fields a line, 16 with a score. DontCare lines are kept.
///
/// Raises:
///     FileNotFoundError: the file does not exist.
///     ParseError: a line has another field count, or a field is not a
///         (finite) number; the message starts with ``file:line:``.
#[pyfunction]
fn read_label(py: Python<'_>, path: PathBuf) -> PyResult<Vec<PyLabel>> {
    guard(|| Ok(wrap_labels(py.detach(|| kitti::read_labels(&path))?)))
}

/// Write a `label_2` file atomically, in KITTI's formatting (``%.2f``,
/// DontCare placeholders as integers); values that need more digits are
/// written exactly, so `read_label` gives the same labels back.
#[pyfunction]
fn write_label(py: Python<'_>, path: PathBuf, labels: Vec<PyLabel>) -> PyResult<()> {
    guard(|| {
        let labels = unwrap_labels(labels);
        Ok(py.detach(|| kitti::write_labels(&path, &labels))?)
    })
}

/// Read a tracking `label_02/SSSS.txt` file as ``(frame, label)`` pairs in
/// file order; each line is ``frame track_id`` then the 15 object fields.
/// Errors as `read_label`.
#[pyfunction]
fn read_tracking_label(py: Python<'_>, path: PathBuf) -> PyResult<Vec<(u32, PyLabel)>> {
    guard(|| {
        let labels = py.detach(|| kitti::read_tracking_labels(&path))?;
        Ok(labels.into_iter().map(|(f, inner)| (f, PyLabel { inner })).collect())
    })
}

/// Write a tracking label file atomically, in KITTI's formatting (``%f``).
#[pyfunction]
fn write_tracking_label(py: Python<'_>, path: PathBuf, labels: Vec<(u32, PyLabel)>) -> PyResult<()> {
    guard(|| {
        let labels: Vec<(u32, Label)> = labels.into_iter().map(|(f, l)| (f, l.inner)).collect();
        Ok(py.detach(|| kitti::write_tracking_labels(&path, &labels))?)
    })
}

/// Read a calib file: P0-P3, R0_rect, Tr_velo_to_cam, Tr_imu_to_velo, or
/// the tracking names (R_rect, Tr_velo_cam, Tr_imu_velo, no colon).
///
/// Raises:
///     FileNotFoundError: the file does not exist.
///     ParseError: a key is missing (file and key in the message), repeated,
///         or has the wrong number of values or a non-number (file:line).
#[pyfunction]
fn read_calib(py: Python<'_>, path: PathBuf) -> PyResult<PyCalib> {
    guard(|| Ok(PyCalib { inner: py.detach(|| kitti::read_calib(&path))? }))
}

/// Write a calib file atomically in its layout (``%.12e``, as KITTI does).
#[pyfunction]
fn write_calib(py: Python<'_>, path: PathBuf, calib: PyCalib) -> PyResult<()> {
    guard(|| Ok(py.detach(|| kitti::write_calib(&path, &calib.inner))?))
}

/// Ground truth of a velodyne cloud ``(N, 3)`` or ``(N, 4+)`` for `labels`.
///
/// The points are copied as float32; the work runs with the GIL released.
///
/// Raises:
///     InvalidArgumentError: `points` has the wrong shape.
///     NonFiniteError: `points` holds a NaN or infinity.
#[pyfunction]
fn ground_truth(
    py: Python<'_>,
    points: &Bound<'_, PyAny>,
    labels: Vec<PyLabel>,
    calib: PyCalib,
) -> PyResult<PyGroundTruth> {
    guard(|| {
        let cloud = cloud_from_array(points, "points")?;
        compute_gt(py, cloud, unwrap_labels(labels), calib.inner)
    })
}

/// Adds this part's classes and functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyLabel>()?;
    m.add_class::<PyCalib>()?;
    m.add_class::<PyGroundTruth>()?;
    m.add_class::<PyFrame>()?;
    m.add_class::<PyKittiDataset>()?;
    m.add_class::<PyKittiTrackingDataset>()?;
    m.add_function(wrap_pyfunction!(read_bin, m)?)?;
    m.add_function(wrap_pyfunction!(read_bin_bytes, m)?)?;
    m.add_function(wrap_pyfunction!(write_bin, m)?)?;
    m.add_function(wrap_pyfunction!(read_label, m)?)?;
    m.add_function(wrap_pyfunction!(write_label, m)?)?;
    m.add_function(wrap_pyfunction!(read_tracking_label, m)?)?;
    m.add_function(wrap_pyfunction!(write_tracking_label, m)?)?;
    m.add_function(wrap_pyfunction!(read_calib, m)?)?;
    m.add_function(wrap_pyfunction!(write_calib, m)?)?;
    m.add_function(wrap_pyfunction!(ground_truth, m)?)?;
    Ok(())
}
