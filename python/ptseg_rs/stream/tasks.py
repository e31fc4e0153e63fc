"""Per-frame work of `ptseg eval`, `segment` and `simulate`, as picklable
factories: ``Task(options)()`` loads the model once and returns the
function a worker applies to each frame."""

from __future__ import annotations

import io
import json
import os
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import _ptseg_rs as core
from .frames import FrameRef

__all__ = [
    "EvalOptions",
    "EvalStats",
    "EvalTask",
    "EvalTotals",
    "SegmentOptions",
    "SegmentTask",
    "SimItem",
    "SimulateTask",
]

BASELINES = ("ec", "oracle", "gt-min", "gt-avg")
OURS = ("min", "avg", "avg-exact", "sum")
NAMES = {"oracle": "EC(all)*", "gt-min": "min (GT objectness)", "gt-avg": "avg (GT objectness)"}


def ceiling_name(objective: str) -> str:
    """The row name of the search with ground-truth objectness for
    `objective`: the ceiling of `ptseg (objective)`."""
    return NAMES.get(f"gt-{objective}", f"{objective} (GT objectness)")


def resolve_model(model: str | None, sweep: bool = False) -> Any:
    """The scorer `segment` is given: loaded here, once per worker. ``None``
    is the embedded model, the sweep one for raw sweeps (``sweep``)."""
    from ..segment import load_model

    return load_model(model, "sweep" if sweep else "foreground")


@dataclass(frozen=True)
class EvalOptions:
    methods: tuple[str, ...]
    eps: tuple[float, ...] = (2.0, 1.0, 0.5, 0.25)
    model: str | None = None
    seed: int = 0
    detections: str | None = None
    detector_eps: float = 1.0

    def __post_init__(self) -> None:
        unknown = [m for m in self.methods if m not in BASELINES + OURS]
        if unknown:
            raise ValueError(f"unknown method(s) {unknown}: expected some of {list(BASELINES + OURS)}")

    def as_dict(self) -> dict[str, Any]:
        return {
            "methods": list(self.methods),
            "eps": list(self.eps),
            "model": self.model,
            "seed": self.seed,
            "detections": self.detections,
            "detector_eps": self.detector_eps,
        }


@dataclass
class EvalStats:
    """One frame's evaluation: per method its error table, its AP
    accumulator (methods that rank segments), its worst-case IoU, and per
    ptseg method the table of the same search on ground-truth objectness
    (``ceilings``, keyed by the method's row name: the ceiling of any
    model). Counts, not percentages, so frames merge exactly wherever they
    were computed."""

    tables: dict[str, core.ErrorTable] = field(default_factory=dict)
    ap: dict[str, core.APAccumulator] = field(default_factory=dict)
    worst: dict[str, float] = field(default_factory=dict)
    stages: dict[str, float] = field(default_factory=dict)
    ceilings: dict[str, core.ErrorTable] = field(default_factory=dict)

    def add(self, name: str, truth: core.GroundTruth, labels: Any, seg: Any = None) -> None:
        self.tables[name] = core.error_table(truth, labels)
        w = core.worst_case_iou(truth, labels)
        if w is not None:
            self.worst[name] = w
        if seg is not None:
            acc = core.APAccumulator()
            acc.add_frame(truth, seg.segments, list(seg.scores))
            self.ap[name] = acc


class EvalTotals:
    """Frames' `EvalStats` merged in input order: the tables of the set."""

    def __init__(self) -> None:
        self.tables: dict[str, core.ErrorTable] = {}
        self.ap: dict[str, core.APAccumulator] = {}
        self.worst: dict[str, list[float]] = {}
        self.ceilings: dict[str, core.ErrorTable] = {}
        self.frames = 0

    def merge(self, stats: EvalStats) -> None:
        self.frames += 1
        for name, t in stats.tables.items():
            self.tables[name] = self.tables[name].merged(t) if name in self.tables else t
        # Statistics cached before the ceilings were kept have none.
        for name, t in getattr(stats, "ceilings", {}).items():
            self.ceilings[name] = self.ceilings[name].merged(t) if name in self.ceilings else t
        for name, acc in stats.ap.items():
            self.ap.setdefault(name, core.APAccumulator()).merge(acc)
        for name, w in stats.worst.items():
            self.worst.setdefault(name, []).append(w)

    def extra(self) -> dict[str, dict[str, float]]:
        return {
            "AP": {name: acc.result()["ap"] for name, acc in self.ap.items()},
            "worst IoU": {name: 100.0 * float(np.mean(v)) for name, v in self.worst.items()},
        }

    def ap_results(self) -> dict[str, Any]:
        return {name: acc.result() for name, acc in self.ap.items()}


