"""Per-frame work of `ptseg eval`, `segment` and `simulate`, as picklable
factories: ``Task(options)()`` loads the model once and returns the
function a worker applies to each frame."""

from __future__ import annotations

import io
import json
import os
import tempfile
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from .. import _ptseg_rs as core
from .._ptseg_rs import InvalidArgumentError, ParseError
from .._warnings import PtsegWarning
from ..export import segment_dicts
from .frames import FrameRef
from .outputs import FrameStore

__all__ = [
    "RAW_METHODS",
    "EvalCache",
    "EvalOptions",
    "EvalStats",
    "EvalTask",
    "EvalTotals",
    "RawEvalOptions",
    "RawEvalStats",
    "RawEvalTask",
    "RawEvalTotals",
    "MODES",
    "CloudResult",
    "SegmentTaskOptions",
    "SegmentTask",
    "SimItem",
    "SimulateTask",
    "choose_mode",
    "segment_cloud",
    "segment_dicts",
]

BASELINES = ("ec", "oracle", "gt-min", "gt-avg")
#: The searches of `segment` (its objectives), as methods.
OURS: tuple[str, ...] = tuple(core.OBJECTIVES)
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
    eps: tuple[float, ...] = core.DEFAULT_EPS
    model: str | None = None
    seed: int = 0
    detections: str | None = None
    detector_eps: float = 1.0

    def __post_init__(self) -> None:
        unknown = [m for m in self.methods if m not in BASELINES + OURS]
        if unknown:
            raise InvalidArgumentError(f"unknown method(s) {unknown}: expected some of {list(BASELINES + OURS)}")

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

    def to_json(self) -> dict[str, Any]:
        """The statistics as plain JSON values (the `--cache` format): each
        table's counts and each accumulator's records, nothing executable."""
        tables = {name: _table_state(t) for name, t in self.tables.items()}
        ceilings = {name: _table_state(t) for name, t in self.ceilings.items()}
        ap = {name: list(acc.__getstate__()) for name, acc in self.ap.items()}
        return {
            "format": CACHE_FORMAT,
            "tables": tables,
            "ceilings": ceilings,
            "ap": ap,
            "worst": self.worst,
            "stages": self.stages,
        }

    @classmethod
    def from_json(cls, doc: Any) -> EvalStats:
        """The inverse of `to_json`, for a document read from disk and so
        untrusted: every field is checked, and anything else is a
        `ParseError` saying what."""
        if not isinstance(doc, dict) or doc.get("format") != CACHE_FORMAT:
            raise ParseError(f"expected a ptseg eval cache entry of format {CACHE_FORMAT}")
        tables, ceilings, ap, worst, stages = (
            _mapping(doc, k) for k in ("tables", "ceilings", "ap", "worst", "stages")
        )
        out = cls(
            worst={k: _number(v, k) for k, v in worst.items()}, stages={k: _number(v, k) for k, v in stages.items()}
        )
        for target, states in ((out.tables, tables), (out.ceilings, ceilings)):
            for name, state in states.items():
                all_, near, per_class = _seq(state, 3, name)
                classes = [_seq(row, 3, name) for row in _seq(per_class, None, name)]
                target[name] = core.ErrorTable._from_state(
                    (
                        _counts(all_, name),
                        _counts(near, name),
                        [(_str(c, name), _counts(a, name), _counts(n, name)) for c, a, n in classes],
                    )
                )
        for name, state in ap.items():
            ignore_shared, parts = _seq(state, 2, name)
            objects, records = _seq(parts, 2, name)
            if not isinstance(ignore_shared, bool):
                raise ParseError(f"{name}: expected a bool, got {ignore_shared!r}")
            objects = [
                (_str(c, name), _count(n, name)) for c, n in (_seq(o, 2, name) for o in _seq(objects, None, name))
            ]
            records = [
                [_record(r, name) for r in _seq(per_threshold, None, name)]
                for per_threshold in _seq(records, None, name)
            ]
            acc = core.APAccumulator(ignore_shared=ignore_shared)
            try:
                acc.__setstate__((ignore_shared, (objects, records)))
            except core.PtsegError as e:
                raise ParseError(f"{name}: {e}") from None
            out.ap[name] = acc
        return out


