"""The `ptseg` command line: `segment`, `eval`, `simulate`, `show` and `demo`."""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from . import _ptseg_rs as core
from ._progress import Progress
from .report import format_ap, format_tables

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


def _picture(
    points: np.ndarray, labels: np.ndarray | None, boxes: object, calib: object, size: int, extent: float
) -> np.ndarray:
    """A bird's-eye view; with labels, each segment's footprint (convex hull) in its colour."""
    outlines = None
    if labels is not None:
        outlines = core.segment_geometry(points, np.asarray(labels, np.int64)).footprints
    return core.render_bev_image(points, labels, boxes=boxes, calib=calib, outlines=outlines, size=size, extent=extent)


def _side_by_side(left: np.ndarray, right: np.ndarray) -> np.ndarray:
    gap = np.full((left.shape[0], 6, 3), 255, np.uint8)
    return np.ascontiguousarray(np.concatenate([left, gap, right], axis=1))


def _cmd_show(args: argparse.Namespace) -> int:
    path = Path(args.input)
    points = _load_points(path)
    if args.labels and args.segment:
        raise ValueError("give --labels or --segment, not both")
    labels = np.load(args.labels) if args.labels else None
    if args.segment:
        from .segment import segment

        labels = segment(points, args.model).labels
    if labels is not None and len(labels) != len(points):
        raise ValueError(f"{args.labels}: {len(labels)} labels for {len(points)} points")
    boxes = calib = None
    # A KITTI-layout frame: draw its boxes when label_2/ and calib/ sit beside velodyne/.
    root = path.parent.parent
    label_file, calib_file = root / "label_2" / f"{path.stem}.txt", root / "calib" / f"{path.stem}.txt"
    if label_file.is_file() and calib_file.is_file():
        boxes, calib = core.read_label(label_file), core.read_calib(calib_file)
    image = _picture(points, labels, boxes, calib, args.size, args.extent)
    if args.truth:
        if boxes is None:
            raise ValueError(f"--truth needs {label_file} and {calib_file}")
        truth = core.ground_truth(points, boxes, calib)
        image = _side_by_side(_picture(points, truth.point_instance, boxes, calib, args.size, args.extent), image)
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
    model = "the embedded default model" if args.model is None else args.model
    n = len(result.segments)
    print(f"segmented with {model}, objective {args.objective}: {n} segments ({t_seg * 1000:.0f} ms)")
    hierarchy = core.build_hierarchy(points, DEFAULT_EPS)
    tables = {f"EC({eps:g})": core.error_table(fg_truth, hierarchy.labels(k)) for k, eps in enumerate(DEFAULT_EPS)}
    tables[f"ptseg ({args.objective})"] = core.error_table(fg_truth, result.labels)
    print()
    print("Under/over-segmentation error (%), paper protocol, this scene:")
    print(format_tables(tables, "md"))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    gt_img = _picture(points, fg_truth.point_instance, frame.labels, frame.calib, 800, 40.0)
    ours = _picture(points, result.labels, frame.labels, frame.calib, 800, 40.0)
    picture = out / f"demo_{args.seed:06d}.png"
    core.write_png(picture, _side_by_side(gt_img, ours))
    print(f"\nwrote {picture} (left: ground truth, right: ptseg with segment footprints; boxes in white)")
    return 0


BASELINES = ("ec", "oracle", "gt-min", "gt-avg")
OURS = ("min", "avg", "avg-exact", "sum")


