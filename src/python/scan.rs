//! Python bindings for whole sweeps: ground removal, crops and
//! `prepare_scan`.

use numpy::{PyArray1, PyArray2, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::arrays::{
    cloud_from_array, f32_rows, float_vec, labels_vec, raw_from_array, raw_from_array_with_invalid, vec_to_array1,
    vec_to_array2,
};
use super::options;
use crate::io::formats::RawCloud;
use crate::python::errors::guard;
use crate::scan::ground::{remove_ground as rust_remove_ground, GroundConfig, GroundSegmentation};
use crate::scan::prepare::{
    default_origin, prepare_scan as rust_prepare_scan, prepare_scan_f32, Crop, PrepareTimes, ScanOptions, StageCounts,
};
use crate::scan::sensor_height::{estimate_sensor_height as rust_estimate, SensorHeightEstimate};
use crate::scan::settle::{settle_points as rust_settle_points, settled_labels, Settle};
use crate::segment::pipeline::SegmentOptions;
use crate::segment::segmentation::NOISE_POINT;
use crate::Error;

/// An optional `(x, y, z)` origin; `None` picks [`default_origin`].
pub(super) fn origin_of(origin: Option<[f64; 3]>, raw: &RawCloud) -> PyResult<[f64; 3]> {
    let o = origin.unwrap_or_else(|| default_origin(&raw.xyz));
    if o.iter().any(|v| !v.is_finite()) {
        return Err(Error::invalid("origin", format!("expected finite coordinates, got {o:?}")).into());
    }
    Ok(o)
}

/// The result of `remove_ground`.
#[pyclass(name = "GroundResult", module = "ptseg_rs", frozen)]
pub struct PyGroundResult {
    /// (N,) true for ground points.
    #[pyo3(get)]
    mask: Py<PyArray1<bool>>,
    /// (N,) signed height of each point (m) above its bin's accepted plane (or
    /// curb layer), else above the global plane.
    #[pyo3(get)]
    height: Py<PyArray1<f32>>,
    /// The sensor position that was subtracted before fitting.
    #[pyo3(get)]
    origin: (f64, f64, f64),
    /// Number of ground points.
    #[pyo3(get)]
    num_ground: usize,
    /// (nx, ny, nz, d) of the fallback plane n.p + d = 0 (sensor frame).
    #[pyo3(get)]
    global_plane: (f32, f32, f32, f32),
    /// Points the planes called ground and re-attachment gave back (not
    /// ground in `mask`).
    #[pyo3(get)]
    reattached: usize,
    inner: GroundSegmentation,
}

#[pymethods]
impl PyGroundResult {
    /// The per-bin ground model: arrays zone, ring, sector, points, ground
    /// (int64, shape (B,)), plane and step ((B, 4) nx, ny, nz, d in the
    /// sensor frame, NaN where none), flatness (B,), mean ((B, 3) centroid
    /// of the plane's inliers) and status (list of "empty", "too_few",
    /// "ground", "not_upright", "too_high", "degenerate").
    #[getter]
    fn bins<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        guard(|| bins_dict(py, &self.inner))
    }

    /// Ground height under each (x, y) row (input frame), shape (M,).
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
const GROUND_OPTIONS: [&str; 14] = [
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
    "reattach_floor_height",
    "reattach_floor_radius",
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
            "reattach_floor_height" => cfg.reattach_floor_height = options::extract(&key, &v)?,
            "reattach_floor_radius" => cfg.reattach_floor_radius = options::extract(&key, &v)?,
            _ => return Err(options::unknown(&key, "ground", &GROUND_OPTIONS)),
        }
    }
    cfg.validate()?;
    Ok(cfg)
}

