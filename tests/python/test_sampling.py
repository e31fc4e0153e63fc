"""`sampling_indices` (src/sampling.rs) against a plain numpy PointNet++
reference: farthest-point sampling from index 0, ball query in index order."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

import ptseg_rs


def fps_ref(x: np.ndarray, n: int) -> np.ndarray:
    dist = np.full(len(x), np.inf, np.float32)
    out, last = [], 0
    for _ in range(n):
        out.append(last)
        d = ((x - x[last]) ** 2).sum(axis=1, dtype=np.float32)
        dist = np.minimum(dist, d)
        last = int(np.argmax(dist))
    return np.array(out)


def ball_ref(x: np.ndarray, centres: np.ndarray, r: float, k: int) -> np.ndarray:
    rows = []
    for c in centres:
        d = ((x - x[c]) ** 2).sum(axis=1, dtype=np.float32)
        hit = np.flatnonzero(d < np.float32(r) * np.float32(r))[:k]
        rows.append(np.r_[hit, np.full(k - len(hit), hit[0])])
    return np.array(rows)


LEVELS = [(32, [0.3, 0.8], [8, 16]), (8, [1.0], [8])]


def test_matches_numpy_reference():
    rng = np.random.default_rng(0)
    x = (rng.standard_normal((5, 128, 3)) * [2.0, 1.0, 0.5]).astype(np.float32)
    out = ptseg_rs.sampling_indices(x, LEVELS)
    assert sorted(out) == ["fps1", "fps2", "group1_0", "group1_1", "group2_0"]
    assert out["fps1"].shape == (5, 32) and out["group1_1"].shape == (5, 32, 16) and out["group2_0"].shape == (5, 8, 8)
    for b in range(5):
        f1 = fps_ref(x[b], 32)
        np.testing.assert_array_equal(out["fps1"][b], f1)
        np.testing.assert_array_equal(out["group1_0"][b], ball_ref(x[b], f1, 0.3, 8))
        np.testing.assert_array_equal(out["group1_1"][b], ball_ref(x[b], f1, 0.8, 16))
        c = x[b][f1]
        f2 = fps_ref(c, 8)
        np.testing.assert_array_equal(out["fps2"][b], f2)
        np.testing.assert_array_equal(out["group2_0"][b], ball_ref(c, f2, 1.0, 8))
    assert all(v.dtype == np.int64 for v in out.values())


def test_each_item_independent_of_its_batch_position():
    x = np.random.default_rng(1).uniform(-2, 2, (40, 64, 3)).astype(np.float32)
    a = ptseg_rs.sampling_indices(x, LEVELS)
    b = ptseg_rs.sampling_indices(x[::-1].copy(), LEVELS)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k][::-1])


# Run in a fresh interpreter: the thread pool is sized once per process
# (PTSEG_NUM_THREADS), so each thread count needs its own process.
_DIGEST = """
import hashlib, numpy as np, ptseg_rs
h = hashlib.sha256()
x = np.random.default_rng(1).uniform(-2, 2, (40, 64, 3)).astype(np.float32)
for v in ptseg_rs.sampling_indices(x, LEVELS).values():
    h.update(np.ascontiguousarray(v).tobytes())
frame = ptseg_rs.simulate(3)
fg, _, _ = ptseg_rs.ground_truth(frame.points, frame.labels, frame.calib).foreground()
h.update(ptseg_rs.build_hierarchy(fg).order.tobytes())
seg = ptseg_rs.segment(fg, "geometric", seed=5)
h.update(np.asarray(seg.labels).tobytes())
h.update(ptseg_rs.preprocess(fg[:, :3], [np.arange(len(fg))], seed=5).tobytes())
print(ptseg_rs.num_threads(), h.hexdigest())
"""


def test_results_do_not_depend_on_the_thread_count():
    seen = {}
    for threads in (1, 2, 3):
        env = {**os.environ, "PTSEG_NUM_THREADS": str(threads)}
        out = subprocess.run(
            [sys.executable, "-c", f"LEVELS = {LEVELS!r}\n" + _DIGEST], env=env, capture_output=True, text=True
        )
        assert out.returncode == 0, out.stderr
        used, digest = out.stdout.split()
        assert int(used) == threads
        seen[threads] = digest
    # One digest over sampling, hierarchy, segment and preprocessing results.
    assert len(set(seen.values())) == 1, seen


def test_bad_input():
    with pytest.raises(ptseg_rs.InvalidArgumentError):
        ptseg_rs.sampling_indices(np.zeros((2, 8, 2), np.float32), LEVELS)
    with pytest.raises(ptseg_rs.InvalidArgumentError):
        ptseg_rs.sampling_indices(np.zeros((2, 8, 3), np.float32), [(4, [0.1, 0.2], [2])])
    with pytest.raises(ptseg_rs.NonFiniteError):
        ptseg_rs.sampling_indices(np.full((1, 8, 3), np.nan, np.float32), LEVELS)
