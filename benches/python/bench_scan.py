"""`segment_scan` speed on the shared raw KITTI sweeps with the embedded sweep
model: per frame, the median of `--repeat` runs and its stage split
(prepare = re-centring, crops and ground removal; then the search's
hierarchy, preprocessing, scoring = sampling indices + onnxruntime, and
search), then the median over frames.

    .venv/bin/python benches/python/bench_scan.py [--kitti DIR] [--repeat N]
        [--objective avg] [--model PATH] [--spin] [--threads N]

`--spin` lets onnxruntime's idle threads busy-wait (off by default; see
`OnnxScorer`), `--threads` sets its intra-op threads.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import ptseg_rs
from ptseg_rs.models import default_model_path

ROOT = Path(__file__).resolve().parents[2]
STAGES = ("prepare_s", "hierarchy_s", "preprocess_s", "scoring_s", "search_s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kitti", default=str(ROOT.parent / "shared" / "data" / "kitti" / "training"))
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--objective", default="avg")
    ap.add_argument("--model", default=None, help="an .onnx model (default: the embedded sweep model)")
    ap.add_argument("--spin", action="store_true")
    ap.add_argument("--threads", type=int, default=None)
    args = ap.parse_args()
    kitti = Path(args.kitti)
    if not kitti.is_dir():
        print(f"SKIPPED: {kitti} not found")
        return
    path = args.model or default_model_path("sweep")
    model = ptseg_rs.OnnxScorer(path, threads=args.threads, spin=args.spin)
    print(
        f"model {Path(path).name}, objective {args.objective}, spin {args.spin}, threads {args.threads}, "
        f"{os.cpu_count()} CPUs, load {os.getloadavg()[0]:.1f}"
    )
    medians = []
    for frame in ptseg_rs.KittiDataset(kitti):
        pts = frame.points
        ptseg_rs.segment_scan(pts, model, objective=args.objective)  # warm-up
        runs = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            res = ptseg_rs.segment_scan(pts, model, objective=args.objective)
            runs.append((time.perf_counter() - t0, res.stats))
        runs.sort(key=lambda r: r[0])
        wall, stats = runs[len(runs) // 2]
        medians.append(wall)
        split = ", ".join(f"{k[:-2]} {stats[k] * 1e3:.1f}" for k in STAGES)
        print(
            f"{frame.id}: {stats['input']} points, {stats['kept']} kept, {stats['scorer_items']} scored; "
            f"median {wall * 1e3:.1f} ms ({split} ms)",
            flush=True,
        )
    median = statistics.median(medians) * 1e3
    print(f"median over {len(medians)} frames: {median:.1f} ms, load {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
