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
//! use ptseg_rs::eval::{evaluate, ErrorTable, GroundTruth, GtObject, OverlapPolicy};
//! use ptseg_rs::sim::{simulate_frame, SceneConfig, Sensor};
//! use ptseg_rs::{segment, GeometricScorer, SegmentOptions};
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
//!
//! ## Reading a file
//!
//! [`read_points`] reads KITTI `.bin`, `.npy`, PCD, PLY and LAS/LAZ into a
//! [`RawCloud`] (f64 coordinates, every row kept in file order; rows with a
//! NaN or infinite coordinate are marked invalid, not dropped);
//! [`read_bin`] reads a KITTI scan as a [`PointCloud`] (f32).
//!
//! ```
//! use ptseg_rs::{read_points, write_points, RawCloud, WriteOptions};
//!
//! let dir = std::env::temp_dir().join(format!("ptseg-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let path = dir.join("two.pcd");
//! let cloud = RawCloud::new(vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]], Some(vec![0.5, 0.25]));
//! write_points(&path, &cloud, WriteOptions::default())?;
//! let back = read_points(&path)?;
//! assert_eq!(back.xyz, cloud.xyz);
//! assert_eq!(back.intensity, cloud.intensity);
//! # std::fs::remove_dir_all(&dir).unwrap();
//! # Ok::<(), ptseg_rs::Error>(())
//! ```
//!
//! ## A custom objectness
//!
//! Any [`Objectness`] scores the tree's candidate segments: a batch of
//! preprocessed segments in ([`Features`]: centred, rotated, resampled
//! points, and each segment's size and centroid), one score in `[0, 1]` per
//! item out. A closure works too.
//!
//! ```
//! use ptseg_rs::{segment, Features, Objectness, Objective, Result, SegmentOptions};
//!
//! /// Prefers segments of about `target` points.
//! struct SizePrior {
//!     target: f32,
//! }
//!
//! impl Objectness for SizePrior {
//!     fn score(&mut self, batch: &Features) -> Result<Vec<f32>> {
//!         // One item per vote of every segment; counts are per segment.
//!         let per_segment = batch.counts.iter().map(|&n| {
//!             let r = n as f32 / self.target;
//!             (r.min(1.0 / r)).clamp(0.0, 1.0)
//!         });
//!         Ok(per_segment.flat_map(|s| std::iter::repeat_n(s, batch.votes)).collect())
//!     }
//! }
//!
//! // Two blobs of 20 points, 5 m apart: the best cut keeps each whole.
//! let xyz: Vec<[f32; 3]> = (0..40)
//!     .map(|i| [if i < 20 { 0.0 } else { 5.0 } + 0.01 * (i % 20) as f32, 0.0, 0.0])
//!     .collect();
//! let options = SegmentOptions { objective: Objective::Min, ..SegmentOptions::default() };
//! let seg = segment(&xyz, &mut SizePrior { target: 20.0 }, &options)?;
//! assert_eq!(seg.nodes.len(), 2);
//! # Ok::<(), ptseg_rs::Error>(())
//! ```
//!
//! ## A whole sweep
//!
//! [`segment_scan`] takes a raw sweep: re-centring, crops, ground removal,
//! then the search on what is left, then settling (the lowest layer of the
//! segments the search calls background goes to the ground, [`Settle`]);
//! every input point gets a label ([`GROUND_LABEL`], [`CROPPED_LABEL`],
//! [`INVALID_LABEL`] or a segment).
//! With the `onnx` feature, `OnnxScorer::embedded_sweep()` is the embedded
//! sweep model that Python's `segment_scan` uses by default.
//!
//! ```
//! use ptseg_rs::sim::{simulate_frame, SceneConfig, Sensor};
//! use ptseg_rs::{segment_scan, GeometricScorer, GroundConfig, RawCloud, ScanOptions, SegmentOptions, GROUND_LABEL};
//!
//! let frame = simulate_frame(&SceneConfig { clutter: true, ..SceneConfig::default() }, &Sensor::hdl64e(), 3);
//! let sweep = RawCloud::from_cloud(&frame.scan.cloud);
//! let options = ScanOptions { ground: Some(GroundConfig::default()), ..ScanOptions::default() };
//! let seg = segment_scan(&sweep, &mut GeometricScorer::default(), &options, &SegmentOptions::default())?;
//! assert_eq!(seg.labels.len(), sweep.len());
//! assert!(seg.labels.iter().any(|&l| l == GROUND_LABEL));
//! let c = seg.prepared.counts;
//! println!("{} segments, {} ground points, {} settled", seg.len(), c.ground, c.settled);
//! # Ok::<(), ptseg_rs::Error>(())
//! ```
//!
//! ## The crate's plan
//!
//! The modules follow the data flow (see `ARCHITECTURE.md`): `io` reads
//! and writes files, `scan` turns a whole sweep into a cloud to segment
//! (crops, ground) and describes the result, `segment` is the paper's
//! pipeline (hierarchy, tree, preprocessing, scoring, search). Their items
//! are re-exported here, flat, and have no other public path. The
//! evaluation protocol ([`eval`]), the simulator ([`sim`]) and the pictures
//! ([`render`]) are namespaces of their own.

mod cloud;
mod defaults;
mod error;
mod grid;
mod interrupt;
mod io;
mod limits;
mod parallel;
mod rng;
mod scan;
mod segment;

