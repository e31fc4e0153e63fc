"""Ground removal on the shared real scans: recall of the ground classes,
what it takes from objects, and (`--segment`) what `segment_scan`'s search
makes of the ground it leaves.

Printed per scan:

* SemanticKITTI 000700 (its sensor at (0.06, -99.8, 0), found by fitting a
  circle to its innermost ground ring) and 000750: recall of road,
  parking, sidewalk and terrain (classes 9, 10, 11, 17 of the 20-class
  map), terrain alone, and the share of thing points (classes 1-8) called
  ground;
* RELLIS-3D 000104 (`sensor_height=1.25`, its zero returns left out):
  recall of grass, concrete, puddle and mud, and the share of person,
  fence, bush and tree points called ground;
* KITTI: the boxes losing a point more than 0.2 m above their bottom face
  to the ground (held-out sweeps, all 8, the 31 tracking frames), and the
  share of those box points called ground.

`--grow` adds the ground-growing rule measured and not kept (see "Ground
recall and object loss" in `benches/README.md`), written here in numpy:
from the ground `remove_ground` leaves, a non-ground point up to
`--grow-height` above its plane with nothing standing over it (no other
non-ground point within `--grow-clearance` in xy and 0.1-2.5 m higher)
joins the ground when a ground point lies within `--grow-radius` in xy and
`--grow-step` in z, until no point joins. `--segment` also runs the sweep
search (`SCAN_DEFAULTS`, the embedded sweep model) on the points each
ground leaves and prints the floor-trimmed error on the held-out KITTI
sweeps and on every second frame of tracking 0001 (validation).

    .venv/bin/python benches/python/eval_ground.py [--grow] [--segment] [--scan] [--peers] [options as k=v ...]

`--scan` measures the ground of `segment_scan`'s labels instead (its
defaults, the embedded sweep model: ground removal, then settling after
the search; the sensor height estimated from each sweep unless the scan
gives one, as for `remove_ground`); `--scan settle_height=0` is the same
without settling.

`--peers` adds the same rows for the peers' ground (Patchwork++ from
`pypatchworkpp`, TRAVEL's ground stage from `travel-seg`; `make bench-scan`'s
`.venv-bench` has both), each skipped with a note when not installed.
"""

from __future__ import annotations

import argparse
import os
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import ptseg_rs

ROOT = Path(__file__).resolve().parents[2]
SHARED = Path(os.environ.get("PTSEG_SHARED", ROOT.parent / "shared"))
HELD_OUT = ("000007", "000010", "000021", "000114", "004139")
SK_GROUND, SK_TERRAIN = (9, 10, 11, 17), 17
RELLIS_GROUND, RELLIS_STANDING = (3, 23, 31, 33), (4, 17, 18, 19)

Ground = Callable[[np.ndarray, dict[str, Any]], np.ndarray]


def plain(options: dict[str, Any]) -> Ground:
    """`remove_ground` with `options` (and the scan's own keywords)."""

    def run(points: np.ndarray, kw: dict[str, Any]) -> np.ndarray:
        return np.asarray(ptseg_rs.remove_ground(points, **options, **kw).mask)

    return run


def scanned(options: dict[str, Any]) -> Ground:
    """The points `segment_scan` (with `options`) labels ground."""
    model = ptseg_rs.OnnxScorer(ptseg_rs.models.default_model_path("sweep"))

    def run(points: np.ndarray, kw: dict[str, Any]) -> np.ndarray:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ptseg_rs.SensorHeightWarning)
            res = ptseg_rs.segment_scan(points, model, **options, **kw)
        return np.asarray(res.labels == ptseg_rs.GROUND_LABEL)

    return run


def grown(options: dict[str, Any], radius: float, step: float, height: float, clearance: float) -> Ground:
    """`remove_ground`, then the ground grown along smooth surfaces."""
    from scipy.spatial import cKDTree

    def run(points: np.ndarray, kw: dict[str, Any]) -> np.ndarray:
        xyz = np.ascontiguousarray(points[:, :3], dtype=np.float32)
        g = ptseg_rs.remove_ground(xyz, **options, **kw)
        mask, h = np.asarray(g.mask), np.asarray(g.height)
        cand = ~mask & (h > 0) & (h <= height)
        standing = np.flatnonzero(~mask & ~cand)
        idx = np.flatnonzero(cand)
        if len(idx) and len(standing):
            near = cKDTree(xyz[standing, :2]).query_ball_point(xyz[idx, :2], clearance)
            z = xyz[:, 2]
            # Standing over it: 0.1-2.5 m higher.
            over = [bool(np.any(np.abs(z[standing[js]] - z[i] - 1.3) < 1.2)) for i, js in zip(idx, near, strict=True)]
            cand[idx[np.asarray(over, bool)]] = False
        idx = np.flatnonzero(cand)
        out = mask.copy()
        if not len(idx):
            return out
        pairs = cKDTree(xyz[:, :2]).query_ball_point(xyz[idx, :2], radius)
        src = np.repeat(idx, [len(q) for q in pairs])
        dst = np.concatenate([np.asarray(q, dtype=np.int64) for q in pairs])
        keep = np.abs(xyz[src, 2] - xyz[dst, 2]) <= step
        src, dst = src[keep], dst[keep]
        while True:
            new = np.unique(src[out[dst] & ~out[src]])
            if not len(new):
                return out
            out[new] = True

    return run


