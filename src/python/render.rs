//! Python bindings for bird's-eye pictures.

use std::path::PathBuf;

use numpy::{PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray2, PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::prelude::*;

use super::arrays::{cloud_from_array, labels_vec, vec_to_array2};
use super::kitti::{PyCalib, PyLabel};
use crate::python::errors::guard;
use crate::render::{
    box_corners as corners_of, decorate as draw_decorations, footprint, point_color, render_bev, BevView, Decorations,
    Image, LegendItem, Outline,
};
use crate::Error;

/// A top-down picture (x up, y left; `extent` metres each side of the
/// sensor) as an (size, size, 3) uint8 array. Points are coloured by label,
/// segments over the negative labels' greys (ground -1 and unlabelled
/// points mid grey, cropped -2 dark, noise -4 light, any other negative
/// label, a background, between); `boxes` (with `calib`) are outlined in white;
/// `outlines[k]`, a (K, 2) polygon in velodyne x, y (e.g. a footprint from
/// `segment_geometry`), is drawn in the colour of the points labelled
/// `outline_labels[k]` (default k; negative: white). Lines are clipped to
/// the image, so an outline far outside costs no more than one inside;
/// edges with a NaN or infinite end are skipped.
///
/// `decorate` adds a scale bar with its length (bottom left), the sensor as
/// an arrow along its heading (+x), and a legend (top right): the number of
/// segments (``f"{n} {segment_name}s"``) with swatches of their colours,
/// each negative label present, named by `names` (default: -1 "ground",
/// -2 "cropped", -4 "noise (small segments)", others "background"), the
/// truth boxes when drawn, the sensor. `title` is written at the top left.
#[pyfunction]
#[pyo3(signature = (
    points, labels = None, *, boxes = None, calib = None, outlines = None, outline_labels = None, size = 800,
    extent = 40.0, decorate = false, title = None, names = None, segment_name = "segment"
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
    decorate: bool,
    title: Option<String>,
    names: Option<std::collections::HashMap<i64, String>>,
    segment_name: &str,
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
        let boxes_drawn = drawn.iter().any(|o| o.label.is_none());
        let decorations = Decorations {
            legend: if decorate {
                legend(labels.as_deref(), boxes_drawn, &names.unwrap_or_default(), segment_name)
            } else {
                Vec::new()
            },
            title,
            scale_bar: decorate,
            sensor: decorate,
        };
        let img = py.detach(|| {
            render_bev(&cloud.xyz_vec(), labels.as_deref(), &drawn, &view).map(|mut img| {
                draw_decorations(&mut img, &view, &decorations);
                img
            })
        })?;
        let (w, h) = (img.width as usize, img.height as usize);
        vec_to_array2(py, img.rgb, w * 3)?.reshape([h, w, 3])
    })
}

/// The legend of a decorated picture: the segments present (counted as
/// `segment_name`s), each negative
/// label present (named by `names`, else ground, cropped, noise,
/// background), the truth boxes when drawn, the sensor.
fn legend(
    labels: Option<&[i64]>,
    boxes: bool,
    names: &std::collections::HashMap<i64, String>,
    segment_name: &str,
) -> Vec<LegendItem> {
    let mut items = Vec::new();
    let name = |l: i64| {
        names.get(&l).cloned().unwrap_or_else(|| {
            match l {
                -1 => "ground",
                -2 => "cropped",
                -4 => "noise (small segments)",
                _ => "background",
            }
            .to_string()
        })
    };
    match labels {
        None => items.push(LegendItem::Points { label: -1, text: names.get(&-1).cloned().unwrap_or("points".into()) }),
        Some(l) => {
            let present: std::collections::BTreeSet<i64> = l.iter().copied().collect();
            let segments: Vec<u32> = present.iter().filter(|&&v| v >= 0).map(|&v| v as u32).collect();
            if !segments.is_empty() {
                let n = segments.len();
                let text = format!("{n} {segment_name}{}", if n == 1 { "" } else { "s" });
                items.push(LegendItem::Segments { labels: segments, text });
            }
            // Ground first, then background, cropped and noise; invalid rows are never drawn.
            let mut negative: Vec<i64> = present.iter().copied().filter(|&v| v < 0 && v != -3).collect();
            negative.sort_by_key(|&v| match v {
                -1 => 0,
                -2 => 2,
                -4 => 3,
                _ => 1,
            });
            items.extend(negative.into_iter().map(|l| LegendItem::Points { label: l, text: name(l) }));
        }
    }
    if boxes {
        items.push(LegendItem::Boxes { text: "truth boxes".into() });
    }
    items.push(LegendItem::Sensor { text: "sensor, heading +x".into() });
    items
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