def _cmd_eval(args: argparse.Namespace) -> int:
    from .segment import segment

    eps = tuple(args.eps)
    methods = list(dict.fromkeys(args.methods))
    unknown = [m for m in methods if m not in BASELINES + OURS]
    if unknown:
        raise ValueError(f"unknown method(s) {unknown}: expected some of {list(BASELINES + OURS)}")
    ds = core.KittiDataset(args.kitti_dir, split=args.split)
    if not ds.labelled:
        raise ValueError(f"{args.kitti_dir} has no label_2/: evaluation needs ground truth")
    names = {"oracle": "EC(all)*", "gt-min": "min (GT objectness)", "gt-avg": "avg (GT objectness)"}
    tables: dict[str, core.ErrorTable] = {}
    ap: dict[str, core.APAccumulator] = {}
    worst: dict[str, list[float]] = {}

    def add(name: str, truth: core.GroundTruth, labels: np.ndarray, seg: object = None) -> None:
        tables[name] = tables.get(name, core.ErrorTable()).merged(core.error_table(truth, labels))
        w = core.worst_case_iou(truth, labels)
        if w is not None:
            worst.setdefault(name, []).append(w)
        if seg is not None:
            ap.setdefault(name, core.APAccumulator()).add_frame(truth, seg.segments, list(seg.scores))

    bar = Progress(len(ds), "eval")
    for done, frame in enumerate(ds, 1):
        points, truth, _ = frame.ground_truth().foreground()
        h = core.build_hierarchy(points, eps)
        if "ec" in methods:
            for k, e in enumerate(eps):
                add(f"EC({e:g})", truth, h.labels(k))
        if "oracle" in methods:
            tables[names["oracle"]] = tables.get(names["oracle"], core.ErrorTable()).merged(core.oracle_table(h, truth))
        if "gt-min" in methods or "gt-avg" in methods:
            scores = core.node_objectness(h, truth)
            for m in ("gt-min", "gt-avg"):
                if m in methods:
                    seg = core.search_scores(h, scores, m[3:])
                    add(names[m], truth, seg.labels, seg)
        if args.detections:
            det_file = Path(args.detections) / f"{frame.id}.txt"
            dets = core.read_label(det_file) if det_file.is_file() else []
            for plus, name in ((False, "Detector"), (True, "Detector++")):
                labels = core.detection_labels(points, dets, frame.calib, plus=plus, eps=args.detector_eps)
                add(name, truth, labels)
        for m in methods:
            if m in OURS:
                seg = segment(points, args.model, eps=eps, objective=m, seed=args.seed)
                add(f"ptseg ({m})", truth, seg.labels, seg)
        bar.update(done)
    bar.close()
    extra = {
        "AP": {name: acc.result()["ap"] for name, acc in ap.items()},
        "worst IoU": {name: 100.0 * float(np.mean(v)) for name, v in worst.items()},
    }
    model = "embedded default model" if args.model is None else args.model
    ap_results = {name: acc.result() for name, acc in ap.items()}
    if args.format == "json":
        doc = json.loads(format_tables(tables, "json", extra))
        doc["ap"] = json.loads(format_ap(ap_results, "json"))
        print(json.dumps(doc, indent=2))
        return 0
    if args.format == "md":
        print(f"{len(ds)} frames of {args.kitti_dir}; model: {model}. Errors, AP and worst IoU in %.\n")
    print(format_tables(tables, args.format, extra))
    print()
    if args.format == "md":
        print("Instance-segmentation AP (%), IoU 0.5:0.05:0.95, segments ranked by objectness:\n")
    print(format_ap(ap_results, args.format))
    return 0


RAW_SUFFIXES = (".bin", ".npy", ".pcd", ".ply", ".las", ".laz")


def _segment_paths(inputs: Sequence[str], raw: bool = False) -> list[Path]:
    suffixes = RAW_SUFFIXES if raw else (".bin", ".npy")
    paths: list[Path] = []
    for item in inputs:
        p = Path(item)
        if p.is_dir():
            paths += sorted(q for q in p.iterdir() if q.suffix.lower() in suffixes)
        elif p.exists():
            paths.append(p)
        else:
            raise FileNotFoundError(f"{p}: no such file or folder")
    if not paths:
        raise ValueError("no .bin or .npy input found")
    return paths


def _segment_dicts(geo: core.SegmentGeometry, scores: Sequence[float]) -> list[dict[str, object]]:
    """The JSON entries of the segments: score, counts, boxes, footprint."""
    return [
        {
            "label": k,
            "score": float(scores[k]),
            "num_points": int(geo.num_points[k]),
            "centroid": geo.centroid[k].tolist(),
            "range": float(geo.range[k]),
            "aabb": {"min": geo.aabb_min[k].tolist(), "max": geo.aabb_max[k].tolist()},
            "box": {
                "center": geo.box_center[k].tolist(),
                "size": geo.box_size[k].tolist(),
                "yaw": float(geo.box_yaw[k]),
            },
            "footprint": geo.footprints[k].tolist(),
        }
        for k in range(len(geo))
    ]


def _segment_raw(path: Path, stem: Path, args: argparse.Namespace) -> dict[str, object]:
    """`segment --raw`: ground removal and crops first (segment_scan); boxes
    from L-shape fitting. Returns the JSON document."""
    from .scan import segment_scan

    points = core.read_points(path)
    res = segment_scan(
        points,
        args.model,
        objective=args.objective,
        seed=args.seed,
        origin=args.origin,
        min_range=args.min_range,
        max_range=args.max_range,
    )
    # uint32 .label: ground and cropped points get the two largest values.
    res.labels.astype(np.int64).astype(np.uint32).tofile(stem.with_suffix(".label"))
    np.save(stem.with_suffix(".npy"), res.labels)
    segments = _segment_dicts(res.geometry(), res.scores)
    stats = {k: v for k, v in res.stats.items() if not isinstance(v, float) or k.endswith("_s")}
    doc: dict[str, object] = {"input": str(path), "objective": res.segmentation.objective, "raw": True}
    doc.update(
        {
            "ground_label": core.GROUND_LABEL,
            "cropped_label": core.CROPPED_LABEL,
            "origin": list(res.origin),
            "stages": stats,
            "segments": segments,
        }
    )
    return doc


