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
from .report import format_ap, format_raw_tables, format_tables
from .stream.tasks import BASELINES, OURS, RAW_METHODS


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
    if args.roadside:
        options["roadside"] = True
    if args.crowds:
        options["crowds"] = args.crowds
    if args.people_groups:
        options["people_groups"] = args.people_groups
    if args.bodies != "articulated":
        options["bodies"] = args.bodies
    # Only what differs from the defaults, so earlier runs' outputs (and
    # their records) stay what they were.
    if args.sensor is not None:
        options["sensor"] = args.sensor
    if args.sensor_height is not None:
        options["sensor_height"] = args.sensor_height
    items = [SimItem(f"{i:06d}", i, args.seed) for i in range(args.frames)]
    layout: dict[str, Any] = {"simulate": options, "seed": args.seed}
    if args.semantic:
        layout["semantic"] = True
    store = FrameStore(args.out, layout) if args.out else None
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
            SimulateTask(args.seed, options, semantic=args.semantic),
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
        sensor = options.get("sensor", "hdl64e")
        height = options.get("sensor_height", 1.73)
        folders = "velodyne/, label_2/, calib/" + (", labels/" if args.semantic else "")
        print(f"wrote {args.frames} frames to {args.out} ({folders}; {sensor} at {height:g} m)")
    return _finish(summary, args)


def _load_points(path: Path) -> np.ndarray:
    """Every format `read_points` reads (.bin and .npy as stored)."""
    from .stream.frames import read_cloud

    return read_cloud(path)


def _rows(points: np.ndarray) -> np.ndarray:
    """An organised ``(H, W, C)`` cloud as ``(H * W, C)`` rows."""
    return points.reshape(-1, points.shape[-1]) if points.ndim == 3 else points


#: Names of the negative labels in the pictures' legends.
_SWEEP_NAMES = {-1: "ground", -2: "cropped", -4: "noise (small segments)"}


def _picture(
    points: np.ndarray,
    labels: np.ndarray | None,
    boxes: object,
    calib: object,
    size: int,
    extent: float,
    *,
    title: str | None = None,
    names: dict[int, str] | None = None,
    segment_name: str = "segment",
) -> np.ndarray:
    """A bird's-eye view of the whole scene: every finite point, the
    negative labels (ground, background) in grey under the segments, each
    segment's footprint (convex hull) in its colour, truth boxes in white,
    a title, a scale bar, the sensor and a legend."""
    pts = _rows(points)
    finite = np.isfinite(pts[:, :3]).all(axis=1)
    if not finite.all():
        pts = pts[finite]
        labels = None if labels is None else labels[finite]
    outlines = outline_labels = None
    if labels is not None:
        geo = core.segment_geometry(pts, labels)
        outlines, outline_labels = geo.footprints, geo.labels
    return core.render_bev_image(
        pts,
        labels,
        boxes=boxes,
        calib=calib,
        outlines=outlines,
        outline_labels=outline_labels,
        size=size,
        extent=extent,
        decorate=True,
        title=title,
        names=names,
        segment_name=segment_name,
    )


def _side_by_side(left: np.ndarray, right: np.ndarray) -> np.ndarray:
    gap = np.full((left.shape[0], 6, 3), 255, np.uint8)
    return np.ascontiguousarray(np.concatenate([left, gap, right], axis=1))


def _mode_line(name: str, detection: dict[str, Any], segments: int) -> str:
    """What `ptseg show --segment` says about the mode it chose."""
    share = 100 * detection["ground_share"]
    height = detection["ground_height"]
    ground = (
        f"{share:.0f} % of the points in a plane {height:.2f} m below the sensor"
        if height is not None
        else "no ground plane below the sensor"
    )
    if detection["mode"] == "sweep":
        how = "a whole sweep" if detection["has_ground"] else "no ground detected"
        run = "segment_scan (crops, ground removal, then segment)"
    else:
        how = "ground detected" if detection["has_ground"] else "a cloud without ground"
        run = "segment (the paper's protocol, no ground removal)"
    chosen = (
        "chosen" if detection["requested"] == "auto" else f"--{'raw' if detection['mode'] == 'sweep' else 'foreground'}"
    )
    return f"{name}: {how} ({ground}); mode {detection['mode']} ({chosen}): {run}, {segments} segments"