def semantic(ground: Ground) -> list[str]:
    rows = []
    base = SHARED / "data" / "semantic"
    for name, origin in (("000700", (0.06, -99.8, 0.0)), ("000750", (0.0, 0.0, 0.0))):
        pts = np.load(base / "semantickitti" / f"{name}_points.npy").astype(np.float32)
        lab = np.load(base / "semantickitti" / f"{name}_labels.npy").reshape(-1)
        m = ground(pts - np.asarray(origin, np.float32), {})
        g, things = np.isin(lab, SK_GROUND), (lab >= 1) & (lab <= 8)
        rows.append(
            f"SemanticKITTI {name}: recall {100 * m[g].mean():.2f} % (terrain {100 * m[lab == SK_TERRAIN].mean():.2f}),"
            f" things called ground {100 * m[things].mean():.2f} %"
        )
    pts = np.fromfile(base / "rellis3d" / "000104.bin", np.float32).reshape(-1, 4)
    lab = np.fromfile(base / "rellis3d" / "000104.label", np.uint32) & 0xFFFF
    valid = np.abs(pts[:, :3]).sum(axis=1) > 0
    m = np.zeros(len(pts), bool)
    m[valid] = ground(pts[valid], {"sensor_height": 1.25})
    g, st = np.isin(lab, RELLIS_GROUND) & valid, np.isin(lab, RELLIS_STANDING) & valid
    rows.append(
        f"RELLIS-3D 000104: recall {100 * m[g].mean():.2f} %, standing called ground {100 * m[st].mean():.2f} %"
    )
    return rows


def kitti_frames() -> list[tuple[str, Any]]:
    data = SHARED / "data"
    frames: list[tuple[str, Any]] = [(f.id, f) for f in ptseg_rs.KittiDataset(data / "kitti" / "training")]
    frames += [("tracking", f) for f in ptseg_rs.KittiTrackingDataset(data / "kitti_tracking" / "training", "0001")]
    return frames


def box_losses(ground: Ground) -> str:
    lost = {"held": 0, "all": 0, "tracking": 0}
    high = taken = 0
    for fid, f in kitti_frames():
        m = ground(f.points, {})
        truth = ptseg_rs.sweep_truth(f.points, boxes=f.labels, calib=f.calib)
        for idx, h in zip(truth.object_points, truth.heights, strict=True):
            top = idx[h > 0.2]
            loses = bool(m[top].any())
            if fid == "tracking":
                lost["tracking"] += loses
                continue
            lost["all"] += loses
            lost["held"] += loses and fid in HELD_OUT
            high, taken = high + len(top), taken + int(m[top].sum())
    return (
        f"KITTI boxes losing a point more than 0.2 m above their bottom: held-out {lost['held']} / all 8: {lost['all']}"
        f" / tracking {lost['tracking']}; those box points called ground {100 * taken / max(high, 1):.2f} %"
    )


def segmented(ground: Ground) -> str:
    """The floor-trimmed error of the sweep search on the points `ground` leaves."""
    d = ptseg_rs.SCAN_DEFAULTS
    model = ptseg_rs.OnnxScorer(ptseg_rs.models.default_model_path("sweep"))
    opts = {k: d[k] for k in ("eps", "z_scale", "objective", "min_points", "max_extent", "max_height", "share_ratio")}
    opts.update(segment_cost=d["segment_cost"], fragment_radius=d["fragment_radius"], small_score=0.0, warn_sweep=False)

    def table(frames: list[Any]) -> dict[str, float]:
        total = None
        for f in frames:
            prepared = ptseg_rs._ptseg_rs.prepare_scan(f.points, origin=None, ground=True, estimate_sensor_height=True)
            m = ground(f.points, {"sensor_height": prepared.sensor_height})
            kept = np.flatnonzero(~m)
            seg = ptseg_rs.segment(f.points[kept, :3], model, **opts)
            labels = np.full(len(f.points), -1, np.int64)
            labels[kept] = np.asarray(seg.labels)
            t = ptseg_rs.sweep_error_table(ptseg_rs.sweep_truth(f.points, boxes=f.labels, calib=f.calib), labels)
            total = t if total is None else total.merged(t)
        assert total is not None
        return total.all

    kitti = ptseg_rs.KittiDataset(SHARED / "data" / "kitti" / "training")
    trk = ptseg_rs.KittiTrackingDataset(SHARED / "data" / "kitti_tracking" / "training", "0001")
    held, val = table([kitti[i] for i in HELD_OUT]), table([trk[i] for i in trk.frames[::2]])
    return (
        f"segment_scan's search, floor-trimmed total: held-out KITTI {held['total']:.1f}"
        f" ({held['objects']:.0f} objects),"
        f" tracking 0001 every second frame {val['total']:.1f} ({val['objects']:.0f}; under {val['under']:.1f},"
        f" over {val['over']:.1f})"
    )