/// Zone-wise ground removal in the spirit of Patchwork++.
///
/// The xy plane around the sensor is cut into concentric zones of rings and
/// sectors; each bin fits a plane (PCA) to seeds drawn from its lowest
/// points, and is accepted when the plane is upright and, near the sensor,
/// low or very flat; far away, a bin must not stand more than 0.3 m above
/// its inner neighbour unless very flat. A bin straddling a curb may add a
/// second, higher layer (`max_step`, 0 disables it). Points outside the
/// zones, in sparse bins, or in bins whose seeds lie on a line are judged
/// against a global plane. Defaults are Patchwork++'s KITTI
/// parameters with a 1.73 m sensor height: zone_edges [2.7, 12.36, 22.03,
/// 41.35, 80], rings [2, 4, 4, 4], sectors [16, 32, 54, 32], distance and
/// seed_margin 0.125 m, uprightness 0.707, max_step 0.25 m.
///
/// Then re-attachment gives object bases back: a ground point more than
/// `reattach_height` (0.1 m) above the plane that judged it and within
/// `reattach_radius` (0.7 m, 3-D) of a non-ground point becomes non-ground,
/// and so does one more than `reattach_floor_height` (0.25 m) above the local
/// floor (the lowest ground point of the 3 x 3 cells of `FLOOR_CELL`, 0.5 m,
/// around it) and within `reattach_floor_radius` (0.35 m) of a non-ground point
/// (one pass: only points that were non-ground vouch); the planes near an
/// object are pulled up by its underside, which takes its lowest points.
/// `reattach_radius=0` and `reattach_floor_radius=0` turn the rules off.
///
/// `points` is (N, 3) or (N, 4+), float32 or float64, with the sensor at
/// `origin` (default: (0, 0, 0) for clouds whose per-axis median point is
/// within 1 km of the origin, else that median rounded to metres, so one
/// stray far point moves nothing; pass the sensor position for map-frame
/// clouds). Coordinates are re-centred in float64 first.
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

/// (N,) true for points kept by the crop: xy range from `origin` in
/// [min_range, max_range] and z - origin_z in [min_z, max_z].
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

/// A sweep after re-centring, crops and ground removal.
#[pyclass(name = "PreparedScan", module = "ptseg_rs", frozen)]
pub struct PyPreparedScan {
    /// The subtracted origin (the sensor position in the input frame).
    #[pyo3(get)]
    origin: (f64, f64, f64),
    /// (N,) INVALID_LABEL, GROUND_LABEL, CROPPED_LABEL, or 0 for kept points.
    #[pyo3(get)]
    labels: Py<PyArray1<i64>>,
    /// (K,) indices of the kept points, ascending.
    #[pyo3(get)]
    kept: Py<PyArray1<i64>>,
    /// (K, 3) the kept points, re-centred (origin subtracted).
    #[pyo3(get)]
    kept_points: Py<PyArray2<f32>>,
    /// (K,) the kept points' heights above the ground model (m), or None
    /// without ground removal.
    #[pyo3(get)]
    kept_heights: Option<Py<PyArray1<f32>>>,
    /// (K,) the kept points' heights above the local ground surface (m; inf
    /// where none is known), what settling measures; None without ground
    /// removal or without `surface=True`.
    #[pyo3(get)]
    kept_surface_heights: Option<Py<PyArray1<f32>>>,
    /// input, invalid, cropped_range, cropped_height, ground, kept (input is
    /// their sum), and reattached: how many of the kept points re-attachment
    /// gave back.
    #[pyo3(get)]
    counts: Py<PyDict>,
    /// Seconds spent re-centring, cropping and removing the ground.
    #[pyo3(get)]
    ground_s: f64,
    /// The sensor height (m) the ground model used; None without ground removal.
    #[pyo3(get)]
    sensor_height: Option<f32>,
    /// The estimate, when `estimate_sensor_height=True` asked for one.
    #[pyo3(get)]
    height_estimate: Option<Py<PySensorHeight>>,
    /// The split of `ground_s` (seconds): crop_s (re-centring, crops),
    /// sensor_height_s (the sensor-height estimate), ground_fit_s (the
    /// ground model), reattach_s (re-attachment), surface_s (the local
    /// ground surface settling measures from).
    #[pyo3(get)]
    times: Py<PyDict>,
}

#[pymethods]
impl PyPreparedScan {
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        guard(|| Ok(format!("PreparedScan(points={}, kept={})", self.labels.bind(py).len(), self.kept.bind(py).len())))
    }
}