def _cmd_show(args: argparse.Namespace) -> int:
    from .stream.frames import load_npy

    path = Path(args.input)
    if args.labels and args.segment:
        raise InvalidArgumentError("give --labels or --segment, not both")
    points = _load_points(path)
    rows = _rows(points)
    labels = load_npy(args.labels).reshape(-1) if args.labels else None
    title = path.name
    names: dict[int, str] | None = None
    if args.segment:
        from .stream.tasks import segment_cloud

        res = segment_cloud(points, _task_options(args), {})
        labels = res.labels.reshape(-1)
        n = res.doc["num_segments"]
        print(_mode_line(path.name, res.doc["detection"], n))
        for text in res.doc.get("warnings", []):
            print(f"ptseg show: warning: {text}", file=sys.stderr)
        title = f"{path.name}: {n} segments ({'segment_scan' if res.mode == 'sweep' else 'segment'})"
        names = _SWEEP_NAMES if res.mode == "sweep" else {-4: "noise (small segments)"}
    if labels is not None and len(labels) != len(rows):
        raise InvalidArgumentError(f"{args.labels}: {len(labels)} labels for {len(rows)} points")
    boxes = calib = None
    # A KITTI-layout frame: draw its boxes when label_2/ and calib/ sit beside velodyne/.
    root = path.parent.parent
    label_file, calib_file = root / "label_2" / f"{path.stem}.txt", root / "calib" / f"{path.stem}.txt"
    if label_file.is_file() and calib_file.is_file():
        boxes, calib = core.read_label(label_file), core.read_calib(calib_file)
    truth = None
    finite = np.isfinite(rows[:, :3]).all(axis=1)
    if args.truth:
        if boxes is None:
            raise InvalidArgumentError(f"--truth needs {label_file} and {calib_file}")
        truth = np.full(len(rows), -1, np.int64)
        truth[finite] = core.ground_truth(rows[finite], boxes, calib).point_instance
    if args.html:
        from .view3d import write_html

        layers = {name: lab[finite] for name, lab in (("segments", labels), ("ground truth", truth)) if lab is not None}
        out = Path(args.out) if args.out else path.with_suffix(".html")
        write_html(out, rows[finite], layers or None, boxes=boxes, calib=calib, title=title)
        print(f"wrote {out}")
        return 0
    image = _picture(rows, labels, boxes, calib, args.size, args.extent, title=title, names=names)
    if truth is not None:
        left = _picture(
            rows,
            truth,
            boxes,
            calib,
            args.size,
            args.extent,
            title=f"ground truth: {len([b for b in boxes or [] if not b.is_dontcare])} boxes",
            names={-1: "outside every box"},
            segment_name="object",
        )
        image = _side_by_side(left, image)
    out = Path(args.out) if args.out else path.with_suffix(".png")
    core.write_png(out, image)
    print(f"wrote {out}")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from .segment import segment

    t0 = time.perf_counter()
    frame = core.simulate(args.seed)
    truth = core.ground_truth(frame.points, frame.labels, frame.calib)
    points, fg_truth, fg_index = truth.foreground()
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
    # The whole scene: the points outside every box (the paper's protocol
    # leaves them out) in grey, the ground darker than the rest.
    ground = core.remove_ground(frame.points).mask
    scene = np.where(ground, -1, -5).astype(np.int64)
    gt_labels, ours = scene.copy(), scene.copy()
    gt_labels[fg_index] = fg_truth.point_instance
    ours[fg_index] = result.labels
    names = {-1: "ground", -5: "background"}
    gt_img = _picture(
        frame.points,
        gt_labels,
        frame.labels,
        frame.calib,
        800,
        40.0,
        title=f"ground truth: {len(frame.labels)} objects",
        names=names,
        segment_name="object",
    )
    ours_img = _picture(
        frame.points,
        ours,
        frame.labels,
        frame.calib,
        800,
        40.0,
        title=f"ptseg ({args.objective}): {n} segments",
        names={-1: "ground (not segmented)", -5: "background (not segmented)"},
    )
    picture = out / f"demo_{args.seed:06d}.png"
    core.write_png(picture, _side_by_side(gt_img, ours_img))
    print(
        f"\nwrote {picture} (left: ground truth, right: ptseg with segment footprints; the points outside every box, "
        "which the paper's protocol leaves out, in grey; truth boxes in white)"
    )
    return 0


