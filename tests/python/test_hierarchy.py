"""Euclidean clustering and the hierarchy from Python, against an independent oracle.

The oracle is scipy: connected components of the radius graph from
``cKDTree.query_pairs(eps)`` (pairs at distance <= eps, the library's convention),
on the float32 coordinates widened to float64 as the library does.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

import ptseg_rs
from ptseg_rs import Hierarchy, InvalidArgumentError, NonFiniteError, build_hierarchy, euclidean_clusters

DEFAULT_EPS = ptseg_rs.DEFAULT_EPS
METHODS = ("grid", "parry-bvh")


def canonical(labels: np.ndarray) -> np.ndarray:
    """Labels renumbered 0..k in order of each component's first point."""
    labels = np.asarray(labels)
    if labels.size == 0:
        return labels.astype(np.int64)
    _, first, inverse = np.unique(labels, return_index=True, return_inverse=True)
    rank = np.empty(first.size, np.int64)
    rank[np.argsort(first)] = np.arange(first.size)
    return rank[inverse.ravel()]


def oracle(xyz: np.ndarray, eps: float) -> np.ndarray:
    """Canonical component labels of the graph "distance <= eps", from scipy."""
    n = len(xyz)
    if n == 0:
        return np.zeros(0, np.int64)
    pts = np.asarray(xyz, np.float32)[:, :3].astype(np.float64)
    pairs = cKDTree(pts).query_pairs(float(np.float32(eps)), output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs), np.int8), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    return canonical(labels)