/// Re-centres `points` on `origin` in float64, crops them, and removes
/// the ground (zone-wise model with the given overrides; see
/// `remove_ground`). With `estimate_sensor_height`, the sensor height is
/// estimated from the cropped sweep (`estimate_sensor_height`) and replaces
/// `sensor_height`, which is kept when the estimate is not reliable. With
/// `surface`, the kept points' heights above the local ground surface are
/// measured too (`kept_surface_heights`, what settling needs). Rows with a
/// NaN or infinite coordinate are labelled INVALID_LABEL and take no part.
/// Every point is counted in exactly one stage. Unknown options raise
/// InvalidArgumentError naming them.
#[pyfunction]
#[pyo3(signature = (points, *, origin = None, ground = true, min_range = 0.0, max_range = f32::INFINITY,
    min_z = f32::NEG_INFINITY, max_z = f32::INFINITY, estimate_sensor_height = false, surface = false,
    **ground_options))]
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
    estimate_sensor_height: bool,
    surface: bool,
    ground_options: Option<&Bound<'py, PyDict>>,
) -> PyResult<PyPreparedScan> {
    guard(|| {
        // A float32 sweep (what the readers return) is read as it is; any
        // other input is widened to a RawCloud.
        enum Input {
            F32(Vec<f32>, usize),
            Raw(RawCloud),
        }
        let input = match f32_rows(points, "points")? {
            Some((rows, cols)) => Input::F32(rows, cols),
            None => Input::Raw(raw_from_array_with_invalid(points, "points")?),
        };
        let ground = if ground { Some(ground_config(ground_options)?) } else { None };
        let crop = Crop { min_range, max_range, min_z, max_z };
        let options = ScanOptions { origin, crop, ground, estimate_sensor_height, settle: Settle::off() };
        let (mut p, secs, surface) = py.detach(|| {
            let t = std::time::Instant::now();
            super::signals::interruptible(|| match &input {
                Input::F32(rows, cols) => prepare_scan_f32(rows, *cols, &options),
                Input::Raw(raw) => rust_prepare_scan(raw, &options),
            })
            .and_then(|p| {
                let ts = std::time::Instant::now();
                let surface = if surface { p.kept_surface_heights().transpose()? } else { None };
                Ok((p, t.elapsed().as_secs_f64(), (surface, ts.elapsed().as_secs_f64())))
            })
        })?;
        let (surface, surface_s) = surface;
        Ok(PyPreparedScan {
            origin: (p.origin[0], p.origin[1], p.origin[2]),
            labels: vec_to_array1(py, std::mem::take(&mut p.class)).unbind(),
            kept: vec_to_array1(py, p.kept.iter().map(|&i| i as i64).collect()).unbind(),
            kept_points: vec_to_array2(py, p.kept_xyz().into_iter().flatten().collect(), 3)?.unbind(),
            kept_heights: p.kept_heights().map(|h| vec_to_array1(py, h).unbind()),
            kept_surface_heights: surface.map(|h| vec_to_array1(py, h).unbind()),
            counts: counts_dict(py, &p.counts)?.unbind(),
            ground_s: secs,
            sensor_height: p.sensor_height,
            height_estimate: p.height_estimate.map(|e| Py::new(py, PySensorHeight { inner: e })).transpose()?,
            times: {
                let d = times_dict(py, &p.times)?;
                d.set_item("surface_s", surface_s)?;
                d.unbind()
            },
        })
    })
}

/// What `estimate_sensor_height` found: the ground plane under the
/// sensor, how sure it is, and whether the cloud holds ground at all.
#[pyclass(name = "SensorHeightEstimate", module = "ptseg_rs", frozen)]
pub struct PySensorHeight {
    inner: SensorHeightEstimate,
}

#[pymethods]
impl PySensorHeight {
    /// Height of the sensor above the ground plane under it (m); None when
    /// no plane was found below the sensor.
    #[getter]
    fn height(&self) -> PyResult<Option<f32>> {
        guard(|| Ok(self.inner.height))
    }

    /// (nx, ny, nz, d) of the ground plane n.p + d = 0 (sensor frame).
    #[getter]
    fn plane(&self) -> PyResult<Option<(f32, f32, f32, f32)>> {
        guard(|| Ok(self.inner.plane.map(|p| (p.normal[0], p.normal[1], p.normal[2], p.offset))))
    }

    /// In [0, 1]: the plane's support times its coverage (0 without a plane).
    #[getter]
    fn confidence(&self) -> PyResult<f32> {
        guard(|| Ok(self.inner.confidence()))
    }

    /// A plane on at least 12 cells, in a quarter of the directions or
    /// more, confidence >= 0.2 and residual <= 5 cm.
    #[getter]
    fn reliable(&self) -> PyResult<bool> {
        guard(|| Ok(self.inner.reliable()))
    }

    /// Why the estimate is not reliable, in words; None when it is.
    #[getter]
    fn doubt(&self) -> PyResult<Option<String>> {
        guard(|| Ok(self.inner.doubt()))
    }

    /// Whether the cloud holds ground (a whole sweep): a plane with at
    /// least 20 % of the points from 1 to 40 m in its band (+-0.1 m), on at
    /// least 48 cells in a third of the directions or more.
    #[getter]
    fn has_ground(&self) -> PyResult<bool> {
        guard(|| Ok(self.inner.has_ground()))
    }

