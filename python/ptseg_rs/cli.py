"""The `ptseg` command line: `segment`, `eval`, `simulate`, `show` and `demo`."""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from . import _ptseg_rs as core
from ._ptseg_rs import InvalidArgumentError
from .report import format_ap, format_tables
from .stream.tasks import BASELINES, OURS


def _engine(args: argparse.Namespace) -> Any:
    from .stream import make_engine

    return make_engine(
        args.engine,
        address=args.ray_address,
        num_cpus=args.num_cpus,
        cpus_per_task=args.cpus_per_task,
        workers=args.workers,
    )


def _finish(summary: Any, args: argparse.Namespace) -> int:
    """Prints the run's summary (stderr), writes --stats; 1 when a frame failed."""
    print(summary.text(), file=sys.stderr)
    if getattr(args, "stats", None):
        summary.write_json(args.stats)
    return 1 if summary.failed else 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    from .stream import FrameStore, run_frames
    from .stream.tasks import SimItem, SimulateTask

    if args.out is None and args.bag is None:
        raise InvalidArgumentError("give --out (KITTI layout) or --bag (ROS 2 bag), or both")
    if args.frames < 1:
        raise InvalidArgumentError(f"--frames: expected at least 1 frame, got {args.frames}")
    if args.crowds < 0:
        raise InvalidArgumentError(f"--crowds: expected a non-negative count, got {args.crowds}")
    options: dict[str, Any] = {"clutter": args.clutter}
    if args.crowds:
        options["crowds"] = args.crowds
    items = [SimItem(f"{i:06d}", i, args.seed) for i in range(args.frames)]
    store = FrameStore(args.out, {"simulate": options, "seed": args.seed}) if args.out else None
    with contextlib.ExitStack() as stack:
        bag = None
        if args.bag is not None:
            from .stream import BagWriter

            bag = stack.enter_context(BagWriter(args.bag, args.topic, storage=args.storage))

        def keep(item: Any, res: Any, digest: str) -> None:
            files = res.value["files"]
            if store is not None:
                store.commit(item.id, digest, files)
            if bag is not None:
                bag.write(core.read_bin_bytes(files[f"velodyne/{item.id}.bin"]))

        def skip(item: Any) -> None:
            if bag is not None:
                bag.write(core.read_bin(Path(args.out) / "velodyne" / f"{item.id}.bin"))

        engine = stack.enter_context(_engine(args))
        summary = run_frames(
            "simulate",
            items,
            len(items),
            SimulateTask(args.seed, options),
            engine,
            store=store,
            on_result=keep,
            on_skip=skip,
            progress=args.progress,
            done_as="written",
        )
    if bag is not None:
        print(f"wrote {bag.count} PointCloud2 messages on {args.topic} to {args.bag}")
    if args.out:
        print(f"wrote {args.frames} frames to {args.out} (velodyne/, label_2/, calib/)")
    return _finish(summary, args)


def _load_points(path: Path) -> np.ndarray:
    from .stream.frames import read_cloud

    return read_cloud(path)


def _picture(
    points: np.ndarray, labels: np.ndarray | None, boxes: object, calib: object, size: int, extent: float
) -> np.ndarray:
    """A bird's-eye view; with labels, each segment's footprint (convex hull) in its colour."""
    outlines = outline_labels = None
    if labels is not None:
        geo = core.segment_geometry(points, labels)
        outlines, outline_labels = geo.footprints, geo.labels
    return core.render_bev_image(
        points,
        labels,
        boxes=boxes,
        calib=calib,
        outlines=outlines,
        outline_labels=outline_labels,
        size=size,
        extent=extent,
    )


def _side_by_side(left: np.ndarray, right: np.ndarray) -> np.ndarray:
    gap = np.full((left.shape[0], 6, 3), 255, np.uint8)
    return np.ascontiguousarray(np.concatenate([left, gap, right], axis=1))


