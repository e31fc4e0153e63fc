//! Reading and writing: KITTI's velodyne `.bin`, `label_2`, `calib` and
//! folder layouts, SemanticKITTI's per-point `.label` files, and the common
//! point-cloud formats (npy, PCD, PLY, LAS/LAZ). Everything user data can
//! break is checked here, before a point reaches the later stages.

pub(crate) mod atomic;
pub(crate) mod formats;
pub(crate) mod kitti;
pub(crate) mod semantic;
