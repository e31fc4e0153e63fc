//! The `ptseg_rs._ptseg_rs` extension module: the only place PyO3 and numpy
//! are used. One file per core module; this file is the export list.

use crate::python::errors::guard;
use pyo3::prelude::*;

pub mod args;
pub mod arrays;
mod boxes;
pub mod errors;
mod eval;
mod formats;
mod hierarchy;
mod kitti;
mod options;
mod render;
mod sampling;
mod scan;
mod search;
mod semantic;
mod signals;
mod sim;
mod sweep;

/// Marks a forked child so later work stays serial (see `parallel`).
#[pyfunction]
fn _after_fork_in_child() -> PyResult<()> {
    guard(|| {
        crate::parallel::mark_forked();
        Ok(())
    })
}

/// Number of worker threads Rust work uses (`PTSEG_NUM_THREADS` caps it).
#[pyfunction]
fn num_threads() -> PyResult<usize> {
    guard(|| Ok(crate::parallel::num_threads()))
}

/// Panics on purpose: the test of the panic boundary ([`guard`]), not part
/// of the API (not in `__all__`). `site` is "here" (holding the
/// interpreter lock), "detached" (inside `py.detach`) or "pool" (in a
/// thread-pool task).
#[pyfunction]
fn _panic_for_tests(py: Python<'_>, site: &str) -> PyResult<()> {
    guard(|| {
        match site {
            "detached" => py.detach(|| panic!("on purpose, without the interpreter lock")),
            "pool" => {
                crate::parallel::map_range(8, |i| assert!(i != 5, "on purpose, in a pool task"));
            }
            _ => panic!("on purpose"),
        }
        Ok(())
    })
}

#[pymodule(gil_used = false)]
fn _ptseg_rs(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    // The defaults every entry point shares (`crate::defaults`), so the
    // Python layer never restates them.
    m.add("DEFAULT_EPS", pyo3::types::PyTuple::new(m.py(), crate::DEFAULT_EPS.map(f64::from))?)?;
    m.add("DEFAULT_MIN_POINTS", crate::DEFAULT_MIN_POINTS)?;
    m.add("DEFAULT_NUM_POINTS", crate::DEFAULT_NUM_POINTS)?;
    m.add("DEFAULT_Z_SCALE", scan::f32_value(crate::DEFAULT_Z_SCALE))?;
    m.add("SWEEP_EPS", pyo3::types::PyTuple::new(m.py(), crate::SWEEP_EPS.map(f64::from))?)?;
    m.add("SWEEP_Z_SCALE", scan::f32_value(crate::SWEEP_Z_SCALE))?;
    m.add("SWEEP_OBJECTIVE", crate::SWEEP_OBJECTIVE.name())?;
    m.add("SWEEP_MAX_EXTENT", scan::f32_value(crate::SWEEP_MAX_EXTENT))?;
    m.add("SWEEP_MAX_HEIGHT", scan::f32_value(crate::SWEEP_MAX_HEIGHT))?;
    m.add("SWEEP_MIN_POINTS", crate::SWEEP_MIN_POINTS)?;
    m.add("SWEEP_SHARE_RATIO", scan::f32_value(crate::SWEEP_SHARE_RATIO))?;
    m.add("SWEEP_SEGMENT_COST", scan::f32_value(crate::SWEEP_SEGMENT_COST))?;
    m.add("SWEEP_FRAGMENT_RADIUS", scan::f32_value(crate::SWEEP_FRAGMENT_RADIUS))?;
    m.add("SWEEP_BASE_HEIGHT", scan::f32_value(crate::SWEEP_BASE_HEIGHT))?;
    m.add("SWEEP_BASE_RADIUS", scan::f32_value(crate::SWEEP_BASE_RADIUS))?;
    m.add("SWEEP_BASE_GLUE", scan::f32_value(crate::SWEEP_BASE_GLUE))?;
    m.add("SWEEP_SETTLE_HEIGHT", scan::f32_value(crate::SWEEP_SETTLE_HEIGHT))?;
    m.add("SWEEP_SETTLE_SCORE", scan::f32_value(crate::SWEEP_SETTLE_SCORE))?;
    m.add("SWEEP_SETTLE_EXTENT", scan::f32_value(crate::SWEEP_SETTLE_EXTENT))?;
    m.add("REATTACH_HEIGHT", scan::f32_value(crate::REATTACH_HEIGHT))?;
    m.add("REATTACH_RADIUS", scan::f32_value(crate::REATTACH_RADIUS))?;
    m.add("REATTACH_FLOOR_HEIGHT", scan::f32_value(crate::REATTACH_FLOOR_HEIGHT))?;
    m.add("REATTACH_FLOOR_RADIUS", scan::f32_value(crate::REATTACH_FLOOR_RADIUS))?;
    m.add("FLOOR_CELL", scan::f32_value(crate::FLOOR_CELL))?;
    // The sizes refused before allocating (`crate::limits`).
    m.add("MAX_NUM_POINTS", crate::MAX_NUM_POINTS)?;
    m.add("MAX_VOTES", crate::MAX_VOTES)?;
    m.add("MAX_BATCH_FLOATS", crate::MAX_BATCH_FLOATS)?;
    m.add("SCORER_BATCH_FLOATS", crate::SCORER_BATCH_FLOATS)?;
    errors::register(m)?;
    m.add_function(wrap_pyfunction!(_after_fork_in_child, m)?)?;
    m.add_function(wrap_pyfunction!(_panic_for_tests, m)?)?;
    m.add_function(wrap_pyfunction!(num_threads, m)?)?;
    kitti::register(m)?;
    hierarchy::register(m)?;
    search::register(m)?;
    eval::register(m)?;
    sim::register(m)?;
    render::register(m)?;
    formats::register(m)?;
    scan::register(m)?;
    boxes::register(m)?;
    sampling::register(m)?;
    semantic::register(m)?;
    sweep::register(m)?;
    Ok(())
}
