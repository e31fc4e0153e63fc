"""The bases grid (benches/README.md, "Bases"): `segment_scan`'s floor-trimmed
total error on the validation sweeps, bases off and on.

    .venv/bin/python benches/python/eval_bases.py [--seeds 0 1 2] [--frames N]
        [--work DIR] [--only off 0.3,1.5 0.35,1.5,0.25 ...] [--model PATH]

Validation sets: KITTI tracking 0001 (all 31 frames, from ../shared) and the
20 simulated validation sweeps of the sweep recipe (seed 4000, clutter and
curbs, 3 groups of people; simulated into --work on the first run). Prints,
per setting and seed, each set's total (under, over) and scored nodes per
sweep, and the sum the rule ranks.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import warnings
from pathlib import Path

import numpy as np

import ptseg_rs
from ptseg_rs.stream.sources import open_source

ROOT = Path(__file__).resolve().parents[2]
SHARED = Path(os.environ.get("PTSEG_SHARED", ROOT.parent / "shared"))
GRID = [(h, r) for h in (0.2, 0.25, 0.3, 0.35) for r in (0.5, 1.0, 1.5)]
SIM_SEED, SIM_FRAMES, SIM_GROUPS = 4000, 20, 3


def validation_sets(work: Path, frames: int | None) -> dict[str, list[tuple[np.ndarray, ptseg_rs.SweepTruth]]]:
    """The sweeps and their objects, floor-trimmed as `ptseg eval --raw` trims them."""
    sim = work / f"sweep_val_g{SIM_GROUPS}"
    if not (sim / "velodyne").is_dir() or len(list((sim / "velodyne").glob("*.bin"))) < SIM_FRAMES:
        ptseg_rs.simulate_dataset(
            sim, SIM_FRAMES, SIM_SEED, clutter=True, curbs=True, people_groups=SIM_GROUPS, semantic=True
        )
    sources = {"simulated validation": open_source(sim, instances=True)}
    tracking = SHARED / "data" / "kitti_tracking" / "training"
    if tracking.is_dir():
        sources = {"tracking 0001": open_source(tracking, sequence="0001"), **sources}
    else:
        print(f"note: {tracking} not found: the simulated sweeps only")
    out = {}
    for name, src in sources.items():
        refs = list(src)[:frames]
        out[name] = [(f.points, f.sweep_truth(0.2, 10)) for f in (r.load(truth=True) for r in refs)]
    return out


def run(sweeps: list[tuple[np.ndarray, ptseg_rs.SweepTruth]], model: object, options: dict) -> dict[str, float]:
    total = None
    scored = 0
    for points, truth in sweeps:
        res = ptseg_rs.segment_scan(points, model, **options)
        t = ptseg_rs.sweep_error_table(truth, res.labels)
        total = t if total is None else total.merged(t)
        scored += res.segmentation.stats["scorer_items"]
    assert total is not None
    return {**{k: total.all[k] for k in ("total", "under", "over", "objects")}, "scored": scored / len(sweeps)}


def parse_setting(text: str) -> dict[str, float] | None:
    """``off`` or ``HEIGHT,RADIUS[,GLUE]`` as segment_scan options."""
    if text == "off":
        return None
    values = [float(v) for v in text.split(",")]
    if len(values) not in (2, 3):
        raise SystemExit(f"--only: expected off or HEIGHT,RADIUS[,GLUE], got {text!r}")
    return dict(zip(("base_height", "base_radius", "base_glue"), values, strict=False))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0], help="resampling seeds (default: 0, the rule's)")
    ap.add_argument("--frames", type=int, default=None, help="the first N sweeps of each set only")
    ap.add_argument("--work", default=None, help="folder for the simulated sweeps (default: a temporary one)")
    ap.add_argument("--only", nargs="+", default=None, help="settings: off, or HEIGHT,RADIUS (default: the grid)")
    ap.add_argument("--model", default=None, help="an .onnx sweep model (default: the embedded sweep.onnx)")
    args = ap.parse_args()
    warnings.simplefilter("ignore", ptseg_rs.SensorHeightWarning)
    grid = [{"base_height": h, "base_radius": r} for h, r in GRID]
    settings = [parse_setting(s) for s in args.only] if args.only else [None, *grid]
    with tempfile.TemporaryDirectory() as tmp:
        sets = validation_sets(Path(args.work or tmp), args.frames)
        model = ptseg_rs.OnnxScorer(args.model or ptseg_rs.models.default_model_path("sweep"))
        names = list(sets)
        print("| bases | seed | " + " | ".join(f"{n} ({len(sets[n])} sweeps)" for n in names) + " | sum |")
        print("|---|---|" + "---|" * len(names) + "---|")
        for setting in settings:
            opts = setting or {}
            label = ", ".join(f"{v:g}" for v in opts.values()) or "off"
            for seed in args.seeds:
                rows = {n: run(sets[n], model, {**opts, "seed": seed}) for n in names}
                cells = [
                    f"{r['total']:.1f} ({r['under']:.1f} + {r['over']:.1f}; {r['objects']:.0f} objects, "
                    f"{r['scored']:.0f} scored)"
                    for r in rows.values()
                ]
                print(
                    f"| {label} | {seed} | " + " | ".join(cells) + f" | {sum(r['total'] for r in rows.values()):.1f} |"
                )


if __name__ == "__main__":
    main()
