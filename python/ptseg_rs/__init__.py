"""ptseg_rs: learning to optimally segment LiDAR point clouds.

Class-agnostic instance segmentation after Hu, Held and Ramanan (RA-L 2020):
a Euclidean-clustering hierarchy proposes nested segments, an objectness
model scores them, and a tree search returns the segmentation with the best
worst-case (provably optimal) or average score. The heavy lifting is Rust;
this package is its Python face.
"""

from __future__ import annotations

import os as _os

from . import _ptseg_rs
from ._ptseg_rs import (
    CROPPED_LABEL,
    GROUND_LABEL,
    APAccumulator,
    Calib,
    ErrorTable,
    Frame,
    GroundResult,
    GroundTruth,
    Hierarchy,
    InvalidArgumentError,
    KittiDataset,
    KittiTrackingDataset,
    Label,
    ModelError,
    NonFiniteError,
    ParseError,
    PreparedScan,
    PtsegError,
    ScorerError,
    Segmentation,
    SegmentGeometry,
    SimulatedFrame,
    build_hierarchy,
    crop_mask,
    detection_labels,
    error_table,
    euclidean_clusters,
    evaluate_objects,
    frame_seed,
    ground_truth,
    node_objectness,
    num_threads,
    oracle_table,
    prepare_scan,
    preprocess,
    read_bin,
    read_bin_bytes,
    read_calib,
    read_label,
    read_points,
    read_tracking_label,
    remove_ground,
    render_bev_image,
    sampling_indices,
    search_scores,
    segment_geometry,
    simulate,
    simulate_dataset,
    worst_case_iou,
    write_bin,
    write_calib,
    write_label,
    write_png,
    write_points,
    write_tracking_label,
)
from .onnx import OnnxScorer
from .scan import ScanSegmentation, segment_scan
from .segment import OBJECTIVES, segment

__version__: str = _ptseg_rs.__version__

# Rayon's pool does not survive fork(); children of a fork run serially.
if hasattr(_os, "register_at_fork"):
    _os.register_at_fork(after_in_child=_ptseg_rs._after_fork_in_child)

__all__ = [
    "CROPPED_LABEL",
    "GROUND_LABEL",
    "APAccumulator",
    "Calib",
    "ErrorTable",
    "Frame",
    "GroundResult",
    "GroundTruth",
    "Hierarchy",
    "InvalidArgumentError",
    "KittiDataset",
    "KittiTrackingDataset",
    "Label",
    "ModelError",
    "NonFiniteError",
    "OBJECTIVES",
    "OnnxScorer",
    "ParseError",
    "PreparedScan",
    "PtsegError",
    "ScanSegmentation",
    "ScorerError",
    "SegmentGeometry",
    "Segmentation",
    "SimulatedFrame",
    "__version__",
    "build_hierarchy",
    "crop_mask",
    "detection_labels",
    "error_table",
    "euclidean_clusters",
    "evaluate_objects",
    "frame_seed",
    "ground_truth",
    "node_objectness",
    "num_threads",
    "oracle_table",
    "prepare_scan",
    "preprocess",
    "read_bin",
    "read_bin_bytes",
    "read_calib",
    "read_label",
    "read_points",
    "read_tracking_label",
    "remove_ground",
    "render_bev_image",
    "sampling_indices",
    "search_scores",
    "segment",
    "segment_geometry",
    "segment_scan",
    "simulate",
    "simulate_dataset",
    "worst_case_iou",
    "write_bin",
    "write_calib",
    "write_label",
    "write_png",
    "write_points",
    "write_tracking_label",
]
