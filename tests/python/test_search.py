"""The pipeline and search from Python: partitions, scorer contract, errors."""

from __future__ import annotations

import hashlib
import sys
import traceback
from pathlib import Path

import numpy as np
import pytest

import ptseg_rs
from ptseg_rs import InvalidArgumentError, NonFiniteError, ScorerError, segment

sys.path.insert(0, str(Path(__file__).parent))
from kitti_fg import foreground, seg_error  # noqa: E402

FRAMES = ["000000", "000021", "000114"]


def scene(seed: int = 0) -> np.ndarray:
    """Two car-sized boxes 1.5 m apart and a pedestrian-sized column."""
    rng = np.random.default_rng(seed)

    def box(cx, cy, length, w, h, n):
        return np.c_[
            cx + rng.uniform(-length / 2, length / 2, n),
            cy + rng.uniform(-w / 2, w / 2, n),
            rng.uniform(-1.7, -1.7 + h, n),
        ]

    return np.vstack(
        [box(10, 0, 4.2, 1.7, 1.5, 600), box(10, 3.2, 4.2, 1.7, 1.5, 600), box(15, -6, 0.6, 0.6, 1.7, 150)]
    )


class Counting:
    """A deterministic scorer that records every item it is shown."""

    def __init__(self) -> None:
        self.calls = 0
        self.items: list[str] = []

    def __call__(self, batch: np.ndarray) -> np.ndarray:
        assert batch.dtype == np.float32 and batch.ndim == 3 and batch.shape[2] == 3
        self.calls += 1
        self.items += [hashlib.sha1(b.tobytes()).hexdigest() for b in batch]
        spread = batch.std(axis=1).sum(axis=1)
        return 1.0 / (1.0 + (spread - 1.2) ** 2)


def assert_partition(seg, n: int) -> None:
    labels = seg.labels
    assert labels.shape == (n,) and labels.dtype == np.int64
    assert len(seg.segments) == len(seg) == len(seg.scores) == len(seg.node_ids)
    if n:
        assert np.array_equal(np.sort(np.concatenate(seg.segments)), np.arange(n))
    for k, idx in enumerate(seg.segments):
        assert (labels[idx] == k).all()


@pytest.mark.parametrize("objective", ["min", "avg", "avg-exact", "sum"])
def test_real_frames_partition_and_score_each_node_once(kitti_dir, objective):
    for frame in FRAMES:
        pts, _ = foreground(kitti_dir, frame)
        scorer = Counting()
        seg = segment(pts, scorer, objective=objective, num_points=256)
        assert_partition(seg, len(pts))
        st = seg.stats
        assert len(scorer.items) == len(set(scorer.items)), "a node was scored twice"
        assert len(scorer.items) == st["scorer_items"] == st["nodes_scored"] - st["nodes_small"]
        assert st["scorer_calls"] == scorer.calls
        assert st["nodes_scored"] + st["nodes_pruned"] == st["nodes_searched"] <= st["nodes"]
        assert seg.objective == objective
        if objective != "min":
            assert scorer.calls == 1 and st["nodes_pruned"] == 0
        if objective in ("avg", "avg-exact"):
            assert seg.exact_value is not None and seg.exact_value >= seg.objective_value - 1e-9
            assert seg.greedy_optimal is not None


def test_min_pruning_matches_unpruned_and_saves_scoring(kitti_dir):
    saved = 0
    for frame in FRAMES:
        pts, _ = foreground(kitti_dir, frame)
        a, b = Counting(), Counting()
        pruned = segment(pts, a, objective="min", num_points=128)
        full = segment(pts, b, objective="min", num_points=128, prune=False)
        assert np.array_equal(pruned.labels, full.labels)
        assert pruned.objective_value == full.objective_value
        saved += len(b.items) - len(a.items)
        assert set(a.items) <= set(b.items)
    assert saved > 0


def test_geometric_scorer_beats_random_on_real_frames(kitti_dir):
    """The built-in scorer must carry signal: fewer errors than random scores."""
    totals = {"geometric": 0, "random": 0}
    for frame in ["000000", "000001", "000002", "000007", "000010", "000021", "000114", "004139"]:
        pts, obj = foreground(kitti_dir, frame)
        if len(pts) == 0:
            continue
        rng = np.random.default_rng(int(frame))
        geo = segment(pts, None, objective="avg")
        rnd = segment(pts, lambda b, rng=rng: rng.uniform(0, 1, len(b)), objective="avg")
        for name, seg in (("geometric", geo), ("random", rnd)):
            u, o, _ = seg_error(seg.labels, obj)
            totals[name] += u + o
    assert totals["geometric"] < totals["random"], totals