class EvalTask:
    """`ptseg eval` on one frame: ground truth, the hierarchy, the chosen
    baselines and ptseg objectives; returns ``{"stats": EvalStats,
    "stages": ...}``."""

    def __init__(self, options: EvalOptions) -> None:
        self.options = options

    def __call__(self) -> Any:
        opts = self.options
        model = resolve_model(opts.model) if any(m in OURS for m in opts.methods) else None

        def run(ref: FrameRef) -> dict[str, Any]:
            from ..segment import segment

            stages: dict[str, float] = {}
            t = time.perf_counter()

            def lap(name: str) -> None:
                nonlocal t
                now = time.perf_counter()
                stages[name] = stages.get(name, 0.0) + now - t
                t = now

            frame = ref.load(truth=True)
            lap("load_s")
            points, truth, _ = frame.ground_truth().foreground()
            lap("truth_s")
            eps, methods = list(opts.eps), opts.methods
            out = EvalStats(stages=stages)
            h = core.build_hierarchy(points, eps)
            lap("hierarchy_s")
            if "ec" in methods:
                for k, e in enumerate(eps):
                    out.add(f"EC({e:g})", truth, h.labels(k))
            if "oracle" in methods:
                out.tables[NAMES["oracle"]] = core.oracle_table(h, truth)
            ours = [m for m in methods if m in OURS]
            if "gt-min" in methods or "gt-avg" in methods or ours:
                scores = core.node_objectness(h, truth)
                for m in ("gt-min", "gt-avg"):
                    if m in methods:
                        seg = core.search_scores(h, scores, m[3:])
                        out.add(NAMES[m], truth, seg.labels, seg)
                # Each objective's ceiling: the same search on the nodes'
                # true objectness.
                for m in ours:
                    name = ceiling_name(m)
                    if name in out.tables:
                        table = out.tables[name]
                    else:
                        table = core.error_table(truth, core.search_scores(h, scores, m).labels)
                    out.ceilings[f"ptseg ({m})"] = table
            if opts.detections:
                det_file = Path(opts.detections) / f"{frame.id}.txt"
                dets = core.read_label(det_file) if det_file.is_file() else []
                for plus, name in ((False, "Detector"), (True, "Detector++")):
                    labels = core.detection_labels(points, dets, frame.calib, plus=plus, eps=opts.detector_eps)
                    out.add(name, truth, labels)
            lap("baselines_s")
            for m in methods:
                if m in OURS:
                    seg = segment(points, model, eps=eps, objective=m, seed=opts.seed)
                    lap("segment_s")
                    out.add(f"ptseg ({m})", truth, seg.labels, seg)
                    lap("metrics_s")
            return {"stats": out, "stages": stages}

        return run


@dataclass(frozen=True)
class SegmentOptions:
    model: str | None = None
    objective: str = "avg"
    seed: int = 0
    raw: bool = False
    origin: tuple[float, float, float] | None = None
    min_range: float = 0.0
    max_range: float = float("inf")

    def as_dict(self) -> dict[str, Any]:
        return {
            "model": self.model,
            "objective": self.objective,
            "seed": self.seed,
            "raw": self.raw,
            "origin": list(self.origin) if self.origin is not None else None,
            "min_range": self.min_range,
            "max_range": str(self.max_range),
        }


def segment_dicts(geo: core.SegmentGeometry, scores: Sequence[float]) -> list[dict[str, object]]:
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


def _npy_bytes(a: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, a)
    return buf.getvalue()


