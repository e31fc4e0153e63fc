//! Integer arguments, checked the same way everywhere.
//!
//! PyO3's own conversion of an unsigned argument raises `OverflowError` for
//! a negative value, without the argument's name, and numpy's conversion
//! of an array truncates `0.5` to `0` without a word. Here an integer
//! argument is a Python int, anything with `__index__` (numpy integers) or
//! a float with no fractional part; anything else, a negative value where
//! unsigned is expected or a value out of range is an
//! `InvalidArgumentError` naming the argument.
//!
//! Bindings take such arguments with `#[pyo3(from_py_with = args::NAME)]`,
//! the functions below being one per argument name (PyO3 does not tell an
//! extractor which argument it converts), so signatures and their defaults
//! stay as Python sees them.

use pyo3::prelude::*;
use pyo3::types::{PyFloat, PyInt};

use crate::segment::sampling::SaLevel;
use crate::Error;

/// `obj` as an integer: `__index__`, or a float that is a whole number.
/// `Ok(None)` when it is neither (the caller says what was expected).
fn integer(obj: &Bound<'_, PyAny>, argument: &str) -> PyResult<Option<i128>> {
    if let Ok(f) = obj.cast::<PyFloat>() {
        let v = f.value();
        if v.is_finite() && v.fract() == 0.0 && v.abs() < 2f64.powi(127) {
            return Ok(Some(v as i128));
        }
        return Err(Error::invalid(argument, format!("expected an integer, got {v}")).into());
    }
    let Ok(index) = obj.call_method0("__index__") else { return Ok(None) };
    let Ok(int) = index.cast::<PyInt>() else { return Ok(None) };
    match int.extract::<i128>() {
        Ok(v) => Ok(Some(v)),
        Err(_) => Err(Error::invalid(argument, format!("expected an integer below 2^127, got {int}")).into()),
    }
}

/// An integer argument in `0..=T::MAX`.
pub fn unsigned<T: TryFrom<i128> + Bounded>(obj: &Bound<'_, PyAny>, argument: &str) -> PyResult<T> {
    let type_name = || obj.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".into());
    let Some(v) = integer(obj, argument)? else {
        return Err(Error::invalid(argument, format!("expected an integer, got {}", type_name())).into());
    };
    if v < 0 {
        return Err(Error::invalid(argument, format!("expected a non-negative integer, got {v}")).into());
    }
    T::try_from(v).map_err(|_| Error::invalid(argument, format!("expected at most {}, got {v}", T::MAX)).into())
}

/// The unsigned types arguments come in, with their largest value.
pub trait Bounded: Sized {
    /// The largest value.
    const MAX: i128;
}

macro_rules! bounded {
    ($($t:ty),*) => { $(impl Bounded for $t { const MAX: i128 = <$t>::MAX as i128; })* };
}
bounded!(u32, u64, usize);

macro_rules! named {
    ($($name:ident: $t:ty),* $(,)?) => {
        $(
            #[doc = concat!("The `", stringify!($name), "` argument (see [`unsigned`]).")]
            pub fn $name(obj: &Bound<'_, PyAny>) -> PyResult<$t> {
                unsigned(obj, stringify!($name))
            }
        )*
    };
}

macro_rules! named_opt {
    ($($name:ident: $t:ty),* $(,)?) => {
        $(
            #[doc = concat!("The optional `", stringify!($name), "` argument (`None` or see [`unsigned`]).")]
            pub fn $name(obj: &Bound<'_, PyAny>) -> PyResult<Option<$t>> {
                if obj.is_none() { Ok(None) } else { unsigned(obj, stringify!($name)).map(Some) }
            }
        )*
    };
}

named!(num_points: usize, votes: usize, seed: u64, min_points: usize, size: u32, frames: usize, index: u64, class_id: u32);
named_opt!(batch_size: usize, scorer_num_points: usize);
named!(min_segment_points: usize);

/// The optional `keys` argument: `None` or a sequence of unsigned integers.
pub fn keys(obj: &Bound<'_, PyAny>) -> PyResult<Option<Vec<u64>>> {
    if obj.is_none() {
        return Ok(None);
    }
    let mut out = Vec::new();
    for (k, item) in obj.try_iter().map_err(|_| Error::invalid("keys", "expected a sequence of integers"))?.enumerate()
    {
        out.push(unsigned(&item?, &format!("keys[{k}]"))?);
    }
    Ok(Some(out))
}

/// The `levels` argument of `sampling_indices`: a sequence of `(centres,
/// radii, samples)`, the counts unsigned integers.
pub fn levels(obj: &Bound<'_, PyAny>) -> PyResult<Vec<SaLevel>> {
    let expected = "expected a sequence of (centres, radii, samples)";
    let mut out = Vec::new();
    for (l, item) in obj.try_iter().map_err(|_| Error::invalid("levels", expected))?.enumerate() {
        let item = item?;
        let parts: Vec<Bound<'_, PyAny>> = item
            .try_iter()
            .and_then(|it| it.collect::<PyResult<Vec<_>>>())
            .map_err(|_| Error::invalid("levels", format!("{expected}, got {item} for level {l}")))?;
        let [centres, radii, samples] = parts.as_slice() else {
            return Err(Error::invalid("levels", format!("{expected}, got {item} for level {l}")).into());
        };
        let radii: Vec<f32> = radii
            .extract()
            .map_err(|_| Error::invalid("levels", format!("level {l}: expected a sequence of radii, got {radii}")))?;
        let counts = samples
            .try_iter()
            .map_err(|_| Error::invalid("levels", format!("level {l}: expected a sequence of sample counts")))?;
        let samples = counts
            .enumerate()
            .map(|(k, s)| unsigned(&s?, &format!("levels[{l}] samples[{k}]")))
            .collect::<PyResult<Vec<usize>>>()?;
        out.push(SaLevel { centres: unsigned(centres, &format!("levels[{l}] centres"))?, radii, samples });
    }
    Ok(out)
}
