//! Python bindings for whole sweeps: ground removal, crops and
//! `prepare_scan`.

use numpy::{PyArray1, PyArray2, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::arrays::{raw_from_array, raw_from_array_with_invalid, vec_to_array1, vec_to_array2};
use super::options;
use crate::io::formats::RawCloud;
use crate::python::errors::guard;
use crate::scan::ground::{remove_ground as rust_remove_ground, GroundConfig, GroundSegmentation};
use crate::scan::prepare::{
    default_origin, prepare_scan as rust_prepare_scan, Crop, PrepareTimes, ScanOptions, StageCounts,
};
use crate::segment::pipeline::SegmentOptions;
use crate::Error;

/// An optional `(x, y, z)` origin; `None` picks [`default_origin`].
pub(super) fn origin_of(origin: Option<[f64; 3]>, raw: &RawCloud) -> PyResult<[f64; 3]> {
    let o = origin.unwrap_or_else(|| default_origin(&raw.xyz));
    if o.iter().any(|v| !v.is_finite()) {
        return Err(Error::invalid("origin", format!("expected finite coordinates, got {o:?}")).into());
    }
    Ok(o)
}

/// The result of `remove_ground` (see the stub).
#[pyclass(name = "GroundResult", module = "ptseg_rs", frozen)]
pub struct PyGroundResult {
    #[pyo3(get)]
    mask: Py<PyArray1<bool>>,
    #[pyo3(get)]
    height: Py<PyArray1<f32>>,
    #[pyo3(get)]
    origin: (f64, f64, f64),
    #[pyo3(get)]
    num_ground: usize,
    #[pyo3(get)]
    global_plane: (f32, f32, f32, f32),
    #[pyo3(get)]
    reattached: usize,
    inner: GroundSegmentation,
}

#[pymethods]
impl PyGroundResult {
    /// Per-bin model as a dict of arrays.
    #[getter]
    fn bins<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        guard(|| bins_dict(py, &self.inner))
    }

    /// Ground height under each `(x, y)` (input frame), shape (M,).
    fn height_at<'py>(&self, py: Python<'py>, xy: PyReadonlyArray2<'py, f64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        guard(|| {
            if xy.shape()[1] < 2 {
                return Err(Error::invalid("xy", format!("expected shape (M, 2), got {:?}", xy.shape())).into());
            }
            let o = self.origin;
            let model = &self.inner.model;
            let out: Vec<f64> = xy
                .as_array()
                .rows()
                .into_iter()
                .map(|r| model.height_at((r[0] - o.0) as f32, (r[1] - o.1) as f32) as f64 + o.2)
                .collect();
            Ok(vec_to_array1(py, out))
        })
    }

    fn __repr__(&self) -> PyResult<String> {
        guard(|| Ok(format!("GroundResult(points={}, ground={})", self.inner.mask.len(), self.num_ground)))
    }
}

fn bins_dict<'py>(py: Python<'py>, g: &GroundSegmentation) -> PyResult<Bound<'py, PyDict>> {
    let bins = &g.model.bins;
    let d = PyDict::new(py);
    d.set_item("zone", vec_to_array1(py, bins.iter().map(|b| b.zone as i64).collect()))?;
    d.set_item("ring", vec_to_array1(py, bins.iter().map(|b| b.ring as i64).collect()))?;
    d.set_item("sector", vec_to_array1(py, bins.iter().map(|b| b.sector as i64).collect()))?;
    d.set_item("points", vec_to_array1(py, bins.iter().map(|b| b.points as i64).collect()))?;
    d.set_item("ground", vec_to_array1(py, bins.iter().map(|b| b.ground as i64).collect()))?;
    d.set_item("status", bins.iter().map(|b| b.status.name()).collect::<Vec<_>>())?;
    let plane = |p: Option<crate::scan::ground::Plane>| {
        p.map_or([f32::NAN; 4], |p| [p.normal[0], p.normal[1], p.normal[2], p.offset])
    };
    d.set_item("plane", vec_to_array2(py, bins.iter().flat_map(|b| plane(b.plane)).collect(), 4)?)?;
    d.set_item("step", vec_to_array2(py, bins.iter().flat_map(|b| plane(b.step)).collect(), 4)?)?;
    d.set_item("flatness", vec_to_array1(py, bins.iter().map(|b| b.flatness).collect()))?;
    d.set_item("mean", vec_to_array2(py, bins.iter().flat_map(|b| b.mean).collect(), 3)?)?;
    Ok(d)
}

