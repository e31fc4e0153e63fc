//! The one integration-test binary: a module per library part.

mod common;
mod groundtruth;
mod kitti;
mod eval;
mod features;
mod search;
mod segment;
mod hierarchy;

// --- raw scans
mod boxes;
mod formats;
mod ground;
mod segment_scan;
