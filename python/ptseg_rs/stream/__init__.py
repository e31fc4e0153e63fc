"""Whole datasets and recordings as streams of frames.

Sources (KITTI object folders, split files, tracking sequences, cloud files,
ROS 1 / ROS 2 bags and MCAP files) yield frames lazily; an engine (`local`,
or `ray` for a Ray cluster) runs a per-frame function over them and streams
results back in input order; `FrameStore` writes each frame's outputs
atomically and lets a re-run skip frames whose input, options and outputs
are unchanged. `ptseg segment`, `eval` and `simulate` are built on it.
"""

from __future__ import annotations

from typing import Any

from .bags import BagSource, BagWriter, SegmentedBagWriter, pointcloud2_to_array, write_bag
from .engines import LocalEngine, RayEngine, Result, make_engine
from .frames import FrameRef, FrameSource, LoadedFrame
from .outputs import FrameStore, atomic_write, options_digest
from .runner import RunSummary, run_frames
from .sources import CloudFilesSource, KittiObjectSource, KittiTrackingSource, SemanticKittiSource, open_source
from .tasks import EvalOptions, EvalStats, EvalTask, EvalTotals, SegmentTask, SegmentTaskOptions, SimItem, SimulateTask

__all__ = [
    "BagSource",
    "BagWriter",
    "CloudFilesSource",
    "EvalOptions",
    "EvalStats",
    "EvalTask",
    "EvalTotals",
    "FrameRef",
    "FrameSource",
    "FrameStore",
    "KittiObjectSource",
    "KittiTrackingSource",
    "LoadedFrame",
    "LocalEngine",
    "RayEngine",
    "Result",
    "RunSummary",
    "SegmentedBagWriter",
    "SemanticKittiSource",
    "SegmentTaskOptions",
    "SegmentTask",
    "SimItem",
    "SimulateTask",
    "atomic_write",
    "make_engine",
    "open_source",
    "options_digest",
    "pointcloud2_to_array",
    "run_frames",
    "write_bag",
]


def __getattr__(name: str) -> Any:
    # The old name of `SegmentTaskOptions`, kept for one release.
    if name == "SegmentOptions":
        from . import tasks

        return tasks.__getattr__(name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