/// The ground-model options `remove_ground` and `prepare_scan` take.
const GROUND_OPTIONS: [&str; 12] = [
    "sensor_height",
    "zone_edges",
    "rings_per_zone",
    "sectors_per_zone",
    "distance",
    "seed_margin",
    "uprightness",
    "max_step",
    "elevation",
    "flatness",
    "reattach_height",
    "reattach_radius",
];

/// `GroundConfig` from keyword options (`None` values keep the default).
pub fn ground_config(options: Option<&Bound<'_, PyDict>>) -> PyResult<GroundConfig> {
    let mut cfg = GroundConfig::default();
    for (k, v) in options.into_iter().flat_map(|d| d.iter()) {
        let key: String = k.extract()?;
        if v.is_none() && GROUND_OPTIONS.contains(&key.as_str()) {
            continue;
        }
        match key.as_str() {
            "sensor_height" => cfg.sensor_height = options::extract(&key, &v)?,
            "zone_edges" => cfg.zone_edges = options::extract(&key, &v)?,
            "rings_per_zone" => cfg.rings_per_zone = options::extract(&key, &v)?,
            "sectors_per_zone" => cfg.sectors_per_zone = options::extract(&key, &v)?,
            "distance" => cfg.distance = options::extract(&key, &v)?,
            "seed_margin" => cfg.seed_margin = options::extract(&key, &v)?,
            "uprightness" => cfg.uprightness = options::extract(&key, &v)?,
            "max_step" => cfg.max_step = options::extract(&key, &v)?,
            "elevation" => cfg.elevation = options::extract(&key, &v)?,
            "flatness" => cfg.flatness = options::extract(&key, &v)?,
            "reattach_height" => cfg.reattach_height = options::extract(&key, &v)?,
            "reattach_radius" => cfg.reattach_radius = options::extract(&key, &v)?,
            _ => return Err(options::unknown(&key, "ground", &GROUND_OPTIONS)),
        }
    }
    cfg.validate()?;
    Ok(cfg)
}

/// Zone-wise ground removal (see the stub).
#[pyfunction]
#[pyo3(signature = (points, *, origin = None, **ground))]
fn remove_ground(
    py: Python<'_>,
    points: &Bound<'_, PyAny>,
    origin: Option<[f64; 3]>,
    ground: Option<&Bound<'_, PyDict>>,
) -> PyResult<PyGroundResult> {
    guard(|| {
        let raw = raw_from_array(points, "points")?;
        let cfg = ground_config(ground)?;
        let o = origin_of(origin, &raw)?;
        let g = py.detach(|| -> crate::Result<GroundSegmentation> {
            let cloud = raw.recentred(o)?;
            rust_remove_ground(&cloud.xyz_vec(), &cfg)
        })?;
        let gp = g.model.global;
        Ok(PyGroundResult {
            mask: vec_to_array1(py, g.mask.clone()).unbind(),
            height: vec_to_array1(py, g.height.clone()).unbind(),
            origin: (o[0], o[1], o[2]),
            num_ground: g.num_ground(),
            global_plane: (gp.normal[0], gp.normal[1], gp.normal[2], gp.offset),
            reattached: g.reattached,
            inner: g,
        })
    })
}

