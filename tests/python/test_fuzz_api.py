"""The main entry points under hostile input (issue #18): arrays with NaN,
infinities, huge and tiny values, empty or oddly shaped, of the wrong dtype,
transposed or not arrays at all, and hostile integer options. Each call
either returns or raises a clean error (a `PtsegError` that is not an
`InternalError`, `TypeError`, `FileNotFoundError`), in bounded time; never
a panic, an abort or a bare numpy error. CI-sized: 40 examples per entry
point; ``PTSEG_FUZZ_EXAMPLES=2000`` searches harder."""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import ptseg_rs

#: Values that have broken something somewhere: overflowing, non-finite,
#: far out, on a grid boundary.
HOSTILE = [0.0, -0.0, 0.25, 1e-30, 1e-45, 1e9, 2e8, -1e12, 1e30, 3e38, -3e38, np.nan, np.inf, -np.inf]
FUZZ = settings(
    max_examples=int(os.environ.get("PTSEG_FUZZ_EXAMPLES", "40")),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
#: Seconds one call may take (a hostile input must not make it quadratic).
CALL_LIMIT_S = 10.0


def _elements() -> st.SearchStrategy[float]:
    return st.one_of(st.floats(-60, 60, width=32), st.sampled_from(HOSTILE))


@st.composite
def arrays(draw: st.DrawFn, cols: tuple[int, ...] = (3, 4, 5)) -> Any:
    """A cloud, mostly well-formed, sometimes anything but."""
    n = draw(st.integers(0, 80))
    a = draw(hnp.arrays(np.float64, (n, draw(st.sampled_from(cols))), elements=_elements()))
    kind = draw(
        st.sampled_from(
            ["float32", "float32", "float64", "int", "bool", "complex", "str", "list", "flat", "two", "3d", "T", "view"]
        )
    )
    if kind == "float32":
        return a.astype(np.float32)
    if kind == "int":
        return np.nan_to_num(a).clip(-1e6, 1e6).astype(np.int32)
    if kind == "bool":
        return a > 0
    if kind == "complex":
        return a.astype(np.complex64)
    if kind == "str":
        return a.astype(str)
    if kind == "list":
        return a.tolist()
    if kind == "flat":
        return a.ravel()
    if kind == "two":
        return a[:, :2]
    if kind == "3d":
        return a[:, :, None]
    if kind == "T":
        return a.T
    if kind == "view":
        return a[::2, ::-1]
    return a


def labels_for(n: int) -> st.SearchStrategy[Any]:
    ints = hnp.arrays(np.int64, n, elements=st.integers(-3, 6))
    return st.one_of(
        ints,
        ints.map(lambda a: a.astype(np.float64)),
        hnp.arrays(np.float64, n, elements=st.sampled_from([0.5, np.nan, np.inf, -1.0, 2.0**63, 3.0])),
        hnp.arrays(np.int64, n, elements=st.sampled_from([0, 10**8, 2**62, -(2**62)])),
        hnp.arrays(np.uint64, n, elements=st.sampled_from([0, 2**63, 2**64 - 1])),
        hnp.arrays(np.int64, st.integers(0, 5)),
        st.just("abc"),
        st.just(None),
        st.just([[0, 1], [2]]),
    )


INTS = st.one_of(st.integers(-3, 40), st.sampled_from([2**31, 2**63, 2**64, 10**30]), st.floats(-2, 40), st.just("3"))
EPS = st.one_of(
    st.lists(st.sampled_from([2.0, 1.0, 0.5, 0.25, 1e-9, 0.0, -1.0, np.nan, np.inf, 1e30]), max_size=5),
    st.just(ptseg_rs.DEFAULT_EPS),
    st.just([1.0, 0.5]),
)


def clean(call: Callable[[], Any]) -> None:
    """`call` returns or raises a clean error, in bounded time."""
    t = time.perf_counter()
    try:
        call()
    except ptseg_rs.InternalError:
        raise
    except (ptseg_rs.PtsegError, TypeError, FileNotFoundError):
        pass
    assert time.perf_counter() - t < CALL_LIMIT_S


@FUZZ
@given(points=arrays(), eps=EPS, method=st.sampled_from(["grid", "parry-bvh", "nope"]))
def test_build_hierarchy(points: Any, eps: list[float], method: str) -> None:
    clean(lambda: ptseg_rs.build_hierarchy(points, eps, method=method))
    clean(lambda: ptseg_rs.euclidean_clusters(points, eps[0] if eps else 1.0, method=method))


@FUZZ
@given(points=arrays(), eps=EPS, data=st.data())
def test_segment(points: Any, eps: list[float], data: st.DataObject) -> None:
    opts = {k: data.draw(INTS, label=k) for k in data.draw(st.sets(st.sampled_from(["min_points", "votes", "seed"])))}
    objective = data.draw(st.sampled_from(list(ptseg_rs.OBJECTIVES) + ["nope"]))
    num_points = data.draw(st.sampled_from([8, 16, 0, -1, 2**40]))
    clean(lambda: ptseg_rs.segment(points, "geometric", eps=eps, objective=objective, num_points=num_points, **opts))


@FUZZ
@given(points=arrays(), data=st.data())
def test_segment_scan_and_ground(points: Any, data: st.DataObject) -> None:
    kw = data.draw(st.fixed_dictionaries({}, optional={"max_range": st.sampled_from([-1.0, 30.0, np.nan, np.inf])}))
    clean(lambda: ptseg_rs.segment_scan(points, "geometric", num_points=16, **kw))
    clean(lambda: ptseg_rs.remove_ground(points))
    clean(lambda: ptseg_rs.crop_mask(points, **kw))


@FUZZ
@given(points=arrays(), data=st.data())
def test_preprocess(points: Any, data: st.DataObject) -> None:
    n = len(points) if hasattr(points, "__len__") else 0
    index = st.one_of(
        hnp.arrays(np.int64, st.integers(0, 6), elements=st.integers(-2, n + 2)),
        hnp.arrays(np.float64, st.integers(1, 4), elements=st.sampled_from([0.0, 0.5, np.nan, 1.0])),
        st.just("x"),
    )
    segments = data.draw(st.one_of(st.lists(index, max_size=4), st.just(None), st.just(3)))
    kw = {k: data.draw(INTS, label=k) for k in data.draw(st.sets(st.sampled_from(["votes", "seed"])))}
    num_points = data.draw(st.sampled_from([4, 16, 0, -3, 2**40, 1.5]))
    clean(lambda: ptseg_rs.preprocess(points, segments, num_points=num_points, **kw))


@pytest.fixture(scope="module")
def truth() -> Any:
    f = ptseg_rs.simulate(3)
    return ptseg_rs.ground_truth(f.points, f.labels, f.calib).foreground()[1]


@FUZZ
@given(data=st.data())
def test_error_tables(truth: Any, data: st.DataObject) -> None:
    n = len(truth.point_instance)
    labels = data.draw(st.one_of(labels_for(n), labels_for(max(n - 1, 0))))
    clean(lambda: ptseg_rs.error_table(truth, labels))
    clean(lambda: ptseg_rs.worst_case_iou(truth, labels))
    clean(lambda: ptseg_rs.evaluate_objects(truth, labels))


@FUZZ
@given(points=arrays(), data=st.data())
def test_geometry_and_pictures(points: Any, data: st.DataObject) -> None:
    n = len(points) if hasattr(points, "__len__") else 0
    labels = data.draw(labels_for(n))
    clean(lambda: ptseg_rs.segment_geometry(points, labels))
    clean(lambda: ptseg_rs.label_colors(labels))
    outlines = data.draw(st.lists(arrays(cols=(2, 3)).filter(lambda a: isinstance(a, np.ndarray)), max_size=3))
    size = data.draw(st.sampled_from([16, 64, 0, -5, 9000, 2.5]))
    clean(lambda: ptseg_rs.render_bev_image(points, labels, outlines=outlines, size=size))
