//! numpy <-> Rust conversions with dtype and shape checks.

use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::cloud::{PointCloud, FIELDS};
use crate::io::formats::RawCloud;
use crate::Error;

/// `obj` as a read-only `(N, C)` array of `T` with `C >= 3` (x, y, z first),
/// converted through `numpy.asarray(obj, dtype)` when it is not one already.
/// Errors name `argument` and say what shape was expected.
pub fn points_array<'py, T: numpy::Element>(
    obj: &Bound<'py, PyAny>,
    argument: &str,
    dtype: &str,
) -> PyResult<PyReadonlyArray2<'py, T>> {
    let arr: PyReadonlyArray2<'py, T> = match obj.extract::<PyReadonlyArray2<'py, T>>() {
        Ok(a) => a,
        Err(_) => {
            let np = obj.py().import("numpy")?;
            let expected = |detail: String| {
                Error::invalid(argument, format!("expected a float array of shape (N, 3) or (N, 4), got {detail}"))
            };
            let converted = np.call_method1("asarray", (obj,)).map_err(|e| expected(e.to_string()))?;
            // Numbers only: numpy would parse strings and drop imaginary parts.
            let dtype_of = converted.getattr("dtype")?;
            if !"fiu".contains(dtype_of.getattr("kind")?.extract::<String>()?.as_str()) {
                return Err(expected(format!("dtype {dtype_of}")).into());
            }
            let converted = converted.call_method1("astype", (dtype,)).map_err(|e| expected(e.to_string()))?;
            converted.extract::<PyReadonlyArray2<'py, T>>().map_err(|_| {
                Error::invalid(
                    argument,
                    format!("expected a 2-d array of shape (N, 3) or (N, 4), got ndim={}", ndim(&converted)),
                )
            })?
        }
    };
    let shape = arr.shape();
    if shape[1] < 3 {
        let msg = format!("expected shape (N, 3) or (N, 4), got ({}, {})", shape[0], shape[1]);
        return Err(Error::invalid(argument, msg).into());
    }
    if shape[0] <= TRANSPOSED_ROWS && shape[1] > TRANSPOSED_COLS {
        let msg = format!(
            "shape ({}, {}) looks transposed: expected (N, 3) or (N, 4+), one row per point (pass points.T)",
            shape[0], shape[1]
        );
        return Err(Error::invalid(argument, msg).into());
    }
    Ok(arr)
}

/// Arrays of at most this many rows and more than [`TRANSPOSED_COLS`]
/// columns are taken for a transposed `(C, N)` cloud and refused.
pub const TRANSPOSED_ROWS: usize = 4;
/// See [`TRANSPOSED_ROWS`].
pub const TRANSPOSED_COLS: usize = 8;

/// Per-point segment labels from any 1-d integer array-like; errors name
/// `argument`. See [`int_vec`].
pub fn labels_vec(obj: &Bound<'_, PyAny>, argument: &str) -> PyResult<Vec<i64>> {
    int_vec(obj, argument, "one label per point")
}

/// `obj` as a numpy array with its dtype and dtype kind, refused (naming
/// `argument`, then `expected()`) when numpy cannot read it or it is not
/// 1-d.
fn one_d_array<'py>(
    obj: &Bound<'py, PyAny>,
    argument: &str,
    expected: &dyn Fn() -> String,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, String)> {
    let np = obj.py().import("numpy")?;
    let arr =
        np.call_method1("asarray", (obj,)).map_err(|e| Error::invalid(argument, format!("{}, got {e}", expected())))?;
    let ndim: usize = arr.getattr("ndim")?.extract()?;
    if ndim != 1 {
        let shape = arr.getattr("shape")?.to_string();
        return Err(Error::invalid(argument, format!("{}, got shape {shape}", expected())).into());
    }
    let dtype = arr.getattr("dtype")?;
    let kind: String = dtype.getattr("kind")?.extract()?;
    Ok((arr, dtype, kind))
}