def _source(args: argparse.Namespace, inputs: Any, suffixes: Sequence[str] | None = None) -> Any:
    from .stream import open_source
    from .stream.sources import CLOUD_SUFFIXES

    return open_source(
        inputs, split=args.split, sequence=args.sequence, topic=args.topic, suffixes=suffixes or CLOUD_SUFFIXES
    )


def _run_eval(args: argparse.Namespace, name: str, source: Any, task: Any, totals: Any, store: Any) -> Any:
    """Runs an evaluation task over `source`, merging each frame's counts
    into `totals` (from `store` for frames it holds, committing the others
    to it) and returning the run's summary."""
    from .stream import run_frames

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
        return run_frames(
            name,
            source,
            len(source),
            task,
            engine,
            store=store,
            truth_digest=True,
            on_result=keep,
            on_skip=skip,
            progress=args.progress,
        )


def _cmd_eval(args: argparse.Namespace) -> int:
    from .stream import EvalOptions, EvalTask, EvalTotals
    from .stream.tasks import EvalCache

    if args.raw:
        return _cmd_eval_raw(args)
    for flag, value in (("--objective", args.objective), ("--objects", args.objects)):
        if value is not None:
            raise InvalidArgumentError(f"{flag} is an option of the whole-sweep protocol: give --raw too")
    opts = EvalOptions(
        methods=tuple(dict.fromkeys(args.methods or PAPER_METHODS)),
        eps=tuple(args.eps or core.DEFAULT_EPS),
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

    summary = _run_eval(args, "eval", source, EvalTask(opts), totals, store)
    tables, extra, ap_results = totals.tables, totals.extra(), totals.ap_results()
    model = "embedded default model" if args.model is None else args.model
    ceilings = totals.ceilings
    if args.format == "json":
        doc = json.loads(format_tables(tables, "json", extra, ceilings))
        doc["ap"] = json.loads(format_ap(ap_results, "json"))
        print(json.dumps(doc, indent=2))
        return _finish(summary, args)
    if args.format == "md":
        print(
            f"{totals.frames} frames of {source.description}; model: {model}. Errors, AP and worst IoU in %; "
            "'ceiling': the same search on ground-truth objectness (the best any model can do).\n"
        )
    print(format_tables(tables, args.format, extra, ceilings))
    print()
    if args.format == "md":
        print("Instance-segmentation AP (%), IoU 0.5:0.05:0.95, segments ranked by objectness:\n")
    print(format_ap(ap_results, args.format))
    return _finish(summary, args)


#: The default methods of `ptseg eval` (the paper's protocol).
PAPER_METHODS = ("ec", "oracle", "gt-min", "gt-avg", "min", "avg")
PATCHWORK_NOTE = "Patchwork++ + EC skipped: pypatchworkpp is not installed (pip install 'ptseg-rs[peers]')"
TRAVEL_NOTE = "TRAVEL skipped: travel-seg (and scipy) are not installed (pip install 'ptseg-rs[peers]')"


def _cmd_eval_raw(args: argparse.Namespace) -> int:
    """`ptseg eval --raw`: the whole-sweep protocol (DESIGN.md)."""
    from .stream import open_source
    from .stream.tasks import (
        EvalCache,
        RawEvalOptions,
        RawEvalStats,
        RawEvalTask,
        RawEvalTotals,
        patchwork_available,
        travel_available,
    )

    if args.detections:
        raise InvalidArgumentError("--detections is a baseline of the paper's protocol, not of --raw")
    methods = tuple(dict.fromkeys(args.methods or RAW_METHODS))
    notes = []
    for method, available, note in (
        ("patchwork", patchwork_available, PATCHWORK_NOTE),
        ("travel", travel_available, TRAVEL_NOTE),
    ):
        if method in methods and not available():
            methods = tuple(m for m in methods if m != method)
            notes.append(note)
            print(f"ptseg eval: note: {note}", file=sys.stderr)
    opts = RawEvalOptions(
        methods=methods,
        model=args.model,
        eps=tuple(args.eps) if args.eps else RawEvalOptions.eps,
        objective=args.objective,
        seed=args.seed,
    )
    root = Path(args.dataset)
    objects = args.objects or "auto"
    instances = (root / "labels").is_dir() if objects == "auto" else objects == "instances"
    source = open_source(args.dataset, split=args.split, sequence=args.sequence, topic=args.topic, instances=instances)
    if not source.labelled:
        raise InvalidArgumentError(
            f"{source.description} has no labels: evaluation needs ground truth "
            "(label_2/ or label_02/ boxes, or labels/ per-point instances)"
        )
    totals = RawEvalTotals()
    store = EvalCache(args.cache, {"eval": opts.as_dict()}, RawEvalStats) if args.cache else None

    summary = _run_eval(args, "eval --raw", source, RawEvalTask(opts), totals, store)
    # Rows in the options' order, whatever order frames filled them in.
    order = {name: k for k, name in enumerate(opts.row_names())}
    tables = {
        mode: dict(sorted(ts.items(), key=lambda kv: order.get(kv[0], len(order))))
        for mode, ts in totals.tables.items()
    }
    kind = "per-point instances (labels/)" if getattr(source, "kind", "") == "semantic" else "boxes"
    protocol = {
        "frames": totals.frames,
        "dataset": source.description,
        "objects": kind,
        "model": model_label_of(args.model),
        "objective": args.objective or "segment_scan's default",
        "floor_m": opts.floor,
        "min_points": opts.min_points,
        "notes": notes,
    }
    text = format_raw_tables(tables, totals.ceilings, args.format, protocol)
    if args.format == "md":
        print(
            f"{totals.frames} frames of {source.description}; objects: {kind}; model: {model_label_of(args.model)}. "
            "Whole-sweep protocol (DESIGN.md), errors in %: floor-trimmed (object points at most "
            f"{opts.floor:g} m above the box's bottom face or the instance's lowest point left out on both sides; "
            f"objects with at least {opts.min_points} points left), strict totals beside it. A point labelled "
            "ground, cropped or unassigned is no segment. The ceiling row: the objects no node of segment_scan's "
            "candidate tree can give their segment (under: none pure enough; over: none holds them).\n"
        )
        for note in notes:
            print(f"Note: {note}.\n")
    print(text)
    return _finish(summary, args)


def model_label_of(model: str | None) -> str:
    from .stream.tasks import model_label

    return "embedded sweep model (sweep.onnx)" if model is None else model_label(model)


def _write_segmented(writer: Any, ref: Any, npy: bytes, doc: bytes) -> None:
    """One frame of `ptseg segment --out-bag`, from the frame's .npy and
    .json (computed now, or read back from --out for a skipped frame)."""
    import io

    labels = np.load(io.BytesIO(npy), allow_pickle=False)
    meta = ref.meta
    segments = json.loads(doc)["segments"]
    writer.write(meta["stamp_ns"], meta["header_stamp_ns"], meta["frame_id"], ref.points, labels, segments)


def _task_options(args: argparse.Namespace) -> Any:
    """`SegmentTaskOptions` from the options `_segment_args` adds."""
    from .stream import SegmentTaskOptions

    if args.min_segment_points < 0:
        raise InvalidArgumentError(f"--min-segment-points: expected a count >= 0, got {args.min_segment_points}")
    return SegmentTaskOptions(
        model=args.model,
        # None: each cloud takes the default of the function its mode picks.
        objective=args.objective,
        seed=args.seed,
        mode="sweep" if args.raw else "foreground" if args.foreground else "auto",
        origin=tuple(args.origin) if args.origin is not None else None,
        min_range=args.min_range,
        max_range=args.max_range,
        min_z=args.min_z,
        max_z=args.max_z,
        ground=not args.no_ground,
        sensor_height=args.sensor_height,
        ground_distance=args.ground_distance,
        max_step=args.max_step,
        min_segment_points=args.min_segment_points,
    )


def _cmd_segment(args: argparse.Namespace) -> int:
    from .stream import FrameStore, SegmentTask, run_frames
    from .stream.sources import RAW_SUFFIXES

    opts = _task_options(args)
    if args.out_storage and not args.out_bag:
        raise InvalidArgumentError("--out-storage is the storage of --out-bag: give --out-bag too")
    source = _source(args, args.inputs, RAW_SUFFIXES)
    modes: dict[str, int] = {}
    forced_on_ground: list[str] = []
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
            mode = res.value["mode"]
            modes[mode] = modes.get(mode, 0) + 1
            for text in res.value["warnings"]:
                print(f"ptseg segment: warning: {ref.id}: {text}", file=sys.stderr)
            if mode == "foreground" and res.value["has_ground"]:
                forced_on_ground.append(ref.id)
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
    if modes:
        how = (
            "chosen per cloud by the ground check"
            if opts.mode == "auto"
            else f"--{'raw' if opts.mode == 'sweep' else 'foreground'}"
        )
        runs = {"sweep": "segment_scan: ground removed first", "foreground": "segment: no ground removal"}
        parts = [
            f"{modes[m]} {'cloud' if modes[m] == 1 else 'clouds'} as {m} ({runs[m]})"
            for m in ("sweep", "foreground")
            if m in modes
        ]
        print(f"mode ({how}): {', '.join(parts)}")
    if forced_on_ground:
        shown = ", ".join(forced_on_ground[:5]) + (", ..." if len(forced_on_ground) > 5 else "")
        print(
            f"ptseg segment: warning: {len(forced_on_ground)} clouds hold ground ({shown}) but --foreground was given: "
            "their ground and walls become one segment; segment_scan (the default for them, or --raw) removes the "
            "ground first",
            file=sys.stderr,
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


def _segment_args(s: argparse.ArgumentParser) -> None:
    """How a cloud is segmented, shared by `segment` and `show --segment`:
    the mode, the model and search, every crop and ground option of
    `segment_scan`, the noise rule."""
    g = s.add_argument_group(
        "mode",
        "A cloud that holds ground (a whole sweep: a large share of its points in a plane under the sensor) is "
        "segmented by segment_scan (crops, ground removal, then segment), any other cloud by segment (the "
        "paper's protocol, for clouds without background); the choice is printed and recorded in the JSON",
    )
    m = g.add_mutually_exclusive_group()
    m.add_argument(
        "--raw",
        action="store_true",
        help="always a whole sweep: segment_scan; ground is labelled -1, cropped points -2, invalid (NaN) rows -3 "
        "(.label: 4294967295, 4294967294, 4294967293)",
    )
    m.add_argument(
        "--foreground", action="store_true", help="always a cloud without background: segment, every point kept"
    )
    g.add_argument(
        "--model",
        default=None,
        help="ONNX objectness model (default: the embedded ones, the sweep model for whole sweeps; "
        "'geometric': size priors)",
    )
    g.add_argument(
        "--objective",
        default=None,
        choices=list(OURS),
        help="the search's objective (default: segment's avg for a foreground cloud, segment_scan's sweep "
        f"objective, {core.SWEEP_OBJECTIVE} less {core.SWEEP_SEGMENT_COST:g} per segment, for a whole sweep)",
    )
    g.add_argument("--seed", type=int, default=0)
    g.add_argument(
        "--min-segment-points",
        type=int,
        default=0,
        metavar="N",
        help="label segments of fewer than N points noise (-4; .label 4294967292); default 0: keep every segment",
    )
    c = s.add_argument_group("whole sweeps: crops and ground (segment_scan's options)")
    c.add_argument("--origin", type=float, nargs=3, default=None, help="sensor position in the file's frame")
    c.add_argument("--min-range", type=float, default=0.0, help="crop points closer than this (m, xy)")
    c.add_argument("--max-range", type=float, default=float("inf"), help="crop points farther than this (m, xy)")
    c.add_argument(
        "--min-z", type=float, default=float("-inf"), help="crop points lower than this (m, from the sensor)"
    )
    c.add_argument(
        "--max-z", type=float, default=float("inf"), help="crop points higher than this (m, from the sensor)"
    )
    c.add_argument("--no-ground", action="store_true", help="keep the ground (crops only)")
    c.add_argument(
        "--sensor-height",
        type=float,
        default=None,
        help="sensor height above the ground (m); default: estimated from each sweep (a warning when unreliable)",
    )
    c.add_argument(
        "--ground-distance",
        type=float,
        default=None,
        help="points this close to the ground plane are ground (m, 0.125)",
    )
    c.add_argument("--max-step", type=float, default=None, help="largest curb step taken as ground (m, 0.25; 0: off)")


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

    s = sub.add_parser(
        "segment", help="segment clouds, datasets or recordings (whole sweeps: ground removed first, by segment_scan)"
    )
    s.add_argument(
        "inputs",
        nargs="+",
        help=".bin, .npy, .pcd, .ply, .las or .laz files or folders of them, a KITTI object or tracking folder, "
        "a split file, or a ROS 1/ROS 2 bag or MCAP file",
    )
    _segment_args(s)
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
    _stream_args(s)
    s.set_defaults(func=_cmd_segment)

    s = sub.add_parser(
        "eval",
        help="the paper's tables on a KITTI object folder or tracking sequence; --raw: the whole-sweep protocol",
    )
    s.add_argument(
        "dataset",
        help="KITTI object folder (velodyne/, label_2/, calib/), tracking folder, or split file; with --raw also "
        "a SemanticKITTI-layout folder (velodyne/, labels/)",
    )
    s.add_argument(
        "--raw",
        action="store_true",
        help="whole sweeps: segment_scan, its candidate tree's ceiling and the ground-removal + EC baselines, "
        "floor-trimmed and strict (DESIGN.md, 'Whole sweeps')",
    )
    s.add_argument(
        "--methods",
        nargs="+",
        default=None,
        help=f"any of {', '.join(BASELINES + OURS)} (default: {' '.join(PAPER_METHODS)}); with --raw any of "
        f"{', '.join(RAW_METHODS)} (default: all; patchwork needs pypatchworkpp, travel travel-seg)",
    )
    s.add_argument(
        "--model",
        default=None,
        help="ONNX objectness model for min/avg/... (default: embedded; 'geometric': size priors); with --raw "
        "segment_scan's model (default: the embedded sweep model)",
    )
    s.add_argument(
        "--eps",
        type=float,
        nargs="+",
        default=None,
        help=f"hierarchy thresholds (m, default {' '.join(f'{e:g}' for e in core.DEFAULT_EPS)}); with --raw the EC "
        "baselines' thresholds (default 0.25 0.5 1 2; segment_scan keeps its own)",
    )
    s.add_argument(
        "--objective",
        default=None,
        choices=list(OURS),
        help="--raw: segment_scan's objective (default: segment_scan's own)",
    )
    s.add_argument(
        "--objects",
        default=None,
        choices=["auto", "boxes", "instances"],
        help="--raw: objects from label_2/ boxes or labels/ per-point instances (auto: instances where labels/ is)",
    )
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
    s.add_argument(
        "--roadside",
        action="store_true",
        help="hedges and fences right behind parked cars, bumper-to-bumper parking, people beside cars",
    )
    s.add_argument("--crowds", type=int, default=0, help="pedestrian crowds (4-16 people) per scene")
    s.add_argument(
        "--semantic",
        action="store_true",
        help="also write labels/NNNNNN.label: per-point SemanticKITTI classes and instance ids (for eval --raw)",
    )
    s.add_argument(
        "--people-groups",
        type=int,
        default=0,
        help="groups of people per scene (side by side, queues, a cyclist among pedestrians, prams, ...)",
    )
    s.add_argument(
        "--bodies",
        default="articulated",
        choices=["articulated", "capsules"],
        help="how people are built (capsules: the first simulator's scenes, bit for bit)",
    )
    s.add_argument(
        "--sensor",
        default=None,
        choices=list(core.SENSOR_PRESETS),
        help="the lidar: its beam layout, resolution, range and noise (default hdl64e, KITTI's)",
    )
    s.add_argument(
        "--sensor-height", type=float, default=None, help="mount height above the ground (m; default 1.73, KITTI's)"
    )
    s.add_argument("--bag", default=None, help="also write the scans as PointCloud2 messages to this new ROS 2 bag")
    s.add_argument("--topic", default="/points", help="--bag: the topic (default /points)")
    s.add_argument("--storage", default="sqlite3", choices=["sqlite3", "mcap"], help="--bag: storage format")
    _stream_args(s, inputs=False)
    s.set_defaults(func=_cmd_simulate)

    s = sub.add_parser("show", help="write a bird's-eye picture (or, with --html, a 3-D view) of a cloud")
    s.add_argument("input", help="a cloud file: .bin, .npy, .pcd, .ply, .las or .laz")
    s.add_argument("--labels", help=".npy of per-point labels to colour by")
    s.add_argument(
        "--segment",
        action="store_true",
        help="segment the cloud (as ptseg segment does: segment_scan for a whole sweep) and colour by segment",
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
    _segment_args(s)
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
