"""`segment_scan` speed on the shared raw KITTI sweeps, its stage split, and
the peers on the same sweeps in the same run.

Per sweep, every method runs once to warm up and then `--repeat` times in
a row, the methods in turn (the order rotates from sweep to sweep), so each
is timed as a user running it on a stream of sweeps sees it, and a change
in the machine's load over a few seconds touches them all alike. With
`--interleave`, each of `--repeat` rounds runs every method once instead:
each call then follows another method's, whose memory traffic has evicted
its caches (TRAVEL's slows the `segment_scan` call after it by 10-20 %;
see `benches/README.md`; `--after` measures it), so both figures are worth
printing. Printed per sweep:
the median of `segment_scan` with its defaults (embedded sweep model) and
the stage split of its median run (crop = re-centring and crops,
sensor_height = the sensor-height estimate, ground = the ground model's
fit, reattach = re-attachment, then the search's
hierarchy, preprocessing, scoring = sampling indices + onnxruntime, and
search, then settle = settling, its local ground surface included), the
scored nodes; and the median of each peer:

* `remove_ground + EC(1)`: the library's ground removal and one Euclidean
  clustering at 1 m of what is left, the best single-threshold baseline;
* `Patchwork++ + EC(1)`: pypatchworkpp's ground (KITTI parameters, one
  frame) and the same clustering; only when `pypatchworkpp` imports (the
  `bench` extra on Linux);
* `TRAVEL`: travel-seg's ground and object clustering (its defaults), only
  when `travel-seg` imports;
* with `--baseline`, `segment_scan` with the previous release's defaults
  (`PREVIOUS`: the paper's four levels, Euclidean distance, `avg`, 10
  points, no re-attachment, gate or sharing), same model.

Then the median over sweeps of each, and segment_scan's ratio to each peer.

    .venv/bin/python benches/python/bench_scan.py [--kitti DIR] [--repeat N]
        [--model PATH] [--threads N] [--spin] [--no-peers] [--interleave | --after]
        [segment_scan options as k=v ...]

Time the wheel users get (a release build: `make bench-scan` installs it
into `.venv-bench` with the peers and runs this script); `make dev`'s
editable build is built for fast rebuilds and runs a few per cent slower.

`--threads` sets onnxruntime's intra-op threads, `--spin` lets its idle
threads busy-wait (off by default; see `OnnxScorer`). Extra `k=v` arguments
are passed to `segment_scan` (`objective=avg`, `max_extent=inf`, ...).
"""

from __future__ import annotations

import argparse
import ast
import os
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import ptseg_rs
from ptseg_rs.models import default_model_path

ROOT = Path(__file__).resolve().parents[2]
SHARED = Path(os.environ.get("PTSEG_SHARED", ROOT.parent / "shared"))
#: segment_scan's defaults before the sweep defaults (for --baseline).
PREVIOUS: dict[str, Any] = dict(
    eps=ptseg_rs.DEFAULT_EPS,
    z_scale=1.0,
    objective="avg",
    min_points=10,
    reattach_radius=0.0,
    reattach_floor_radius=0.0,
    max_extent=float("inf"),
    max_height=float("inf"),
    share_ratio=0.0,
)
STAGES = (
    "crop_s",
    "sensor_height_s",
    "ground_fit_s",
    "reattach_s",
    "hierarchy_s",
    "preprocess_s",
    "scoring_s",
    "search_s",
    "settle_s",
)


def ec_after_ground(points: np.ndarray) -> int:
    """The library's baseline: `remove_ground`, then EC at 1 m."""
    g = ptseg_rs.remove_ground(points)
    rest = points[~np.asarray(g.mask)]
    return len(np.unique(ptseg_rs.euclidean_clusters(rest, 1.0)))


