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

pub mod error;
pub mod cloud;
pub mod rng;
pub mod parallel;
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
pub mod sampling;
pub mod score;
pub mod search;
pub mod segmentation;
pub mod segment;
pub use features::{FeatureConfig, Features};
pub use sampling::{SaLevel, SamplingConfig};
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

#[cfg(feature = "python")]
mod python;

pub use cloud::PointCloud;
pub use error::{Error, Result};
pub use rng::Rng;
pub use tree::{Node, NodeId, Tree};