/// Range and height crop: a keep mask (see the stub).
#[pyfunction]
#[pyo3(signature = (points, *, min_range = 0.0, max_range = f32::INFINITY, min_z = f32::NEG_INFINITY, max_z = f32::INFINITY, origin = None))]
fn crop_mask<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    min_range: f32,
    max_range: f32,
    min_z: f32,
    max_z: f32,
    origin: Option<[f64; 3]>,
) -> PyResult<Bound<'py, PyArray1<bool>>> {
    guard(|| {
        let raw = raw_from_array(points, "points")?;
        let crop = Crop { min_range, max_range, min_z, max_z };
        crop.validate()?;
        let o = origin_of(origin, &raw)?;
        let keep = py.detach(|| -> crate::Result<Vec<bool>> {
            let cloud = raw.recentred(o)?;
            Ok(crop.classify(&cloud.xyz_vec()).into_iter().map(|c| c == 0).collect())
        })?;
        Ok(vec_to_array1(py, keep))
    })
}

/// A sweep after re-centring, crops and ground removal (see the stub).
#[pyclass(name = "PreparedScan", module = "ptseg_rs", frozen)]
pub struct PyPreparedScan {
    #[pyo3(get)]
    origin: (f64, f64, f64),
    #[pyo3(get)]
    labels: Py<PyArray1<i64>>,
    #[pyo3(get)]
    kept: Py<PyArray1<i64>>,
    #[pyo3(get)]
    kept_points: Py<PyArray2<f32>>,
    #[pyo3(get)]
    counts: Py<PyDict>,
    #[pyo3(get)]
    ground_s: f64,
    #[pyo3(get)]
    times: Py<PyDict>,
}

#[pymethods]
impl PyPreparedScan {
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        guard(|| Ok(format!("PreparedScan(points={}, kept={})", self.labels.bind(py).len(), self.kept.bind(py).len())))
    }
}

/// Re-centring, crops and ground removal (see the stub).
#[pyfunction]
#[pyo3(signature = (points, *, origin = None, ground = true, min_range = 0.0, max_range = f32::INFINITY,
    min_z = f32::NEG_INFINITY, max_z = f32::INFINITY, **ground_options))]
#[allow(clippy::too_many_arguments)]
fn prepare_scan<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    origin: Option<[f64; 3]>,
    ground: bool,
    min_range: f32,
    max_range: f32,
    min_z: f32,
    max_z: f32,
    ground_options: Option<&Bound<'py, PyDict>>,
) -> PyResult<PyPreparedScan> {
    guard(|| {
        let raw = raw_from_array_with_invalid(points, "points")?;
        let ground = if ground { Some(ground_config(ground_options)?) } else { None };
        let options = ScanOptions { origin, crop: Crop { min_range, max_range, min_z, max_z }, ground };
        let (p, secs) = py.detach(|| {
            let t = std::time::Instant::now();
            super::signals::interruptible(|| rust_prepare_scan(&raw, &options)).map(|p| (p, t.elapsed().as_secs_f64()))
        })?;
        Ok(PyPreparedScan {
            origin: (p.origin[0], p.origin[1], p.origin[2]),
            labels: vec_to_array1(py, p.class.clone()).unbind(),
            kept: vec_to_array1(py, p.kept.iter().map(|&i| i as i64).collect()).unbind(),
            kept_points: vec_to_array2(py, p.kept_xyz().into_iter().flatten().collect(), 3)?.unbind(),
            counts: counts_dict(py, &p.counts)?.unbind(),
            ground_s: secs,
            times: times_dict(py, &p.times)?.unbind(),
        })
    })
}

/// The per-stage counts as a dict.
pub fn counts_dict<'py>(py: Python<'py>, c: &StageCounts) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("input", c.input)?;
    d.set_item("invalid", c.invalid)?;
    d.set_item("cropped_range", c.cropped_range)?;
    d.set_item("cropped_height", c.cropped_height)?;
    d.set_item("ground", c.ground)?;
    d.set_item("kept", c.kept)?;
    d.set_item("reattached", c.reattached)?;
    Ok(d)
}

