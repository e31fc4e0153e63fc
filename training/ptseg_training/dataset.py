"""Training sets of hierarchy nodes and their ground-truth objectness.

For each frame the Euclidean-clustering hierarchy is built and every node of
at least ``min_points`` points becomes a sample whose target is its best
weighted IoU with a ground-truth object (Eq. 9; vanilla IoU with
``weighted=False``), all through ``ptseg_rs`` itself. A source is read
either as the paper's protocol has it (the foreground: the points inside
the ground-truth boxes) or as ``segment_scan`` sees a sweep (``scan``: the
whole cloud after ``prepare_scan``'s ground removal, where points outside
every box are background, so a node that joins an object to a wall or a
hedge scores low: the segments a model meets on raw sweeps). A frame is
cached as one ``.npz`` (the points, foreground or ground-removed sweep; the
hierarchy's order and node ranges; the targets); the network input is made
from it at training time by ``ptseg_rs.preprocess`` and
``ptseg_rs.sampling_indices``, the code the segmentation pipeline runs, so
training and inference cannot drift (and each epoch draws a fresh
resampling).
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import ptseg_rs
import ptseg_rs.stream

__all__ = [
    "CLASSES",
    "CachedFrame",
    "SourceSpec",
    "StuffFrame",
    "batch_parents",
    "build_cache",
    "load_cache",
    "make_batch_inputs",
    "nested_parents",
    "scored_nodes",
    "stuff_frames",
    "sweep_tree",
    "sweep_tree_options",
]

DEFAULT_EPS = ptseg_rs.DEFAULT_EPS
# A node's class (`CachedFrame.classes`) indexes this tuple: the KITTI class
# of the object holding most of the node's points; -1 when most of them are
# background (sweeps) or the class is another one.
CLASSES = ("Car", "Van", "Truck", "Pedestrian", "Person_sitting", "Cyclist", "Tram", "Misc")


# KITTI labels cover the front camera's view only: a sweep's nodes outside
# it may be unlabelled objects, so `camera_fov` sources keep only nodes
# inside it. Half the horizontal field of view of KITTI's colour cameras
# (1242 px at fx ~ 721 px) is atan(621 / 721) ~ 40.7 degrees.
CAMERA_HALF_FOV_TAN = 0.84
# What of `ptseg_rs.SCAN_DEFAULTS` decides the tree and the nodes a sweep
# source is sampled on.
SWEEP_TREE_KEYS = (
    "ground_distance",
    "max_step",
    "reattach_height",
    "reattach_radius",
    "reattach_floor_height",
    "reattach_floor_radius",
    "eps",
    "z_scale",
    "min_points",
    "max_extent",
    "max_height",
    "share_ratio",
    "base_height",
    "base_radius",
    "base_glue",
)


def sweep_tree_options(overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """The `segment_scan` options of `SWEEP_TREE_KEYS` a sweep source is
    sampled with: `ptseg_rs.SCAN_DEFAULTS`, with `overrides` (a model for a
    tree other than the default one). Unknown keys raise ValueError."""
    bad = sorted(set(overrides or {}) - set(SWEEP_TREE_KEYS))
    if bad:
        raise ValueError(f"unknown sweep tree options {bad}; expected some of {list(SWEEP_TREE_KEYS)}")
    return {**{k: ptseg_rs.SCAN_DEFAULTS[k] for k in SWEEP_TREE_KEYS}, **(overrides or {})}


@dataclass
class SourceSpec:
    """Where frames come from: a KITTI object folder (``kind="object"``,
    optionally restricted to ``ids``), a tracking sequence
    (``kind="tracking"``), or anything ``ptseg_rs.stream.open_source`` reads
    (``kind="stream"``: a KITTI or tracking folder, a split file, ...). All
    kinds are read through those streamed sources, one frame at a time.
    ``scan``: sample the ground-removed whole sweep instead of the
    foreground; ``camera_fov``: with ``scan``, keep only nodes whose points
    all lie in the camera's view (real KITTI frames, whose objects are
    labelled there only). ``kind="semantic"``: real sweeps with a semantic
    class per point and no instances (`StuffFrame`), whose nodes of stuff
    points only are negatives (always sampled as sweeps)."""

    name: str
    kind: str
    root: str
    ids: Sequence[str] | None = None
    sequence: str | None = None
    scan: bool = False
    camera_fov: bool = False

    def mode(self) -> dict[str, Any]:
        """What decides the cached arrays besides the global settings: a
        source read another way, or from another folder, is rebuilt."""
        return {"scan": self.scan, "camera_fov": self.camera_fov, "root": str(Path(self.root).resolve())}

    def frames(self) -> Iterator[ptseg_rs.stream.LoadedFrame | StuffFrame]:
        from ptseg_rs.stream import open_source

        if self.kind == "semantic":
            yield from stuff_frames(self.root, self.ids)
            return
        if self.kind == "tracking":
            source = open_source(self.root, sequence=self.sequence or "0000")
        elif self.kind == "object":
            source = open_source(self.root, split=list(self.ids) if self.ids is not None else None)
        elif self.kind == "stream":
            source = open_source(self.root, sequence=self.sequence)
        else:
            raise ValueError(f"source {self.name}: unknown kind {self.kind!r} (object, tracking, stream or semantic)")
        for ref in source:
            yield ref.load(truth=True)


# SemanticKITTI's learning map (the 20 training classes): 0 unlabeled,
# 1-8 things (car ... motorcyclist), 9-19 stuff (road ... traffic-sign).
LEARNING_THINGS = range(1, 9)
# A node is a negative when none of its points is a thing and at most this
# share is unlabeled (an unlabeled return may be part of an object).
MAX_UNLABELED_SHARE = 0.1


@dataclass
class StuffFrame:
    """A real sweep labelled per point with semantic classes only: ``thing``
    marks the points of a thing class, ``unlabeled`` those without a class."""

    id: str
    points: np.ndarray
    thing: np.ndarray
    unlabeled: np.ndarray


def stuff_frames(root: str | os.PathLike[str], ids: Sequence[str] | None = None) -> Iterator[StuffFrame]:
    """The scans of a folder of semantic scans: ``ID_points.npy`` (N, 3 or
    4) with ``ID_labels.npy`` (N or N, 1; learning-map ids), or the
    SemanticKITTI layout ``velodyne/ID.bin`` with ``labels/ID.label`` (raw
    class ids, checked by `ptseg_rs.read_semantic_label`)."""
    root = Path(root)
    npy = sorted(p.name.removesuffix("_points.npy") for p in root.glob("*_points.npy"))
    bins = sorted(p.stem for p in (root / "velodyne").glob("*.bin")) if (root / "velodyne").is_dir() else []
    found = npy or bins
    if not found:
        raise ValueError(f"{root}: no semantic scans (ID_points.npy with ID_labels.npy, or velodyne/ and labels/)")
    for fid in ids if ids is not None else found:
        if fid not in found:
            raise ValueError(f"{root}: no scan {fid} (have {', '.join(found)})")
        if npy:
            pts = np.load(root / f"{fid}_points.npy").astype(np.float32)
            cls = np.load(root / f"{fid}_labels.npy").reshape(-1)
            if len(cls) != len(pts):
                raise ValueError(f"{root / f'{fid}_labels.npy'}: {len(cls)} labels for {len(pts)} points")
            thing = np.isin(cls, LEARNING_THINGS)
            unlabeled = cls == 0
        else:
            pts = ptseg_rs.read_bin(root / "velodyne" / f"{fid}.bin")
            raw = ptseg_rs.read_semantic_label(root / "labels" / f"{fid}.label", len(pts)) & 0xFFFF
            ids_, inverse = np.unique(raw, return_inverse=True)
            thing = np.array([ptseg_rs.thing_class(int(c)) is not None for c in ids_], bool)[inverse]
            unlabeled = raw <= 1  # 0 unlabeled, 1 outlier
        if pts.shape[1] == 3:
            pts = np.concatenate([pts, np.zeros((len(pts), 1), np.float32)], axis=1)
        yield StuffFrame(fid, np.ascontiguousarray(pts[:, :4]), thing, unlabeled)


def stuff_samples(frame: StuffFrame, tree: dict[str, Any] | None = None) -> dict[str, np.ndarray]:
    """The negatives of a `StuffFrame`: the nodes `segment_scan` scores whose
    points are all stuff (see `MAX_UNLABELED_SHARE`), target 0; ``tree`` as
    for `sweep_tree`."""
    kept, h = sweep_tree(frame.points, tree)
    xyz = np.ascontiguousarray(frame.points[kept, :3], dtype=np.float32)
    if len(xyz) == 0:
        return _empty_samples()
    order = np.asarray(h.order)
    starts, ends = np.asarray(h.starts, np.int64), np.asarray(h.ends, np.int64)
    things = _node_counts(h, frame.thing[kept])
    unl = _node_counts(h, frame.unlabeled[kept])
    stuff = (things == 0) & (unl <= MAX_UNLABELED_SHARE * (ends - starts))
    keep_mask = scored_nodes(h, xyz, sweep_tree_options(tree)) & stuff
    keep = np.flatnonzero(keep_mask).astype(np.uint32)
    return dict(
        points=xyz,
        order=order.astype(np.uint32),
        starts=starts[keep].astype(np.uint32),
        ends=ends[keep].astype(np.uint32),
        targets=np.zeros(len(keep), np.float32),
        keys=keep,
        classes=np.full(len(keep), -1, np.int8),
    )


@dataclass
class CachedFrame:
    """One frame's samples: ``points`` (N, 3) foreground, node ``segments``
    (point indices), ``targets``, ``keys`` (node ids, seeding the
    resampling) and ``classes`` (per node, an index into `CLASSES` or -1:
    what the per-class validation errors are grouped by)."""

    name: str
    points: np.ndarray
    order: np.ndarray
    starts: np.ndarray
    ends: np.ndarray
    targets: np.ndarray
    keys: np.ndarray
    classes: np.ndarray | None = None

    def node_classes(self) -> np.ndarray:
        """``classes``, or all -1 for a cache written without them."""
        return self.classes if self.classes is not None else np.full(len(self.targets), -1, np.int8)

    def __len__(self) -> int:
        return len(self.targets)

    def segments(self) -> list[np.ndarray]:
        return [self.order[s:e] for s, e in zip(self.starts, self.ends, strict=True)]

    def parents(self) -> np.ndarray:
        """Per node, the index of its parent among this frame's nodes: the
        smallest node whose range strictly holds its own (nodes are nested
        ranges of ``order``; a node with the same range as another shares
        its parent); -1 for a root."""
        return nested_parents(self.starts, self.ends)


def _in_camera_view(points: np.ndarray, calib: ptseg_rs.Calib) -> np.ndarray:
    rect = calib.velo_to_rect(points[:, :3])
    return (rect[:, 2] > 0) & (np.abs(rect[:, 0]) < CAMERA_HALF_FOV_TAN * rect[:, 2])


def _node_counts(h: ptseg_rs.Hierarchy, flags: np.ndarray) -> np.ndarray:
    """Per node, how many of its points are flagged (``flags`` per point of
    the cloud): a prefix sum over the hierarchy's order, whose node ranges
    are contiguous."""
    prefix = np.concatenate([[0], np.cumsum(flags[np.asarray(h.order)])])
    return prefix[np.asarray(h.ends)] - prefix[np.asarray(h.starts)]


def _empty_samples() -> dict[str, np.ndarray]:
    empty = np.zeros(0, np.uint32)
    return dict(
        points=np.zeros((0, 3), np.float32),
        order=empty,
        starts=empty,
        ends=empty,
        targets=np.zeros(0, np.float32),
        keys=empty,
        classes=np.zeros(0, np.int8),
    )


def sweep_tree(points: np.ndarray, tree: dict[str, Any] | None = None) -> tuple[np.ndarray, ptseg_rs.Hierarchy]:
    """The candidate tree `segment_scan` builds with its defaults (or with
    the options ``tree``, see `sweep_tree_options`): the input indices of
    the points it keeps (after the crops, the ground removal and the
    re-attachment) and the hierarchy over them. The geometric scorer keeps
    the search cheap; the tree does not depend on the scorer."""
    res = ptseg_rs.segment_scan(points, model="geometric", keep_hierarchy=True, **sweep_tree_options(tree))
    h = res.segmentation.hierarchy
    assert h is not None
    return res.kept, h


def scored_nodes(h: ptseg_rs.Hierarchy, xyz: np.ndarray, defaults: dict[str, Any] | None = None) -> np.ndarray:
    """Which nodes of a `sweep_tree` the model scores in `segment_scan`: at
    least ``min_points`` points, inside the size gates (``max_extent`` on the
    xy box's diagonal, ``max_height``), and not sharing the score of the
    nearest scored ancestor (``share_ratio``). What a sweep model meets,
    hence what it is trained and validated on."""
    d = ptseg_rs.SCAN_DEFAULTS if defaults is None else defaults
    order = np.asarray(h.order, np.int64)
    starts, ends = np.asarray(h.starts, np.int64), np.asarray(h.ends, np.int64)
    sizes = ends - starts
    n = len(sizes)
    if n == 0:
        return np.zeros(0, bool)
    p = xyz[order].astype(np.float64)
    # Nodes are nested ranges of `order`; only those the gates can change
    # (at least min_points points) are measured.
    ext = np.zeros((n, 3))
    for k in np.flatnonzero(sizes >= d["min_points"]):
        seg = p[starts[k] : ends[k]]
        ext[k] = seg.max(axis=0) - seg.min(axis=0)
    gated = (np.hypot(ext[:, 0], ext[:, 1]) > d["max_extent"]) | (ext[:, 2] > d["max_height"])
    candidate = (sizes >= d["min_points"]) & ~gated
    parents = np.asarray(h.parents, np.int64)
    ratio = float(d["share_ratio"])
    # Parents come before their children in node order, as in the search.
    seen = np.full(n, -1, np.int64)
    scored = np.zeros(n, bool)
    for k in range(n):
        if not candidate[k]:
            continue
        rep = seen[parents[k]] if parents[k] >= 0 else -1
        if ratio > 0 and rep >= 0 and sizes[k] >= ratio * sizes[rep]:
            seen[k] = rep
        else:
            seen[k] = k
            scored[k] = True
    return scored


def frame_samples(
    frame: ptseg_rs.Frame | ptseg_rs.stream.LoadedFrame,
    *,
    eps: Sequence[float] = DEFAULT_EPS,
    min_points: int = 10,
    weighted: bool = True,
    scan: bool = False,
    camera_fov: bool = False,
    tree: dict[str, Any] | None = None,
) -> dict[str, np.ndarray]:
    """The arrays cached for one frame (see `SourceSpec` for ``scan`` and
    ``camera_fov``). Foreground frames: every node of the hierarchy over
    ``eps`` with at least ``min_points`` points. Sweeps: the nodes
    `segment_scan` scores on its own tree (`sweep_tree`, `scored_nodes`;
    ``eps`` and ``min_points`` are then segment_scan's, or ``tree``'s)."""
    if scan:
        if frame.calib is None:
            raise ValueError(f"frame {frame.id}: a sweep source needs calib to place the boxes")
        kept, h = sweep_tree(frame.points, tree)
        points = np.ascontiguousarray(np.asarray(frame.points)[kept])
        truth = ptseg_rs.ground_truth(points, frame.labels or [], frame.calib)
    else:
        points, truth, _ = frame.ground_truth().foreground()
    xyz = np.ascontiguousarray(points[:, :3], dtype=np.float32)
    if len(xyz) == 0:
        return _empty_samples()
    if not scan:
        h = ptseg_rs.build_hierarchy(points, list(eps))
    target = ptseg_rs.node_objectness(h, truth, weighted=weighted)
    big = scored_nodes(h, xyz, sweep_tree_options(tree)) if scan else np.asarray(h.sizes) >= min_points
    if scan and camera_fov:
        # A node is in view when all its points are.
        big &= _node_counts(h, ~_in_camera_view(xyz, frame.calib)) == 0
    keep = np.flatnonzero(big).astype(np.uint32)
    starts = np.asarray(h.starts, np.uint32)[keep]
    ends = np.asarray(h.ends, np.uint32)[keep]
    return dict(
        points=xyz,
        order=np.asarray(h.order, np.uint32),
        starts=starts,
        ends=ends,
        targets=np.asarray(target, np.float32)[keep],
        keys=keep,
        classes=_node_classes(truth, np.asarray(h.order), starts, ends),
    )


def _node_classes(truth: ptseg_rs.GroundTruth, order: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """Per node, the `CLASSES` index of the object holding most of its
    points, -1 when background holds more."""
    box_class = np.array([CLASSES.index(b.type) if b.type in CLASSES else -1 for b in truth.boxes] + [-1], np.int8)
    inst = np.asarray(truth.point_instance)[order]
    # Background as the last box index, so bincount takes every point.
    inst = np.where(inst < 0, len(box_class) - 1, inst)
    out = np.empty(len(starts), np.int8)
    for k, (s, e) in enumerate(zip(starts, ends, strict=True)):
        out[k] = box_class[np.bincount(inst[s:e]).argmax()]
    return out


def build_cache(
    sources: Iterable[SourceSpec],
    out: str | os.PathLike[str],
    *,
    eps: Sequence[float] = DEFAULT_EPS,
    min_points: int = 10,
    weighted: bool = True,
    progress: bool = True,
    tree: dict[str, Any] | None = None,
) -> Path:
    """Writes ``out/<source>/<frame>.npz`` and ``out/index.json``; frames
    already cached with the same settings are kept. Sweep sources are
    sampled on `segment_scan`'s tree, with the options ``tree`` overriding
    its defaults (`sweep_tree_options`). Returns ``out``."""
    from tqdm import tqdm

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    # "classes": caches written before the per-node classes are rebuilt.
    # Sweep sources are sampled on segment_scan's tree: its settings are
    # part of the cache's.
    tree = sweep_tree_options(tree)
    settings = {
        "eps": [float(e) for e in eps],
        "min_points": min_points,
        "weighted": weighted,
        "classes": True,
        "sweep_tree": json.loads(json.dumps(tree, default=list)),
    }
    index_path = out / "index.json"
    index = json.loads(index_path.read_text()) if index_path.exists() else {"settings": settings, "sources": {}}
    if index.get("settings") != settings:
        index = {"settings": settings, "sources": {}}
    modes = index.setdefault("modes", {})
    for src in sources:
        folder = out / src.name
        folder.mkdir(exist_ok=True)
        if modes.get(src.name, {"scan": False, "camera_fov": False}) != src.mode():
            index["sources"].pop(src.name, None)  # cached under another mode: rebuild
        modes[src.name] = src.mode()
        names = []
        frames = list(src.frames())
        for frame in tqdm(frames, desc=f"dataset {src.name}", disable=not progress, leave=False):
            name = f"{frame.id}"
            path = folder / f"{name}.npz"
            if not (path.exists() and src.name in index["sources"] and name in index["sources"][src.name]):
                if isinstance(frame, StuffFrame):
                    arrays = stuff_samples(frame, tree)
                else:
                    arrays = frame_samples(
                        frame,
                        eps=eps,
                        min_points=min_points,
                        weighted=weighted,
                        scan=src.scan,
                        camera_fov=src.camera_fov,
                        tree=tree,
                    )
                tmp = folder / f".{name}.tmp.npz"
                np.savez(tmp, **arrays)
                os.replace(tmp, path)
            names.append(name)
        index["sources"][src.name] = names
        index_path.write_text(json.dumps(index, indent=1))
    return out


def load_cache(root: str | os.PathLike[str], sources: Sequence[str] | None = None) -> list[CachedFrame]:
    """The cached frames of the named sources (all when ``None``), source by
    source in the order asked for, so that the training order, hence the
    weights, does not depend on the order the cache was filled in."""
    root = Path(root)
    index = json.loads((root / "index.json").read_text())
    cached = index["sources"]
    if sources is None:
        sources = list(cached)
    missing = [s for s in sources if s not in cached]
    if missing:
        raise ValueError(f"{root}: no cached source {', '.join(missing)} (cached: {', '.join(cached)})")
    frames = []
    for src in dict.fromkeys(sources):
        for name in cached[src]:
            with np.load(root / src / f"{name}.npz") as z:
                frames.append(
                    CachedFrame(
                        f"{src}/{name}",
                        z["points"],
                        z["order"],
                        z["starts"],
                        z["ends"],
                        z["targets"],
                        z["keys"].astype(np.uint64),
                        z["classes"] if "classes" in z else None,
                    )
                )
    return frames


def _thinned(segments: list[np.ndarray], keep: tuple[float, float], rng: np.random.Generator) -> list[np.ndarray]:
    """Each segment with a random fraction in `keep` of its points (at least
    10, or all when it has fewer): the same object seen sparser, as farther
    away or partly occluded, with the same target."""
    out = []
    for seg in segments:
        n = len(seg)
        k = max(min(n, 10), int(round(n * rng.uniform(*keep))))
        out.append(np.sort(rng.choice(seg, k, replace=False)) if k < n else seg)
    return out


def nested_parents(starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """For nested or disjoint ranges ``[starts[k], ends[k])``, the index of
    the smallest range strictly holding each one, -1 where none does."""
    starts = np.asarray(starts, np.int64)
    ends = np.asarray(ends, np.int64)
    out = np.full(len(starts), -1, np.int64)
    # Outer ranges first among those starting at the same place.
    stack: list[int] = []
    for k in np.lexsort((-ends, starts)):
        s, e = starts[k], ends[k]
        while stack and not (starts[stack[-1]] <= s and e <= ends[stack[-1]]):
            stack.pop()
        i = len(stack) - 1
        while i >= 0 and starts[stack[i]] == s and ends[stack[i]] == e:
            i -= 1
        out[k] = stack[i] if i >= 0 else -1
        stack.append(int(k))
    return out


def batch_parents(frames: Sequence[CachedFrame]) -> np.ndarray:
    """The parents (`CachedFrame.parents`) of `make_batch_inputs`' samples,
    as indices into its order; -1 for roots."""
    parts, offset = [], 0
    for f in frames:
        if not len(f):
            continue
        p = f.parents()
        parts.append(np.where(p >= 0, p + offset, -1))
        offset += len(f)
    return np.concatenate(parts) if parts else np.zeros(0, np.int64)


def batch_classes(frames: Sequence[CachedFrame]) -> np.ndarray:
    """The node classes of `make_batch_inputs`' samples, in its order."""
    parts = [f.node_classes() for f in frames if len(f)]
    return np.concatenate(parts) if parts else np.zeros(0, np.int8)


def make_batch_inputs(
    frames: Sequence[CachedFrame],
    num_points: int,
    sampling: list,
    seed: int,
    *,
    thin: tuple[float, float] | None = None,
    jitter: float = 0.0,
) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray]:
    """Network inputs for every sample of ``frames``: the preprocessed points
    ``(M, P, 3)``, the sampling-index arrays, and the targets ``(M,)``.

    Augmentation (training only; all seeded by ``seed``): ``thin`` keeps a
    random fraction in ``[lo, hi]`` of each segment's points before the
    preprocessing, ``jitter`` adds Gaussian noise of that standard deviation
    (metres) to the preprocessed points."""
    rng = np.random.default_rng(seed)
    xs, ts = [], []
    for f in frames:
        if len(f) == 0:
            continue
        segments = f.segments() if thin is None else _thinned(f.segments(), thin, rng)
        xs.append(ptseg_rs.preprocess(f.points, segments, num_points=num_points, seed=seed, keys=list(f.keys)))
        ts.append(f.targets)
    if not xs:
        return np.zeros((0, num_points, 3), np.float32), {}, np.zeros(0, np.float32)
    x = np.concatenate(xs)
    if jitter > 0:
        x += rng.normal(0.0, jitter, size=x.shape).astype(np.float32)
    idx = ptseg_rs.sampling_indices(x, sampling)
    return x, idx, np.concatenate(ts).astype(np.float32)


def __getattr__(name: str) -> Any:
    # `FrameSource` was renamed `SourceSpec` (it collided with
    # `ptseg_rs.stream.FrameSource`, an iterator base); kept for one release.
    if name == "FrameSource":
        import warnings

        warnings.warn("ptseg_training.dataset.FrameSource is renamed SourceSpec", DeprecationWarning, stacklevel=2)
        return SourceSpec
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