/// A 1-d array-like of integers as `i64`: an integer or bool array, or a
/// float array whose values are all whole numbers. A fractional, NaN or
/// out-of-range value is an error naming `argument` and the value's index
/// (numpy's own conversion would truncate 0.5 to 0 or wrap 2^63 around);
/// `what` says what the array holds.
pub fn int_vec(obj: &Bound<'_, PyAny>, argument: &str, what: &str) -> PyResult<Vec<i64>> {
    let expected = || format!("expected a 1-d integer array, {what}");
    let (arr, dtype, kind) = one_d_array(obj, argument, &expected)?;
    let bad =
        |k: usize, v: String| Error::invalid(argument, format!("{}; value {k} is {v}, not an integer", expected()));
    match kind.as_str() {
        "i" | "b" => {}
        "u" if dtype.getattr("itemsize")?.extract::<usize>()? < 8 => {}
        "u" => {
            let wide: numpy::PyReadonlyArray1<'_, u64> = arr.call_method1("astype", ("uint64",))?.extract()?;
            if let Some(k) = wide.as_array().iter().position(|&v| v > i64::MAX as u64) {
                return Err(bad(k, wide.as_array()[k].to_string()).into());
            }
        }
        "f" => {
            let wide: numpy::PyReadonlyArray1<'_, f64> = arr.call_method1("astype", ("float64",))?.extract()?;
            // Whole numbers below 2^63 in magnitude convert exactly.
            let limit = 2f64.powi(63);
            if let Some(k) = wide.as_array().iter().position(|v| !(v.fract() == 0.0 && v.abs() < limit)) {
                return Err(bad(k, wide.as_array()[k].to_string()).into());
            }
        }
        _ => return Err(Error::invalid(argument, format!("{}, got dtype {dtype}", expected())).into()),
    }
    let arr: numpy::PyReadonlyArray1<'_, i64> = arr.call_method1("astype", ("int64",))?.extract()?;
    Ok(arr.as_array().to_vec())
}

/// A 1-d array-like of numbers as `f32` (any integer, bool or float
/// dtype); errors name `argument`, and `what` says what the array holds.
/// Finiteness is the caller's to check.
pub fn float_vec(obj: &Bound<'_, PyAny>, argument: &str, what: &str) -> PyResult<Vec<f32>> {
    let expected = || format!("expected a 1-d float array, {what}");
    let (arr, dtype, kind) = one_d_array(obj, argument, &expected)?;
    if !matches!(kind.as_str(), "f" | "i" | "u" | "b") {
        return Err(Error::invalid(argument, format!("{}, got dtype {dtype}", expected())).into());
    }
    let arr: numpy::PyReadonlyArray1<'_, f32> = arr.call_method1("astype", ("float32",))?.extract()?;
    Ok(arr.as_array().to_vec())
}

/// A point cloud from an `(N, 3)` or `(N, 4+)` float array (float32 or
/// float64; extra columns past reflectance are ignored). The data is copied,
/// so nothing the caller does while Rust runs without the GIL can change it.
pub fn cloud_from_array(obj: &Bound<'_, PyAny>, argument: &str) -> PyResult<PointCloud> {
    let arr = points_array::<f32>(obj, argument, "float32")?;
    let (n, cols) = (arr.shape()[0], arr.shape()[1]);
    let mut data = Vec::with_capacity(n * FIELDS);
    match arr.as_slice() {
        Ok(flat) if cols == FIELDS => data.extend_from_slice(flat),
        _ => {
            let view = arr.as_array();
            for row in view.rows() {
                data.extend_from_slice(&[row[0], row[1], row[2], if cols > 3 { row[3] } else { 0.0 }]);
            }
        }
    }
    Ok(PointCloud::from_flat(data, argument)?)
}

fn ndim(obj: &Bound<'_, PyAny>) -> String {
    obj.getattr("ndim").map(|v| v.to_string()).unwrap_or_else(|_| "?".into())
}

/// A Rust-owned `(len / cols, cols)` array, handed over without a copy.
pub fn vec_to_array2<'py, T: numpy::Element>(
    py: Python<'py>,
    data: Vec<T>,
    cols: usize,
) -> PyResult<Bound<'py, PyArray2<T>>> {
    let rows = data.len().checked_div(cols).unwrap_or(0);
    data.into_pyarray(py).reshape([rows, cols])
}