/// The per-stage times of `prepare_scan` as a dict.
fn times_dict<'py>(py: Python<'py>, t: &PrepareTimes) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("crop_s", t.crop_s)?;
    d.set_item("ground_fit_s", t.ground_s)?;
    d.set_item("reattach_s", t.reattach_s)?;
    Ok(d)
}

/// An f32 as the f64 of its shortest decimal form (1.73, not
/// 1.7300000190734863), as a Python default shows it.
pub(super) fn f32_value(v: f32) -> f64 {
    v.to_string().parse().unwrap_or(v as f64)
}

/// `segment_scan`'s defaults, from [`ScanOptions::default`] and
/// [`SegmentOptions::sweep`], keyed by the name of Python's keyword
/// argument: Python's `segment_scan` takes its defaults from here, and a
/// test holds the two equal.
fn scan_defaults<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
    let scan = ScanOptions::default();
    let seg = SegmentOptions::sweep();
    let g = scan.ground.clone().unwrap_or_default();
    let d = PyDict::new(py);
    d.set_item("origin", scan.origin.map(|o| (o[0], o[1], o[2])))?;
    d.set_item("ground", scan.ground.is_some())?;
    d.set_item("sensor_height", f32_value(g.sensor_height))?;
    d.set_item("ground_distance", f32_value(g.distance))?;
    d.set_item("max_step", f32_value(g.max_step))?;
    d.set_item("reattach_height", f32_value(g.reattach_height))?;
    d.set_item("reattach_radius", f32_value(g.reattach_radius))?;
    d.set_item("min_range", f32_value(scan.crop.min_range))?;
    d.set_item("max_range", f32_value(scan.crop.max_range))?;
    d.set_item("min_z", f32_value(scan.crop.min_z))?;
    d.set_item("max_z", f32_value(scan.crop.max_z))?;
    d.set_item("eps", pyo3::types::PyTuple::new(py, seg.eps.iter().map(|&e| f32_value(e)))?)?;
    d.set_item("z_scale", f32_value(seg.z_scale))?;
    d.set_item("objective", seg.objective.name())?;
    d.set_item("min_points", seg.min_points)?;
    d.set_item("max_extent", f32_value(seg.max_extent))?;
    d.set_item("max_height", f32_value(seg.max_height))?;
    d.set_item("share_ratio", f32_value(seg.share_ratio))?;
    Ok(d)
}

/// The Rust `segment_scan` with the Rust defaults (`ScanOptions::default()`,
/// `SegmentOptions::sweep()`) and the geometric scorer: the labels, for the
/// test that Python's defaults are Rust's.
#[pyfunction]
fn _segment_scan_rust_defaults<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<i64>>> {
    guard(|| {
        let raw = raw_from_array_with_invalid(points, "points")?;
        let s = py.detach(|| {
            crate::scan::prepare::segment_scan(
                &raw,
                &mut crate::GeometricScorer::default(),
                &ScanOptions::default(),
                &SegmentOptions::sweep(),
            )
        })?;
        Ok(vec_to_array1(py, s.labels))
    })
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyGroundResult>()?;
    m.add_class::<PyPreparedScan>()?;
    m.add_function(wrap_pyfunction!(prepare_scan, m)?)?;
    m.add("GROUND_LABEL", crate::scan::prepare::GROUND_LABEL)?;
    m.add("CROPPED_LABEL", crate::scan::prepare::CROPPED_LABEL)?;
    m.add("INVALID_LABEL", crate::scan::prepare::INVALID_LABEL)?;
    m.add_function(wrap_pyfunction!(remove_ground, m)?)?;
    m.add_function(wrap_pyfunction!(crop_mask, m)?)?;
    m.add_function(wrap_pyfunction!(_segment_scan_rust_defaults, m)?)?;
    m.add("SCAN_DEFAULTS", scan_defaults(m.py())?)?;
    Ok(())
}
