//! # ptseg-rs
//!
//! Class-agnostic instance segmentation of LiDAR point clouds, after Hu,
//! Held and Ramanan, "Learning to Optimally Segment Point Clouds" (RA-L
//! 2020): a Euclidean-clustering hierarchy proposes nested segments, an
//! objectness model scores them, and a tree search picks the segmentation
//! with the best worst-case (provably optimal) or average score.
//!
//! The crate is a plain Rust library; the `python` feature adds the PyO3
//! module that the `ptseg_rs` Python package wraps.
//!
//! ```
//! use ptseg_rs::eval::{evaluate, ErrorTable, GtObject, OverlapPolicy};
//! use ptseg_rs::sim::{simulate_frame, SceneConfig, Sensor};
//! use ptseg_rs::{segment, GeometricScorer, GroundTruth, SegmentOptions};
//!
//! // A simulated KITTI-like sweep, reduced to the points inside the boxes
//! // (the paper's protocol), segmented and scored against its boxes.
//! let frame = simulate_frame(&SceneConfig::default(), &Sensor::hdl64e(), 7);
//! let truth = GroundTruth::compute(&frame.scan.cloud, &frame.labels, &frame.calib);
//! let fg = truth.foreground(&frame.scan.cloud)?;
//! let xyz = fg.cloud.xyz_vec();
//! let seg = segment(&xyz, &mut GeometricScorer::default(), &SegmentOptions::default())?;
//! assert_eq!(seg.labels.len(), xyz.len());
//! let outcomes = evaluate(&seg.labels, &xyz, &GtObject::from_truth(&fg.truth), OverlapPolicy::SkipObject)?;
//! let table = ErrorTable::from_outcomes(&outcomes);
//! assert!(table.all.objects > 0);
//! # Ok::<(), ptseg_rs::Error>(())
//! ```

pub mod cloud;
pub mod error;
pub mod parallel;
pub mod rng;
pub mod tree;

// --- KITTI I/O and ground truth -------------------------------------------
pub mod groundtruth;
pub mod kitti;
pub use groundtruth::{Foreground, GroundTruth};
pub use kitti::{Calib, CalibLayout, Frame, KittiDataset, KittiTrackingDataset, Label};

// --- Euclidean-clustering hierarchy ---------------------------------------
pub mod cluster;
pub mod hierarchy;
pub use cluster::{euclidean_clusters, ClusterMethod};
pub use hierarchy::{Hierarchy, HierarchyBuilder, DEFAULT_EPS};

// --- scoring and search ---------------------------------------------------
pub mod features;
pub mod score;
pub mod search;
pub mod segment;
pub mod segmentation;
pub use features::{FeatureConfig, Features};
pub use score::{GeometricScorer, Objectness};
pub use search::{Cut, Objective};
pub use segment::{segment, segment_tree, SegmentOptions};
pub use segmentation::{SearchStats, Segmentation};

// --- evaluation --------------------------------------------------------------
pub mod eval;

// --- pictures ----------------------------------------------------------------
pub mod render;

// --- simulator ---------------------------------------------------------------
pub mod sim;

// --- raw scans ---------------------------------------------------------------
pub mod boxes;
pub mod formats;
pub mod ground;
pub mod prepare;
pub use boxes::{describe, describe_segments, Aabb, BoxMethod, OrientedBox, SegmentGeometry};
pub use formats::{read_points, write_points, RawCloud, WriteOptions};
pub use ground::{remove_ground, GroundConfig, GroundModel, GroundSegmentation};
pub use prepare::{prepare_scan, Crop, PreparedScan, ScanOptions, StageCounts, CROPPED_LABEL, GROUND_LABEL};

#[cfg(feature = "python")]
mod python;

pub use cloud::PointCloud;
pub use error::{Error, Result};
pub use rng::Rng;
pub use tree::{Node, NodeId, Tree};
