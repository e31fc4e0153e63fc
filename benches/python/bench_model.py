"""End-to-end `segment` with the embedded default model on real foreground
frames, split into hierarchy, preprocessing, inference (sampling indices +
onnxruntime) and search; and the faithful PointNet++ MSG preset's time per
frame for comparison (needs `ptseg_training` and torch to export it).

"segment ms" is `segment(points)` as users call it, the scorer's chunks
side by side on its workers. The split comes from separate runs through a
timing wrapper that scores each batch in one onnxruntime call on one
thread, so its "total ms" is the one-call figure, not the user's.

    .venv/bin/python benches/python/bench_model.py [--kitti DIR] [--repeat N] [--faithful]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import ptseg_rs
from ptseg_rs.models import default_scorer
from ptseg_rs.onnx import OnnxScorer

ROOT = Path(__file__).resolve().parents[2]
FRAMES = ["000000", "000001", "000002", "000007", "000010", "000021", "000114", "004139"]


class Timed:
    """An OnnxScorer with the sampling and onnxruntime parts timed apart."""

    def __init__(self, scorer: OnnxScorer) -> None:
        self.s, self.num_points = scorer, scorer.num_points
        self.sampling_s = self.ort_s = 0.0

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, np.float32)
        t0 = time.perf_counter()
        feeds = {self.s._input: x}
        if self.s.sampling is not None:
            idx = ptseg_rs.sampling_indices(x, self.s.sampling)
            feeds.update((n, idx[n]) for n in self.s._index_inputs)
        t1 = time.perf_counter()
        (y,) = self.s._session.run([self.s._output], feeds)
        self.sampling_s += t1 - t0
        self.ort_s += time.perf_counter() - t1
        return np.asarray(y, np.float32).reshape(-1)


def frames(kitti: Path):
    ds = ptseg_rs.KittiDataset(kitti)
    for f in ds:
        points, _, _ = f.ground_truth().foreground()
        yield f.id, points


def bench(scorer: OnnxScorer, clouds, repeat: int, objective: str) -> list[dict]:
    rows = []
    for fid, points in clouds:
        runs = []
        for _ in range(repeat):
            t = Timed(scorer)
            t0 = time.perf_counter()
            seg = ptseg_rs.segment(points, t, objective=objective)
            wall = time.perf_counter() - t0
            st = seg.stats
            runs.append(
                dict(
                    total=wall,
                    hierarchy=st["hierarchy_s"],
                    preprocess=st["preprocess_s"],
                    sampling=t.sampling_s,
                    onnx=t.ort_s,
                    search=st["search_s"],
                    scored=st["nodes_scored"] - st["nodes_small"],
                )
            )
        med = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
        walls = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            ptseg_rs.segment(points, scorer, objective=objective)
            walls.append(time.perf_counter() - t0)
        rows.append(dict(frame=fid, points=len(points), segment=statistics.median(walls), **med))
    return rows


def show(title: str, rows: list[dict]) -> None:
    print(f"\n{title}")
    print(
        "| frame | points | segments scored | **segment ms** | total ms (one call) | hierarchy | preprocess | "
        "sampling | onnxruntime | search |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['frame']} | {r['points']} | {r['scored']:.0f} | **{r['segment'] * 1e3:.1f}** | "
            f"{r['total'] * 1e3:.1f} | "
            f"{r['hierarchy'] * 1e3:.1f} | {r['preprocess'] * 1e3:.1f} | {r['sampling'] * 1e3:.1f} | "
            f"{r['onnx'] * 1e3:.1f} | {r['search'] * 1e3:.2f} |"
        )
    seg, tot = [r["segment"] for r in rows], [r["total"] for r in rows]
    print(
        f"median over frames: segment {statistics.median(seg) * 1e3:.1f} ms, max {max(seg) * 1e3:.1f} ms; "
        f"one call per batch {statistics.median(tot) * 1e3:.1f} ms, max {max(tot) * 1e3:.1f} ms"
    )


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--kitti", default=str(ROOT.parent / "shared" / "data" / "kitti" / "training"))
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--objective", default="avg")
    ap.add_argument("--faithful", action="store_true", help="also time the paper's network (random weights)")
    ap.add_argument("--faithful-frames", default="000010,000021,000114", help="frames for the faithful preset")
    args = ap.parse_args()
    kitti = Path(args.kitti)
    if not kitti.is_dir():
        print(f"no KITTI frames at {kitti}; simulating 4 scenes instead")
        sims = [ptseg_rs.simulate(s) for s in range(4)]
        clouds = [
            (f"sim{s}", ptseg_rs.ground_truth(f.points, f.labels, f.calib).foreground()[0]) for s, f in enumerate(sims)
        ]
    else:
        clouds = list(frames(kitti))
    print(f"threads: {ptseg_rs.num_threads()}; objective {args.objective}; median of {args.repeat} runs per frame")
    default = default_scorer()
    bench(default, clouds[:1], 2, args.objective)  # warm-up
    show(f"default model ({default.path}, P={default.num_points})", bench(default, clouds, args.repeat, args.objective))
    if args.faithful:
        try:
            from ptseg_training.export import export_onnx
            from ptseg_training.model import build_model
        except ImportError as e:
            print(f"\nfaithful preset skipped: {e} (pip install -e training/)")
            return 0
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "faithful.onnx"
            export_onnx(build_model("faithful"), path, check=False)
            faithful = OnnxScorer(path)
            chosen = [c for c in clouds if c[0] in args.faithful_frames.split(",")] or clouds[:3]
            rows = bench(faithful, chosen, 1, args.objective)
            show("faithful PointNet++ MSG preset (P=1024, untrained weights)", rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
