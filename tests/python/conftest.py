"""Shared fixtures: the real KITTI frames in ../shared, skipped with a reason where absent."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SHARED = Path(os.environ.get("PTSEG_SHARED", ROOT.parent / "shared"))
KITTI_FRAMES = ["000000", "000001", "000002", "000007", "000010", "000021", "000114", "004139"]


@pytest.fixture(scope="session")
def kitti_dir() -> Path:
    """`../shared/data/kitti/training`, or a skip saying it is absent."""
    d = SHARED / "data" / "kitti" / "training"
    if not d.is_dir():
        pytest.skip(f"real KITTI frames not found at {d}")
    return d


@pytest.fixture(scope="session")
def tracking_dir() -> Path:
    """`../shared/data/kitti_tracking/training`, or a skip saying it is absent."""
    d = SHARED / "data" / "kitti_tracking" / "training"
    if not d.is_dir():
        pytest.skip(f"KITTI tracking sequence not found at {d}")
    return d
