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
    InvalidArgumentError,
    ModelError,
    NonFiniteError,
    ParseError,
    PtsegError,
    ScorerError,
    num_threads,
)

__version__: str = _ptseg_rs.__version__

# Rayon's pool does not survive fork(); children of a fork run serially.
if hasattr(_os, "register_at_fork"):
    _os.register_at_fork(after_in_child=_ptseg_rs._after_fork_in_child)

# --- KITTI I/O and ground truth ---------------------------------------------
from ._ptseg_rs import (
    Calib,
    Frame,
    GroundTruth,
    KittiDataset,
    KittiTrackingDataset,
    Label,
    ground_truth,
    read_bin,
    read_bin_bytes,
    read_calib,
    read_label,
    read_tracking_label,
    write_bin,
    write_calib,
    write_label,
    write_tracking_label,
)

# --- Euclidean-clustering hierarchy -----------------------------------------
from ._ptseg_rs import Hierarchy, build_hierarchy, euclidean_clusters  # noqa: E402

# --- scoring and search ------------------------------------------------------
from ._ptseg_rs import Segmentation, preprocess, sampling_indices  # noqa: E402
from .onnx import OnnxScorer  # noqa: E402
from .segment import OBJECTIVES, segment  # noqa: E402

# --- evaluation, simulator, pictures ----------------------------------------
from ._ptseg_rs import (
    APAccumulator,
    ErrorTable,
    SimulatedFrame,
    error_table,
    evaluate_objects,
    node_objectness,
    oracle_table,
    search_scores,
    worst_case_iou,
    render_bev_image,
    simulate,
    simulate_dataset,
    write_png,
)

__all__ = [
    "InvalidArgumentError",
    "ModelError",
    "NonFiniteError",
    "ParseError",
    "PtsegError",
    "ScorerError",
    "__version__",
    "num_threads",
    # --- KITTI I/O and ground truth
    "Calib",
    "Frame",
    "GroundTruth",
    "KittiDataset",
    "KittiTrackingDataset",
    "Label",
    "ground_truth",
    "read_bin",
    "read_bin_bytes",
    "read_calib",
    "read_label",
    "read_tracking_label",
    "write_bin",
    "write_calib",
    "write_label",
    "write_tracking_label",
    # --- Euclidean-clustering hierarchy
    "Hierarchy",
    "build_hierarchy",
    "euclidean_clusters",
    # --- scoring and search
    # --- evaluation, simulator, pictures
    "APAccumulator",
    "ErrorTable",
    "node_objectness",
    "oracle_table",
    "search_scores",
    "worst_case_iou",
    "SimulatedFrame",
    "error_table",
    "evaluate_objects",
    "render_bev_image",
    "simulate",
    "simulate_dataset",
    "write_png",
    "OBJECTIVES",
    "OnnxScorer",
    "Segmentation",
    "preprocess",
    "sampling_indices",
    "segment",
]
