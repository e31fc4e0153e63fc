//! Python bindings for the simulator.

use std::path::PathBuf;

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::arrays::{cloud_to_array, vec_to_array1};
use super::kitti::{PyCalib, PyLabel};
use super::options;
use crate::python::errors::guard;
use crate::sim::{self, Bodies, SceneConfig, Sensor, SENSOR_PRESETS};
use crate::Error;

/// One simulated sweep of a street scene.
///
/// `instance[i]` is the index into `labels` of the object point i hit, or -1
/// for the ground and unlabelled clutter. The labels' boxes contain exactly
/// their object's points, so `ground_truth(points, labels, calib)` recovers
/// `instance`.
#[pyclass(name = "SimulatedFrame", module = "ptseg_rs", frozen)]
pub struct PySimulatedFrame {
    /// (N, 4) x, y, z, reflectance in the velodyne frame.
    #[pyo3(get)]
    points: Py<PyArray2<f32>>,
    /// (N,) object index per point, -1 for background.
    #[pyo3(get)]
    instance: Py<PyArray1<i32>>,
    /// (N,) the per-point labels `simulate_dataset(..., semantic=True)`
    /// writes (SemanticKITTI layout, ``class | instance << 16``): car 10,
    /// van as other-vehicle 20, truck 18, tram as on-rails 16, walking and
    /// seated persons 30, cyclist as bicyclist 31, each with instance id
    /// ``instance + 1``; misc objects other-object 99, the ground road 40,
    /// clutter by shape (walls building 50, curbs' sidewalks 48, poles 80,
    /// trunks 71, tree crowns and roadside hedges vegetation 70, roadside
    /// fences 51, road bumps road 40), all with instance 0.
    #[pyo3(get)]
    semantic: Py<PyArray1<u32>>,
    /// One KITTI label per object (rectified camera coordinates).
    #[pyo3(get)]
    labels: Vec<Py<PyLabel>>,
    /// The nominal calibration the labels use.
    #[pyo3(get)]
    calib: Py<PyCalib>,
    /// The seed the frame was simulated with.
    #[pyo3(get)]
    seed: u64,
}

#[pymethods]
impl PySimulatedFrame {
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        guard(|| {
            Ok({
                use numpy::PyUntypedArrayMethods;
                format!(
                    "SimulatedFrame(points={}, objects={}, seed={})",
                    self.points.bind(py).shape()[0],
                    self.labels.len(),
                    self.seed
                )
            })
        })
    }
}

/// Scene and sensor settings shared by `simulate` and `simulate_dataset`.
#[derive(Clone)]
struct Settings {
    scene: SceneConfig,
    sensor: Sensor,
}

/// The keyword options both functions take, as the stub lists them.
const OPTIONS: [&str; 16] = [
    "clutter",
    "curbs",
    "bumps",
    "roadside",
    "max_slope",
    "min_range",
    "max_range",
    "parked_per_side",
    "moving_vehicles",
    "pedestrian_groups",
    "others",
    "crowds",
    "people_groups",
    "bodies",
    "range_noise",
    "dropout",
];

/// The sensor options, read before the others: a preset first, then the
/// mount height, so `range_noise` and `dropout` override the preset's.
const SENSOR_OPTIONS: [&str; 2] = ["sensor", "sensor_height"];

/// The sensor preset (`sensor`, default HDL-64E) at its mount height
/// (`sensor_height`, default 1.73 m), the scene's ground set to match.
fn sensor_settings(options: Option<&Bound<'_, PyDict>>, scene: &mut SceneConfig) -> PyResult<Sensor> {
    let get = |name: &str| options.map(|d| d.get_item(name)).transpose().map(Option::flatten);
    let mut sensor = match get("sensor")? {
        Some(v) if !v.is_none() => {
            let name: String = options::extract("sensor", &v)?;
            Sensor::preset(&name).ok_or_else(|| {
                Error::invalid("sensor", format!("expected one of {}, got {name:?}", SENSOR_PRESETS.join(", ")))
            })?
        }
        _ => Sensor::hdl64e(),
    };
    if let Some(v) = get("sensor_height")?.filter(|v| !v.is_none()) {
        let h: f32 = options::extract("sensor_height", &v)?;
        if !(h.is_finite() && (0.1..=10.0).contains(&h)) {
            return Err(Error::invalid("sensor_height", format!("expected a value in [0.1, 10] m, got {h}")).into());
        }
        scene.sensor_height = h;
        sensor = sensor.at_height(h);
    }
    Ok(sensor)
}