def patchwork_peer() -> Callable[[np.ndarray], int] | None:
    """Patchwork++ (pypatchworkpp, KITTI parameters) then EC at 1 m, or None
    when pypatchworkpp is not installed."""
    try:
        import pypatchworkpp as pw
    except ImportError:
        return None
    params = pw.Parameters()
    params.verbose = False
    pp = pw.patchworkpp(params)

    def run(points: np.ndarray) -> int:
        pp.estimateGround(np.ascontiguousarray(points[:, :4], dtype=np.float64))
        mask = np.ones(len(points), bool)
        mask[np.asarray(pp.getGroundIndices())] = False
        rest = points[mask]
        return len(np.unique(ptseg_rs.euclidean_clusters(rest, 1.0)))

    return run


def travel_peer() -> Callable[[np.ndarray], int] | None:
    """TRAVEL (travel-seg, its default parameters: ground, then its range-image
    object clustering), its two stages built once; None when travel-seg is
    not installed. Its C++ side prints per frame: kept off the output. The
    leftover attachment `ptseg eval --raw` adds is not timed (a scipy
    query, about 10 ms)."""
    try:
        import travel_seg as ts
    except ImportError:
        return None
    from ptseg_rs.stream.tasks import QuietNative

    with QuietNative():
        tgs, aos = ts.TravelGroundSeg(None), ts.ObjectCluster(None)

    def run(points: np.ndarray) -> int:
        pts = np.ascontiguousarray(points[:, :4], dtype=np.float32)
        with QuietNative():
            ground, _ = tgs.estimate_ground(pts)
            labels = aos.segment_objects(pts[~ground])
        return len(np.unique(labels))

    return run