#: Version of the `--cache` entries (`EvalStats.to_json`); entries of
#: another version are recomputed. 2: the GT-objectness ceilings per method.
CACHE_FORMAT = 2
#: A frame's entry is a few KB; anything past this is not ours.
MAX_CACHE_ENTRY_BYTES = 64 << 20


def _table_state(t: core.ErrorTable) -> list[Any]:
    _, (state,) = t.__reduce__()
    return list(state)


def _mapping(doc: dict[str, Any], key: str) -> dict[str, Any]:
    v = doc.get(key)
    if not isinstance(v, dict) or not all(isinstance(k, str) for k in v):
        raise ParseError(f"{key}: expected an object keyed by name")
    return v


def _seq(v: Any, n: int | None, where: str) -> list[Any]:
    if not isinstance(v, list) or (n is not None and len(v) != n):
        raise ParseError(f"{where}: expected a list{'' if n is None else f' of {n}'}, got {v!r:.80}")
    return v


def _count(v: Any, where: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < 2**63:
        raise ParseError(f"{where}: expected a count, got {v!r:.80}")
    return v


def _counts(v: Any, where: str) -> tuple[int, int, int]:
    a, b, c = (_count(x, where) for x in _seq(v, 3, where))
    return a, b, c


def _number(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ParseError(f"{where}: expected a number, got {v!r:.80}")
    return float(v)


def _str(v: Any, where: str) -> str:
    if not isinstance(v, str):
        raise ParseError(f"{where}: expected a string, got {v!r:.80}")
    return v


def _record(v: Any, where: str) -> tuple[float, int, str | None]:
    score, kind, cls = _seq(v, 3, where)
    if cls is not None:
        cls = _str(cls, where)
    if kind not in (0, 1, 2) or isinstance(kind, bool):
        raise ParseError(f"{where}: expected a record outcome 0, 1 or 2, got {kind!r:.80}")
    return _number(score, where), kind, cls


class EvalCache(FrameStore):
    """`ptseg eval --cache DIR`: a `FrameStore` of per-frame `EvalStats`
    as JSON (``ID.stats.json``). A cache folder is untrusted input: an
    entry is parsed and checked (`EvalStats.from_json`) before a frame is
    skipped, and one that does not parse is computed again and rewritten.
    Nothing in it is ever executed (earlier versions kept pickles; their
    ``ID.pkl`` files are ignored, and those frames recomputed)."""

    def __init__(self, out: str | os.PathLike[str], options: dict[str, Any], stats: type[Any] = EvalStats) -> None:
        super().__init__(out, {**options, "cache_format": CACHE_FORMAT})
        # `EvalStats`, or `RawEvalStats` for `--raw`: the type entries are parsed as.
        self._stats = stats
        self._loaded: dict[str, Any] = {}

    def _stats_path(self, frame_id: str) -> Path:
        return self.out / f"{frame_id}.stats.json"

    def done(self, frame_id: str, input_digest: str) -> bool:
        if not super().done(frame_id, input_digest):
            return False
        path = self._stats_path(frame_id)
        try:
            if path.stat().st_size > MAX_CACHE_ENTRY_BYTES:
                return False
            self._loaded[frame_id] = self._stats.from_json(json.loads(path.read_bytes()))
        except (OSError, ValueError, RecursionError):  # ParseError and bad JSON are ValueErrors
            return False
        return True

    def cached(self, frame_id: str) -> Any:
        """The statistics of a frame `done` accepted."""
        return self._loaded.pop(frame_id)

    def commit_stats(self, frame_id: str, input_digest: str, stats: Any) -> None:
        self.commit(frame_id, input_digest, {self._stats_path(frame_id).name: json.dumps(stats.to_json()).encode()})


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


class _Laps:
    """Seconds per stage of one frame: each call adds the time since the
    previous call (or since creation) to ``stages[name]``."""

    def __init__(self) -> None:
        self.stages: dict[str, float] = {}
        self.t = time.perf_counter()

    def __call__(self, name: str) -> None:
        now = time.perf_counter()
        self.stages[name] = self.stages.get(name, 0.0) + now - self.t
        self.t = now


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

            lap = _Laps()
            stages = lap.stages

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


# --- `ptseg eval --raw`: the whole-sweep protocol ------------------------------

#: Methods of `ptseg eval --raw`: `segment_scan` with the model, with the
#: geometric scorer, the ceiling of segment_scan's candidate tree, EC after
#: the library's ground removal, Patchwork++ + EC (pypatchworkpp) and TRAVEL
#: (travel-seg).
RAW_METHODS = ("scan", "geometric", "ceiling", "ec", "patchwork", "travel")
#: TRAVEL's non-ground points outside its objects join the object of their
#: nearest object point within this distance (m).
TRAVEL_ATTACH = 0.5
TRAVEL_NAME = f"TRAVEL (+ nearest object within {TRAVEL_ATTACH:g} m)"
#: EC thresholds of the raw baselines (m).
RAW_EC_EPS = (0.25, 0.5, 1.0, 2.0)
#: The protocol's two modes: floor-trimmed (the main figure) and strict.
RAW_MODES = ("trimmed", "strict")
#: Version of the `--raw --cache` entries (`RawEvalStats.to_json`).
RAW_CACHE_FORMAT = 1
CEILING_NAME = "ceiling (segment_scan tree)"
_CEILING_KEYS = ("objects", "lost", "split", "impure")


def patchwork_available() -> bool:
    """Whether `pypatchworkpp` (Patchwork++, the ``peers`` extra) imports."""
    import importlib.util

    return importlib.util.find_spec("pypatchworkpp") is not None


def travel_available() -> bool:
    """Whether `travel_seg` (TRAVEL, the ``peers`` extra) and scipy import."""
    import importlib.util

    return all(importlib.util.find_spec(m) is not None for m in ("travel_seg", "scipy"))


def model_label(model: str | None) -> str:
    """How a model appears in row names: ``sweep.onnx`` for the embedded
    sweep model, ``geometric``, or the file's name."""
    if model is None:
        return "sweep.onnx"
    return model if model == "geometric" else Path(model).name


@dataclass(frozen=True)
class RawEvalOptions:
    """What `ptseg eval --raw` computes per frame. ``objective`` None keeps
    `segment_scan`'s own default; ``eps`` are the EC baselines' thresholds
    (segment_scan's hierarchy is its own)."""

    methods: tuple[str, ...] = RAW_METHODS
    model: str | None = None
    eps: tuple[float, ...] = RAW_EC_EPS
    objective: str | None = None
    seed: int = 0
    floor: float = core.FLOOR_HEIGHT
    min_points: int = core.MIN_TRIMMED_POINTS

    def __post_init__(self) -> None:
        unknown = [m for m in self.methods if m not in RAW_METHODS]
        if unknown:
            raise InvalidArgumentError(f"unknown raw method(s) {unknown}: expected some of {list(RAW_METHODS)}")
        if self.objective is not None and self.objective not in OURS:
            raise InvalidArgumentError(f"unknown objective {self.objective!r}: expected one of {list(OURS)}")

    def as_dict(self) -> dict[str, Any]:
        return {
            "raw": True,
            "methods": list(self.methods),
            "model": self.model,
            "eps": list(self.eps),
            "objective": self.objective,
            "seed": self.seed,
            "floor": self.floor,
            "min_points": self.min_points,
        }

    def row_names(self) -> list[str]:
        """The table's rows, in order."""
        names = []
        for m in self.methods:
            if m == "scan":
                names.append(f"segment_scan ({model_label(self.model)})")
            elif m == "geometric" and self.model != "geometric":
                names.append("segment_scan (geometric)")
            elif m == "ceiling":
                names.append(CEILING_NAME)
            elif m == "ec":
                names += [f"ground + EC({e:g})" for e in sorted(self.eps)]
            elif m == "patchwork":
                names += [f"Patchwork++ + EC({e:g})" for e in sorted(self.eps)]
            elif m == "travel":
                names.append(TRAVEL_NAME)
        return list(dict.fromkeys(names))


@dataclass
class RawEvalStats:
    """One frame under the whole-sweep protocol: per mode ("trimmed",
    "strict") each method's error table, and per candidate set the
    ceiling's misses by cause (``ceilings[name][mode] = {"all": counts,
    "near": counts}``). Counts, so frames merge exactly."""

    tables: dict[str, dict[str, core.ErrorTable]] = field(default_factory=lambda: {m: {} for m in RAW_MODES})
    ceilings: dict[str, dict[str, dict[str, dict[str, int]]]] = field(default_factory=dict)
    stages: dict[str, float] = field(default_factory=dict)

    def add(self, name: str, truth: core.SweepTruth, labels: Any) -> None:
        for mode in RAW_MODES:
            self.tables[mode][name] = core.sweep_error_table(truth, labels, strict=mode == "strict")

    def add_ceiling(self, name: str, truth: core.SweepTruth, hierarchy: core.Hierarchy, indices: Any) -> None:
        self.ceilings[name] = {}
        for mode in RAW_MODES:
            c = core.sweep_ceiling(truth, hierarchy, indices, strict=mode == "strict")
            self.tables[mode][name] = c.table
            self.ceilings[name][mode] = {k: dict(v) for k, v in c.counts.items()}

    def to_json(self) -> dict[str, Any]:
        """Plain JSON values (the `--raw --cache` format)."""
        tables = {mode: {name: _table_state(t) for name, t in ts.items()} for mode, ts in self.tables.items()}
        return {
            "format": RAW_CACHE_FORMAT,
            "kind": "raw",
            "tables": tables,
            "ceilings": self.ceilings,
            "stages": self.stages,
        }

    @classmethod
    def from_json(cls, doc: Any) -> RawEvalStats:
        """The inverse of `to_json` for an untrusted document: every field is
        checked, anything else is a `ParseError`."""
        if not isinstance(doc, dict) or doc.get("format") != RAW_CACHE_FORMAT or doc.get("kind") != "raw":
            raise ParseError(f"expected a ptseg eval --raw cache entry of format {RAW_CACHE_FORMAT}")
        tables, ceilings, stages = (_mapping(doc, k) for k in ("tables", "ceilings", "stages"))
        if set(tables) != set(RAW_MODES):
            raise ParseError(f"tables: expected the modes {list(RAW_MODES)}")
        out = cls(stages={k: _number(v, k) for k, v in stages.items()})
        for mode in RAW_MODES:
            for name, state in _mapping(tables, mode).items():
                out.tables[mode][name] = _table_from_state(state, name)
        for name, per_mode in ceilings.items():
            per_mode = _mapping(ceilings, name)
            if set(per_mode) != set(RAW_MODES):
                raise ParseError(f"ceilings: {name}: expected the modes {list(RAW_MODES)}")
            out.ceilings[name] = {}
            for mode in RAW_MODES:
                parts = _mapping(per_mode, mode)
                if set(parts) != {"all", "near"}:
                    raise ParseError(f"ceilings: {name}: expected 'all' and 'near'")
                out.ceilings[name][mode] = {}
                for part in ("all", "near"):
                    counts = _mapping(parts, part)
                    if set(counts) != set(_CEILING_KEYS):
                        raise ParseError(f"ceilings: {name}: expected the counts {list(_CEILING_KEYS)}")
                    out.ceilings[name][mode][part] = {k: _count(counts[k], name) for k in _CEILING_KEYS}
        return out


def _table_from_state(state: Any, name: str) -> core.ErrorTable:
    all_, near, per_class = _seq(state, 3, name)
    classes = [_seq(row, 3, name) for row in _seq(per_class, None, name)]
    return core.ErrorTable._from_state(
        (
            _counts(all_, name),
            _counts(near, name),
            [(_str(c, name), _counts(a, name), _counts(n, name)) for c, a, n in classes],
        )
    )


class RawEvalTotals:
    """Frames' `RawEvalStats` merged in input order."""

    def __init__(self) -> None:
        self.tables: dict[str, dict[str, core.ErrorTable]] = {m: {} for m in RAW_MODES}
        self.ceilings: dict[str, dict[str, dict[str, dict[str, int]]]] = {}
        self.frames = 0

    def merge(self, stats: RawEvalStats) -> None:
        self.frames += 1
        for mode, ts in stats.tables.items():
            mine = self.tables[mode]
            for name, t in ts.items():
                mine[name] = mine[name].merged(t) if name in mine else t
        for name, per_mode in stats.ceilings.items():
            into = self.ceilings.setdefault(name, {})
            for mode, parts in per_mode.items():
                for part, counts in parts.items():
                    acc = into.setdefault(mode, {}).setdefault(part, dict.fromkeys(_CEILING_KEYS, 0))
                    for k in _CEILING_KEYS:
                        acc[k] += counts[k]


class QuietNative:
    """Keeps what C++ peers print to the process's stdout and stderr (at
    construction, per frame) off this process's output."""

    def __enter__(self) -> None:
        import sys

        sys.stdout.flush()
        sys.stderr.flush()
        self.saved = [os.dup(1), os.dup(2)]
        self.null = open(os.devnull, "w")  # noqa: SIM115 (closed in __exit__)
        os.dup2(self.null.fileno(), 1)
        os.dup2(self.null.fileno(), 2)

    def __exit__(self, *exc: object) -> None:
        for fd, saved in zip((1, 2), self.saved, strict=True):
            os.dup2(saved, fd)
            os.close(saved)
        self.null.close()


def patchwork_ground(points: Any) -> Any:
    """Patchwork++'s ground mask of a sweep (pypatchworkpp, its default
    KITTI parameters, one frame)."""
    import pypatchworkpp as pw

    pts = np.ascontiguousarray(points, dtype=np.float64)
    params = pw.Parameters()
    if pts.shape[1] < 4:
        # Reflected-noise removal reads the intensity: without one it
        # would take the scan for noise.
        pts = np.concatenate([pts[:, :3], np.zeros((len(pts), 1))], axis=1)
        params.enable_RNR = False
    with QuietNative():
        pp = pw.patchworkpp(params)
        pp.estimateGround(pts[:, :4])
        ground = np.asarray(pp.getGroundIndices(), dtype=np.int64)
    mask = np.zeros(len(pts), bool)
    mask[ground] = True
    return mask


def attach_to_nearest(points: Any, labels: Any, radius: float) -> npt.NDArray[np.int64]:
    """``labels`` with each point labelled `NOISE_LABEL` that lies within
    ``radius`` (m) of a point of a segment (label >= 0) given the label of
    its nearest such point; other labels are kept."""
    from scipy.spatial import cKDTree

    out = np.array(labels, dtype=np.int64)
    xyz = np.asarray(points, dtype=np.float64)[:, :3]
    seg = np.flatnonzero(out >= 0)
    loose = np.flatnonzero(out == core.NOISE_LABEL)
    if len(seg) == 0 or len(loose) == 0:
        return out
    dist, near = cKDTree(xyz[seg]).query(xyz[loose], distance_upper_bound=radius)
    hit = np.isfinite(dist)
    out[loose[hit]] = out[seg[near[hit]]]
    return out


def travel_labels(points: Any, attach: float = TRAVEL_ATTACH) -> npt.NDArray[np.int64]:
    """TRAVEL's segmentation of a sweep (travel-seg, its default parameters)
    as labels of every point: its ground `GROUND_LABEL`, each of its
    objects a label, and the non-ground points it leaves outside every
    object given the object of their nearest object point within ``attach``
    m (`attach_to_nearest`), else `NOISE_LABEL`."""
    import travel_seg as ts

    pts = np.ascontiguousarray(points, dtype=np.float32)
    if pts.shape[1] < 4:
        pts = np.concatenate([pts[:, :3], np.zeros((len(pts), 1), np.float32)], axis=1)
    with QuietNative():
        res = ts.segment(pts[:, :4])
    inst = np.asarray(res.instance_labels, dtype=np.int64)
    labels = np.where(inst > 0, inst - 1, core.NOISE_LABEL)
    labels[np.asarray(res.ground_mask, bool)] = core.GROUND_LABEL
    return attach_to_nearest(pts, labels, attach)


class RawEvalTask:
    """`ptseg eval --raw` on one frame: the frame's `SweepTruth` (boxes or
    instances), then each method's labelling of the whole sweep judged in
    both modes; returns ``{"stats": RawEvalStats, "stages": ...}``.

    The ceiling is measured on the hierarchy `segment_scan` itself searched
    (``keep_hierarchy=True``), so it follows whatever candidate set
    `segment_scan` builds by default."""

    def __init__(self, options: RawEvalOptions) -> None:
        self.options = options

    def __call__(self) -> Any:
        opts = self.options
        model = resolve_model(opts.model, sweep=True) if "scan" in opts.methods else None

        def run(ref: FrameRef) -> dict[str, Any]:
            from ..scan import segment_scan

            lap = _Laps()
            stages = lap.stages

            frame = ref.load(truth=True)
            lap("load_s")
            truth = frame.sweep_truth(opts.floor, opts.min_points)
            points = frame.points
            lap("truth_s")
            out = RawEvalStats(stages=stages)
            scan_options: dict[str, Any] = {"seed": opts.seed, "keep_hierarchy": True}
            if opts.objective is not None:
                scan_options["objective"] = opts.objective
            searched = None  # a segment_scan result whose hierarchy the ceiling uses
            methods = opts.methods
            if "scan" in methods:
                res = segment_scan(points, model, **scan_options)
                lap("segment_scan_s")
                out.add(f"segment_scan ({model_label(opts.model)})", truth, res.labels)
                lap("metrics_s")
                searched = res
            if "geometric" in methods and opts.model != "geometric":
                res = segment_scan(points, "geometric", **scan_options)
                lap("geometric_s")
                out.add("segment_scan (geometric)", truth, res.labels)
                lap("metrics_s")
                searched = searched or res
            if "ceiling" in methods:
                if searched is None:
                    # The tree does not depend on the scorer: the cheapest one builds it.
                    searched = segment_scan(points, "geometric", **scan_options)
                out.add_ceiling(CEILING_NAME, truth, searched.segmentation.hierarchy, searched.kept)
                lap("ceiling_s")
            eps = sorted(opts.eps)
            if "ec" in methods:
                prepared = core.prepare_scan(points)
                for e in eps:
                    labels = prepared.labels.copy()
                    labels[prepared.kept] = core.euclidean_clusters(prepared.kept_points, e)
                    out.add(f"ground + EC({e:g})", truth, labels)
                lap("ec_s")
            if "patchwork" in methods:
                ground = patchwork_ground(points)
                keep = np.flatnonzero(~ground)
                for e in eps:
                    labels = np.full(len(points), core.GROUND_LABEL, np.int64)
                    labels[keep] = core.euclidean_clusters(points[keep, :3], e)
                    out.add(f"Patchwork++ + EC({e:g})", truth, labels)
                lap("patchwork_s")
            if "travel" in methods:
                out.add(TRAVEL_NAME, truth, travel_labels(points))
                lap("travel_s")
            return {"stats": out, "stages": stages}

        return run


@dataclass(frozen=True)
class SegmentTaskOptions:
    """What `ptseg segment` does with each cloud. ``mode`` ``"auto"`` (the
    default) runs `segment_scan` on clouds that hold ground
    (`estimate_sensor_height(...).has_ground`: whole sweeps) and `segment`
    on the others; ``"sweep"`` (``raw=True``, ``--raw``) and
    ``"foreground"`` (``--foreground``) force one. The crop and ground
    options are `segment_scan`'s (``None``: its default);
    ``min_segment_points`` labels smaller segments noise in both modes."""

    model: str | None = None
    #: ``None``: the default of the function the mode picks (`segment`'s
    #: avg, `segment_scan`'s sweep objective).
    objective: str | None = None
    seed: int = 0
    raw: bool = False
    origin: tuple[float, float, float] | None = None
    min_range: float = 0.0
    max_range: float = float("inf")
    mode: str = "auto"
    min_z: float = float("-inf")
    max_z: float = float("inf")
    ground: bool = True
    sensor_height: float | None = None
    ground_distance: float | None = None
    max_step: float | None = None
    min_segment_points: int = 0

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise InvalidArgumentError(f"mode {self.mode!r}: expected one of {', '.join(MODES)}")
        if self.raw:
            if self.mode == "foreground":
                raise InvalidArgumentError("raw (a whole sweep) and mode 'foreground' contradict each other")
            object.__setattr__(self, "mode", "sweep")

    def scan_options(self) -> dict[str, Any]:
        """The keyword arguments of `segment_scan` (crop and ground)."""
        return {
            "origin": self.origin,
            "min_range": self.min_range,
            "max_range": self.max_range,
            "min_z": self.min_z,
            "max_z": self.max_z,
            "ground": self.ground,
            "sensor_height": self.sensor_height,
            "ground_distance": self.ground_distance,
            "max_step": self.max_step,
        }

    def as_dict(self) -> dict[str, Any]:
        return {
            "model": self.model,
            "objective": self.objective,
            "seed": self.seed,
            "mode": self.mode,
            "origin": list(self.origin) if self.origin is not None else None,
            "min_range": self.min_range,
            "max_range": str(self.max_range),
            "min_z": str(self.min_z),
            "max_z": str(self.max_z),
            "ground": self.ground,
            "sensor_height": self.sensor_height,
            "ground_distance": self.ground_distance,
            "max_step": self.max_step,
            "min_segment_points": self.min_segment_points,
        }


#: ``SegmentTaskOptions.mode``: choose per cloud, or force one.
MODES = ("auto", "sweep", "foreground")


def choose_mode(
    points: np.ndarray, requested: str = "auto", origin: Sequence[float] | None = None
) -> tuple[str, dict[str, Any]]:
    """``"sweep"`` or ``"foreground"`` for `points`, and the record of why
    (the JSON's ``detection``): ``requested`` as given, the ``mode``
    chosen, ``has_ground`` and the ground check's figures
    (`estimate_sensor_height`: the share of points in a low plane under the
    sensor, its height, how far around the sensor it reaches). ``"auto"``
    picks ``"sweep"`` exactly when the cloud holds ground; a forced mode is
    kept and the check still recorded (`ptseg segment` warns when
    ``"foreground"`` was forced on a cloud with ground). `origin` is the
    sensor position (default: `segment_scan`'s)."""
    flat = points.reshape(-1, points.shape[-1]) if points.ndim == 3 else points
    e = core.estimate_sensor_height(flat, origin=None if origin is None else tuple(float(v) for v in origin))
    mode = ("sweep" if e.has_ground else "foreground") if requested == "auto" else requested
    record = {
        "requested": requested,
        "mode": mode,
        "has_ground": bool(e.has_ground),
        "ground_share": float(e.ground_share),
        "ground_height": None if e.height is None else float(e.height),
        "coverage": float(e.coverage),
    }
    return mode, record


@dataclass
class CloudResult:
    """One cloud segmented by `segment_cloud`: per-point labels (int64, the
    input's shape: ``(N,)`` or ``(H, W)``), the JSON document, the mode
    used and the search's statistics (and, for a sweep, ``prepare_s``)."""

    labels: npt.NDArray[np.int64]
    doc: dict[str, Any]
    mode: str
    search_stats: dict[str, Any]
    prepare_s: float | None = None


def segment_cloud(points: npt.ArrayLike, opts: SegmentTaskOptions, models: dict[str, Any]) -> CloudResult:
    """Segments one cloud as `ptseg segment` and `ptseg show --segment`
    do: in the mode `choose_mode` picks, `segment_scan` (a sweep) or
    `segment` (a foreground cloud; rows with a NaN or infinite coordinate
    are left out and labelled ``INVALID_LABEL``). `models` caches the
    loaded scorer per mode (see `resolve_model`). The warnings ptseg_rs
    gives on the way (an unreliable sensor-height estimate) are caught and
    kept in the document's ``warnings``, for the driver to print: a worker's
    warnings would otherwise go to its own stderr, or, where warnings are
    errors, fail the frame."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", PtsegWarning)
        res = _segment_cloud(points, opts, models)
    said = [str(w.message) for w in caught if issubclass(w.category, PtsegWarning)]
    if said:
        res.doc["warnings"] = said
    for w in caught:
        if not issubclass(w.category, PtsegWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return res


def _segment_cloud(points: npt.ArrayLike, opts: SegmentTaskOptions, models: dict[str, Any]) -> CloudResult:
    from ..scan import segment_scan
    from ..segment import segment

    arr = np.asarray(points)
    mode, detection = choose_mode(arr, opts.mode, opts.origin)
    if mode not in models:
        models[mode] = resolve_model(opts.model, sweep=mode == "sweep")
    model = models[mode]
    common: dict[str, Any] = {"seed": opts.seed, "min_segment_points": opts.min_segment_points}
    if opts.objective is not None:
        common["objective"] = opts.objective
    if mode == "sweep":
        res = segment_scan(arr, model, **opts.scan_options(), **common)
        doc = {"detection": detection, **res.to_dict()}
        return CloudResult(res.labels, doc, mode, dict(res.segmentation.stats), float(res.stats["prepare_s"]))
    flat = arr.reshape(-1, arr.shape[-1]) if arr.ndim == 3 else arr
    finite = np.isfinite(flat[:, :3]).all(axis=1) if flat.ndim == 2 else np.ones(len(flat), bool)
    labels = np.full(len(flat), core.INVALID_LABEL, np.int64)
    seg = segment(flat if finite.all() else flat[finite], model, warn_sweep=False, **common)
    labels[finite] = seg.labels
    doc = {"detection": detection, **seg.to_dict()}
    if not finite.all():
        doc["invalid_points"] = int((~finite).sum())
    return CloudResult(labels.reshape(arr.shape[:-1]), doc, mode, dict(seg.stats))


def _npy_bytes(a: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, a)
    return buf.getvalue()


class SegmentTask:
    """`ptseg segment` on one frame (`segment_cloud`); returns ``{"files":
    {name: bytes}, "stages": ..., "mode": ..., "has_ground": ...}``:
    ``ID.label`` (uint32; a negative label as its two's complement, ground
    4294967295), ``ID.npy`` (int64, the input's shape) and ``ID.json``
    (`to_dict`'s document with the frame's ``input``, ``meta`` and
    ``detection``), for the driver to write atomically. Stages (seconds):
    ``load_s``, for a sweep ``ground_s`` (re-centring, crops, ground
    removal), then the search's ``hierarchy_s``, ``preprocess_s``,
    ``scoring_s``, ``search_s``, and ``total_s``."""

    def __init__(self, options: SegmentTaskOptions) -> None:
        self.options = options

    def __call__(self) -> Any:
        opts = self.options
        # Loaded once per worker, for the mode(s) its frames need.
        models: dict[str, Any] = {}
        if opts.mode != "auto":
            models[opts.mode] = resolve_model(opts.model, sweep=opts.mode == "sweep")

        def run(ref: FrameRef) -> dict[str, Any]:
            t0 = time.perf_counter()
            points = ref.load().points
            stages = {"load_s": time.perf_counter() - t0}
            res = segment_cloud(points, opts, models)
            doc: dict[str, Any] = {"input": ref.origin}
            if ref.meta:
                doc["meta"] = ref.meta
            doc.update(res.doc)
            if res.prepare_s is not None:
                # Re-centring, crops and ground removal (segment_scan's prepare_s).
                stages["ground_s"] = res.prepare_s
            for k in ("hierarchy_s", "preprocess_s", "scoring_s", "search_s"):
                if k in res.search_stats:
                    stages[k] = float(res.search_stats[k])
            # uint32 .label: ground, cropped, invalid and noise points get the largest values.
            files = {
                f"{ref.id}.label": res.labels.reshape(-1).astype(np.uint32).tobytes(),
                f"{ref.id}.npy": _npy_bytes(res.labels),
                f"{ref.id}.json": json.dumps(doc, indent=1).encode(),
            }
            stages["total_s"] = time.perf_counter() - t0
            return {
                "files": files,
                "stages": stages,
                "mode": res.mode,
                "has_ground": doc["detection"]["has_ground"],
                "warnings": doc.get("warnings", []),
            }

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
    (``velodyne/ID.bin``, ``label_2/ID.txt``, ``calib/ID.txt``; with
    ``semantic``, ``labels/ID.label`` too), identical to what
    `simulate_dataset` writes."""

    def __init__(self, seed: int, options: dict[str, Any], semantic: bool = False) -> None:
        self.seed, self.options, self.semantic = seed, dict(options), semantic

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
                if self.semantic:
                    names[f"labels/{item.id}.label"] = lambda p: core.write_semantic_label(p, frame.semantic)
                files = {}
                for name, write in names.items():
                    p = os.path.join(tmp, os.path.basename(name))
                    write(p)
                    with open(p, "rb") as f:
                        files[name] = f.read()
            stages["write_s"] = time.perf_counter() - t0 - stages["simulate_s"]
            return {"files": files, "stages": stages}

        return run


def __getattr__(name: str) -> Any:
    # Renamed in 0.2 (it collided with the Rust core's `SegmentOptions`);
    # the old name stays for one release.
    if name == "SegmentOptions":
        import warnings

        warnings.warn(
            "ptseg_rs.stream.tasks.SegmentOptions is renamed SegmentTaskOptions", DeprecationWarning, stacklevel=2
        )
        return SegmentTaskOptions
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
