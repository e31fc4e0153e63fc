"""An independent numpy implementation of the whole-sweep protocol
(DESIGN.md, "Whole sweeps: the protocol beyond the paper"), the oracle the
Rust one (`ptseg_rs.sweep_truth`, `sweep_error_table`, `sweep_ceiling`) is
checked against. It uses no metric code of ptseg_rs: only its readers and
the calibration's matrix.

* Objects: each non-DontCare KITTI box's points on the full sweep (velodyne
  to rectified camera with R0_rect @ Tr_velo_to_cam; inside when
  |x_obj| <= l/2, |z_obj| <= w/2, -h <= y_obj <= 0), heights above the
  bottom face; or each (thing class, instance id > 0) of SemanticKITTI
  labels, heights above the instance's lowest point.
* "trimmed": points at most `FLOOR` above their object's floor leave the
  evaluation cloud, on both sides; objects need `MIN_POINTS` points left.
  "strict": every point, objects with one. Objects with a judged point in
  another object are skipped.
* Labels < 0 are no segment: never C*, and a judged point labelled so makes
  its object over-segmented.
* Held et al.: C* = argmax |C & G| over segments in the evaluation cloud
  (ties: the smaller C, then the lower label); under when 3|C* & G| < 2|C*|,
  over when |C* & G| < |G|.
* Ceiling of a hierarchy over the sweep points `kept`: an object is reachable
  when some component at some level holds all its judged points and
  3|G| >= 2|node in the evaluation cloud|; misses are "lost" (a judged point
  not in `kept`), else "split" (not one component at the coarsest level),
  else "impure".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FLOOR = 0.2
MIN_POINTS = 10
NEAR = 15.0
MODES = ("trimmed", "strict")

# semantic-kitti.yaml: the raw ids the learning map sends to its eight
# thing classes (bus and on-rails are other-vehicle; moving-X is X).
THINGS = {
    10: "car",
    252: "car",
    11: "bicycle",
    15: "motorcycle",
    18: "truck",
    258: "truck",
    13: "other-vehicle",
    16: "other-vehicle",
    20: "other-vehicle",
    256: "other-vehicle",
    257: "other-vehicle",
    259: "other-vehicle",
    30: "person",
    254: "person",
    31: "bicyclist",
    253: "bicyclist",
    32: "motorcyclist",
    255: "motorcyclist",
}
THING_ORDER = ["car", "bicycle", "motorcycle", "truck", "other-vehicle", "person", "bicyclist", "motorcyclist"]


@dataclass
class Obj:
    cls: str
    idx: np.ndarray  # sweep indices, ascending
    height: np.ndarray  # above the floor (m), float64


def kitti_objects(points: np.ndarray, labels: list, calib) -> list[Obj]:
    m = np.asarray(calib.velo_to_rect_matrix, np.float64)
    rect = points[:, :3].astype(np.float64) @ m[:3, :3].T + m[:3, 3]
    out = []
    for lab in labels:
        if lab.type == "DontCare":
            continue
        h, w, length = lab.dimensions
        d = rect - np.asarray(lab.location, np.float64)
        c, s = np.cos(lab.rotation_y), np.sin(lab.rotation_y)
        xo = c * d[:, 0] - s * d[:, 2]
        zo = s * d[:, 0] + c * d[:, 2]
        yo = d[:, 1]
        inside = (np.abs(xo) <= length / 2) & (np.abs(zo) <= w / 2) & (yo >= -h) & (yo <= 0)
        idx = np.flatnonzero(inside)
        out.append(Obj(lab.type, idx, -yo[idx]))
    return out


def instance_objects(points: np.ndarray, packed: np.ndarray) -> list[Obj]:
    packed = np.asarray(packed, np.uint32)
    sem, inst = packed & 0xFFFF, packed >> 16
    cls = np.array([THING_ORDER.index(THINGS[s]) if s in THINGS else -1 for s in sem.tolist()], np.int64)
    ok = (cls >= 0) & (inst > 0)
    out = []
    for k, i in sorted({(int(a), int(b)) for a, b in zip(cls[ok], inst[ok], strict=True)}):
        idx = np.flatnonzero(ok & (cls == k) & (inst == i))
        z = points[idx, 2].astype(np.float64)
        out.append(Obj(THING_ORDER[k], idx, z - z.min()))
    return out


@dataclass
class Judged:
    obj: int
    idx: np.ndarray
    range: float


def eval_set(objs: list[Obj], points: np.ndarray, mode: str) -> tuple[np.ndarray, list[Judged]]:
    n = len(points)
    member = np.zeros(n, np.int64)
    floor = np.zeros(n, bool)
    for o in objs:
        member[o.idx] += 1
        floor[o.idx[o.height <= FLOOR]] = True
    mask = ~floor if mode == "trimmed" else np.ones(n, bool)
    judged = []
    for k, o in enumerate(objs):
        g = o.idx[(o.height > FLOOR) & mask[o.idx]] if mode == "trimmed" else o.idx
        if len(g) < (MIN_POINTS if mode == "trimmed" else 1) or (member[g] > 1).any():
            continue
        c = points[g, :3].astype(np.float64).mean(axis=0)
        judged.append(Judged(k, g, float(np.linalg.norm(c))))
    return mask, judged


def evaluate(objs: list[Obj], points: np.ndarray, labels: np.ndarray, mode: str) -> list[dict]:
    labels = np.asarray(labels, np.int64)
    mask, judged = eval_set(objs, points, mode)
    real = mask & (labels >= 0)
    sizes = np.bincount(labels[real], minlength=int(labels.max(initial=-1)) + 1)
    out = []
    for j in judged:
        lab = labels[j.idx]
        r = lab[lab >= 0]
        if len(r) == 0:
            seg, inter, size, under, over = None, 0, 0, False, True
        else:
            u, cnt = np.unique(r, return_counts=True)
            cand = u[cnt == cnt.max()]
            seg = int(cand[np.argmin(sizes[cand])])  # smallest; argmin keeps the lowest label
            inter, size = int(cnt.max()), int(sizes[seg])
            under, over = 3 * inter < 2 * size, inter < len(j.idx)
        out.append(
            dict(
                object=j.obj,
                cls=objs[j.obj].cls,
                range=j.range,
                segment=seg,
                intersection=inter,
                segment_size=size,
                object_size=len(j.idx),
                lost=int((lab < 0).sum()),
                under=bool(under),
                over=bool(over),
            )
        )
    return out


def table(records: list[dict], key_under: str = "under", key_over: str = "over") -> dict:
    """{"all": (objects, under, over), "near": ..., "class": {cls: ((all), (near))}}, counts."""

    def counts(rs):
        return (len(rs), sum(r[key_under] for r in rs), sum(r[key_over] for r in rs))

    near = [r for r in records if r["range"] <= NEAR]
    classes = sorted({r["cls"] for r in records})
    return dict(
        all=counts(records),
        near=counts(near),
        cls={
            c: (counts([r for r in records if r["cls"] == c]), counts([r for r in near if r["cls"] == c]))
            for c in classes
        },
    )


def ceiling(objs: list[Obj], points: np.ndarray, levels: list[np.ndarray], kept: np.ndarray, mode: str) -> list[dict]:
    """`levels`: per hierarchy level, each kept point's component label
    (level 0 the coarsest); `kept[j]` is hierarchy point j's sweep index."""
    n = len(points)
    mask, judged = eval_set(objs, points, mode)
    sweep_levels = []
    for lv in levels:
        full = np.full(n, -1, np.int64)
        full[np.asarray(kept, np.int64)] = np.asarray(lv, np.int64)
        size = np.bincount(full[mask & (full >= 0)], minlength=int(full.max(initial=-1)) + 1)
        sweep_levels.append((full, size))
    out = []
    for j in judged:
        g = j.idx
        reachable = False
        for full, size in sweep_levels:
            lab = full[g]
            if lab[0] >= 0 and (lab == lab[0]).all() and 3 * len(g) >= 2 * int(size[lab[0]]):
                reachable = True
                break
        top = sweep_levels[0][0][g]
        if reachable:
            miss = None
        elif (top < 0).any():
            miss = "lost"
        elif (top != top[0]).any():
            miss = "split"
        else:
            miss = "impure"
        out.append(
            dict(
                object=j.obj,
                cls=objs[j.obj].cls,
                range=j.range,
                miss=miss,
                lost=int((top < 0).sum()),
                under=miss == "impure",
                over=miss in ("lost", "split"),
            )
        )
    return out
