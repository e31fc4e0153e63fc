"""Preprocessing and scorers from Python: preprocess, OnnxScorer, ModelError."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

import ptseg_rs
from ptseg_rs import InvalidArgumentError, ModelError, OnnxScorer, preprocess, segment

onnx = pytest.importorskip("onnx")
from onnx import TensorProto, helper  # noqa: E402


def ray_points() -> np.ndarray:
    a = np.deg2rad(30)
    r = 10 + 0.08 * np.arange(50)
    return np.c_[r * np.cos(a), r * np.sin(a), np.ones(50)].astype(np.float32)


def test_preprocess_centres_rotates_and_resamples():
    pts = ray_points()
    out = preprocess(pts, [np.arange(50)], num_points=4000, seed=1)
    assert out.shape == (1, 4000, 3) and out.dtype == np.float32
    assert np.abs(out[0, :, 1:]).max() < 1e-4, "the viewing direction must map to +x"
    assert abs(out[0, :, 0].mean()) < 0.05
    # Only the segment's own points: each sample is a point of the ray.
    own = np.sort(np.hypot(pts[:, 0], pts[:, 1]) - np.hypot(pts[:, 0], pts[:, 1]).mean())
    d = np.abs(out[0, :, 0][:, None] - own[None, :]).min(axis=1)
    assert d.max() < 1e-4


def test_preprocess_votes_keys_and_determinism():
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(1000, 4)).astype(np.float32)
    segs = [np.arange(k * 50, k * 50 + 20 + k) for k in range(10)]
    a = preprocess(pts, segs, num_points=64, votes=2, seed=5)
    assert a.shape == (20, 64, 3)
    assert np.array_equal(a, preprocess(pts, segs, num_points=64, votes=2, seed=5))
    assert not np.array_equal(a, preprocess(pts, segs, num_points=64, votes=2, seed=6))
    alone = preprocess(pts, [segs[3]], num_points=64, votes=2, seed=5, keys=[3])
    assert np.array_equal(alone, a[6:8])
    script = (
        "import numpy as np, ptseg_rs, sys;"
        "rng=np.random.default_rng(0); p=rng.normal(size=(1000,4)).astype(np.float32);"
        "s=[np.arange(k*50,k*50+20+k) for k in range(10)];"
        "sys.stdout.buffer.write(ptseg_rs.preprocess(p,s,num_points=64,votes=2,seed=5).tobytes())"
    )
    for threads in ("1", "2"):
        env = dict(os.environ, PTSEG_NUM_THREADS=threads)
        got = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, check=True).stdout
        assert got == a.tobytes(), f"{threads} thread(s) changed the output"


def test_preprocess_bad_input():
    pts = np.zeros((10, 3), np.float32)
    with pytest.raises(InvalidArgumentError, match="empty"):
        preprocess(pts, [np.array([], int)])
    with pytest.raises(InvalidArgumentError, match="outside"):
        preprocess(pts, [np.array([3, 10])])
    with pytest.raises(InvalidArgumentError, match="not in"):
        preprocess(pts, [np.array([-1])])
    with pytest.raises(InvalidArgumentError, match="1-d"):
        preprocess(pts, [np.zeros((2, 2), int)])
    assert preprocess(pts, []).shape == (0, 1024, 3)


def test_pipeline_feeds_the_same_tensors_as_preprocess():
    """A single compact cluster is one root (node 0); its first batch must be
    exactly preprocess(..., keys=[0])."""
    rng = np.random.default_rng(1)
    pts = rng.uniform(-0.1, 0.1, size=(200, 3)).astype(np.float32) + [10, 2, 0]
    seen = []

    def scorer(b):
        seen.append(b.copy())
        return np.full(len(b), 0.5)

    seg = segment(pts, scorer, objective="min", num_points=32, seed=7)
    assert list(seg.node_ids) == [0]
    assert np.array_equal(seen[0], preprocess(pts, [np.arange(200)], num_points=32, seed=7, keys=[0]))


def make_model(path, in_shape, out="vec", in_type=TensorProto.FLOAT, inputs=1):
    """Sigmoid of the mean of each segment's values: a valid scorer when the
    shapes are right. `out` is "vec" (batch,), "col" (batch, 1) or "two"
    (batch, 2)."""
    xs = [helper.make_tensor_value_info(f"x{i}", in_type, in_shape) for i in range(inputs)]
    nodes = [
        helper.make_node("Cast", ["x0"], ["xf"], to=TensorProto.FLOAT),
        helper.make_node("Flatten", ["xf"], ["flat"], axis=1),
        helper.make_node("ReduceMean", ["flat"], ["m"], axes=[1], keepdims=0 if out == "vec" else 1),
    ]
    if out == "two":
        nodes.append(helper.make_node("Concat", ["m", "m"], ["m2"], axis=1))
    nodes.append(helper.make_node("Sigmoid", ["m2" if out == "two" else "m"], ["y"]))
    batch = in_shape[0]
    out_shape = {"vec": [batch], "col": [batch, 1], "two": [batch, 2]}[out]
    y = helper.make_tensor_value_info("y", TensorProto.FLOAT, out_shape)
    graph = helper.make_graph(nodes, "scorer", xs, [y])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 13)])
    model.ir_version = 8
    onnx.checker.check_model(model)
    onnx.save(model, str(path))
    return str(path)


def test_onnx_scorer_runs_and_drives_segment(tmp_path):
    path = make_model(tmp_path / "ok.onnx", ["batch", 64, 3])
    s = OnnxScorer(path)
    assert s.num_points == 64 and s.batch_size is None
    x = np.random.default_rng(0).normal(size=(5, 64, 3)).astype(np.float32)
    y = s(x)
    assert y.shape == (5,) and np.allclose(y, 1 / (1 + np.exp(-x.mean(axis=(1, 2)))), atol=1e-6)
    pts = np.random.default_rng(1).uniform(0, 20, size=(500, 3)).astype(np.float32)
    by_path = segment(pts, path, objective="avg")
    by_obj = segment(pts, s, objective="avg")
    assert np.array_equal(by_path.labels, by_obj.labels)
    with pytest.raises(InvalidArgumentError, match="64"):
        segment(pts, s, num_points=128)


def test_onnx_threads_option_gives_the_same_scores(tmp_path, monkeypatch):
    path = make_model(tmp_path / "ok.onnx", ["batch", 64, 3])
    x = np.random.default_rng(0).normal(size=(9, 64, 3)).astype(np.float32)
    base = OnnxScorer(path)(x)
    for kw in ({"threads": 1}, {"threads": 2, "spin": True}):
        assert np.array_equal(OnnxScorer(path, **kw)(x), base)
    monkeypatch.setenv("PTSEG_NUM_THREADS", "1")
    assert np.array_equal(OnnxScorer(path)(x), base)
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="threads"):
            OnnxScorer(path, threads=bad)


def test_onnx_chunks_of_a_dynamic_batch_give_the_same_scores(tmp_path):
    path = make_model(tmp_path / "ok.onnx", ["batch", 64, 3])
    x = np.random.default_rng(2).normal(size=(300, 64, 3)).astype(np.float32)
    whole = OnnxScorer(path, chunk_size=None)(x)
    assert whole.shape == (300,)
    for c in (1, 7, 64, 299, 300, 1000):
        np.testing.assert_array_equal(OnnxScorer(path, chunk_size=c)(x), whole)
    assert OnnxScorer(path)(x[:0]).shape == (0,)
    for bad in (0, -3, 2.0, False):
        with pytest.raises(ValueError, match="chunk_size"):
            OnnxScorer(path, chunk_size=bad)


def test_onnx_workers_give_the_same_scores():
    from ptseg_rs.models import default_model_path

    path = default_model_path("sweep")
    x = np.random.default_rng(3).normal(size=(300, 64, 3)).astype(np.float32)
    base = OnnxScorer(path, workers=1, threads=1)(x)
    for kw in ({"workers": 2}, {"workers": 3, "chunk_size": 7}, {"workers": 8}, {}):
        s = OnnxScorer(path, **kw)
        np.testing.assert_allclose(s(x), base, atol=1e-6)
        # Batches of one chunk or less are split over the workers too.
        for n in (1, 2, 5, 64, 65):
            np.testing.assert_allclose(s(x[:n]), base[:n], atol=1e-6)
    assert OnnxScorer(path).workers == ptseg_rs.num_threads()
    assert OnnxScorer(path, threads=2).workers == 1
    assert "workers=" in repr(OnnxScorer(path, workers=2))
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="workers"):
            OnnxScorer(path, workers=bad)


def test_onnx_chunks_are_balanced_over_the_workers():
    from ptseg_rs.onnx import _balanced_chunks

    assert _balanced_chunks(300, 64, 2) == [(s, 50) for s in range(0, 300, 50)]
    assert _balanced_chunks(0, 64, 2) == []
    for items in range(0, 200, 7):
        for size, workers in ((64, 1), (64, 2), (7, 3), (1, 2)):
            chunks = _balanced_chunks(items, size, workers)
            assert [s for s, _ in chunks] == list(np.cumsum([0] + [n for _, n in chunks])[:-1])
            assert sum(n for _, n in chunks) == items
            assert all(1 <= n <= size for _, n in chunks)
            if chunks:
                assert max(n for _, n in chunks) - min(n for _, n in chunks) <= 1
            wanted = -(-items // size)
            if -(-wanted // workers) * workers <= items:
                assert len(chunks) % workers == 0


def test_onnx_workers_in_a_forked_child():
    """A child forked after the parent scored has no pool threads: it must
    make its own instead of waiting forever."""
    import multiprocessing as mp

    from ptseg_rs.models import default_model_path

    s = OnnxScorer(default_model_path("sweep"), workers=2)
    x = np.random.default_rng(4).normal(size=(200, 64, 3)).astype(np.float32)
    want = s(x)
    ctx = mp.get_context("fork")
    queue = ctx.Queue()
    # A fork start pickles nothing: the child has the scorer and its dead pool.
    child = ctx.Process(target=lambda: queue.put(s(x)))
    child.start()
    got = queue.get(timeout=60)
    child.join(timeout=10)
    np.testing.assert_allclose(got, want, atol=1e-6)


def test_onnx_fixed_batch_and_column_output(tmp_path):
    s = OnnxScorer(make_model(tmp_path / "fixed.onnx", [2, 32, 3], "col"))
    assert s.batch_size == 2
    x = np.random.default_rng(0).normal(size=(5, 32, 3)).astype(np.float32)
    assert np.allclose(s(x), 1 / (1 + np.exp(-x.mean(axis=(1, 2)))), atol=1e-6)
    for workers in (1, 2, 3):
        w = OnnxScorer(s.path, workers=workers)
        assert np.allclose(w(x), 1 / (1 + np.exp(-x.mean(axis=(1, 2)))), atol=1e-6)


@pytest.mark.parametrize(
    ("in_shape", "kw", "match"),
    [
        (["batch", 64, 4], {}, r"\(batch, P, 3\)"),
        (["batch", "p", 3], {}, "P fixed"),
        (["batch", 64], {}, r"\(batch, P, 3\)"),
        (["batch", 64, 3], {"out": "two"}, "output"),
        (["batch", 64, 3], {"inputs": 2}, "one float input"),
        (["batch", 64, 3], {"in_type": TensorProto.INT32}, r"tensor\(int32\)"),
    ],
)
def test_onnx_wrong_shapes_raise_model_error(tmp_path, in_shape, kw, match):
    path = make_model(tmp_path / "bad.onnx", in_shape, **kw)
    with pytest.raises(ModelError, match=match) as info:
        OnnxScorer(path)
    assert "expected" in str(info.value)


def test_onnx_missing_and_garbage_files(tmp_path):
    with pytest.raises(FileNotFoundError):
        OnnxScorer(tmp_path / "nope.onnx")
    junk = tmp_path / "junk.onnx"
    junk.write_bytes(b"not a model")
    with pytest.raises(ModelError, match="cannot load"):
        OnnxScorer(junk)
