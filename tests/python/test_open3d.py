"""Labelled PCD and PLY files written by ptseg_rs, read back by Open3D's
tensor I/O (custom attributes by name). Open3D is large (~400 MB) and
needs libusb-1.0 at import: it lives in its own environment, `make
test-open3d`; elsewhere these tests skip, saying why."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import ptseg_rs

try:
    import open3d as o3d
except (ImportError, OSError) as e:  # OSError: libusb-1.0 missing
    pytest.skip(f"open3d cannot be imported ({e}); run `make test-open3d`", allow_module_level=True)


def _cloud(n: int = 300) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(5)
    pts = np.column_stack([rng.uniform(-20, 20, (n, 3)), rng.random(n)])
    return pts, rng.integers(-3, 50, n), (np.arange(n) % 64).astype(np.uint16)


@pytest.mark.parametrize(
    ("ext", "opts"),
    [
        ("pcd", {"binary": False}),
        ("pcd", {}),
        ("pcd", {"compressed": True}),
        ("ply", {"binary": False}),
        ("ply", {}),
    ],
)
def test_open3d_reads_labels(tmp_path: Path, ext: str, opts: dict[str, bool]) -> None:
    pts, labels, ring = _cloud()
    if ext == "ply":
        ring = ring.astype(np.int32)  # Open3D's PLY reader skips ushort properties
    path = tmp_path / f"l.{ext}"
    ptseg_rs.write_points(path, pts, labels=labels, fields={"ring": ring}, **opts)
    pc = o3d.t.io.read_point_cloud(str(path))
    np.testing.assert_allclose(pc.point["positions"].numpy(), pts[:, :3], rtol=1e-6, atol=1e-5)
    np.testing.assert_array_equal(pc.point["label"].numpy().reshape(-1), labels)
    np.testing.assert_array_equal(pc.point["ring"].numpy().reshape(-1), ring)
    np.testing.assert_allclose(pc.point["intensity"].numpy().reshape(-1), pts[:, 3], rtol=1e-6)