def parse_options(items: list[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items:
        k, _, v = item.partition("=")
        try:
            out[k] = ast.literal_eval(v)
        except (ValueError, SyntaxError):
            out[k] = float(v) if v in ("inf", "-inf") else v
    return out


def time_after(methods: dict[str, Callable[[np.ndarray], object]], kitti: Path, repeat: int) -> None:
    """`segment_scan` timed right after one call of each other method (and
    after nothing), `repeat` times per sweep, the predecessors in turn:
    the median over sweeps of the per-sweep medians, per predecessor."""
    ours = methods["segment_scan"]
    before: dict[str, Callable[[np.ndarray], object] | None] = {"nothing": None}
    before.update({m: fn for m, fn in methods.items() if m != "segment_scan"})
    per: dict[str, list[float]] = {m: [] for m in before}
    for frame in ptseg_rs.KittiDataset(kitti):
        pts = frame.points
        ours(pts)  # warm-up
        times: dict[str, list[float]] = {m: [] for m in before}
        for _ in range(repeat):
            for name, fn in before.items():
                if fn is not None:
                    fn(pts)
                t0 = time.perf_counter()
                ours(pts)
                times[name].append(time.perf_counter() - t0)
        for name, t in times.items():
            per[name].append(statistics.median(t))
    line = "; ".join(f"after {m} {statistics.median(t) * 1e3:.1f} ms" for m, t in per.items())
    print(f"segment_scan median over {len(per['nothing'])} frames: {line}; load {os.getloadavg()[0]:.1f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kitti", default=str(SHARED / "data" / "kitti" / "training"))
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--model", default=None, help="an .onnx model (default: the embedded sweep model)")
    ap.add_argument("--spin", action="store_true")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--no-peers", action="store_true", help="time segment_scan alone")
    ap.add_argument("--baseline", action="store_true", help="also time segment_scan with the previous defaults")
    ap.add_argument(
        "--interleave", action="store_true", help="one call of each method per round instead of a block per method"
    )
    ap.add_argument(
        "--after",
        action="store_true",
        help="time segment_scan right after each other method's call instead (what a peer's call costs the next one)",
    )
    ap.add_argument("options", nargs="*", help="segment_scan options, k=v")
    args = ap.parse_args()
    kitti = Path(args.kitti)
    if not kitti.is_dir():
        print(f"SKIPPED: {kitti} not found")
        return
    options = parse_options(args.options)
    path = args.model or default_model_path("sweep")
    model = ptseg_rs.OnnxScorer(path, threads=args.threads, spin=args.spin)
    methods: dict[str, Callable[[np.ndarray], object]] = {
        "segment_scan": lambda p: ptseg_rs.segment_scan(p, model, **options),
    }
    if args.baseline:
        methods["segment_scan, previous defaults"] = lambda p: ptseg_rs.segment_scan(p, model, **PREVIOUS)
    if not args.no_peers:
        methods["remove_ground + EC(1)"] = ec_after_ground
        pw = patchwork_peer()
        if pw is not None:
            methods["Patchwork++ + EC(1)"] = pw
        else:
            print("Patchwork++: pypatchworkpp not installed, skipped (pip install pypatchworkpp)")
        tr = travel_peer()
        if tr is not None:
            methods["TRAVEL"] = tr
        else:
            print("TRAVEL: travel-seg not installed, skipped (pip install travel-seg)")
    print(
        f"model {Path(path).name}, options {options or 'defaults'}, spin {args.spin}, threads {args.threads}, "
        f"{os.cpu_count()} CPUs, {ptseg_rs.num_threads()} Rust threads, load {os.getloadavg()[0]:.1f}"
    )
    if args.after:
        time_after(methods, kitti, args.repeat)
        return
    per_method: dict[str, list[float]] = {m: [] for m in methods}
    per_stage: dict[str, list[float]] = {k: [] for k in STAGES}
    print(f"timing: {'one call of each method per round' if args.interleave else 'a block of calls per method'}")
    for f, frame in enumerate(ptseg_rs.KittiDataset(kitti)):
        pts = frame.points
        names = list(methods)
        names = names[f % len(names) :] + names[: f % len(names)]
        times: dict[str, list[float]] = {m: [] for m in methods}
        runs = []
        # A method's first call warms it up and is not timed.
        if args.interleave:
            schedule = [name for _ in range(args.repeat + 1) for name in names]
        else:
            schedule = [name for name in names for _ in range(args.repeat + 1)]
        warm: set[str] = set()
        for name in schedule:
            t0 = time.perf_counter()
            res = methods[name](pts)
            dt = time.perf_counter() - t0
            if name not in warm:
                warm.add(name)
                continue
            times[name].append(dt)
            if name == "segment_scan":
                runs.append((dt, res.stats))  # type: ignore[attr-defined]
        runs.sort(key=lambda r: r[0])
        wall, stats = runs[len(runs) // 2]
        split = ", ".join(f"{k[:-2]} {stats[k] * 1e3:.1f}" for k in STAGES)
        peers = "; ".join(f"{m} {statistics.median(t) * 1e3:.1f}" for m, t in times.items() if m != "segment_scan")
        for m, t in times.items():
            per_method[m].append(statistics.median(t))
        for k in STAGES:
            per_stage[k].append(stats[k])
        print(
            f"{frame.id}: {stats['input']} points, {stats['kept']} kept ({stats['reattached']} re-attached), "
            f"{stats['scorer_items']} scored, {stats['nodes_gated']} gated; segment_scan median {wall * 1e3:.1f} ms "
            f"({split} ms)" + (f"; {peers} ms" if peers else ""),
            flush=True,
        )
    split = ", ".join(f"{k[:-2]} {statistics.median(v) * 1e3:.1f}" for k, v in per_stage.items())
    print(f"stage medians over frames (ms): {split}")
    ours = statistics.median(per_method["segment_scan"]) * 1e3
    print(f"median over {len(per_method['segment_scan'])} frames: segment_scan {ours:.1f} ms", end="")
    for m, t in per_method.items():
        if m != "segment_scan":
            med = statistics.median(t) * 1e3
            print(f"; {m} {med:.1f} ms (segment_scan / it: {ours / med:.2f}x)", end="")
    print(f"; load {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