def _xyzi(points: np.ndarray, dtype: type) -> np.ndarray:
    """(N, 4) x, y, z, intensity (0 where the scan has none)."""
    out = np.zeros((len(points), 4), dtype)
    out[:, : min(4, points.shape[1])] = points[:, :4]
    return out


def peer_grounds() -> dict[str, Ground]:
    """The peers' ground masks that import here: Patchwork++ (pypatchworkpp,
    KITTI parameters, the scan's sensor height where given) and TRAVEL
    (travel-seg's ground stage, its defaults)."""
    from ptseg_rs.stream.tasks import QuietNative

    peers: dict[str, Ground] = {}
    try:
        import pypatchworkpp as pw

        def patchwork(points: np.ndarray, kw: dict[str, Any]) -> np.ndarray:
            params = pw.Parameters()
            params.verbose = False
            if "sensor_height" in kw:
                params.sensor_height = kw["sensor_height"]
            with QuietNative():  # its C++ side prints on construction
                pp = pw.patchworkpp(params)
                pp.estimateGround(np.ascontiguousarray(_xyzi(points, np.float64)))
            mask = np.zeros(len(points), bool)
            mask[np.asarray(pp.getGroundIndices(), np.int64)] = True
            return mask

        peers["Patchwork++"] = patchwork
    except ImportError:
        print("Patchwork++: pypatchworkpp not installed, skipped (pip install pypatchworkpp)")
    try:
        import travel_seg as ts

        def travel(points: np.ndarray, kw: dict[str, Any]) -> np.ndarray:
            with QuietNative():
                ground, _ = ts.TravelGroundSeg(None).estimate_ground(_xyzi(points, np.float32))
            return np.asarray(ground, bool)

        peers["TRAVEL"] = travel
    except ImportError:
        print("TRAVEL: travel-seg not installed, skipped (pip install travel-seg)")
    return peers


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grow", action="store_true", help="add the ground-growing rule (measured, not kept)")
    ap.add_argument("--grow-radius", type=float, default=0.25)
    ap.add_argument("--grow-step", type=float, default=0.05)
    ap.add_argument("--grow-height", type=float, default=0.3)
    ap.add_argument("--grow-clearance", type=float, default=0.4)
    ap.add_argument("--segment", action="store_true", help="also run the sweep search on the ground's leftovers")
    ap.add_argument("--peers", action="store_true", help="also the peers' ground: Patchwork++, TRAVEL (if installed)")
    ap.add_argument("--scan", action="store_true", help="the ground of segment_scan's labels (settling included)")
    ap.add_argument("options", nargs="*", help="remove_ground (or, with --scan, segment_scan) options, k=v")
    args = ap.parse_args()
    if not (SHARED / "data" / "semantic").is_dir():
        print(f"SKIPPED: {SHARED / 'data' / 'semantic'} not found")
        return
    options = {k: float(v) for k, _, v in (o.partition("=") for o in args.options)}
    if args.scan and (args.grow or args.segment):
        ap.error("--scan measures segment_scan's own ground: not with --grow or --segment")
    ground = scanned(options) if args.scan else plain(options)
    if args.grow:
        ground = grown(options, args.grow_radius, args.grow_step, args.grow_height, args.grow_clearance)
    what = "segment_scan" if args.scan else "remove_ground"
    print(f"{what} {options or 'defaults'}" + (", grown" if args.grow else ""))
    for row in semantic(ground):
        print(row)
    print(box_losses(ground))
    if args.segment:
        print(segmented(ground))
    for name, peer in (peer_grounds() if args.peers else {}).items():
        print(name)
        for row in semantic(peer):
            print(row)
        print(box_losses(peer))


if __name__ == "__main__":
    main()
