"""Segment geometry: boxes, footprints, degenerate segments, far-away frames."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ptseg_rs


def _car_l(cx: float, cy: float, yaw: float) -> np.ndarray:
    """Two visible sides of a 4.5 x 1.8 m car at heading `yaw`."""
    a = np.column_stack([np.linspace(-2.25, 2.25, 46), np.full(46, -0.9)])
    b = np.column_stack([np.full(18, -2.25), np.linspace(-0.8, 0.9, 18)])
    local = np.vstack([a, b])
    c, s = np.cos(yaw), np.sin(yaw)
    xy = local @ np.array([[c, s], [-s, c]]) + [cx, cy]
    return np.vstack([np.column_stack([xy, np.full(len(xy), z)]) for z in (-1.4, -0.9, -0.4)])


@pytest.mark.parametrize("yaw", [0.0, 0.4, -1.0])
def test_lshape_box_of_a_car(yaw: float) -> None:
    pts = _car_l(15.0, -3.0, yaw)
    geo = ptseg_rs.segment_geometry(pts, np.zeros(len(pts), np.int64))
    assert len(geo) == 1
    np.testing.assert_allclose(geo.box_size[0], [4.5, 1.8, 1.0], atol=0.05)
    np.testing.assert_allclose(geo.box_center[0, :2], [15.0, -3.0], atol=0.05)
    d = (geo.box_yaw[0] - yaw + np.pi / 2) % np.pi - np.pi / 2
    assert abs(d) < 0.03
    np.testing.assert_allclose(geo.centroid[0], pts.mean(axis=0))
    assert geo.range[0] == pytest.approx(np.linalg.norm(pts.mean(axis=0)))
    mr = ptseg_rs.segment_geometry(pts, np.zeros(len(pts)), method="min_area")
    assert mr.box_size[0, 0] * mr.box_size[0, 1] <= geo.box_size[0, 0] * geo.box_size[0, 1] + 1e-9


def test_degenerate_segments_are_finite() -> None:
    pts = np.array(
        [
            [1.0, 2.0, 3.0],  # segment 0: one point
            [5.0, 5.0, 0.0],  # segment 1: duplicates
            [5.0, 5.0, 0.0],
            [5.0, 5.0, 0.0],
            [0.0, 0.0, 0.0],  # segment 2: collinear
            [1.0, 1.0, 0.0],
            [2.0, 2.0, 0.0],
            [9.0, 9.0, 9.0],  # ground (-1): in no segment
        ]
    )
    labels = np.array([0, 1, 1, 1, 2, 2, 2, -1])
    geo = ptseg_rs.segment_geometry(pts, labels)
    assert len(geo) == 3
    for arr in (geo.centroid, geo.range, geo.aabb_min, geo.aabb_max, geo.box_center, geo.box_size, geo.box_yaw):
        assert np.isfinite(arr).all()
    np.testing.assert_array_equal(geo.num_points, [1, 3, 3])
    np.testing.assert_array_equal(geo.box_size[0], [0, 0, 0])
    np.testing.assert_array_equal(geo.box_center[1], [5, 5, 0])
    assert geo.box_size[2, 0] == pytest.approx(np.sqrt(8)) and geo.box_size[2, 1] == pytest.approx(0)
    assert [len(f) for f in geo.footprints] == [1, 1, 2]
    np.testing.assert_array_equal(geo.labels, [0, 1, 2])
    # A label with no point has no segment: one row per label present.
    geo = ptseg_rs.segment_geometry(pts[:1], np.array([1]))
    assert geo.labels.tolist() == [1] and geo.num_points.tolist() == [1] and np.isfinite(geo.box_size).all()


def test_r18_sparse_huge_and_float_labels() -> None:
    pts = _car_l(15.0, -3.0, 0.4)
    n = len(pts)
    # One label of 1e8 used to allocate a segment per label value (abort);
    # segments are now the labels present, in ascending order.
    labels = np.zeros(n, np.int64)
    labels[: n // 2] = 10**8
    labels[-1] = 2**62
    geo = ptseg_rs.segment_geometry(pts, labels)
    assert geo.labels.tolist() == [0, 10**8, 2**62] and geo.num_points.tolist() == [n - n // 2 - 1, n // 2, 1]
    # Whole-number floats are labels; fractional ones are refused, never truncated.
    same = ptseg_rs.segment_geometry(pts, labels.astype(np.float64) * 0 + 3.0)
    assert same.labels.tolist() == [3] and same.num_points.tolist() == [n]
    for bad in (0.5, np.nan, np.inf, 2.0**64):
        with pytest.raises(ptseg_rs.InvalidArgumentError, match="labels"):
            ptseg_rs.segment_geometry(pts, np.full(n, bad))
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="labels"):
        ptseg_rs.segment_geometry(pts, np.full(n, 2**63, np.uint64))
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="labels"):
        ptseg_rs.segment_geometry(pts, np.full(n, "a"))


def test_far_from_origin_boxes_match() -> None:
    pts = _car_l(15.0, -3.0, 0.4)
    shift = np.array([4e5, 3e5, 50.0])
    near = ptseg_rs.segment_geometry(pts, np.zeros(len(pts)))
    far = ptseg_rs.segment_geometry(pts + shift, np.zeros(len(pts)), origin=tuple(shift))
    np.testing.assert_allclose(far.box_center - shift, near.box_center, atol=1e-6)
    np.testing.assert_allclose(far.box_size, near.box_size, atol=1e-6)
    np.testing.assert_allclose(far.footprints[0] - shift[:2], near.footprints[0], atol=1e-6)
    assert far.range[0] == pytest.approx(near.range[0])


def test_bad_arguments() -> None:
    pts = np.zeros((3, 3))
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="labels"):
        ptseg_rs.segment_geometry(pts, np.zeros(2))
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="box_method"):
        ptseg_rs.segment_geometry(pts, np.zeros(3), method="obb")


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.tuples(*[st.sampled_from([-1.0, 0.0, 0.5, 1.0, 1e-7, 3.0]) for _ in range(3)]),
        min_size=1,
        max_size=8,
    )
)
def test_small_segments_never_give_nan(rows: list[tuple[float, float, float]]) -> None:
    # Few points on a tiny lattice: duplicates, collinear and coplanar sets.
    pts = np.array(rows)
    for method in ("lshape", "min_area"):
        geo = ptseg_rs.segment_geometry(pts, np.zeros(len(pts)), method=method)
        for arr in (geo.box_center, geo.box_size, geo.box_yaw, geo.aabb_min, geo.aabb_max, geo.footprints[0]):
            assert np.isfinite(arr).all()
        assert geo.box_size[0, 0] >= geo.box_size[0, 1] >= 0
        # The oriented box holds every point (footprint within the rectangle).
        c, s = np.cos(geo.box_yaw[0]), np.sin(geo.box_yaw[0])
        d = pts[:, :2] - geo.box_center[0, :2]
        assert (np.abs(d @ [c, s]) <= geo.box_size[0, 0] / 2 + 1e-9).all()
        assert (np.abs(d @ [-s, c]) <= geo.box_size[0, 1] / 2 + 1e-9).all()
