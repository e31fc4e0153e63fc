"""The `ptseg` command line: `simulate`, `show` and `demo`."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from . import _ptseg_rs as core
from ._progress import Progress
from .report import format_tables

DEFAULT_EPS = (2.0, 1.0, 0.5, 0.25)


def _cmd_simulate(args: argparse.Namespace) -> int:
    bar = Progress(args.frames, "simulate")
    ids = core.simulate_dataset(args.out, args.frames, args.seed, progress=bar.update, clutter=args.clutter)
    bar.close()
    print(f"wrote {len(ids)} frames to {args.out} (velodyne/, label_2/, calib/)")
    return 0


def _load_points(path: Path) -> np.ndarray:
    if path.suffix == ".npy":
        return np.load(path)
    return core.read_bin(path)


def _cmd_show(args: argparse.Namespace) -> int:
    path = Path(args.input)
    points = _load_points(path)
    labels = np.load(args.labels) if args.labels else None
    boxes = calib = None
    # A KITTI-layout frame: draw its boxes when label_2/ and calib/ sit beside velodyne/.
    root = path.parent.parent
    label_file, calib_file = root / "label_2" / f"{path.stem}.txt", root / "calib" / f"{path.stem}.txt"
    if label_file.is_file() and calib_file.is_file():
        boxes, calib = core.read_label(label_file), core.read_calib(calib_file)
    image = core.render_bev_image(points, labels, boxes=boxes, calib=calib, size=args.size, extent=args.extent)
    out = Path(args.out) if args.out else path.with_suffix(".png")
    core.write_png(out, image)
    print(f"wrote {out}")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from .segment import segment

    t0 = time.perf_counter()
    frame = core.simulate(args.seed)
    truth = core.ground_truth(frame.points, frame.labels, frame.calib)
    points, fg_truth, _ = truth.foreground()
    t_sim = time.perf_counter() - t0
    print(
        f"simulated scene (seed {args.seed}): {len(frame.points)} points, {len(frame.labels)} objects, "
        f"{len(points)} foreground points ({t_sim:.2f} s)"
    )
    t0 = time.perf_counter()
    result = segment(points, args.model, objective=args.objective, seed=args.seed)
    t_seg = time.perf_counter() - t0
    model = "the built-in geometric scorer" if args.model is None else args.model
    print(f"segmented with {model}, objective {args.objective}: {len(result.segments)} segments ({t_seg * 1000:.0f} ms)")
    hierarchy = core.build_hierarchy(points, DEFAULT_EPS)
    tables = {f"EC({eps:g})": core.error_table(fg_truth, hierarchy.labels(k)) for k, eps in enumerate(DEFAULT_EPS)}
    tables[f"ptseg ({args.objective})"] = core.error_table(fg_truth, result.labels)
    print()
    print("Under/over-segmentation error (%), paper protocol, this scene:")
    print(format_tables(tables, "md"))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    gt_img = core.render_bev_image(points, fg_truth.point_instance, boxes=frame.labels, calib=frame.calib)
    ours = core.render_bev_image(points, result.labels, boxes=frame.labels, calib=frame.calib)
    gap = np.full((gt_img.shape[0], 6, 3), 255, np.uint8)
    picture = out / f"demo_{args.seed:06d}.png"
    core.write_png(picture, np.ascontiguousarray(np.concatenate([gt_img, gap, ours], axis=1)))
    print(f"\nwrote {picture} (left: ground truth, right: ptseg; boxes in white)")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="ptseg", description="Learning to optimally segment LiDAR point clouds.")
    p.add_argument("--version", action="version", version=f"ptseg {core.__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("simulate", help="simulate KITTI-layout frames")
    s.add_argument("--frames", type=int, required=True, help="number of frames")
    s.add_argument("--out", required=True, help="output folder (velodyne/, label_2/, calib/ are created)")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--clutter", action="store_true", help="add walls, poles and trees (raw-scan use)")
    s.set_defaults(func=_cmd_simulate)

    s = sub.add_parser("show", help="write a bird's-eye picture of a cloud")
    s.add_argument("input", help=".bin or .npy cloud")
    s.add_argument("--labels", help=".npy of per-point labels to colour by")
    s.add_argument("--out", help="PNG path (default: beside the input)")
    s.add_argument("--size", type=int, default=800, help="image side in pixels")
    s.add_argument("--extent", type=float, default=40.0, help="metres shown on each side of the sensor")
    s.set_defaults(func=_cmd_show)

    s = sub.add_parser("demo", help="simulate a scene, segment it, print the error table, draw it")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--model", default=None, help="ONNX objectness model (default: built-in)")
    s.add_argument("--objective", default="avg", choices=["avg", "min", "avg-exact", "sum"])
    s.add_argument("--out", default="ptseg-demo", help="folder for the picture")
    s.set_defaults(func=_cmd_demo)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except (core.PtsegError, OSError, ValueError) as e:
        print(f"ptseg {args.command}: error: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
