//! Python binding for PointNet++ sampling and grouping: `sampling_indices`.

use numpy::{PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::python::arrays::vec_to_array1;
use crate::python::errors::guard;
use crate::segment::sampling::{sample_batch, SaLevel, SamplingConfig};
use crate::Error;

/// PointNet++ farthest-point-sampling and ball-query indices of a
/// preprocessed batch `points` (B, P, 3), for the set-abstraction `levels`
/// `(centres, radii, samples)`: `fps{l}` (B, centres) and `group{l}_{k}`
/// (B, centres, samples[k]), l from 1, indices into the level's input points
/// (level 1: the P points; level l + 1: the centres of level l). FPS starts at
/// index 0; a ball holds the first points in index order strictly within the
/// radius, padded with the first. Deterministic, in parallel over items.
#[pyfunction]
#[pyo3(signature = (points, levels))]
fn sampling_indices<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = super::args::levels)] levels: Vec<SaLevel>,
) -> PyResult<Bound<'py, PyDict>> {
    guard(|| {
        let np = py.import("numpy")?;
        let arr = np
            .call_method1("ascontiguousarray", (points, "float32"))
            .map_err(|e| Error::invalid("points", format!("expected a float array of shape (B, P, 3), got {e}")))?;
        let arr: PyReadonlyArrayDyn<'_, f32> = arr.extract()?;
        let shape = arr.shape().to_vec();
        if shape.len() != 3 || shape[2] != 3 || shape[1] == 0 {
            return Err(Error::invalid("points", format!("expected shape (B, P, 3) with P >= 1, got {shape:?}")).into());
        }
        let flat: Vec<f32> = arr.as_slice()?.to_vec();
        let config = SamplingConfig { levels };
        let num_points = shape[1];
        let batch = py.detach(|| sample_batch(&flat, num_points, &config))?;
        let out = PyDict::new(py);
        for (name, item_shape, idx) in batch.arrays {
            let mut full = vec![batch.items];
            full.extend(item_shape);
            let a: Bound<'py, PyArrayDyn<i64>> =
                vec_to_array1(py, idx.into_iter().map(i64::from).collect()).reshape(full)?;
            out.set_item(name, a)?;
        }
        Ok(out)
    })
}

/// Adds this part's functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(sampling_indices, m)?)?;
    Ok(())
}
