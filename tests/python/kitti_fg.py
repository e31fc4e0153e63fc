"""Test helpers: the paper's foreground (points in KITTI GT boxes) and its
under/over-segmentation error, in plain numpy, independent of the library."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _calib(path: Path) -> dict[str, np.ndarray]:
    out = {}
    for line in path.read_text().splitlines():
        if ":" in line:
            k, v = line.split(":", 1)
            out[k.strip()] = np.array([float(x) for x in v.split()])
    return out


def foreground(root: Path, frame: str) -> tuple[np.ndarray, np.ndarray]:
    """The points inside GT boxes of `frame` (N, 4) and each point's object
    id (N,), -1 for points shared by overlapping boxes (their objects are
    skipped by the protocol)."""
    pts = np.fromfile(root / "velodyne" / f"{frame}.bin", np.float32).reshape(-1, 4)
    cal = _calib(root / "calib" / f"{frame}.txt")
    r0 = np.eye(4)
    r0[:3, :3] = cal["R0_rect"].reshape(3, 3)
    tr = np.eye(4)
    tr[:3, :4] = cal["Tr_velo_to_cam"].reshape(3, 4)
    homo = np.c_[pts[:, :3].astype(np.float64), np.ones(len(pts))]
    cam = (r0 @ tr @ homo.T).T[:, :3]
    masks = []
    for line in (root / "label_2" / f"{frame}.txt").read_text().splitlines():
        f = line.split()
        if not f or f[0] == "DontCare":
            continue
        h, w, length, x, y, z, ry = map(float, f[8:15])
        d = cam - np.array([x, y, z])
        c, s = np.cos(ry), np.sin(ry)
        xo, zo = c * d[:, 0] - s * d[:, 2], s * d[:, 0] + c * d[:, 2]
        masks.append((np.abs(xo) <= length / 2) & (np.abs(zo) <= w / 2) & (d[:, 1] >= -h) & (d[:, 1] <= 0))
    if not masks:
        return pts[:0], np.zeros(0, int)
    m = np.array(masks)
    count = m.sum(axis=0)
    keep = count > 0
    obj = np.where(count == 1, m.argmax(axis=0), -1)[keep]
    shared = np.unique(m[:, count > 1].nonzero()[0])
    obj[np.isin(obj, shared)] = -1
    return pts[keep], obj


def seg_error(labels: np.ndarray, obj: np.ndarray) -> tuple[int, int, int]:
    """(under, over, objects): the paper's under/over-segmentation counts."""
    sizes = np.bincount(labels)
    under = over = n = 0
    for o in np.unique(obj[obj >= 0]):
        g = obj == o
        inter = np.bincount(labels[g], minlength=len(sizes))
        best = inter.max()
        cands = np.flatnonzero(inter == best)
        i = cands[np.argmin(sizes[cands])]
        n += 1
        under += int(best / sizes[i] < 2 / 3)
        over += int(best / g.sum() < 1)
    return under, over, n
