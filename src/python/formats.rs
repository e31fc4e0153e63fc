//! Python bindings for the point-cloud formats: `read_points` and
//! `write_points`.

use std::path::{Path, PathBuf};

use numpy::{IntoPyArray, PyReadonlyArray1, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use super::arrays::{labels_vec, points_array, raw_from_array_with_invalid, vec_to_array2};
use crate::io::formats::{self, Column, Field, PointFields, WriteOptions};
use crate::python::errors::guard;
use crate::Error;

/// A column as a numpy array of its own dtype, shaped `(N,)`, `(N, count)`,
/// or `(H, W[, count])` for an organised cloud.
fn column_array<'py>(py: Python<'py>, field: Field, shape: Option<[usize; 2]>) -> PyResult<Bound<'py, PyAny>> {
    let arr: Bound<'py, PyAny> = match field.values {
        Column::I8(v) => v.into_pyarray(py).into_any(),
        Column::U8(v) => v.into_pyarray(py).into_any(),
        Column::I16(v) => v.into_pyarray(py).into_any(),
        Column::U16(v) => v.into_pyarray(py).into_any(),
        Column::I32(v) => v.into_pyarray(py).into_any(),
        Column::U32(v) => v.into_pyarray(py).into_any(),
        Column::I64(v) => v.into_pyarray(py).into_any(),
        Column::U64(v) => v.into_pyarray(py).into_any(),
        Column::F32(v) => v.into_pyarray(py).into_any(),
        Column::F64(v) => v.into_pyarray(py).into_any(),
    };
    let mut dims: Vec<usize> = match shape {
        Some([h, w]) => vec![h, w],
        None => vec![arr.len()? / field.count.max(1)],
    };
    if field.count != 1 {
        dims.push(field.count);
    }
    arr.call_method1("reshape", (dims,))
}

/// The dict `read_points(path, fields=...)` returns.
fn fields_dict<'py>(
    py: Python<'py>,
    pf: PointFields,
    wanted: Option<Vec<String>>,
    path: &Path,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let names: Vec<String> = pf.fields.iter().map(|f| f.name.clone()).collect();
    let shape = pf.shape;
    let mut fields = pf.fields;
    match wanted {
        None => {
            for f in fields {
                let name = f.name.clone();
                d.set_item(name, column_array(py, f, shape)?)?;
            }
        }
        Some(wanted) => {
            for w in wanted {
                let Some(k) = fields.iter().position(|f| f.name == w) else {
                    let msg = format!("{}: no field {w:?} (fields: {})", path.display(), names.join(", "));
                    return Err(Error::invalid("fields", msg).into());
                };
                let f = fields.swap_remove(k);
                d.set_item(w, column_array(py, f, shape)?)?;
            }
        }
    }
    Ok(d)
}

/// A point cloud file: every row of the file, in file order (see the
/// overload with `fields` for the details).
#[pyfunction]
#[pyo3(signature = (path, fields = None))]
fn read_points<'py>(py: Python<'py>, path: PathBuf, fields: Option<&Bound<'py, PyAny>>) -> PyResult<Bound<'py, PyAny>> {
    guard(|| {
        let wanted: Option<Option<Vec<String>>> = match fields {
            None => None,
            Some(f) if f.is_instance_of::<PyString>() => {
                let s: String = f.extract()?;
                if s != "all" {
                    let msg = format!("expected None, \"all\" or a list of field names, got {s:?}");
                    return Err(Error::invalid("fields", msg).into());
                }
                Some(None)
            }
            Some(f) => Some(Some(
                f.extract().map_err(|_| Error::invalid("fields", "expected None, \"all\" or a list of field names"))?,
            )),
        };
        let pf = py.detach(|| formats::read_fields(&path))?;
        if let Some(wanted) = wanted {
            return Ok(fields_dict(py, pf, wanted, &path)?.into_any());
        }
        let raw = py.detach(|| pf.to_raw(&path))?;
        let cols = if raw.intensity.is_some() { 4 } else { 3 };
        let mut flat = Vec::with_capacity(raw.len() * cols);
        for (k, p) in raw.xyz.iter().enumerate() {
            flat.extend_from_slice(p);
            if let Some(i) = &raw.intensity {
                flat.push(i[k] as f64);
            }
        }
        Ok(vec_to_array2(py, flat, cols)?.into_any())
    })
}

/// A named extra field from any array of `n` values (or `n` rows of `count`
/// values), in its own numeric type.
fn field_from_array(name: &str, obj: &Bound<'_, PyAny>, n: usize) -> PyResult<Field> {
    let py = obj.py();
    let np = py.import("numpy")?;
    let bad = |m: String| -> PyErr { Error::invalid("fields", format!("field {name:?}: {m}")).into() };
    let arr = np.call_method1("asarray", (obj,))?;
    let kind: String = arr.getattr("dtype")?.getattr("kind")?.extract()?;
    let size: usize = arr.getattr("dtype")?.getattr("itemsize")?.extract()?;
    let total: usize = arr.getattr("size")?.extract()?;
    let ndim: usize = arr.getattr("ndim")?.extract()?;
    if ndim == 0 || (n == 0 && total != 0) || (n > 0 && !total.is_multiple_of(n)) || (n > 0 && total == 0) {
        return Err(bad(format!("expected one value (or a row of values) per point, {n} points, got {total} values")));
    }
    let count = total.checked_div(n).unwrap_or(1);
    let native = match (kind.as_str(), size) {
        ("b", 1) | ("u", 1) => "uint8",
        ("i", 1) => "int8",
        ("i", 2) => "int16",
        ("u", 2) => "uint16",
        ("i", 4) => "int32",
        ("u", 4) => "uint32",
        ("i", 8) => "int64",
        ("u", 8) => "uint64",
        ("f", 2) | ("f", 4) => "float32",
        ("f", 8) => "float64",
        _ => return Err(bad(format!("unsupported dtype {}", arr.getattr("dtype")?))),
    };
    let flat = np.call_method1("ascontiguousarray", (arr.call_method1("reshape", (-1,))?, native))?;
    macro_rules! col {
        ($t:ty, $v:ident) => {{
            let a: PyReadonlyArray1<'_, $t> = flat.extract()?;
            Column::$v(a.as_array().to_vec())
        }};
    }
    let values = match native {
        "uint8" => col!(u8, U8),
        "int8" => col!(i8, I8),
        "int16" => col!(i16, I16),
        "uint16" => col!(u16, U16),
        "int32" => col!(i32, I32),
        "uint32" => col!(u32, U32),
        "int64" => col!(i64, I64),
        "uint64" => col!(u64, U64),
        "float32" => col!(f32, F32),
        _ => col!(f64, F64),
    };
    Ok(Field { name: name.to_string(), count, values })
}

