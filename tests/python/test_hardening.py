"""Hostile arguments and files (issue #18): every case is a clean exception
(an `Exception`, a `PtsegError` where the library decides), raised before
anything large is allocated, in bounded time, with nothing half-written."""

from __future__ import annotations

import time

import numpy as np

import ptseg_rs


def _cloud(n: int = 300, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(-5, 5, (n, 3)).astype(np.float32)


# --- 5: one far point ---------------------------------------------------------


def test_r18_far_point_clustering_stays_fast() -> None:
    xyz = ptseg_rs.simulate(1).points[:, :3]
    far = np.vstack([xyz, [[1e9, 0.0, 0.0]]]).astype(np.float32)

    def best(f: object) -> float:
        times = []
        for _ in range(2):
            t = time.perf_counter()
            f()  # type: ignore[operator]
            times.append(time.perf_counter() - t)
        return min(times)

    t_near = best(lambda: ptseg_rs.euclidean_clusters(xyz, 0.25))
    t_far = best(lambda: ptseg_rs.euclidean_clusters(far, 0.25))
    assert t_far < 10 * t_near + 0.5, (t_far, t_near)
    labels = ptseg_rs.euclidean_clusters(far, 0.25)
    assert np.array_equal(labels[:-1], ptseg_rs.euclidean_clusters(xyz, 0.25))
    # A sweep with a stray return far out: same labels for the other points.
    scan = ptseg_rs.simulate(2, clutter=True).points
    stray = np.vstack([scan, [[2e8, 0.0, 0.0, 0.0]]]).astype(np.float32)
    t = time.perf_counter()
    res = ptseg_rs.segment_scan(stray, "geometric")
    assert time.perf_counter() - t < 10.0
    assert res.origin == (0.0, 0.0, 0.0)
    np.testing.assert_array_equal(res.labels[:-1], ptseg_rs.segment_scan(scan, "geometric").labels)
