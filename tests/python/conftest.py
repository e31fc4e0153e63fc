"""Shared fixtures: the real KITTI frames in ../shared, skipped with a reason where absent."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SHARED = Path(os.environ.get("PTSEG_SHARED", ROOT.parent / "shared"))
KITTI_FRAMES = ["000000", "000001", "000002", "000007", "000010", "000021", "000114", "004139"]
#: CI sets it where ../shared is present: a missing folder then fails the
#: tests that need it instead of skipping them.
REQUIRE_DATA = os.environ.get("PTSEG_REQUIRE_DATA") == "1"


def shared_or_skip(d: Path, what: str) -> Path:
    """`d` when it exists; else a skip naming it, or a failure under
    ``PTSEG_REQUIRE_DATA=1``."""
    if d.is_dir():
        return d
    if REQUIRE_DATA:
        pytest.fail(f"{what} not found at {d} and PTSEG_REQUIRE_DATA=1")
    pytest.skip(f"{what} not found at {d}")


@pytest.fixture(scope="session")
def kitti_dir() -> Path:
    """`../shared/data/kitti/training` (see `shared_or_skip`)."""
    return shared_or_skip(SHARED / "data" / "kitti" / "training", "real KITTI frames")


@pytest.fixture(scope="session")
def tracking_dir() -> Path:
    """`../shared/data/kitti_tracking/training` (see `shared_or_skip`)."""
    return shared_or_skip(SHARED / "data" / "kitti_tracking" / "training", "KITTI tracking sequence")
