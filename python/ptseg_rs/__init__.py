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

# --- scoring and search ------------------------------------------------------

# --- evaluation, simulator, pictures ----------------------------------------
from ._ptseg_rs import (
    ErrorTable,
    SimulatedFrame,
    error_table,
    evaluate_objects,
    render_bev_image,
    simulate,
    simulate_dataset,
    write_png,
)

# --- raw scans ---------------------------------------------------------------
from ._ptseg_rs import (
    CROPPED_LABEL,
    GROUND_LABEL,
    GroundResult,
    PreparedScan,
    SegmentGeometry,
    crop_mask,
    prepare_scan,
    read_points,
    remove_ground,
    segment_geometry,
    write_points,
)
from .scan import ScanSegmentation, segment_scan  # noqa: E402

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
    # --- scoring and search
    # --- evaluation, simulator, pictures
    "ErrorTable",
    "SimulatedFrame",
    "error_table",
    "evaluate_objects",
    "render_bev_image",
    "simulate",
    "simulate_dataset",
    "write_png",
    # --- raw scans
    "CROPPED_LABEL",
    "GROUND_LABEL",
    "GroundResult",
    "PreparedScan",
    "ScanSegmentation",
    "SegmentGeometry",
    "crop_mask",
    "prepare_scan",
    "read_points",
    "remove_ground",
    "segment_geometry",
    "segment_scan",
    "write_points",
]
