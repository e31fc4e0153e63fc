"""How much a model's segmentation depends on the resampling seed: the
paper's protocol (foreground, total under+over error over all objects, and
per class for Car, Pedestrian and Cyclist) for `segment(..., seed=s)` over
several seeds and vote counts, next to the deterministic EC(eps) baselines
and the search on ground-truth objectness (the ceiling of any model).

    .venv/bin/python benches/python/eval_seeds.py [--kitti DIR] [--split IDS_OR_FILE]
        [--sim DIR ...] [--model PATH] [--seeds N] [--votes 1,3]

The default split is the embedded model's held-out frames (see its
MODEL_CARD.md). `--sim` (repeatable) adds a KITTI-layout folder of
simulated scenes (for instance the held-out scenes `ptseg-train reproduce`
writes to WORK/scenes/sim_test).
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

import numpy as np

import ptseg_rs

from splits import parse_split

ROOT = Path(__file__).resolve().parents[2]
HELDOUT = "000007,000010,000021,000114,004139"
EPS = ptseg_rs.DEFAULT_EPS
CLASSES = ("Car", "Pedestrian", "Cyclist")


def _table(frames: list, labels_of, truth_labels: str | None = None) -> ptseg_rs.ErrorTable:
    """The merged table of `labels_of(points)` over the frames; with
    `truth_labels`, the search of that objective on ground-truth
    objectness instead."""
    table = ptseg_rs.ErrorTable()
    for points, truth in frames:
        labels = _gt_labels(points, truth, truth_labels) if truth_labels else labels_of(points)
        table = table.merged(ptseg_rs.error_table(truth, np.asarray(labels, np.int64)))
    return table


def _totals(table: ptseg_rs.ErrorTable) -> dict[str, float | None]:
    """Total error over all objects and per class of `CLASSES` (None: none)."""
    out: dict[str, float | None] = {"all": float(table.all["total"])}
    for c in CLASSES:
        pc = table.per_class.get(c)
        out[c] = float(pc["all"]["total"]) if pc else None
    return out


def _gt_labels(points: np.ndarray, truth: ptseg_rs.GroundTruth, objective: str) -> np.ndarray:
    h = ptseg_rs.build_hierarchy(points, list(EPS))
    return np.asarray(ptseg_rs.search_scores(h, ptseg_rs.node_objectness(h, truth), objective).labels)


def report(name: str, frames: list, model: object, seeds: int, votes: list[int]) -> None:
    first = _table(frames, lambda p: ptseg_rs.segment(p, eps=[EPS[0]]).labels)
    counts = ", ".join(f"{c} {first.per_class[c]['all']['objects']}" for c in CLASSES if c in first.per_class)
    print(f"{name}: {len(frames)} frames, {first.all['objects']} objects ({counts}); total error in % of objects")
    columns = ("all",) + CLASSES

    def line(label: str, values: list[dict[str, float | None]]) -> str:
        cells = []
        for c in columns:
            vs = [v[c] for v in values if v[c] is not None]
            if not vs:
                continue
            if len(vs) == 1:
                cells.append(f"{c} {vs[0]:.1f}")
            else:
                cells.append(f"{c} {' / '.join(f'{x:.1f}' for x in vs)} (mean {statistics.mean(vs):.1f})")
        return f"  {label}: " + "; ".join(cells)

    for e in EPS:
        print(line(f"EC({e})", [_totals(_table(frames, lambda p, e=e: ptseg_rs.segment(p, eps=[e]).labels))]))
    for objective in ("min", "avg"):
        ceiling = _table([(p, t) for p, t in frames], None, truth_labels=objective)
        print(line(f"{objective} (GT objectness, ceiling)", [_totals(ceiling)]))
        for v in votes:
            tables = [
                _totals(
                    _table(
                        frames,
                        lambda p, o=objective, s=s, v=v: (
                            ptseg_rs.segment(p, model, objective=o, seed=s, votes=v).labels
                        ),
                    )
                )
                for s in range(seeds)
            ]
            print(line(f"{objective} votes={v}, seeds 0-{seeds - 1}", tables), flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kitti", default=str(ROOT.parent / "shared" / "data" / "kitti" / "training"))
    ap.add_argument("--split", default=HELDOUT, help="split file or comma-separated frame ids")
    ap.add_argument("--sim", action="append", default=[], help="a KITTI-layout folder of simulated scenes (repeatable)")
    ap.add_argument("--model", default=None, help="an .onnx model (default: the embedded one)")
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--votes", default="1,3", help="comma-separated vote counts")
    args = ap.parse_args()
    model = ptseg_rs.OnnxScorer(args.model) if args.model else None
    votes = [int(v) for v in args.votes.split(",") if v]
    kitti = Path(args.kitti)
    if kitti.is_dir():
        ds = ptseg_rs.KittiDataset(kitti, split=parse_split(args.split))
        report(f"real {kitti}", [f.ground_truth().foreground()[:2] for f in ds], model, args.seeds, votes)
    else:
        print(f"SKIPPED real frames: {kitti} not found")
    for sim in args.sim:
        ds = ptseg_rs.KittiDataset(sim)
        report(f"simulated {sim}", [f.ground_truth().foreground()[:2] for f in ds], model, args.seeds, votes)


if __name__ == "__main__":
    main()