    /// Share of the points from 1 to 40 m (xy) in the ground band.
    #[getter]
    fn ground_share(&self) -> PyResult<f32> {
        guard(|| Ok(self.inner.ground_share()))
    }

    /// Points in the ground band (1 to 40 m).
    #[getter]
    fn ground_points(&self) -> PyResult<usize> {
        guard(|| Ok(self.inner.ground_points))
    }

    /// Finite points from 1 to 40 m (xy), any height.
    #[getter]
    fn range_points(&self) -> PyResult<usize> {
        guard(|| Ok(self.inner.range_points))
    }

    /// Finite points looked at.
    #[getter]
    fn points(&self) -> PyResult<usize> {
        guard(|| Ok(self.inner.points))
    }

    /// Cells of the polar grid (14 rings from 1 to 40 m, 36 sectors) with at least 3 points below the sensor.
    #[getter]
    fn cells(&self) -> PyResult<usize> {
        guard(|| Ok(self.inner.cells))
    }

    /// Of which on the plane.
    #[getter]
    fn inlier_cells(&self) -> PyResult<usize> {
        guard(|| Ok(self.inner.inlier_cells))
    }

    /// Share of the 36 sectors holding an inlier cell.
    #[getter]
    fn coverage(&self) -> PyResult<f32> {
        guard(|| Ok(self.inner.coverage))
    }

    /// Share of the cells' weight (1 / range) on the plane.
    #[getter]
    fn support(&self) -> PyResult<f32> {
        guard(|| Ok(self.inner.support))
    }

    /// RMS distance (m) of the band's points to the plane.
    #[getter]
    fn residual(&self) -> PyResult<f32> {
        guard(|| Ok(self.inner.residual))
    }

    /// Every field above as plain values (the command line's JSON).
    fn as_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        guard(|| {
            let e = &self.inner;
            let d = PyDict::new(py);
            d.set_item("height", e.height)?;
            d.set_item("confidence", e.confidence())?;
            d.set_item("reliable", e.reliable())?;
            d.set_item("doubt", e.doubt())?;
            d.set_item("has_ground", e.has_ground())?;
            d.set_item("ground_share", e.ground_share())?;
            d.set_item("ground_points", e.ground_points)?;
            d.set_item("range_points", e.range_points)?;
            d.set_item("points", e.points)?;
            d.set_item("cells", e.cells)?;
            d.set_item("inlier_cells", e.inlier_cells)?;
            d.set_item("coverage", e.coverage)?;
            d.set_item("support", e.support)?;
            d.set_item("residual", e.residual)?;
            d.set_item("plane", e.plane.map(|p| vec![p.normal[0], p.normal[1], p.normal[2], p.offset]))?;
            Ok(d)
        })
    }

    fn __repr__(&self) -> PyResult<String> {
        guard(|| {
            let e = &self.inner;
            Ok(match e.height {
                Some(h) => format!(
                    "SensorHeightEstimate(height={h:.3}, confidence={:.2}, reliable={}, has_ground={}, ground_share={:.2})",
                    e.confidence(),
                    if e.reliable() { "True" } else { "False" },
                    if e.has_ground() { "True" } else { "False" },
                    e.ground_share()
                ),
                None => format!("SensorHeightEstimate(height=None, points={})", e.points),
            })
        })
    }
}

