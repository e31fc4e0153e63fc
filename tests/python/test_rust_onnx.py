"""The Rust example `segment_kitti` (feature `onnx`) against the Python
package on the 8 shared KITTI frames: with the embedded models, Rust's
`OnnxScorer` and Python's give the same segments.

The example is built by cargo (profile `dev-python`, which `make dev`
keeps warm) unless ``PTSEG_RUST_EXAMPLE`` names a built one; without cargo
the tests skip. Both sides run the same ONNX Runtime library: the one of
the ``onnxruntime`` imported here.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import KITTI_FRAMES, ROOT

import ptseg_rs


@pytest.fixture(scope="module")
def example() -> Path:
    given = os.environ.get("PTSEG_RUST_EXAMPLE")
    if given:
        return Path(given)
    if shutil.which("cargo") is None:
        pytest.skip("cargo not found: the Rust example cannot be built")
    cmd = ["cargo", "build", "--profile", "dev-python", "--features", "onnx", "--example", "segment_kitti"]
    out = subprocess.run([*cmd, "--message-format", "json"], cwd=ROOT, capture_output=True, text=True, check=False)
    if out.returncode != 0:
        pytest.fail(f"{' '.join(cmd)} failed:\n{out.stderr[-3000:]}")
    for line in out.stdout.splitlines():
        msg = json.loads(line)
        if (
            msg.get("reason") == "compiler-artifact"
            and msg.get("executable")
            and msg["target"]["name"] == "segment_kitti"
        ):
            return Path(msg["executable"])
    pytest.fail("cargo built no segment_kitti executable")


def _onnxruntime_library() -> str:
    import onnxruntime

    capi = Path(onnxruntime.__file__).parent / "capi"
    libs = sorted(p for p in capi.iterdir() if p.name.startswith("libonnxruntime.") or p.name == "onnxruntime.dll")
    if not libs:
        pytest.skip(f"no ONNX Runtime library in {capi}")
    return str(libs[0])


def _rust_labels(example: Path, tmp_path: Path, args: list[str]) -> np.ndarray:
    out = tmp_path / "labels.txt"
    env = {**os.environ, "ORT_DYLIB_PATH": _onnxruntime_library()}
    run = subprocess.run(
        [str(example), *args, "--quiet", "--labels", str(out)], env=env, capture_output=True, text=True, check=False
    )
    assert run.returncode == 0, run.stderr
    return np.loadtxt(out, dtype=np.int64, ndmin=1)


def _same_up_to_renumbering(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal partitions with the special labels (< 0) equal as they are."""
    if a.shape != b.shape or not np.array_equal(a < 0, b < 0) or not np.array_equal(a[a < 0], b[b < 0]):
        return False
    pairs = np.unique(np.stack([a[a >= 0], b[b >= 0]]), axis=1)
    return len(np.unique(pairs[0])) == len(np.unique(pairs[1])) == pairs.shape[1]


@pytest.mark.parametrize("frame", KITTI_FRAMES)
def test_sweep_segments_equal_python(example: Path, kitti_dir: Path, tmp_path: Path, frame: str) -> None:
    path = kitti_dir / "velodyne" / f"{frame}.bin"
    py = ptseg_rs.segment_scan(ptseg_rs.read_bin(path))
    rust = _rust_labels(example, tmp_path, [str(path)])
    assert _same_up_to_renumbering(py.labels, rust), f"{frame}: {np.sum(py.labels != rust)} labels differ"


@pytest.mark.parametrize("frame", KITTI_FRAMES)
def test_foreground_segments_equal_python(example: Path, kitti_dir: Path, tmp_path: Path, frame: str) -> None:
    points = ptseg_rs.read_bin(kitti_dir / "velodyne" / f"{frame}.bin")
    labels = ptseg_rs.read_label(kitti_dir / "label_2" / f"{frame}.txt")
    calib = ptseg_rs.read_calib(kitti_dir / "calib" / f"{frame}.txt")
    fg = ptseg_rs.ground_truth(points, labels, calib).foreground()[0]
    py = np.asarray(ptseg_rs.segment(fg).labels, dtype=np.int64)
    rust = _rust_labels(example, tmp_path, [str(kitti_dir / "velodyne" / f"{frame}.bin"), "--foreground"])
    assert _same_up_to_renumbering(py, rust), f"{frame}: {np.sum(py != rust)} labels differ"


def test_renumbering_check() -> None:
    a = np.array([0, 0, 1, -1, 2])
    assert _same_up_to_renumbering(a, np.array([2, 2, 0, -1, 1]))
    assert not _same_up_to_renumbering(a, np.array([0, 0, 0, -1, 2]))
    assert not _same_up_to_renumbering(a, np.array([0, 0, 1, -2, 2]))