def _cmd_show(args: argparse.Namespace) -> int:
    from .stream.frames import load_npy

    path = Path(args.input)
    points = _load_points(path)
    if args.labels and args.segment:
        raise InvalidArgumentError("give --labels or --segment, not both")
    labels = load_npy(args.labels) if args.labels else None
    if args.segment:
        from .segment import segment

        labels = segment(points, args.model).labels
    if labels is not None and len(labels) != len(points):
        raise InvalidArgumentError(f"{args.labels}: {len(labels)} labels for {len(points)} points")
    boxes = calib = None
    # A KITTI-layout frame: draw its boxes when label_2/ and calib/ sit beside velodyne/.
    root = path.parent.parent
    label_file, calib_file = root / "label_2" / f"{path.stem}.txt", root / "calib" / f"{path.stem}.txt"
    if label_file.is_file() and calib_file.is_file():
        boxes, calib = core.read_label(label_file), core.read_calib(calib_file)
    truth = None
    if args.truth:
        if boxes is None:
            raise InvalidArgumentError(f"--truth needs {label_file} and {calib_file}")
        truth = core.ground_truth(points, boxes, calib).point_instance
    if args.html:
        from .view3d import write_html

        layers = {name: lab for name, lab in (("segments", labels), ("ground truth", truth)) if lab is not None}
        out = Path(args.out) if args.out else path.with_suffix(".html")
        write_html(out, points, layers or None, boxes=boxes, calib=calib, title=path.name)
        print(f"wrote {out}")
        return 0
    image = _picture(points, labels, boxes, calib, args.size, args.extent)
    if truth is not None:
        image = _side_by_side(_picture(points, truth, boxes, calib, args.size, args.extent), image)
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
    hierarchy = core.build_hierarchy(points, core.DEFAULT_EPS)
    tables = {f"EC({eps:g})": core.error_table(fg_truth, hierarchy.labels(k)) for k, eps in enumerate(core.DEFAULT_EPS)}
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


def _source(args: argparse.Namespace, inputs: Any, suffixes: Sequence[str] | None = None) -> Any:
    from .stream import open_source
    from .stream.sources import CLOUD_SUFFIXES

    return open_source(
        inputs, split=args.split, sequence=args.sequence, topic=args.topic, suffixes=suffixes or CLOUD_SUFFIXES
    )


def _cmd_eval(args: argparse.Namespace) -> int:
    from .stream import EvalOptions, EvalTask, EvalTotals, run_frames
    from .stream.tasks import EvalCache

    opts = EvalOptions(
        methods=tuple(dict.fromkeys(args.methods)),
        eps=tuple(args.eps),
        model=args.model,
        seed=args.seed,
        detections=args.detections,
        detector_eps=args.detector_eps,
    )
    source = _source(args, args.dataset)
    if not source.labelled:
        raise InvalidArgumentError(
            f"{source.description} has no labels: evaluation needs ground truth (label_2/, label_02/)"
        )
    totals = EvalTotals()
    store = EvalCache(args.cache, {"eval": opts.as_dict()}) if args.cache else None

    def keep(ref: Any, res: Any, digest: str) -> None:
        stats = res.value["stats"]
        if store is not None:
            store.commit_stats(ref.id, digest, stats)
        totals.merge(stats)

    def skip(ref: Any) -> None:
        # Parsed and checked when the store accepted the frame as done.
        assert store is not None
        totals.merge(store.cached(ref.id))

    with _engine(args) as engine:
        summary = run_frames(
            "eval",
            source,
            len(source),
            EvalTask(opts),
            engine,
            store=store,
            truth_digest=True,
            on_result=keep,
            on_skip=skip,
            progress=args.progress,
        )
    tables, extra, ap_results = totals.tables, totals.extra(), totals.ap_results()
    model = "embedded default model" if args.model is None else args.model
    if args.format == "json":
        doc = json.loads(format_tables(tables, "json", extra))
        doc["ap"] = json.loads(format_ap(ap_results, "json"))
        print(json.dumps(doc, indent=2))
        return _finish(summary, args)
    if args.format == "md":
        print(f"{totals.frames} frames of {source.description}; model: {model}. Errors, AP and worst IoU in %.\n")
    print(format_tables(tables, args.format, extra))
    print()
    if args.format == "md":
        print("Instance-segmentation AP (%), IoU 0.5:0.05:0.95, segments ranked by objectness:\n")
    print(format_ap(ap_results, args.format))
    return _finish(summary, args)


def _write_segmented(writer: Any, ref: Any, npy: bytes, doc: bytes) -> None:
    """One frame of `ptseg segment --out-bag`, from the frame's .npy and
    .json (computed now, or read back from --out for a skipped frame)."""
    import io

    labels = np.load(io.BytesIO(npy), allow_pickle=False)
    meta = ref.meta
    segments = json.loads(doc)["segments"]
    writer.write(meta["stamp_ns"], meta["header_stamp_ns"], meta["frame_id"], ref.points, labels, segments)


