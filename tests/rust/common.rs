//! Shared helpers for the integration tests.

#![allow(dead_code)]

use std::path::PathBuf;

/// `../shared/data/kitti/training` when present; otherwise prints why the
/// caller skips and returns `None`.
pub fn kitti_training() -> Option<PathBuf> {
    shared_dir("data/kitti/training")
}

/// `../shared/data/kitti_tracking/training` when present.
pub fn kitti_tracking() -> Option<PathBuf> {
    shared_dir("data/kitti_tracking/training")
}

fn shared_dir(rel: &str) -> Option<PathBuf> {
    let root = std::env::var_os("PTSEG_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared"));
    let dir = root.join(rel);
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!("SKIPPED: {} not found (real KITTI data lives in ../shared)", dir.display());
        None
    }
}

/// The 8 shared KITTI object frames.
pub const KITTI_FRAMES: [&str; 8] = ["000000", "000001", "000002", "000007", "000010", "000021", "000114", "004139"];