/// Writes an (N, 3), (N, 4+) or organised (H, W, 3|4+) array in the
/// format of the extension, atomically (a temporary file renamed into
/// place: never half a file under the name).
///
/// Columns: x, y, z, intensity, then any further column as a float field
/// c4, c5, ... `labels` (one int per point, int32 range) is written as a
/// field named ``label`` (PCD ``I 4``, PLY ``int label``, LAS 1.4 extra
/// bytes ``label`` int32), `fields` as further named fields (name -> one
/// value per point, any integer, bool or float dtype; in PCD also (N, k)
/// for COUNT k; PLY has no 64-bit integers); CloudCompare, Open3D,
/// pypcd4 and laspy read them back by name. An organised array is written
/// WIDTH x HEIGHT in PCD and as (H, W, C) in .npy, flat in PLY and LAS.
/// NaN rows are written as they are (LAS, which stores scaled integers,
/// refuses them with NonFiniteError).
///
/// .npy writes the plain float array (labels and named fields are refused
/// with InvalidArgumentError: save them with numpy, or pick .pcd, .ply,
/// .las); .bin is always float32 x, y, z, intensity.
///
/// `double` stores float64 coordinates (a value past float32's range
/// without it is an InvalidArgumentError, not an inf), `binary=False`
/// writes ascii PCD/PLY, `compressed=True` writes PCD as `DATA
/// binary_compressed` (LZF, as PCL does; other formats ignore it).
///
/// LAS intensity: when every intensity lies in [0, 1] it is scaled to
/// round(i * 65535); otherwise the values are taken for raw counts and
/// written rounded and clipped to [0, 65535], unscaled (read back as
/// count / 65535). A [0, 1] reflectance survives a round trip within
/// 1 / 65535. LAS coordinates are stored at millimetre scale from an offset
/// at the cloud's minimum, at a coarser power-of-ten scale for clouds wider
/// than about 2,147 km.
#[pyfunction]
#[pyo3(signature = (path, points, *, labels = None, fields = None, binary = true, double = false, intensity = true,
    compressed = false))]
#[allow(clippy::too_many_arguments)]
fn write_points(
    py: Python<'_>,
    path: PathBuf,
    points: &Bound<'_, PyAny>,
    labels: Option<&Bound<'_, PyAny>>,
    fields: Option<&Bound<'_, PyDict>>,
    binary: bool,
    double: bool,
    intensity: bool,
    compressed: bool,
) -> PyResult<()> {
    guard(|| {
        let np = py.import("numpy")?;
        let mut arr = np.call_method1("asarray", (points,))?;
        let mut shape = None;
        if arr.getattr("ndim")?.extract::<usize>()? == 3 {
            let dims: (usize, usize, usize) = arr.getattr("shape")?.extract()?;
            shape = Some([dims.0, dims.1]);
            arr = arr.call_method1("reshape", ((dims.0 * dims.1, dims.2),))?;
        }
        let mut raw = raw_from_array_with_invalid(&arr, "points")?;
        raw.shape = shape;
        let n = raw.len();
        let mut extra = Vec::new();
        // Columns past intensity are written too, as fields c4, c5, ...
        let view = points_array::<f64>(&arr, "points", "float64")?;
        for c in 4..view.shape()[1] {
            let col: Vec<f64> = view.as_array().column(c).to_vec();
            let values = if double {
                Column::F64(col)
            } else {
                if let Some((k, v)) = col.iter().enumerate().find(|(_, v)| v.is_finite() && !((**v as f32).is_finite()))
                {
                    let msg =
                        format!("point {k}: column {c} value {v:e} does not fit float32 (write with double=True)");
                    return Err(Error::invalid("points", msg).into());
                }
                Column::F32(col.iter().map(|&v| v as f32).collect())
            };
            extra.push(Field::new(crate::io::formats::npy_column_name(c), values));
        }
        if let Some(labels) = labels {
            let flat = np.call_method1("ravel", (labels,))?;
            let l = labels_vec(&flat, "labels")?;
            if l.len() != n {
                return Err(
                    Error::invalid("labels", format!("expected one label per point ({n}), got {}", l.len())).into()
                );
            }
            extra.push(Field::labels(&l)?);
        }
        for (k, v) in fields.into_iter().flat_map(|d| d.iter()) {
            let name: String =
                k.extract().map_err(|_| Error::invalid("fields", "expected a dict of field names to arrays"))?;
            extra.push(field_from_array(&name, &v, n)?);
        }
        let options = WriteOptions { binary, double, intensity, compressed };
        py.detach(|| formats::write_points_with(&path, &raw, &extra, options))?;
        Ok(())
    })
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(read_points, m)?)?;
    m.add_function(wrap_pyfunction!(write_points, m)?)?;
    Ok(())
}