def _cmd_segment(args: argparse.Namespace) -> int:
    from .segment import segment

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    paths = _segment_paths(args.inputs, raw=args.raw)
    bar = Progress(len(paths), "segment")
    for done, path in enumerate(paths, 1):
        stem = out / path.stem
        if args.raw:
            doc = _segment_raw(path, stem, args)
            stem.with_suffix(".json").write_text(json.dumps(doc, indent=1))
            bar.update(done)
            continue
        points = _load_points(path)
        seg = segment(points, args.model, objective=args.objective, seed=args.seed)
        labels = seg.labels.astype(np.uint32)
        labels.tofile(stem.with_suffix(".label"))
        np.save(stem.with_suffix(".npy"), labels)
        segments = _segment_dicts(core.segment_geometry(points, labels.astype(np.int64)), seg.scores)
        doc = {"input": str(path), "objective": seg.objective, "objective_value": seg.objective_value}
        doc["segments"] = segments
        stem.with_suffix(".json").write_text(json.dumps(doc, indent=1))
        bar.update(done)
    bar.close()
    print(f"wrote labels (.label, .npy) and segments (.json) for {len(paths)} clouds to {out}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="ptseg", description="Learning to optimally segment LiDAR point clouds.")
    p.add_argument("--version", action="version", version=f"ptseg {core.__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("segment", help="segment .bin/.npy clouds (with --raw: any sweep, ground removed first)")
    s.add_argument("inputs", nargs="+", help=".bin or .npy files (--raw: also .pcd .ply .las .laz), or folders of them")
    s.add_argument(
        "--raw",
        action="store_true",
        help="a raw sweep: crop and remove the ground first (segment_scan); ground is labelled -1, "
        "cropped points -2 (.label: 4294967295 and 4294967294); the JSON gains oriented boxes and footprints",
    )
    s.add_argument("--origin", type=float, nargs=3, default=None, help="--raw: sensor position in the file's frame")
    s.add_argument("--min-range", type=float, default=0.0, help="--raw: crop points closer than this (m)")
    s.add_argument("--max-range", type=float, default=float("inf"), help="--raw: crop points farther than this (m)")
    s.add_argument("--model", default=None, help="ONNX objectness model (default: embedded; 'geometric': size priors)")
    s.add_argument("--objective", default="avg", choices=list(OURS))
    s.add_argument("--out", default="ptseg-out", help="output folder")
    s.add_argument("--seed", type=int, default=0)
    s.set_defaults(func=_cmd_segment)

    s = sub.add_parser("eval", help="the paper's tables on a KITTI-layout folder")
    s.add_argument("kitti_dir", help="folder with velodyne/, label_2/, calib/")
    s.add_argument("--split", default=None, help="file of frame ids, one per line")
    s.add_argument(
        "--methods",
        nargs="+",
        default=["ec", "oracle", "gt-min", "gt-avg", "min", "avg"],
        help=f"any of {', '.join(BASELINES + OURS)}",
    )
    s.add_argument(
        "--model",
        default=None,
        help="ONNX objectness model for min/avg/... (default: embedded; 'geometric': size priors)",
    )
    s.add_argument("--eps", type=float, nargs="+", default=list(DEFAULT_EPS), help="hierarchy thresholds (m)")
    s.add_argument(
        "--detections", default=None, help="folder of KITTI result files (NNNNNN.txt, 16 fields): Detector baselines"
    )
    s.add_argument("--detector-eps", type=float, default=1.0, help="Detector++ clustering and merging distance (m)")
    s.add_argument("--format", default="md", choices=["md", "csv", "json"])
    s.add_argument("--seed", type=int, default=0)
    s.set_defaults(func=_cmd_eval)

    s = sub.add_parser("simulate", help="simulate KITTI-layout frames")
    s.add_argument("--frames", type=int, required=True, help="number of frames")
    s.add_argument("--out", required=True, help="output folder (velodyne/, label_2/, calib/ are created)")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--clutter", action="store_true", help="add walls, poles and trees (raw-scan use)")
    s.set_defaults(func=_cmd_simulate)

    s = sub.add_parser("show", help="write a bird's-eye picture of a cloud")
    s.add_argument("input", help=".bin or .npy cloud")
    s.add_argument("--labels", help=".npy of per-point labels to colour by")
    s.add_argument("--segment", action="store_true", help="segment the cloud and colour by segment")
    s.add_argument(
        "--model",
        default=None,
        help="with --segment: ONNX objectness model (default: embedded; 'geometric': size priors)",
    )
    s.add_argument("--truth", action="store_true", help="ground truth beside it (KITTI layout: label_2/, calib/)")
    s.add_argument("--out", help="PNG path (default: beside the input)")
    s.add_argument("--size", type=int, default=800, help="image side in pixels")
    s.add_argument("--extent", type=float, default=40.0, help="metres shown on each side of the sensor")
    s.set_defaults(func=_cmd_show)

    s = sub.add_parser("demo", help="simulate a scene, segment it, print the error table, draw it")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument(
        "--model",
        default=None,
        help="ONNX objectness model (default: embedded; 'geometric': size priors)",
    )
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
