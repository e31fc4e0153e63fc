//! The `ptseg_rs._ptseg_rs` extension module: the only place PyO3 and numpy
//! are used. One file per core module; this file is the export list.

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
mod signals;
mod sim;

/// Marks a forked child so later work stays serial (see `parallel`).
#[pyfunction]
fn _after_fork_in_child() {
    crate::parallel::mark_forked();
}

/// Number of worker threads Rust work uses (`PTSEG_NUM_THREADS` caps it).
#[pyfunction]
fn num_threads() -> usize {
    crate::parallel::num_threads()
}

#[pymodule(gil_used = false)]
fn _ptseg_rs(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    // The defaults every entry point shares (`crate::defaults`), so the
    // Python layer never restates them.
    m.add("DEFAULT_EPS", pyo3::types::PyTuple::new(m.py(), crate::DEFAULT_EPS.map(f64::from))?)?;
    m.add("DEFAULT_MIN_POINTS", crate::DEFAULT_MIN_POINTS)?;
    m.add("DEFAULT_NUM_POINTS", crate::DEFAULT_NUM_POINTS)?;
    // The sizes refused before allocating (`crate::limits`).
    m.add("MAX_NUM_POINTS", crate::MAX_NUM_POINTS)?;
    m.add("MAX_VOTES", crate::MAX_VOTES)?;
    m.add("MAX_BATCH_FLOATS", crate::MAX_BATCH_FLOATS)?;
    m.add("SCORER_BATCH_FLOATS", crate::SCORER_BATCH_FLOATS)?;
    errors::register(m)?;
    m.add_function(wrap_pyfunction!(_after_fork_in_child, m)?)?;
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
    Ok(())
}
