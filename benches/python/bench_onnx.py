"""The Rust `OnnxScorer` beside Python's on the shared KITTI frames: per
frame, the median of `--repeat` runs of the whole call (`segment_scan` of
the raw sweep with the embedded sweep model, or with `--foreground`
`segment` of the points in the boxes with default.onnx) and of its scoring
stage (sampling indices + ONNX Runtime, as the pipeline times the scorer),
for the Python package and for the Rust example `segment_kitti`.

    .venv/bin/python benches/python/bench_onnx.py [--kitti DIR] [--repeat N]
        [--foreground] [--threads N] [--example PATH] [--profile dev-python]

Both sides load the same ONNX Runtime library (this interpreter's
onnxruntime) and run the same Rust core: compare like builds (`make dev`
and the default profile `dev-python`, or `make install` and `--profile
release`). Frames alternate between the two sides, so a change in the
machine's load hits both.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
FRAMES = ["000000", "000001", "000002", "000007", "000010", "000021", "000114", "004139"]


def build_example(profile: str) -> Path:
    cmd = ["cargo", "build", "--profile", profile, "--features", "onnx", "--example", "segment_kitti"]
    out = subprocess.run([*cmd, "--message-format", "json"], cwd=ROOT, capture_output=True, text=True, check=True)
    for line in out.stdout.splitlines():
        msg = json.loads(line)
        if msg.get("reason") == "compiler-artifact" and msg.get("executable"):
            if msg["target"]["name"] == "segment_kitti":
                return Path(msg["executable"])
    raise SystemExit("cargo built no segment_kitti executable")


def onnxruntime_library() -> str:
    import onnxruntime

    capi = Path(onnxruntime.__file__).parent / "capi"
    return str(sorted(p for p in capi.iterdir() if p.name.startswith("libonnxruntime."))[0])


def python_frame(kitti: Path, frame: str, foreground: bool, repeat: int) -> tuple[float, float, int]:
    import ptseg_rs

    points = ptseg_rs.read_bin(kitti / "velodyne" / f"{frame}.bin")
    if foreground:
        labels = ptseg_rs.read_label(kitti / "label_2" / f"{frame}.txt")
        calib = ptseg_rs.read_calib(kitti / "calib" / f"{frame}.txt")
        points = ptseg_rs.ground_truth(points, labels, calib).foreground()[0]
        run = ptseg_rs.segment
    else:
        run = ptseg_rs.segment_scan
    run(points)  # warm-up: the model loads once per process
    total, scoring = [], []
    for _ in range(repeat):
        t = time.perf_counter()
        seg = run(points)
        total.append(time.perf_counter() - t)
        scoring.append(seg.stats["scoring_s"])
    return statistics.median(total) * 1e3, statistics.median(scoring) * 1e3, len(seg.segments)


def rust_frame(example: Path, kitti: Path, frame: str, foreground: bool, repeat: int) -> tuple[float, float, int]:
    args = [str(example), str(kitti / "velodyne" / f"{frame}.bin"), "--quiet", "--repeat", str(repeat + 1)]
    env = {**os.environ, "ORT_DYLIB_PATH": onnxruntime_library()}
    out = subprocess.run(args + (["--foreground"] if foreground else []), env=env, capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(out.stderr)
    m = re.search(r"(\d+) segments;.*; ([\d.]+) ms per run, scoring ([\d.]+) ms", out.stdout)
    if m is None:
        raise SystemExit(f"unexpected output: {out.stdout}")
    return float(m.group(2)), float(m.group(3)), int(m.group(1))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    shared = Path(os.environ.get("PTSEG_SHARED", ROOT.parent / "shared"))
    ap.add_argument("--kitti", default=str(shared / "data" / "kitti" / "training"))
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--foreground", action="store_true", help="segment the points in the boxes with default.onnx")
    ap.add_argument("--threads", type=int, default=None, help="PTSEG_NUM_THREADS for both sides")
    ap.add_argument("--example", default=None, help="a built segment_kitti (default: cargo builds it)")
    ap.add_argument("--profile", default="dev-python", help="cargo profile of the example")
    args = ap.parse_args()
    kitti = Path(args.kitti)
    if not kitti.is_dir():
        print(f"SKIPPED: {kitti} not found")
        return 0
    if args.threads is not None:
        # Before ptseg_rs is imported: its thread pool reads it once.
        os.environ["PTSEG_NUM_THREADS"] = str(args.threads)
    example = Path(args.example) if args.example else build_example(args.profile)
    what = "segment, foreground, default.onnx" if args.foreground else "segment_scan, raw sweep, sweep.onnx"
    load = os.getloadavg()[0]
    print(f"{what}; threads {os.environ.get('PTSEG_NUM_THREADS', 'default')}; median of {args.repeat} runs")
    print("| frame | segments | Python total ms | Rust total ms | Python scoring ms | Rust scoring ms |")
    print("|---|---|---|---|---|---|")
    rows = []
    for frame in FRAMES:
        py = python_frame(kitti, frame, args.foreground, args.repeat)
        rs = rust_frame(example, kitti, frame, args.foreground, args.repeat)
        if py[2] != rs[2]:
            print(f"note: {frame}: Python found {py[2]} segments, Rust {rs[2]}", file=sys.stderr)
        rows.append((py, rs))
        print(f"| {frame} | {py[2]} | {py[0]:.1f} | {rs[0]:.1f} | {py[1]:.1f} | {rs[1]:.1f} |", flush=True)
    med = [statistics.median(r[s][k] for r in rows) for s in (0, 1) for k in (0, 1)]
    print(
        f"| median over frames | | {med[0]:.1f} | {med[2]:.1f} | {med[1]:.1f} | {med[3]:.1f} |\n"
        f"load average {load:.1f} at the start, {os.getloadavg()[0]:.1f} at the end"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
