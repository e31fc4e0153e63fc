"""`segment_scan` per class on held-out simulated sweeps: the total error of
Car, Pedestrian and Cyclist objects, "ground excused" (the points the
ground removal took are left out on both sides; see eval_rawscan.py), for
each model given, next to EC at each threshold and the ceiling (the same
search on the ground-removed cloud with ground-truth objectness).

    .venv/bin/python benches/python/eval_scan_classes.py [--frames 20]
        [--models sweep,default,PATH...] [--objective avg] [--seed 0]

Sets: 20 street sweeps of seed 5000 (walls, poles, trees and curbs: the
sweep model's held-out sweeps) and 20 of seed 11000 with five groups of
people each (the people scenes' held-out seed, as sweeps). ``sweep`` is
`segment_scan`'s default (sweep.onnx), ``default`` the embedded
default.onnx; any other entry is an .onnx path.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import ptseg_rs
from ptseg_rs.models import default_model_path

EPS = (2.0, 1.0, 0.5, 0.25)
CLASSES = ("Car", "Pedestrian", "Cyclist")
SETS = {"street sweeps (seed 5000)": (5000, {}), "people sweeps (seed 11000)": (11000, {"people_groups": 5})}


def nonneg(labels: np.ndarray) -> np.ndarray:
    """Ground (-1) and cropped (-2) points as two extra segments."""
    out = labels.astype(np.int64).copy()
    top = int(out.max(initial=-1)) + 1
    out[labels == ptseg_rs.GROUND_LABEL] = top
    out[labels == ptseg_rs.CROPPED_LABEL] = top + 1
    return out


def row(t: ptseg_rs.ErrorTable) -> list[str]:
    cells = [f"{t.all['total']:.1f}"]
    for c in CLASSES:
        pc = t.per_class.get(c)
        cells.append(f"{pc['all']['total']:.1f} ({pc['all']['objects']})" if pc else "-")
    return cells


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--models", default="sweep,default", help="comma-separated: sweep, default or .onnx paths")
    ap.add_argument("--objective", default="avg")
    ap.add_argument("--seed", type=int, default=0, help="segment_scan's resampling seed")
    args = ap.parse_args()
    models: dict[str, object] = {}
    for m in args.models.split(","):
        if m == "sweep":
            models["sweep.onnx (segment_scan's default)"] = None
        elif m == "default":
            models["default.onnx"] = ptseg_rs.OnnxScorer(default_model_path())
        else:
            models[Path(m).name] = ptseg_rs.OnnxScorer(m)
    for set_name, (seed, extra) in SETS.items():
        tables: dict[str, ptseg_rs.ErrorTable] = {}

        def add(name: str, truth: ptseg_rs.GroundTruth, labels: np.ndarray, into: dict = tables) -> None:
            t = ptseg_rs.error_table(truth, labels)
            into[name] = into[name].merged(t) if name in into else t

        for i in range(args.frames):
            f = ptseg_rs.simulate(ptseg_rs.frame_seed(seed, i), clutter=True, curbs=True, **extra)
            prep = ptseg_rs.prepare_scan(f.points)
            not_ground = prep.labels != ptseg_rs.GROUND_LABEL
            excused = ptseg_rs.ground_truth(f.points[not_ground], f.labels, f.calib)
            kept = prep.kept_points
            for e in EPS:
                lab = prep.labels.copy()
                lab[prep.kept] = ptseg_rs.euclidean_clusters(kept, e).astype(np.int64)
                add(f"EC({e:g})", excused, nonneg(lab)[not_ground])
            # The ceiling: the search over the same hierarchy with each
            # node's true objectness on the ground-removed cloud.
            h = ptseg_rs.build_hierarchy(kept, list(EPS))
            scores = ptseg_rs.node_objectness(h, ptseg_rs.ground_truth(kept, f.labels, f.calib))
            lab = prep.labels.copy()
            lab[prep.kept] = np.asarray(ptseg_rs.search_scores(h, scores, args.objective).labels, np.int64)
            add(f"{args.objective} (GT objectness, ceiling)", excused, nonneg(lab)[not_ground])
            for name, model in models.items():
                res = ptseg_rs.segment_scan(f.points, model, objective=args.objective, seed=args.seed)
                add(f"segment_scan {args.objective}, {name}", excused, nonneg(res.labels)[not_ground])
        first = next(iter(tables.values()))
        print(f"\n{set_name}: {args.frames} sweeps, {first.all['objects']} objects, ground excused; total error %")
        print("\n| method | all | " + " | ".join(f"{c} (objects)" for c in CLASSES) + " |")
        print("|---" * (len(CLASSES) + 2) + "|")
        for name, t in tables.items():
            print(f"| {name} | " + " | ".join(row(t)) + " |", flush=True)


if __name__ == "__main__":
    main()
