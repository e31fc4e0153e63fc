"""Raw-scan evaluation on the shared KITTI frames: `segment_scan` on the full
sweep versus the paper's foreground protocol and EC-only baselines.

    .venv/bin/python benches/python/eval_rawscan.py [KITTI_TRAINING_DIR]
        [--split IDS_OR_FILE] [--model PATH] [--repeats N]

``--split`` takes a split file or comma-separated ids (the default model's
held-out frames: ``--split 000007,000010,000021,000114,004139``); ``--model``
an ``.onnx`` file in place of the embedded model.

Every GT object is scored with the under/over-segmentation metric
(`error_table`). Raw rows use the full cloud: points outside all boxes are
background, ground points are one segment (so a segment that swallows
background, or an object eaten by the ground, under-segments). "floor-trimmed"
rows leave out, on both sides, the points within 0.2 m of a box's bottom
face: the road under an object's wheels lies inside its box, and any ground
removal takes it, which the strict rows count as over-segmentation.
"ground excused" rows leave out every point the ground removal took (on
both sides): what remains is the segmentation's own error on what it was
given, the ground removal's losses set aside.
Foreground rows segment only the points inside boxes (the paper's protocol).
"""

from __future__ import annotations

import argparse
import resource
import statistics
import time
from pathlib import Path

import numpy as np

import ptseg_rs

from splits import parse_split

ROOT = Path(__file__).resolve().parents[2]
EPS = ptseg_rs.DEFAULT_EPS
FLOOR = 0.2


def nonneg(labels: np.ndarray) -> np.ndarray:
    """Ground (-1) and cropped (-2) points as two extra segments."""
    out = labels.astype(np.int64).copy()
    top = int(out.max(initial=-1)) + 1
    out[labels == ptseg_rs.GROUND_LABEL] = top
    out[labels == ptseg_rs.CROPPED_LABEL] = top + 1
    return out


def floor_points(points: np.ndarray, truth: ptseg_rs.GroundTruth, calib: ptseg_rs.Calib) -> np.ndarray:
    """Mask of points inside a box and within FLOOR of its bottom face."""
    rect = calib.velo_to_rect(points[:, :3])
    mask = np.zeros(len(points), bool)
    for box, idx in zip(truth.boxes, truth.box_points, strict=True):
        idx = idx.astype(np.int64)
        # Camera y points down; the box spans y in [loc_y - h, loc_y].
        mask[idx[rect[idx, 1] > box.location[1] - FLOOR]] = True
    return mask


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("kitti", nargs="?", default=str(ROOT.parent / "shared" / "data" / "kitti" / "training"))
    ap.add_argument("--split", default=None, help="split file or comma-separated frame ids")
    ap.add_argument("--model", default=None, help="an .onnx model (default: the embedded one)")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs per frame and objective")
    args = ap.parse_args()
    kitti = Path(args.kitti)
    if not kitti.is_dir():
        print(f"SKIPPED: {kitti} not found")
        return
    ds = ptseg_rs.KittiDataset(kitti, split=parse_split(args.split))
    model = ptseg_rs.OnnxScorer(args.model) if args.model else None
    # Without --model each call takes its own embedded default: default.onnx
    # for foreground clouds, sweep.onnx for segment_scan.
    fg_label, raw_label = (Path(args.model).name,) * 2 if args.model else ("default.onnx", "sweep.onnx")
    tables: dict[str, ptseg_rs.ErrorTable] = {}
    times: dict[str, list[float]] = {}

    def add(name: str, truth: ptseg_rs.GroundTruth, labels: np.ndarray) -> None:
        t = ptseg_rs.error_table(truth, labels)
        tables[name] = tables[name].merged(t) if name in tables else t

    for frame in ds:
        pts, labels, calib = frame.points, frame.labels or [], frame.calib
        truth = frame.ground_truth()
        floor = floor_points(pts, truth, calib)
        trimmed = ptseg_rs.ground_truth(pts[~floor], labels, calib)
        # Paper protocol: only the points inside boxes.
        fg, fg_truth, _ = truth.foreground()
        for e in EPS:
            add(f"foreground EC({e})", fg_truth, np.asarray(ptseg_rs.segment(fg, eps=[e]).labels))
        for obj in ("min", "avg"):
            seg = ptseg_rs.segment(fg, model, objective=obj)
            add(f"foreground {obj} ({fg_label})", fg_truth, np.asarray(seg.labels))
        # Raw sweep: ground removal, then EC alone ...
        prep = ptseg_rs.prepare_scan(pts)
        not_ground = prep.labels != ptseg_rs.GROUND_LABEL
        excused = ptseg_rs.ground_truth(pts[not_ground], labels, calib)
        for e in EPS:
            lab = prep.labels.copy()
            lab[prep.kept] = ptseg_rs.euclidean_clusters(prep.kept_points, e).astype(np.int64)
            lab = nonneg(lab)
            add(f"raw EC({e})", truth, lab)
            add(f"raw EC({e}) floor-trimmed", trimmed, lab[~floor])
            add(f"raw EC({e}) ground excused", excused, lab[not_ground])
        # ... and the whole pipeline.
        for obj in ("min", "avg"):
            res = ptseg_rs.segment_scan(pts, model, objective=obj)  # warm-up: thread pool, caches
            runs = []
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                res = ptseg_rs.segment_scan(pts, model, objective=obj)
                runs.append(time.perf_counter() - t0)
            times.setdefault(obj, []).append(statistics.median(runs))
            lab = nonneg(res.labels)
            add(f"raw segment_scan {obj} ({raw_label})", truth, lab)
            add(f"raw segment_scan {obj} ({raw_label}) floor-trimmed", trimmed, lab[~floor])
            add(f"raw segment_scan {obj} ({raw_label}) ground excused", excused, lab[not_ground])
            if obj == "avg":
                s = res.stats
                print(
                    f"{frame.id}: {s['input']} points, ground {s['ground']}, kept {s['kept']}, "
                    f"{s['segments']} segments; prepare {s['prepare_s'] * 1e3:.1f} ms, "
                    f"hierarchy {s['hierarchy_s'] * 1e3:.1f} ms, preprocess {s['preprocess_s'] * 1e3:.1f} ms, "
                    f"scoring {s['scoring_s'] * 1e3:.1f} ms, search {s['search_s'] * 1e3:.1f} ms, "
                    f"total {s['total_s'] * 1e3:.1f} ms"
                )

    print()
    print("under/over/total in percent of objects; an object can be both, so total can pass 100")
    print(f"{'method':54s} {'under':>6s} {'over':>6s} {'total':>6s} {'objects':>7s} {'total<15m':>9s} {'n<15m':>5s}")
    for name, t in tables.items():
        a, n = t.all, t.near
        print(
            f"{name:54s} {a['under']:6.1f} {a['over']:6.1f} {a['total']:6.1f} {a['objects']:7d}"
            f" {n['total']:9.1f} {n['objects']:5d}"
        )
    print()
    for obj, ts in times.items():
        print(f"segment_scan {obj}: median over frames of per-frame medians {statistics.median(ts) * 1e3:.1f} ms")
    # Linux reports kilobytes. The whole evaluation process: Python, numpy,
    # every frame and every method above.
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak RSS of this process: {peak:.0f} MB")


if __name__ == "__main__":
    main()
