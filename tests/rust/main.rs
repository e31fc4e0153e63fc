//! The one integration-test binary: a module per library part.

mod common;
mod groundtruth;
mod kitti;
mod eval;

// --- raw scans
mod boxes;
mod formats;
mod ground;