def random_cloud(n: int, extent: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    xyz = rng.uniform(-extent, extent, size=(n, 3)).astype(np.float32)
    xyz[:, 2] /= extent  # street-like: flat in z
    return xyz


def check_hierarchy(h: Hierarchy, xyz: np.ndarray, eps: tuple[float, ...]) -> None:
    """Structure invariants, and every level equal to the oracle's partition."""
    n = len(xyz)
    assert h.num_points == n == len(h.order)
    assert len(h) == h.num_nodes
    assert np.array_equal(np.sort(h.order), np.arange(n))
    starts, ends, parents = h.starts, h.ends, h.parents
    assert np.array_equal(h.sizes, ends - starts)
    for k in range(h.num_nodes):
        p = parents[k]
        if p >= 0:
            assert p < k and starts[p] <= starts[k] and ends[k] <= ends[p]
            assert h.first_levels[k] == h.last_levels[p] + 1
        kids = h.children(k)
        if len(kids):
            # Children tile the parent's range, in order.
            assert starts[kids[0]] == starts[k] and ends[kids[-1]] == ends[k]
            assert np.array_equal(starts[kids[1:]], ends[kids[:-1]])
    roots = h.roots
    assert np.all(parents[roots] == -1) and set(roots.tolist()) == set(np.flatnonzero(parents == -1).tolist())
    for level, e in enumerate(eps):
        labels = h.labels(level)
        assert labels.shape == (n,)
        assert np.array_equal(canonical(labels), oracle(xyz, e)), f"level {level} eps {e}"
        # Each label is a node covering that level, holding exactly its points.
        for node in np.unique(labels)[:50]:
            assert np.array_equal(np.sort(h.points(int(node))), np.flatnonzero(labels == node))


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize(
    ("n", "extent", "eps"), [(500, 20.0, 0.5), (2000, 5.0, 0.25), (1500, 2.0, 0.1), (300, 1.0, 2.0)]
)
def test_random_clouds_match_oracle(method: str, n: int, extent: float, eps: float) -> None:
    xyz = random_cloud(n, extent, seed=n)
    got = euclidean_clusters(xyz, eps, method=method)
    assert got.dtype == np.uint32 and got.shape == (n,)
    assert np.array_equal(got, oracle(xyz, eps))


@pytest.mark.parametrize("method", METHODS)
def test_duplicates_and_exact_eps_pairs(method: str) -> None:
    # A 0.25 lattice: neighbours exactly eps apart, with duplicated points.
    g = np.stack(np.meshgrid(np.arange(8), np.arange(8), np.arange(3), indexing="ij"), -1).reshape(-1, 3)
    lattice = (g[(g.sum(1) * 7) % 5 != 0] * 0.25).astype(np.float32)
    xyz = np.concatenate([lattice, lattice[::4], np.full((20, 3), 0.5, np.float32)])
    for eps in (0.25, 0.2499999, 0.5, 0.125):
        assert np.array_equal(euclidean_clusters(xyz, eps, method=method), oracle(xyz, eps)), eps
    chain = np.zeros((30, 3), np.float32)
    chain[:, 0] = np.arange(30) * 0.5
    assert np.array_equal(euclidean_clusters(chain, 0.5, method=method), np.zeros(30))
    assert np.array_equal(euclidean_clusters(chain, 0.4999, method=method), np.arange(30))


def test_single_point_and_empty_cloud() -> None:
    h = build_hierarchy(np.array([[1.0, 2.0, 3.0]], np.float32))
    assert (h.num_nodes, h.num_points) == (1, 1)
    assert h.first_levels.tolist() == [0] and h.last_levels.tolist() == [3]
    assert h.parents.tolist() == [-1] and h.points(0).tolist() == [0]
    assert h.labels(3).tolist() == [0]
    empty = build_hierarchy(np.zeros((0, 3), np.float32))
    assert (len(empty), empty.num_points, empty.order.shape, empty.roots.shape) == (0, 0, (0,), (0,))
    assert empty.labels(0).shape == (0,)
    assert euclidean_clusters(np.zeros((0, 3)), 1.0).shape == (0,)
    assert repr(empty) == "Hierarchy(num_points=0, num_nodes=0, eps=(2, 1, 0.5, 0.25))"


@pytest.mark.parametrize("method", METHODS)
def test_hierarchy_on_random_cloud(method: str) -> None:
    xyz = random_cloud(3000, 8.0, seed=4)
    h = build_hierarchy(xyz, method=method)
    assert h.eps == DEFAULT_EPS
    check_hierarchy(h, xyz, DEFAULT_EPS)
    other = build_hierarchy(xyz.astype(np.float64), eps=[0.9, 0.3])
    assert other.eps == (pytest.approx(0.9), pytest.approx(0.3))
    check_hierarchy(other, xyz, (0.9, 0.3))


def test_input_layouts_and_views() -> None:
    xyz = random_cloud(400, 3.0, seed=2)
    with_r = np.concatenate([xyz, np.ones((400, 2), np.float32)], axis=1)
    a, b = build_hierarchy(xyz), build_hierarchy(with_r)
    assert np.array_equal(a.order, b.order) and np.array_equal(a.parents, b.parents)
    view = a.points(int(a.roots[0]))
    assert view.dtype == np.uint32 and not view.flags.writeable
    assert view.base is not None  # a view into `order`, not a copy
    with pytest.raises(ValueError):
        view[0] = 1
    with pytest.raises(IndexError):
        a.points(a.num_nodes)
    with pytest.raises(IndexError):
        a.children(-1)
    with pytest.raises(IndexError):
        a.labels(4)
    assert repr(a).startswith("Hierarchy(num_points=400, num_nodes=")


@pytest.mark.parametrize(
    ("eps", "message"),
    [
        ([], "at least one"),
        ([1.0, 1.0], "strictly descending"),
        ([0.5, 1.0], "strictly descending"),
        ([1.0, -0.5], "positive finite"),
        ([float("nan")], "positive finite"),
        ([float("inf")], "positive finite"),
    ],
)
def test_bad_eps(eps: list[float], message: str) -> None:
    with pytest.raises(InvalidArgumentError, match=f"eps.*{message}"):
        build_hierarchy(np.zeros((3, 3), np.float32), eps=eps)


def test_bad_arguments() -> None:
    for eps in (0.0, -1.0, float("nan")):
        with pytest.raises(InvalidArgumentError, match="eps"):
            euclidean_clusters(np.zeros((3, 3)), eps)
    xyz = np.zeros((5, 3), np.float32)
    xyz[3, 1] = np.nan
    with pytest.raises(NonFiniteError, match="point 3"):
        build_hierarchy(xyz)
    with pytest.raises(NonFiniteError):
        euclidean_clusters(xyz, 1.0)
    with pytest.raises(InvalidArgumentError, match="points"):
        build_hierarchy(np.zeros((5, 2)))
    with pytest.raises(InvalidArgumentError, match="method"):
        build_hierarchy(np.zeros((5, 3)), method="kdtree")


def read_scan(kitti_dir: Path, frame: str) -> np.ndarray:
    return np.fromfile(kitti_dir / "velodyne" / f"{frame}.bin", np.float32).reshape(-1, 4)


def foreground(kitti_dir: Path, frame: str) -> np.ndarray:
    """The points inside the frame's GT boxes (the library's ground truth,
    itself checked against numpy in test_groundtruth.py)."""
    return ptseg_rs.KittiDataset(kitti_dir)[frame].ground_truth().foreground()[0]


def test_real_foreground_clouds(kitti_dir: Path) -> None:
    from conftest import KITTI_FRAMES

    for frame in KITTI_FRAMES:
        fg = foreground(kitti_dir, frame)
        assert len(fg) > 0, frame
        check_hierarchy(build_hierarchy(fg), fg[:, :3], DEFAULT_EPS)


def test_real_raw_scan(kitti_dir: Path) -> None:
    scan = read_scan(kitti_dir, "000001")
    assert len(scan) == 120_268
    h = build_hierarchy(scan)
    # At eps 2 the radius graph of the raw scan has too many pairs for the
    # oracle: the two finest levels exactly, the two coarsest against sets
    # of the finest level's components (an exact reduction, see below).
    for level, e in enumerate(DEFAULT_EPS):
        got = canonical(h.labels(level))
        if e <= 0.5:
            assert np.array_equal(got, oracle(scan, e)), e
        else:
            assert np.array_equal(got, coarse_oracle(scan, e, oracle(scan, 0.5))), e
    assert np.array_equal(canonical(h.labels(3)), euclidean_clusters(scan, 0.25))


def coarse_oracle(xyz: np.ndarray, eps: float, fine: np.ndarray) -> np.ndarray:
    """Canonical components at ``eps`` from an exact finer partition ``fine``.

    The radius graph of a raw scan at eps 2 has 124 million pairs (35 s and
    4 GB through ``query_pairs``). Instead, two fine components merge exactly
    when their closest pair is within eps: candidates are the component pairs
    whose bounding boxes are within eps, and each is settled by a KD-tree
    query of the smaller component against the larger one.
    """
    pts = np.asarray(xyz, np.float32)[:, :3].astype(np.float64)
    k = int(fine.max()) + 1
    order = np.argsort(fine, kind="stable")
    bounds = np.searchsorted(fine[order], np.arange(k + 1))
    members = [order[bounds[c] : bounds[c + 1]] for c in range(k)]
    lo = np.array([pts[m].min(0) for m in members])
    hi = np.array([pts[m].max(0) for m in members])
    parent = list(range(k))

    def find(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    trees: dict[int, cKDTree] = {}
    eps32 = float(np.float32(eps))
    for a in range(k):
        gap = np.maximum(0.0, np.maximum(lo[a] - hi[a + 1 :], lo[a + 1 :] - hi[a]))
        for b in np.flatnonzero((gap**2).sum(1) <= eps32**2) + a + 1:
            ra, rb = find(a), find(int(b))
            if ra == rb:
                continue
            small, big = sorted((a, int(b)), key=lambda c: len(members[c]))
            if big not in trees:
                trees[big] = cKDTree(pts[members[big]])
            d, _ = trees[big].query(pts[members[small]], distance_upper_bound=eps32 * (1 + 1e-9))
            if np.any(d <= eps32):
                parent[ra] = rb
    roots = np.array([find(c) for c in range(k)])
    return canonical(roots[fine])


def test_threads_do_not_change_the_result() -> None:
    assert ptseg_rs.num_threads() >= 1
    xyz = random_cloud(20_000, 30.0, seed=9)
    first = build_hierarchy(xyz)
    again = build_hierarchy(xyz)
    assert np.array_equal(first.order, again.order) and np.array_equal(first.parents, again.parents)


def brute_force(xyz: np.ndarray, eps: float) -> np.ndarray:
    """Every pair tested, as the library's convention says: distance in
    float64 from the float32 coordinates, joined when at most eps."""
    p = np.asarray(xyz, np.float32).astype(np.float64)
    e = float(np.float32(eps))
    d2 = ((p[:, None, :] - p[None, :, :]) ** 2).sum(-1)
    _, labels = connected_components(coo_matrix(d2 <= e * e), directed=False)
    return canonical(labels)


_coord = st.one_of(
    st.floats(-20, 20, width=32),
    # Lattice points: pairs exactly eps apart, the boundary case.
    st.integers(-40, 40).map(lambda k: np.float32(k * 0.25)),
)
_clouds = st.lists(st.tuples(_coord, _coord, _coord), min_size=0, max_size=120).map(
    lambda rows: np.array(rows, np.float32).reshape(-1, 3)
)


@settings(max_examples=60, deadline=None)
@given(xyz=_clouds, eps=st.sampled_from([0.1, 0.25, 0.5, 1.0, 2.0, 3.3]), method=st.sampled_from(METHODS))
def test_property_clusters_equal_brute_force(xyz: np.ndarray, eps: float, method: str) -> None:
    assert np.array_equal(euclidean_clusters(xyz, eps, method=method), brute_force(xyz, eps))


@settings(max_examples=40, deadline=None)
@given(xyz=_clouds, far=st.sampled_from([0.0, 1e5, 1e9]))
def test_property_hierarchy_levels_equal_brute_force(xyz: np.ndarray, far: float) -> None:
    # With or without one far outlier (the grid then splits the cloud).
    if far and len(xyz):
        xyz = np.vstack([xyz, np.array([[far, 0.0, 0.0]], np.float32)])
    h = build_hierarchy(xyz, DEFAULT_EPS)
    for level, e in enumerate(DEFAULT_EPS):
        assert np.array_equal(canonical(h.labels(level)), brute_force(xyz, e)), f"level {level}"


def test_z_scale_is_the_hierarchy_of_the_scaled_points() -> None:
    rng = np.random.default_rng(7)
    pts = np.c_[rng.uniform(-5, 5, (600, 2)), rng.uniform(-2, 3, 600)].astype(np.float32)
    scaled = pts * np.array([1, 1, 0.5], np.float32)
    eps = ptseg_rs.SWEEP_EPS
    a = build_hierarchy(pts, eps, z_scale=0.5)
    b = build_hierarchy(scaled, eps)
    for attr in ("order", "starts", "ends", "parents", "first_levels", "last_levels"):
        np.testing.assert_array_equal(getattr(a, attr), getattr(b, attr), err_msg=attr)
    # Each level is the clustering of the scaled points (the oracle), and
    # the levels nest.
    check_hierarchy(a, scaled, eps)
    assert len(build_hierarchy(pts, eps)) != len(a)
    for bad in (0.0, -1.0, float("inf"), float("nan")):
        with pytest.raises(InvalidArgumentError, match="z_scale"):
            build_hierarchy(pts, eps, z_scale=bad)
    # segment builds the same tree.
    seg = ptseg_rs.segment(pts, "geometric", eps=eps, z_scale=0.5)
    assert seg.stats["nodes"] == len(a)