fn settings(options: Option<&Bound<'_, PyDict>>) -> PyResult<Settings> {
    let mut scene = SceneConfig::default();
    let mut sensor = sensor_settings(options, &mut scene)?;
    for (k, v) in options.into_iter().flat_map(|d| d.iter()) {
        let key: String = k.extract()?;
        if SENSOR_OPTIONS.contains(&key.as_str()) {
            continue;
        }
        match key.as_str() {
            "clutter" => scene.clutter = options::extract(&key, &v)?,
            "curbs" => scene.curbs = options::extract(&key, &v)?,
            "bumps" => scene.bumps = options::extract(&key, &v)?,
            "roadside" => scene.roadside = options::extract(&key, &v)?,
            "max_slope" => scene.max_slope = options::extract(&key, &v)?,
            "min_range" => scene.min_range = options::extract(&key, &v)?,
            "max_range" => scene.max_range = options::extract(&key, &v)?,
            "parked_per_side" => scene.parked_per_side = options::extract(&key, &v)?,
            "moving_vehicles" => scene.moving_vehicles = options::extract(&key, &v)?,
            "pedestrian_groups" => scene.pedestrian_groups = options::extract(&key, &v)?,
            "others" => scene.others = options::extract(&key, &v)?,
            "crowds" => scene.crowds = options::extract(&key, &v)?,
            "people_groups" => scene.people_groups = options::extract(&key, &v)?,
            "bodies" => {
                let name: String = options::extract(&key, &v)?;
                scene.bodies = Bodies::from_name(&name).ok_or_else(|| {
                    Error::invalid("bodies", format!("expected 'articulated' or 'capsules', got {name:?}"))
                })?;
            }
            "range_noise" => sensor.range_noise = options::extract(&key, &v)?,
            "dropout" => sensor.dropout = options::extract(&key, &v)?,
            _ => {
                let known: Vec<&str> = OPTIONS.iter().chain(&SENSOR_OPTIONS).copied().collect();
                return Err(options::unknown(&key, "simulator", &known));
            }
        }
    }
    let check = |name: &str, v: f32, lo: f32, hi: f32| {
        if v.is_finite() && (lo..=hi).contains(&v) {
            Ok(())
        } else {
            Err(Error::invalid(name, format!("expected a value in [{lo}, {hi}], got {v}")))
        }
    };
    check("max_slope", scene.max_slope, 0.0, 0.1)?;
    check("min_range", scene.min_range, 0.0, 200.0)?;
    check("max_range", scene.max_range, scene.min_range, 200.0)?;
    check("range_noise", sensor.range_noise, 0.0, 1.0)?;
    check("dropout", sensor.dropout, 0.0, 1.0)?;
    Ok(Settings { scene, sensor })
}

fn frame_to_py(py: Python<'_>, f: sim::SimFrame, seed: u64) -> PyResult<PySimulatedFrame> {
    let semantic = vec_to_array1(py, sim::semantic_labels(&f)).unbind();
    Ok(PySimulatedFrame {
        semantic,
        points: cloud_to_array(py, f.scan.cloud)?.unbind(),
        instance: vec_to_array1(py, f.scan.instance).unbind(),
        labels: f.labels.into_iter().map(|l| Py::new(py, PyLabel::from_rust(l))).collect::<PyResult<_>>()?,
        calib: Py::new(py, PyCalib::from_rust(f.calib))?,
        seed,
    })
}

/// Simulates one sweep of a LiDAR (by default KITTI's: HDL-64E layout,
/// 1.73 m high; `sensor` and `sensor_height` pick another preset and mount)
/// over a random street: parked rows with small gaps, moving vehicles,
/// groups of pedestrians, cyclists, seated persons and misc objects between
/// `min_range` and `max_range`. Deterministic for a seed. Unknown or
/// out-of-range options raise InvalidArgumentError naming the option.
#[pyfunction]
#[pyo3(signature = (seed = 0, **options))]
fn simulate(
    py: Python<'_>,
    #[pyo3(from_py_with = super::args::seed)] seed: u64,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<PySimulatedFrame> {
    guard(|| {
        let s = settings(options)?;
        let frame = py.detach(|| sim::simulate_frame(&s.scene, &s.sensor, seed));
        frame_to_py(py, frame, seed)
    })
}

/// Simulates `frames` frames into `out` (velodyne/, label_2/, calib/; ids
/// 000000, 000001, ...), calling `progress(done, total)` after each frame.
/// With `semantic`, also labels/NNNNNN.label: per-point labels in the
/// SemanticKITTI layout (`SimulatedFrame.semantic`). Frame i uses a seed
/// derived from (`seed`, i). Files are written atomically. Returns the ids.
#[pyfunction]
#[pyo3(signature = (out, frames, seed = 0, *, progress = None, semantic = false, **options))]
#[allow(clippy::too_many_arguments)]
fn simulate_dataset(
    py: Python<'_>,
    out: PathBuf,
    #[pyo3(from_py_with = super::args::frames)] frames: usize,
    #[pyo3(from_py_with = super::args::seed)] seed: u64,
    progress: Option<Bound<'_, PyAny>>,
    semantic: bool,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<Vec<String>> {
    guard(|| {
        let s = settings(options)?;
        let mut ids = Vec::with_capacity(frames);
        for i in 0..frames {
            // One frame per GIL release keeps a progress callback (and Ctrl-C)
            // responsive between frames.
            let id = format!("{i:06}");
            py.detach(|| {
                let frame = sim::simulate_frame(&s.scene, &s.sensor, sim::frame_seed(seed, i as u64));
                sim::write_frame(&out, &id, &frame)?;
                if semantic {
                    sim::write_semantic_frame(&out, &id, &frame)?;
                }
                Ok::<(), crate::Error>(())
            })?;
            ids.push(id);
            py.check_signals()?;
            if let Some(cb) = &progress {
                cb.call1((i + 1, frames))?;
            }
        }
        Ok(ids)
    })
}

/// The seed `simulate_dataset` uses for frame `index` of a dataset
/// simulated with `seed`: ``simulate(frame_seed(seed, i), **options)`` is
/// frame ``i``, so frames can be simulated one at a time, in any process.
#[pyfunction]
fn frame_seed(
    #[pyo3(from_py_with = super::args::seed)] seed: u64,
    #[pyo3(from_py_with = super::args::index)] index: u64,
) -> PyResult<u64> {
    guard(|| Ok(sim::frame_seed(seed, index)))
}

/// Adds this part's classes and functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySimulatedFrame>()?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_dataset, m)?)?;
    m.add_function(wrap_pyfunction!(frame_seed, m)?)?;
    m.add("SENSOR_PRESETS", SENSOR_PRESETS.to_vec())?;
    Ok(())
}
