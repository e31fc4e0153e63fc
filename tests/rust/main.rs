//! The one integration-test binary: a module per library part.

mod alloc_meter;

#[global_allocator]
static ALLOC: alloc_meter::Meter = alloc_meter::Meter;

mod eval;
mod features;
mod groundtruth;
mod hierarchy;
mod kitti;
mod search;
mod segment;

// --- the ONNX scorer (feature `onnx`)
#[cfg(feature = "onnx")]
mod onnx;
#[cfg(not(feature = "onnx"))]
#[test]
fn onnx_scorer_tests_need_the_onnx_feature() {
    eprintln!("SKIPPED: the OnnxScorer tests (tests/rust/onnx.rs) run with `cargo test --features onnx`");
}

// --- raw scans
mod boxes;
mod formats;
mod ground;
mod segment_scan;
mod sensor_height;
mod sim;