def _cmd_segment(args: argparse.Namespace) -> int:
    from .scan import SCAN_DEFAULTS
    from .stream import FrameStore, SegmentTask, SegmentTaskOptions, run_frames
    from .stream.sources import CLOUD_SUFFIXES, RAW_SUFFIXES

    opts = SegmentTaskOptions(
        model=args.model,
        # A whole sweep takes segment_scan's objective unless one is given.
        objective=args.objective or (SCAN_DEFAULTS["objective"] if args.raw else "avg"),
        seed=args.seed,
        raw=args.raw,
        origin=tuple(args.origin) if args.origin is not None else None,
        min_range=args.min_range,
        max_range=args.max_range,
    )
    if args.out_storage and not args.out_bag:
        raise InvalidArgumentError("--out-storage is the storage of --out-bag: give --out-bag too")
    source = _source(args, args.inputs, RAW_SUFFIXES if args.raw else CLOUD_SUFFIXES)
    with contextlib.ExitStack() as stack:
        bag = None
        if args.out_bag:
            from .stream.bags import BagSource, SegmentedBagWriter

            if not isinstance(source, BagSource):
                raise InvalidArgumentError(
                    f"--out-bag needs a recording as input (a ROS 1 .bag, a ROS 2 bag folder or an .mcap file), "
                    f"got {source.description}"
                )
            storage = args.out_storage or source.storage
            bag = stack.enter_context(SegmentedBagWriter(args.out_bag, source.topic, storage=storage))
        store = FrameStore(args.out, {"segment": opts.as_dict()})

        def keep(ref: Any, res: Any, digest: str) -> None:
            files = res.value["files"]
            store.commit(ref.id, digest, files)
            if bag is not None:
                _write_segmented(bag, ref, files[f"{ref.id}.npy"], files[f"{ref.id}.json"])

        def skip(ref: Any) -> None:
            if bag is not None:
                out = Path(args.out)
                _write_segmented(bag, ref, (out / f"{ref.id}.npy").read_bytes(), (out / f"{ref.id}.json").read_bytes())

        engine = stack.enter_context(_engine(args))
        summary = run_frames(
            "segment",
            source,
            len(source),
            SegmentTask(opts),
            engine,
            store=store,
            on_result=keep,
            on_skip=skip,
            progress=args.progress,
            done_as="written",
        )
    if summary.done:
        line = f"wrote labels (.label, .npy) and segments (.json) for {summary.done} clouds to {args.out}"
        if summary.skipped:
            line += f" ({summary.skipped} more there already, skipped)"
        print(line)
    elif summary.skipped:
        print(f"{args.out}: all {summary.skipped} clouds already done, nothing written")
    if bag is not None:
        topics = ", ".join(f"{t} ({m.split('/')[-1]})" for t, m in bag.topics.items())
        print(f"wrote {bag.count} segmented messages to {args.out_bag} ({bag.storage}): {topics}")
    return _finish(summary, args)


