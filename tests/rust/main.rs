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

// --- raw scans
mod boxes;
mod formats;
mod ground;
mod segment_scan;
mod sensor_height;