pub mod eval;
pub mod render;
pub mod sim;

#[cfg(any(test, feature = "test-utils"))]
pub mod testing;

#[cfg(feature = "python")]
mod python;

// --- core types ---------------------------------------------------------------
pub use cloud::{check_finite, PointCloud, FIELDS};
pub use defaults::{
    DEFAULT_EPS, DEFAULT_MIN_POINTS, DEFAULT_NUM_POINTS, DEFAULT_Z_SCALE, REATTACH_FLOOR_HEIGHT, REATTACH_FLOOR_RADIUS,
    REATTACH_HEIGHT, REATTACH_RADIUS, SWEEP_BASE_GLUE, SWEEP_BASE_HEIGHT, SWEEP_BASE_RADIUS, SWEEP_EPS,
    SWEEP_FRAGMENT_RADIUS, SWEEP_MAX_EXTENT, SWEEP_MAX_HEIGHT, SWEEP_MIN_POINTS, SWEEP_OBJECTIVE, SWEEP_SEGMENT_COST,
    SWEEP_SETTLE_EXTENT, SWEEP_SETTLE_HEIGHT, SWEEP_SETTLE_SCORE, SWEEP_SHARE_RATIO, SWEEP_Z_SCALE,
};
pub use error::{Error, Result};
pub use interrupt::{check as check_interrupt, with_hook as with_interrupt_hook};
pub use limits::{available_memory, MAX_BATCH_FLOATS, MAX_NUM_POINTS, MAX_VOTES, SCORER_BATCH_FLOATS};
pub use parallel::{mark_forked, num_threads, NUM_THREADS_ENV};
pub use rng::Rng;

// --- io: KITTI files and point-cloud formats ---------------------------------
pub use io::formats::{
    npy_bytes, parse_npy, parse_pcd, parse_ply, pcd_bytes, ply_bytes, read_fields, read_points, write_npy, write_pcd,
    write_ply, write_points, write_points_with, Column, Field, PointFields, RawCloud, WriteOptions,
};
#[cfg(feature = "las")]
pub use io::formats::{read_las, write_las};
pub use io::kitti::{
    apply_transform, bin_bytes, format_calib, format_label, format_labels, format_tracking_label,
    format_tracking_labels, parse_calib, parse_labels, parse_tracking_labels, read_bin, read_bin_bytes, read_calib,
    read_labels, read_tracking_labels, write_bin, write_calib, write_labels, write_tracking_labels, Calib, CalibLayout,
    Frame, KittiDataset, KittiTrackingDataset, Label, DONTCARE, POINT_BYTES,
};

pub use io::semantic::{
    check_classes as check_semantic_classes, pack_semantic, parse_semantic_labels, read_semantic_labels,
    semantic_class_name, semantic_label_bytes, thing_class, unpack_semantic, write_semantic_labels,
    SEMANTIC_KITTI_CLASSES, SEMANTIC_LABEL_BYTES, THING_CLASSES,
};

// --- scan: whole sweeps ------------------------------------------------------
pub use scan::boxes::{
    convex_hull, describe, describe_segments, min_area_rect, Aabb, BoxMethod, OrientedBox, SegmentGeometry,
    LSHAPE_MAX_POINTS,
};
pub use scan::ground::{
    fit_ground, remove_ground, BinStatus, GroundBin, GroundConfig, GroundModel, GroundSegmentation, Plane,
};
pub use scan::prepare::{
    default_origin, prepare_scan, prepare_scan_f32, segment_scan, Crop, PrepareTimes, PreparedScan, ScanOptions,
    ScanSegmentation, StageCounts, CROPPED_LABEL, GROUND_LABEL, INVALID_LABEL, SENSOR_FRAME_RADIUS,
};
pub use scan::reattach::{reattach_ground, reattach_ground_with, Reattach, FLOOR_CELL};
pub use scan::sensor_height::{estimate_sensor_height, SensorHeightEstimate};
pub use scan::settle::{settle_points, surface_heights, Settle, SURFACE_CELL, SURFACE_MIN_POINTS, SURFACE_WINDOW};

// --- segment: hierarchy, tree, scoring, search --------------------------------
pub use segment::cluster::{euclidean_clusters, euclidean_clusters_with, ClusterMethod};
pub use segment::features::{preprocess, FeatureConfig, Features};
pub use segment::hierarchy::{Hierarchy, HierarchyBuilder};
pub use segment::pipeline::{segment, segment_tree, segment_with_heights, segment_with_hierarchy, SegmentOptions};
pub use segment::sampling::{
    ball_query, farthest_point_sample, sample_batch, sample_item, SaLevel, SampledBatch, SamplingConfig,
};
pub use segment::score::{check_scores, GeometricScorer, Objectness, SizeTemplate};
#[cfg(feature = "onnx")]
pub use segment::score::{
    onnxruntime_candidates, EmbeddedModel, OnnxOptions, OnnxScorer, DEFAULT_CHUNK, ORT_DYLIB_ENV,
};
pub use segment::search::{
    mean_score, search, search_avg, search_avg_exact, search_min, search_min_lazy, search_min_unpruned, search_sum,
    search_sum_cost, search_with_cost, Cut, MinStats, Objective,
};
pub use segment::segmentation::{SearchStats, Segmentation, NOISE_LABEL, NOISE_POINT};
pub use segment::tree::{Node, NodeId, Tree};