def _stream_args(s: argparse.ArgumentParser, inputs: bool = True) -> None:
    """Options of the streamed commands: where frames come from, which
    engine runs them, the throughput report."""
    if inputs:
        s.add_argument("--split", default=None, help="KITTI split file (one frame id per line)")
        s.add_argument("--sequence", default=None, help="KITTI tracking sequence (default: the only one)")
        s.add_argument("--topic", default=None, help="bag/MCAP PointCloud2 topic (default: the only one)")
    g = s.add_argument_group("engine")
    g.add_argument("--engine", default="local", choices=["local", "ray"], help="where frames run (default: local)")
    g.add_argument("--ray-address", default=None, help="ray.init address ('auto', 'ray://host:10001'; default: local)")
    g.add_argument("--num-cpus", type=int, default=None, help="CPUs of a local Ray instance started here")
    g.add_argument("--cpus-per-task", type=float, default=1.0, help="CPUs each Ray worker reserves (default 1)")
    g.add_argument("--workers", type=int, default=None, help="Ray workers (default: cluster CPUs / cpus-per-task)")
    g.add_argument("--stats", default=None, help="write the throughput summary (frames/s, stages) as JSON here")
    g.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="a progress bar with ETA on stderr (default: on a terminal only)",
    )


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="ptseg", description="Learning to optimally segment LiDAR point clouds.")
    p.add_argument("--version", action="version", version=f"ptseg {core.__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("segment", help="segment clouds, datasets or recordings (with --raw: ground removed first)")
    s.add_argument(
        "inputs",
        nargs="+",
        help=".bin or .npy files (--raw: also .pcd .ply .las .laz) or folders of them, a KITTI object or "
        "tracking folder, a split file, or a ROS 1/ROS 2 bag or MCAP file",
    )
    s.add_argument(
        "--raw",
        action="store_true",
        help="a raw sweep: crop and remove the ground first (segment_scan); ground is labelled -1, "
        "cropped points -2 (.label: 4294967295 and 4294967294); the JSON gains oriented boxes and footprints",
    )
    s.add_argument("--origin", type=float, nargs=3, default=None, help="--raw: sensor position in the file's frame")
    s.add_argument("--min-range", type=float, default=0.0, help="--raw: crop points closer than this (m)")
    s.add_argument("--max-range", type=float, default=float("inf"), help="--raw: crop points farther than this (m)")
    s.add_argument(
        "--model",
        default=None,
        help="ONNX objectness model (default: the embedded one; with --raw the embedded sweep model; "
        "'geometric': size priors)",
    )
    s.add_argument(
        "--objective", default=None, choices=list(OURS), help="default: avg; with --raw segment_scan's (avg-exact)"
    )
    s.add_argument("--out", default="ptseg-out", help="output folder (a re-run skips frames already done)")
    s.add_argument(
        "--out-bag",
        default=None,
        help="a recording input: also write a new recording here, per input message a labelled PointCloud2 "
        "(<topic>/segmented), a MarkerArray (<topic>/segments/markers) and a vision_msgs Detection3DArray "
        "(<topic>/segments/detections), each with the input's stamp and frame id",
    )
    s.add_argument(
        "--out-storage",
        default=None,
        choices=["rosbag1", "sqlite3", "mcap"],
        help="--out-bag: a ROS 1 .bag, or a ROS 2 bag folder in sqlite3 or mcap (default: as the input)",
    )
    s.add_argument("--seed", type=int, default=0)
    _stream_args(s)
    s.set_defaults(func=_cmd_segment)

    s = sub.add_parser("eval", help="the paper's tables on a KITTI object folder or tracking sequence")
    s.add_argument("dataset", help="KITTI object folder (velodyne/, label_2/, calib/), tracking folder, or split file")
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
    s.add_argument("--eps", type=float, nargs="+", default=list(core.DEFAULT_EPS), help="hierarchy thresholds (m)")
    s.add_argument(
        "--detections", default=None, help="folder of KITTI result files (NNNNNN.txt, 16 fields): Detector baselines"
    )
    s.add_argument("--detector-eps", type=float, default=1.0, help="Detector++ clustering and merging distance (m)")
    s.add_argument("--format", default="md", choices=["md", "csv", "json"])
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--cache", default=None, help="folder of per-frame statistics: a re-run skips frames done")
    _stream_args(s)
    s.set_defaults(func=_cmd_eval)

    s = sub.add_parser("simulate", help="simulate KITTI-layout frames")
    s.add_argument("--frames", type=int, required=True, help="number of frames")
    s.add_argument(
        "--out", default=None, help="output folder (velodyne/, label_2/, calib/); a re-run skips frames done"
    )
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--clutter", action="store_true", help="add walls, poles and trees (raw-scan use)")
    s.add_argument("--crowds", type=int, default=0, help="pedestrian crowds (4-16 people) per scene")
    s.add_argument("--bag", default=None, help="also write the scans as PointCloud2 messages to this new ROS 2 bag")
    s.add_argument("--topic", default="/points", help="--bag: the topic (default /points)")
    s.add_argument("--storage", default="sqlite3", choices=["sqlite3", "mcap"], help="--bag: storage format")
    _stream_args(s, inputs=False)
    s.set_defaults(func=_cmd_simulate)

    s = sub.add_parser("show", help="write a bird's-eye picture (or, with --html, a 3-D view) of a cloud")
    s.add_argument("input", help=".bin or .npy cloud")
    s.add_argument("--labels", help=".npy of per-point labels to colour by")
    s.add_argument("--segment", action="store_true", help="segment the cloud and colour by segment")
    s.add_argument(
        "--model",
        default=None,
        help="with --segment: ONNX objectness model (default: embedded; 'geometric': size priors)",
    )
    s.add_argument("--truth", action="store_true", help="ground truth beside it (KITTI layout: label_2/, calib/)")
    s.add_argument(
        "--html",
        action="store_true",
        help="write an interactive 3-D view (one self-contained HTML file) instead of the PNG",
    )
    s.add_argument("--out", help="PNG (or HTML) path (default: beside the input)")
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
    s.add_argument("--objective", default="avg", choices=list(OURS))
    s.add_argument("--out", default="ptseg-demo", help="folder for the picture")
    s.set_defaults(func=_cmd_demo)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except (core.PtsegError, OSError, ImportError) as e:
        print(f"ptseg {args.command}: error: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