/// A Rust-owned 1-d array, handed over without a copy.
pub fn vec_to_array1<T: numpy::Element>(py: Python<'_>, data: Vec<T>) -> Bound<'_, PyArray1<T>> {
    data.into_pyarray(py)
}

/// A cloud as an `(N, 4)` float32 array, without a copy.
pub fn cloud_to_array(py: Python<'_>, cloud: PointCloud) -> PyResult<Bound<'_, PyArray2<f32>>> {
    vec_to_array2(py, cloud.into_flat(), FIELDS)
}

/// `RawCloud` from an `(N, 3)` or `(N, 4+)` float array, kept in float64 so
/// far-away coordinates survive until re-centring. Copied, so nothing the
/// caller does while Rust runs can change it. A NaN or infinite coordinate
/// is a `NonFiniteError`.
pub fn raw_from_array(obj: &Bound<'_, PyAny>, argument: &str) -> PyResult<RawCloud> {
    let raw = raw_from_array_with_invalid(obj, argument)?;
    if let Some(k) = (0..raw.len()).find(|&k| !raw.is_valid(k)) {
        let value = raw.xyz[k].iter().copied().find(|v| !v.is_finite()).unwrap_or(f64::NAN) as f32;
        return Err(Error::NonFinite { what: argument.into(), index: k, value }.into());
    }
    Ok(raw)
}

/// A contiguous float32 points array copied as it is, `(values, columns)`;
/// `None` for any other input, which [`raw_from_array_with_invalid`] reads.
/// The copy is what the binding needs to release the GIL safely, and it is
/// a third of the float64 widening's bytes.
pub fn f32_rows(obj: &Bound<'_, PyAny>, argument: &str) -> PyResult<Option<(Vec<f32>, usize)>> {
    if obj.extract::<PyReadonlyArray2<'_, f32>>().is_err() {
        return Ok(None);
    }
    let arr = points_array::<f32>(obj, argument, "float32")?;
    let cols = arr.shape()[1];
    Ok(arr.as_slice().ok().map(|flat| (flat.to_vec(), cols)))
}

/// Like [`raw_from_array`], but rows with a NaN or infinite coordinate are
/// kept (invalid rows: see [`RawCloud::is_valid`]). An intensity that does
/// not fit float32 is an `InvalidArgumentError`.
pub fn raw_from_array_with_invalid(obj: &Bound<'_, PyAny>, argument: &str) -> PyResult<RawCloud> {
    // A contiguous float32 array (what the readers return) is read as it
    // is: widening it to a float64 copy first cost a sweep ~1.5 ms.
    if obj.extract::<PyReadonlyArray2<'_, f32>>().is_ok() {
        let arr = points_array::<f32>(obj, argument, "float32")?;
        let cols = arr.shape()[1];
        if let Ok(flat) = arr.as_slice() {
            // Widened in parallel chunks: a sweep's 3 MB of f64 is mostly
            // page faults, which two threads take in half the time.
            use crate::parallel::CHUNK_POINTS as ROWS;
            let n = flat.len() / cols;
            let mut xyz = vec![[0f64; 3]; n];
            crate::parallel::for_each_chunk_mut(&mut xyz, ROWS, |c, out| {
                for (o, r) in out.iter_mut().zip(flat[c * ROWS * cols..].chunks_exact(cols)) {
                    *o = [r[0] as f64, r[1] as f64, r[2] as f64];
                }
            });
            let intensity = (cols > 3).then(|| flat.chunks_exact(cols).map(|r| r[3]).collect());
            return Ok(RawCloud::new(xyz, intensity));
        }
    }
    let arr = points_array::<f64>(obj, argument, "float64")?;
    let (n, cols) = (arr.shape()[0], arr.shape()[1]);
    let view = arr.as_array();
    let mut xyz = Vec::with_capacity(n);
    let mut intensity = (cols > 3).then(|| Vec::with_capacity(n));
    for (k, row) in view.rows().into_iter().enumerate() {
        xyz.push([row[0], row[1], row[2]]);
        if let Some(i) = &mut intensity {
            let v = row[3];
            if v.is_finite() && !(v as f32).is_finite() {
                let msg = format!("point {k}: intensity {v:e} does not fit float32");
                return Err(Error::invalid(argument, msg).into());
            }
            i.push(v as f32);
        }
    }
    Ok(RawCloud::new(xyz, intensity))
}

/// [`cloud_from_array`] for `segment`, which takes foreground clouds (the
/// paper's protocol): its NaN error points to `segment_scan`.
pub fn foreground_cloud(obj: &Bound<'_, PyAny>, argument: &str) -> PyResult<PointCloud> {
    let py = obj.py();
    cloud_from_array(obj, argument).map_err(|e| {
        if super::errors::is_non_finite(py, &e) {
            super::errors::non_finite(
                py,
                format!(
                    "{}; segment takes a cloud without invalid returns: segment_scan takes whole sweeps and labels \
                 rows with NaN or infinite coordinates INVALID_LABEL (-3)",
                    e.value(py)
                ),
            )
        } else {
            e
        }
    })
}
