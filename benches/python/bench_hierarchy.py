"""The Euclidean-clustering hierarchy against scikit-learn and Open3D, in one process.

For each cloud (the foreground of KITTI 000021 and the raw scan 000001 from
../shared, or a seeded synthetic cloud where those are absent) this times
``ptseg_rs.build_hierarchy`` and the same four levels (eps 2, 1, 0.5, 0.25) with
``sklearn.cluster.DBSCAN(min_samples=1)`` and Open3D's
``cluster_dbscan(min_points=1)``, checks that every level's partition agrees,
and prints best and median wall times with the peers' ratios to ours. A peer
that is not installed is skipped with a message.

    python benches/python/bench_hierarchy.py [--repeat N] [--peer-repeat N]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

import ptseg_rs

EPS = ptseg_rs.DEFAULT_EPS
ROOT = Path(__file__).resolve().parents[2]
KITTI = Path(os.environ.get("PTSEG_SHARED", ROOT.parent / "shared")) / "data" / "kitti" / "training"


def read_scan(frame: str) -> np.ndarray:
    return np.fromfile(KITTI / "velodyne" / f"{frame}.bin", np.float32).reshape(-1, 4)


def foreground(frame: str) -> np.ndarray:
    """The points inside the frame's GT boxes (the paper's foreground)."""
    return ptseg_rs.KittiDataset(KITTI)[frame].ground_truth().foreground()[0]


def synthetic(n: int, seed: int = 7) -> np.ndarray:
    rng = np.random.default_rng(seed)
    ground = np.column_stack([rng.uniform(-50, 50, (n // 2, 2)), rng.normal(-1.7, 0.05, n // 2)])
    centers = rng.uniform([-40, -40, -1], [40, 40, 1], (60, 3))
    blobs = centers[rng.integers(0, 60, n - n // 2)] + rng.uniform([-2, -1, -0.8], [2, 1, 0.8], (n - n // 2, 3))
    return np.concatenate([ground, blobs]).astype(np.float32)


def canonical(labels: np.ndarray) -> np.ndarray:
    _, first, inverse = np.unique(labels, return_index=True, return_inverse=True)
    rank = np.empty(first.size, np.int64)
    rank[np.argsort(first)] = np.arange(first.size)
    return rank[inverse.ravel()]


def timed(fn: Callable[[], object], repeat: int) -> tuple[list[float], object]:
    times, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return times, out


def ours(xyz: np.ndarray) -> ptseg_rs.Hierarchy:
    """The timed call: the hierarchy holds every level (labels come after)."""
    return ptseg_rs.build_hierarchy(xyz, EPS)


def peers() -> dict[str, Callable[[np.ndarray], list[np.ndarray]]]:
    found: dict[str, Callable[[np.ndarray], list[np.ndarray]]] = {}
    try:
        from sklearn.cluster import DBSCAN

        def sklearn_levels(xyz: np.ndarray) -> list[np.ndarray]:
            return [DBSCAN(eps=e, min_samples=1).fit_predict(xyz) for e in EPS]

        found["scikit-learn"] = sklearn_levels
    except ImportError:
        print("SKIPPED scikit-learn: not installed (pip install scikit-learn)")
    try:
        import open3d as o3d

        def open3d_levels(xyz: np.ndarray) -> list[np.ndarray]:
            pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(xyz.astype(np.float64)))
            return [np.asarray(pcd.cluster_dbscan(eps=e, min_points=1, print_progress=False)) for e in EPS]

        found["Open3D"] = open3d_levels
    except ImportError:
        print("SKIPPED Open3D: not installed (pip install open3d)")
    return found


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=20, help="runs of ours per cloud")
    ap.add_argument("--peer-repeat", type=int, default=3, help="runs of each peer on small clouds")
    ap.add_argument("--raw-peer-repeat", type=int, default=1, help="runs of each peer on the raw scan (~15 s each)")
    args = ap.parse_args()

    if KITTI.is_dir():
        clouds = [
            ("000021 foreground", foreground("000021")[:, :3], False),
            ("000001 raw", read_scan("000001")[:, :3], True),
        ]
    else:
        print(f"SKIPPED real KITTI clouds: {KITTI} not found; synthetic clouds only")
        clouds = [("synthetic 4k", synthetic(4000), False), ("synthetic 120k", synthetic(120_000), True)]
    found = peers()
    print(f"ptseg_rs {ptseg_rs.__version__}, {ptseg_rs.num_threads()} threads, eps {EPS}\n")
    rows = []
    for name, xyz, big in clouds:
        xyz = np.ascontiguousarray(xyz, np.float32)
        ours(xyz)  # warm-up: thread pool, page faults
        our_times, hierarchy = timed(lambda xyz=xyz: ours(xyz), args.repeat)
        our_labels = [hierarchy.labels(k) for k in range(len(EPS))]
        row = [name, len(xyz), min(our_times), statistics.median(our_times)]
        for peer, fn in found.items():
            reps = args.raw_peer_repeat if big else args.peer_repeat
            peer_times, peer_labels = timed(lambda fn=fn, xyz=xyz: fn(xyz), reps)
            for k, e in enumerate(EPS):
                agree = np.array_equal(canonical(our_labels[k]), canonical(peer_labels[k]))
                assert agree, f"{peer} disagrees with ptseg_rs on {name} at eps {e}"
            row += [peer, min(peer_times), statistics.median(peer_times)]
        rows.append(row)

    header = f"{'cloud':<20}{'points':>9}{'ours best':>12}{'ours med':>12}"
    for peer in found:
        header += f"{peer + ' best':>20}{'ratio':>9}{'median':>12}{'ratio':>9}"
    print(header)
    for row in rows:
        name, n, best, med = row[:4]
        line = f"{name:<20}{n:>9}{best * 1e3:>10.2f}ms{med * 1e3:>10.2f}ms"
        for i in range(4, len(row), 3):
            pbest, pmed = row[i + 1], row[i + 2]
            line += f"{pbest * 1e3:>18.1f}ms{pbest / best:>8.0f}x{pmed * 1e3:>10.1f}ms{pmed / med:>8.0f}x"
        print(line)
    print("\nAll partitions agree with every peer at every level.")
    print("Ratios: peer time / ours (best vs best, median vs median).")


if __name__ == "__main__":
    main()