/// The sensor's height above the ground, from the sweep itself, and the
/// cheap test of whether a cloud holds ground (`has_ground`).
///
/// The lowest dense plane under the sensor: per cell of a polar grid (14
/// geometric rings from 1 to 40 m, 36 sectors) the point at its 10th
/// height percentile, a seeded RANSAC over those (planes within 15 degrees
/// of horizontal, 0.1 to 6 m below the sensor, inliers within 0.1 m
/// weighted by 1 / range, so the ground under the sensor outweighs far
/// sidewalks, car roofs and slopes), then two PCA refinements on every
/// point within 0.1 m of the plane. Rows with a NaN or infinite coordinate
/// are ignored; `origin` is the sensor position (default as
/// `remove_ground`). Within 2 cm on simulated sweeps of every preset
/// sensor at 0.5 to 2.5 m, curbs and slopes included; 1.69-1.78 m on the
/// real KITTI sweeps (1.73 m mount), 1.31 m on the RELLIS-3D scan (about
/// 1.25 m).
#[pyfunction]
#[pyo3(signature = (points, *, origin = None))]
fn estimate_sensor_height(
    py: Python<'_>,
    points: &Bound<'_, PyAny>,
    origin: Option<[f64; 3]>,
) -> PyResult<PySensorHeight> {
    guard(|| {
        let raw = raw_from_array_with_invalid(points, "points")?;
        let o = origin_of(origin, &raw)?;
        // The estimate ignores the invalid rows, NaN in the re-centred xyz.
        let inner = py.detach(|| raw.recentred_with_xyz(o).map(|(_, xyz)| rust_estimate(&xyz)))?;
        Ok(PySensorHeight { inner })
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
    d.set_item("sensor_height_s", t.sensor_height_s)?;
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
    // None: estimated from the sweep, as ScanOptions::default() does.
    let height = (!scan.estimate_sensor_height).then(|| f32_value(g.sensor_height));
    d.set_item("sensor_height", height)?;
    d.set_item("ground_distance", f32_value(g.distance))?;
    d.set_item("max_step", f32_value(g.max_step))?;
    d.set_item("reattach_height", f32_value(g.reattach_height))?;
    d.set_item("reattach_radius", f32_value(g.reattach_radius))?;
    d.set_item("reattach_floor_height", f32_value(g.reattach_floor_height))?;
    d.set_item("reattach_floor_radius", f32_value(g.reattach_floor_radius))?;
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
    d.set_item("segment_cost", f32_value(seg.segment_cost))?;
    d.set_item("fragment_radius", f32_value(seg.fragment_radius))?;
    d.set_item("base_height", f32_value(seg.base_height))?;
    d.set_item("base_radius", f32_value(seg.base_radius))?;
    d.set_item("base_glue", f32_value(seg.base_glue))?;
    d.set_item("settle_height", f32_value(scan.settle.height))?;
    d.set_item("settle_score", f32_value(scan.settle.score))?;
    d.set_item("settle_extent", f32_value(scan.settle.extent))?;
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

/// The points settling labels ground after the search (see `segment_scan`):
/// indices into `points` ((K, 3), the segmented points), ascending, of the
/// points whose `labels` segment (negative: none) is background (its
/// `scores` entry below `score`, or its xy box's diagonal over `extent` m)
/// and whose `heights` (`PreparedScan.kept_surface_heights`) are below
/// `height` m. Returns `(settled, labels, segment_ids)`: those indices, the
/// points' labels after settling (GROUND_LABEL for a settled point,
/// NOISE_LABEL for a negative label, else the index among the segments that
/// keep a point) and, per such segment, its index among `scores`.
#[pyfunction]
#[pyo3(signature = (points, heights, labels, scores, *, height, score, extent))]
#[allow(clippy::too_many_arguments)]
fn settle_points<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    heights: &Bound<'py, PyAny>,
    labels: &Bound<'py, PyAny>,
    scores: &Bound<'py, PyAny>,
    height: f32,
    score: f32,
    extent: f32,
) -> PyResult<SettledArrays<'py>> {
    guard(|| {
        let xyz = cloud_from_array(points, "points")?.xyz_vec();
        let heights = float_vec(heights, "heights", "one per point")?;
        let labels: Vec<u32> = labels_vec(labels, "labels")?
            .into_iter()
            .map(|l| if l < 0 { NOISE_POINT } else { u32::try_from(l).unwrap_or(NOISE_POINT - 1) })
            .collect();
        let scores = float_vec(scores, "scores", "one per segment")?;
        let rule = Settle { height, score, extent };
        let (settled, kept_labels, ids) = py.detach(|| -> crate::Result<_> {
            let settled = rust_settle_points(&xyz, &heights, &labels, &scores, &rule)?;
            let (kept_labels, ids) = settled_labels(&labels, scores.len(), &settled);
            Ok((settled, kept_labels, ids))
        })?;
        let to_i64 = |v: Vec<u32>| v.into_iter().map(i64::from).collect::<Vec<i64>>();
        Ok((vec_to_array1(py, to_i64(settled)), vec_to_array1(py, kept_labels), vec_to_array1(py, to_i64(ids))))
    })
}

/// `settle_points`' answer: settled indices, labels after settling, segment ids.
type SettledArrays<'py> = (Bound<'py, PyArray1<i64>>, Bound<'py, PyArray1<i64>>, Bound<'py, PyArray1<i64>>);

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(settle_points, m)?)?;
    m.add_class::<PyGroundResult>()?;
    m.add_class::<PyPreparedScan>()?;
    m.add_class::<PySensorHeight>()?;
    m.add_function(wrap_pyfunction!(estimate_sensor_height, m)?)?;
    m.add("NOISE_LABEL", crate::segment::segmentation::NOISE_LABEL)?;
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