class SegmentTask:
    """`ptseg segment` on one frame; returns ``{"files": {name: bytes},
    "stages": ...}``: ``ID.label`` (uint32), ``ID.npy`` and ``ID.json``, for
    the driver to write atomically."""

    def __init__(self, options: SegmentOptions) -> None:
        self.options = options

    def __call__(self) -> Any:
        opts = self.options
        model = resolve_model(opts.model, sweep=opts.raw)

        def run(ref: FrameRef) -> dict[str, Any]:
            from ..scan import segment_scan
            from ..segment import segment

            t0 = time.perf_counter()
            points = ref.load().points
            stages = {"load_s": time.perf_counter() - t0}
            doc: dict[str, Any] = {"input": ref.origin}
            if ref.meta:
                doc["meta"] = ref.meta
            if opts.raw:
                res = segment_scan(
                    points,
                    model,
                    objective=opts.objective,
                    seed=opts.seed,
                    origin=opts.origin,
                    min_range=opts.min_range,
                    max_range=opts.max_range,
                )
                # uint32 .label: ground and cropped points get the two largest values.
                labels = res.labels.astype(np.int64).astype(np.uint32)
                npy = res.labels
                stats = {k: v for k, v in res.stats.items() if not isinstance(v, float) or k.endswith("_s")}
                doc.update({"objective": res.segmentation.objective, "raw": True})
                doc.update(
                    {
                        "ground_label": core.GROUND_LABEL,
                        "cropped_label": core.CROPPED_LABEL,
                        "origin": list(res.origin),
                        "stages": stats,
                        "segments": segment_dicts(res.geometry(), res.scores),
                    }
                )
                seg_stats = res.segmentation.stats
            else:
                seg = segment(points, model, objective=opts.objective, seed=opts.seed)
                labels = seg.labels.astype(np.uint32)
                npy = labels
                doc.update({"objective": seg.objective, "objective_value": seg.objective_value})
                doc["segments"] = segment_dicts(core.segment_geometry(points, labels.astype(np.int64)), seg.scores)
                seg_stats = seg.stats
            for k in ("hierarchy_s", "preprocess_s", "scoring_s", "search_s"):
                if k in seg_stats:
                    stages[k] = float(seg_stats[k])
            files = {
                f"{ref.id}.label": labels.tobytes(),
                f"{ref.id}.npy": _npy_bytes(npy),
                f"{ref.id}.json": json.dumps(doc, indent=1).encode(),
            }
            stages["total_s"] = time.perf_counter() - t0
            return {"files": files, "stages": stages}

        return run


@dataclass(frozen=True)
class SimItem:
    """Frame ``index`` of a dataset simulated with ``seed`` (what a simulate
    worker gets); its 'input' is the pair."""

    id: str
    index: int
    seed: int

    def digest(self, truth: bool = False) -> str:
        return f"sim:{self.seed}:{self.index}"


class SimulateTask:
    """`ptseg simulate` of one frame: its KITTI files as bytes
    (``velodyne/ID.bin``, ``label_2/ID.txt``, ``calib/ID.txt``), identical to
    what `simulate_dataset` writes."""

    def __init__(self, seed: int, options: dict[str, Any]) -> None:
        self.seed, self.options = seed, dict(options)

    def __call__(self) -> Any:
        def run(item: SimItem) -> dict[str, Any]:
            t0 = time.perf_counter()
            frame = core.simulate(core.frame_seed(self.seed, item.index), **self.options)
            stages = {"simulate_s": time.perf_counter() - t0}
            # The Rust writers are the reference format: write with them
            # into a private folder and hand the bytes back.
            with tempfile.TemporaryDirectory(prefix="ptseg-sim-") as tmp:
                names = {
                    f"velodyne/{item.id}.bin": lambda p: core.write_bin(p, frame.points),
                    f"label_2/{item.id}.txt": lambda p: core.write_label(p, frame.labels),
                    f"calib/{item.id}.txt": lambda p: core.write_calib(p, frame.calib),
                }
                files = {}
                for name, write in names.items():
                    p = os.path.join(tmp, os.path.basename(name))
                    write(p)
                    with open(p, "rb") as f:
                        files[name] = f.read()
            stages["write_s"] = time.perf_counter() - t0 - stages["simulate_s"]
            return {"files": files, "stages": stages}

        return run
