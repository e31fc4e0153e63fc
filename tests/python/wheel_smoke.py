"""Smoke test of an installed ptseg_rs, run by the interpreter it is installed in.

    python tests/python/wheel_smoke.py [--version 0.1.0]

Checks that the extension module is the stable-ABI build, segments a simulated
scene with the embedded model and a whole simulated sweep with the embedded
sweep model, and checks that every point gets a label. Prints one JSON line.
Used by tests/python/test_wheel.py (one fresh venv per CPython) and by the
release workflow's test jobs; run it from outside the repository's root so the
installed package is the one imported.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
from pathlib import Path

import numpy as np
import onnxruntime

import ptseg_rs
from ptseg_rs import _ptseg_rs


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--version", help="the version the installed package must report")
    parser.add_argument("--seed", type=int, default=3)
    args = parser.parse_args()

    ext = Path(_ptseg_rs.__file__ or "")
    # abi3 builds are named _ptseg_rs.abi3.so on Linux and macOS; Windows has
    # no ABI tag in the name (_ptseg_rs.pyd), the wheel's tag says abi3.
    if ext.suffix != ".pyd" and not ext.name.endswith(".abi3.so"):
        raise SystemExit(f"not a stable-ABI extension: {ext}")
    if "site-packages" not in ext.parts:
        raise SystemExit(f"ptseg_rs imported from {ext}, not from an installed wheel")
    if args.version is not None and ptseg_rs.__version__ != args.version:
        raise SystemExit(f"installed version {ptseg_rs.__version__}, expected {args.version}")

    frame = ptseg_rs.simulate(args.seed)
    fg, truth, _ = ptseg_rs.ground_truth(frame.points, frame.labels, frame.calib).foreground()
    seg = ptseg_rs.segment(fg)  # model=None: the embedded default.onnx
    labels = np.asarray(seg.labels)
    n = len(fg)
    if n == 0 or labels.shape != (n,) or labels.min() < 0 or labels.max() != len(seg.segments) - 1:
        raise SystemExit(f"labels do not cover the {n} points: shape {labels.shape}")
    members = np.sort(np.concatenate(seg.segments))
    if not np.array_equal(members, np.arange(n)):
        raise SystemExit("segments are not a partition of the points")
    for k, idx in enumerate(seg.segments):
        if not (labels[idx] == k).all():
            raise SystemExit(f"segment {k} disagrees with the labels")
    table = ptseg_rs.error_table(truth, seg.labels).all

    scan = ptseg_rs.segment_scan(frame.points)  # the embedded sweep.onnx
    scan_labels = np.asarray(scan.labels)
    if scan_labels.shape != (len(frame.points),) or scan_labels.min() < ptseg_rs.CROPPED_LABEL:
        raise SystemExit("segment_scan left points without a label")

    print(
        json.dumps(
            {
                "python": platform.python_version(),
                "extension": ext.name,
                "ptseg_rs": ptseg_rs.__version__,
                "numpy": np.__version__,
                "onnxruntime": onnxruntime.__version__,
                "points": n,
                "segments": len(seg.segments),
                "total_error": table["total"],
                "scan_points": len(frame.points),
                "scan_segments": len(scan.segments),
            }
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