def test_synthetic_scene_all_objectives():
    pts = scene()
    for objective in ptseg_rs.OBJECTIVES:
        seg = segment(pts, objective=objective)
        assert_partition(seg, len(pts))
        if objective != "sum":
            assert len(seg) == 3
    assert "min" in repr(segment(pts, objective="min"))


class Boom(RuntimeError):
    pass


def exploding_scorer(batch):
    raise Boom(f"model exploded on {len(batch)} segments")


def test_scorer_exception_propagates_unchanged():
    with pytest.raises(Boom, match="model exploded on") as info:
        segment(scene(), exploding_scorer)
    frames = [f.name for f in traceback.extract_tb(info.value.__traceback__)]
    assert "exploding_scorer" in frames


@pytest.mark.parametrize(
    ("scorer", "match"),
    [
        (lambda b: np.full(len(b) - 1, 0.5), "expected .* scores"),
        (lambda b: np.full(len(b) + 1, 0.5), "expected .* scores"),
        (lambda b: np.full(len(b), np.nan), "NaN"),
        (lambda b: np.full(len(b), 1.5), r"outside \[0, 1\]"),
        (lambda b: np.full(len(b), -0.1), r"outside \[0, 1\]"),
        (lambda b: np.full((len(b), 2), 0.5), "shape"),
        (lambda b: "high", "not numeric|float32"),
        (lambda b: None, r"got shape \[\]"),
    ],
)
def test_scorer_contract_violations(scorer, match):
    for objective in ("min", "avg"):
        with pytest.raises(ScorerError, match=match):
            segment(scene(), scorer, objective=objective)


def test_clip_scores_and_column_output():
    seg = segment(scene(), lambda b: np.full(len(b), 3.0), clip_scores=True)
    assert (seg.scores == 1.0).all()
    seg = segment(scene(), lambda b: np.full((len(b), 1), 0.5))
    assert (seg.scores == 0.5).all()
    with pytest.raises(ScorerError, match="NaN"):
        segment(scene(), lambda b: np.full(len(b), np.nan), clip_scores=True)


def test_empty_cloud_is_an_empty_result():
    scorer = Counting()
    for objective in ptseg_rs.OBJECTIVES:
        for pts in (np.zeros((0, 4), np.float32), np.zeros((0, 3))):
            seg = segment(pts, scorer, objective=objective)
            assert len(seg) == 0 and seg.labels.shape == (0,) and seg.segments == []
            assert seg.objective_value == 0.0
    assert scorer.calls == 0


def test_bad_arguments():
    with pytest.raises(InvalidArgumentError, match="'min', 'avg', 'avg-exact', 'sum'.*'best'"):
        segment(scene(), objective="best")
    with pytest.raises(InvalidArgumentError, match="callable"):
        segment(scene(), 42)
    bad = scene()
    bad[5, 1] = np.nan
    with pytest.raises(NonFiniteError):
        segment(bad)
    with pytest.raises(InvalidArgumentError, match="eps"):
        segment(scene(), eps=(0.5, 1.0))
    with pytest.raises(InvalidArgumentError, match="num_points"):
        segment(scene(), num_points=0)
    with pytest.raises(InvalidArgumentError, match="votes"):
        segment(scene(), votes=0)
    with pytest.raises(InvalidArgumentError, match="small_score"):
        segment(scene(), small_score=2.0)
    with pytest.raises(InvalidArgumentError, match="shape"):
        segment(np.zeros((5, 2)))


def test_votes_batches_and_min_points():
    pts = scene(1)
    scorer = Counting()
    seg = segment(pts, scorer, objective="sum", votes=3, batch_size=2, num_points=64)
    assert seg.stats["scorer_items"] == 3 * (seg.stats["nodes_scored"] - seg.stats["nodes_small"])
    assert max(len(h) for h in [scorer.items]) > 0 and scorer.calls == seg.stats["scorer_calls"] > 1
    few = segment(pts, objective="min", min_points=100000)
    # Every root is then too small for the model: it gets the embedded
    # model's small-node score (its metadata ptseg.small_score), never split.
    from ptseg_rs.models import default_scorer
    from ptseg_rs.segment import model_small_score

    small = model_small_score(default_scorer())
    assert few.stats["scorer_calls"] == 0 and (few.scores == np.float32(small)).all()
    assert (segment(pts, objective="min", min_points=100000, small_score=0.0).scores == 0).all()
    all_nodes = segment(pts, objective="sum", min_points=0)
    assert all_nodes.stats["nodes_small"] == 0 and all_nodes.stats["nodes_searched"] == all_nodes.stats["nodes"]
