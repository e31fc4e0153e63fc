//! Python bindings for bird's-eye pictures.

use std::path::PathBuf;

use numpy::{PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray2, PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::prelude::*;

use super::arrays::{cloud_from_array, labels_vec, vec_to_array2};
use super::kitti::{PyCalib, PyLabel};
use crate::python::errors::guard;
use crate::render::{box_corners as corners_of, footprint, point_color, render_bev, BevView, Image, Outline};
use crate::Error;

/// A top-down picture (x up, y left; `extent` metres each side of the
/// sensor) as an (size, size, 3) uint8 array. Points are coloured by label
/// (negative labels grey); `boxes` (with `calib`) are outlined in white;
/// `outlines[k]`, a (K, 2) polygon in velodyne x, y (e.g. a footprint from
/// `segment_geometry`), is drawn in the colour of the points labelled
/// `outline_labels[k]` (default k; negative: white). Lines are clipped to
/// the image, so an outline far outside costs no more than one inside;
/// edges with a NaN or infinite end are skipped.
#[pyfunction]
#[pyo3(signature = (
    points, labels = None, *, boxes = None, calib = None, outlines = None, outline_labels = None, size = 800,
    extent = 40.0
))]
#[allow(clippy::too_many_arguments)]
fn render_bev_image<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    labels: Option<&Bound<'py, PyAny>>,
    boxes: Option<Vec<PyLabel>>,
    calib: Option<PyCalib>,
    outlines: Option<Vec<PyReadonlyArray2<'py, f64>>>,
    outline_labels: Option<&Bound<'py, PyAny>>,
    #[pyo3(from_py_with = super::args::size)] size: u32,
    extent: f32,
) -> PyResult<Bound<'py, PyArray3<u8>>> {
    guard(|| {
        let cloud = cloud_from_array(points, "points")?;
        let labels = labels.map(|l| labels_vec(l, "labels")).transpose()?;
        let mut drawn: Vec<Outline> = match (boxes, calib) {
            (None, _) => Vec::new(),
            (Some(_), None) => return Err(Error::invalid("calib", "boxes need the frame's calib").into()),
            (Some(b), Some(c)) => b
                .iter()
                .filter(|l| !l.rust().is_dontcare())
                .map(|l| {
                    footprint(l.rust(), c.rust())
                        .map(|fp| Outline::white(&fp))
                        .ok_or_else(|| Error::invalid("calib", "singular velodyne-to-camera transform"))
                })
                .collect::<Result<Vec<_>, _>>()?,
        };
        let outlines = outlines.unwrap_or_default();
        let colours = match outline_labels {
            None => (0..outlines.len() as i64).collect(),
            Some(l) => labels_vec(l, "outline_labels")?,
        };
        if colours.len() != outlines.len() {
            let msg = format!("expected one label per outline ({}), got {}", outlines.len(), colours.len());
            return Err(Error::invalid("outline_labels", msg).into());
        }
        for (k, (poly, &label)) in outlines.iter().zip(&colours).enumerate() {
            let shape = poly.shape();
            if shape[1] != 2 {
                let msg = format!("expected (K, 2) polygons, got {shape:?} for outline {k}");
                return Err(Error::invalid("outlines", msg).into());
            }
            let corners: Vec<[f32; 2]> =
                poly.as_array().rows().into_iter().map(|r| [r[0] as f32, r[1] as f32]).collect();
            if !corners.is_empty() {
                // The colour of the points labelled `label` (as `point_color`).
                drawn.push(Outline { corners, label: (label >= 0).then_some(label as u32) });
            }
        }
        let view = BevView { size_px: size, half_extent_m: extent };
        let img = py.detach(|| render_bev(&cloud.xyz_vec(), labels.as_deref(), &drawn, &view))?;
        let (w, h) = (img.width as usize, img.height as usize);
        vec_to_array2(py, img.rgb, w * 3)?.reshape([h, w, 3])
    })
}

/// Writes an (H, W, 3) uint8 image as PNG, atomically.
#[pyfunction]
fn write_png(py: Python<'_>, path: PathBuf, image: PyReadonlyArray3<'_, u8>) -> PyResult<()> {
    guard(|| {
        let shape = image.shape();
        if shape[2] != 3 {
            return Err(Error::invalid("image", format!("expected shape (H, W, 3), got {shape:?}")).into());
        }
        let img =
            Image { width: shape[1] as u32, height: shape[0] as u32, rgb: image.as_array().iter().copied().collect() };
        py.detach(|| img.write_png(&path))?;
        Ok(())
    })
}

/// Each point's colour, (N, 3) uint8, as `render_bev_image` and the 3-D
/// view draw it: segment ``k`` in a distinct bright hue (golden-angle
/// steps), negative labels grey.
#[pyfunction]
fn label_colors<'py>(py: Python<'py>, labels: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<u8>>> {
    guard(|| {
        let rgb: Vec<u8> = labels_vec(labels, "labels")?.into_iter().flat_map(point_color).collect();
        vec_to_array2(py, rgb, 3)
    })
}

/// The eight corners of `label`'s 3D box in the velodyne frame, (8, 3)
/// float32: the bottom face first (the two front corners, then the two
/// back ones), then the top face in the same order. `InvalidArgumentError`
/// for a DontCare label or a singular calibration.
#[pyfunction]
fn box_corners<'py>(py: Python<'py>, label: PyLabel, calib: PyCalib) -> PyResult<Bound<'py, PyArray2<f32>>> {
    guard(|| {
        if label.rust().is_dontcare() {
            return Err(Error::invalid("label", "a DontCare label has no 3D box").into());
        }
        let c = corners_of(label.rust(), calib.rust())
            .ok_or_else(|| Error::invalid("calib", "singular velodyne-to-camera transform"))?;
        vec_to_array2(py, c.iter().flatten().copied().collect(), 3)
    })
}

/// Adds this part's functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(render_bev_image, m)?)?;
    m.add_function(wrap_pyfunction!(write_png, m)?)?;
    m.add_function(wrap_pyfunction!(label_colors, m)?)?;
    m.add_function(wrap_pyfunction!(box_corners, m)?)?;
    Ok(())
}
