"""How much a model's segmentation depends on the resampling seed: the
paper's protocol (foreground, total under+over error over all objects) for
`segment(..., seed=s)` over several seeds and vote counts, next to the
deterministic EC(eps) baselines.

    .venv/bin/python benches/python/eval_seeds.py [--kitti DIR] [--split IDS_OR_FILE]
        [--sim DIR] [--model PATH] [--seeds N] [--votes 1,3]

The default split is the embedded model's held-out frames (see its
MODEL_CARD.md). `--sim` adds a KITTI-layout folder of simulated scenes (for
instance the held-out scenes `ptseg-train reproduce` writes to
WORK/scenes/sim_test).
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


def _table(frames: list, labels_of) -> ptseg_rs.ErrorTable:
    table = ptseg_rs.ErrorTable()
    for points, truth in frames:
        table = table.merged(ptseg_rs.error_table(truth, np.asarray(labels_of(points), np.int64)))
    return table


def _total(frames: list, labels_of) -> float:
    return float(_table(frames, labels_of).all["total"])


def report(name: str, frames: list, model: object, seeds: int, votes: list[int]) -> None:
    objects = _table(frames, lambda p: ptseg_rs.segment(p, eps=[EPS[0]]).labels).all["objects"]
    print(f"{name}: {len(frames)} frames, {objects} objects; total error in % of objects")
    for e in EPS:
        print(f"  EC({e}): {_total(frames, lambda p, e=e: ptseg_rs.segment(p, eps=[e]).labels):.1f}")
    for objective in ("min", "avg"):
        for v in votes:
            totals = [
                _total(
                    frames,
                    lambda p, o=objective, s=s, v=v: ptseg_rs.segment(p, model, objective=o, seed=s, votes=v).labels,
                )
                for s in range(seeds)
            ]
            print(
                f"  {objective} votes={v}: per seed {[round(t, 1) for t in totals]}, "
                f"mean {statistics.mean(totals):.1f}, worst {max(totals):.1f}",
                flush=True,
            )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kitti", default=str(ROOT.parent / "shared" / "data" / "kitti" / "training"))
    ap.add_argument("--split", default=HELDOUT, help="split file or comma-separated frame ids")
    ap.add_argument("--sim", default=None, help="a KITTI-layout folder of simulated scenes")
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
    if args.sim:
        ds = ptseg_rs.KittiDataset(args.sim)
        report(f"simulated {args.sim}", [f.ground_truth().foreground()[:2] for f in ds], model, args.seeds, votes)


if __name__ == "__main__":
    main()
