"""The embedded default objectness model (python/ptseg_rs/models/)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

import ptseg_rs
from ptseg_rs.models import default_model_path, default_scorer

sys.path.insert(0, str(Path(__file__).parent))
from kitti_fg import foreground, seg_error  # noqa: E402


def test_shipped_model_loads():
    path = default_model_path()
    assert path.is_file(), f"the wheel must ship {path}"
    assert path.stat().st_size < 10_000_000
    scorer = default_scorer()
    assert scorer is default_scorer()  # loaded once
    assert scorer.sampling is not None and scorer.batch_size is None
    preset = json.loads(scorer.metadata["ptseg.preset"])
    assert preset["num_points"] == scorer.num_points
    assert (path.parent / "MODEL_CARD.md").is_file()


def test_scores_real_segments_in_unit_interval(kitti_dir):
    scorer = default_scorer()
    scored = 0
    for frame in ("000007", "000021", "000114"):
        pts, _ = foreground(kitti_dir, frame)
        h = ptseg_rs.build_hierarchy(pts, ptseg_rs.DEFAULT_EPS)
        nodes = [n for n in range(h.num_nodes) if h.sizes[n] >= 10]
        x = ptseg_rs.preprocess(pts, [h.points(n) for n in nodes], num_points=scorer.num_points, keys=nodes)
        s = scorer(x)
        assert s.shape == (len(nodes),) and s.dtype == np.float32
        assert ((s >= 0) & (s <= 1)).all() and np.isfinite(s).all()
        assert s.std() > 0.01  # not a constant
        scored += len(s)
    assert scored > 50


def test_segment_uses_the_default_model():
    frame = ptseg_rs.simulate(3)
    pts, _, _ = ptseg_rs.ground_truth(frame.points, frame.labels, frame.calib).foreground()
    default = ptseg_rs.segment(pts, objective="avg")
    explicit = ptseg_rs.segment(pts, default_scorer(), objective="avg")
    np.testing.assert_array_equal(default.labels, explicit.labels)
    np.testing.assert_array_equal(default.scores, explicit.scores)
    by_path = ptseg_rs.segment(pts, str(default_model_path()), objective="avg")
    np.testing.assert_array_equal(default.labels, by_path.labels)
    geo = ptseg_rs.segment(pts, "geometric", objective="avg")
    assert len(geo.labels) == len(pts)
    assert not np.array_equal(geo.scores, default.scores) or len(geo) != len(default)


def test_multi_input_model_needs_its_sampling_metadata(tmp_path):
    onnx = pytest.importorskip("onnx")
    m = onnx.load(str(default_model_path()))
    del m.metadata_props[:]
    bad = tmp_path / "no_meta.onnx"
    onnx.save(m, str(bad))
    with pytest.raises(ptseg_rs.ModelError, match="ptseg.sampling"):
        ptseg_rs.OnnxScorer(bad)
    m = onnx.load(str(default_model_path()))
    for p in m.metadata_props:
        if p.key == "ptseg.sampling":
            levels = json.loads(p.value)
            levels[0][2][0] += 1
            p.value = json.dumps(levels)
    wrong = tmp_path / "wrong_meta.onnx"
    onnx.save(m, str(wrong))
    with pytest.raises(ptseg_rs.ModelError, match="group1_0"):
        ptseg_rs.OnnxScorer(wrong)


HELDOUT = ("000007", "000010", "000021", "000114", "004139")  # see MODEL_CARD.md


def test_default_model_beats_every_ec_threshold_on_heldout_frames(kitti_dir):
    # The model card's claim, recounted with the test helpers' own protocol:
    # on the real frames kept out of training, both objectives have a lower
    # total error than the best single clustering threshold.
    frames = [foreground(kitti_dir, f) for f in HELDOUT]

    def total(labels_of) -> float:
        counts = np.array([seg_error(np.asarray(labels_of(p)), obj) for p, obj in frames]).sum(axis=0)
        return 100.0 * (counts[0] + counts[1]) / counts[2]

    best_ec = min(total(lambda p, e=e: ptseg_rs.euclidean_clusters(p, e)) for e in ptseg_rs.DEFAULT_EPS)
    for objective in ("min", "avg"):
        ours = total(lambda p, o=objective: ptseg_rs.segment(p, objective=o).labels)
        assert ours < best_ec, f"{objective}: {ours:.1f} against EC {best_ec:.1f}"


def _classes(root: Path, frame: str) -> list[str]:
    """The class of each non-DontCare label of `frame`, in file order (the
    object ids `foreground` gives)."""
    lines = (root / "label_2" / f"{frame}.txt").read_text().split("\n")
    return [f.split()[0] for f in lines if f.split() and f.split()[0] != "DontCare"]


def test_default_model_beats_each_class_s_best_ec_threshold_on_heldout_frames(kitti_dir):
    # The model card's per-class claims on the real held-out frames, for the
    # classes with at least 5 objects there (Car 29, Pedestrian 16): both
    # objectives beat the best threshold for cars, `avg` for pedestrians
    # too (`min` ties EC(0.5) there at most seeds, see the card).
    frames = [(*foreground(kitti_dir, f), _classes(kitti_dir, f)) for f in HELDOUT]

    def total(labels_of, cls: str) -> float:
        counts = np.zeros(3)
        for p, obj, classes in frames:
            keep = np.array([o >= 0 and classes[o] == cls for o in obj])
            counts += seg_error(np.asarray(labels_of(p)), np.where(keep, obj, -1))
        return 100.0 * (counts[0] + counts[1]) / counts[2]

    for cls, objectives in (("Car", ("min", "avg")), ("Pedestrian", ("avg",))):
        best_ec = min(total(lambda p, e=e: ptseg_rs.euclidean_clusters(p, e), cls) for e in (2.0, 1.0, 0.5, 0.25))
        for objective in objectives:
            ours = total(lambda p, o=objective: ptseg_rs.segment(p, objective=o).labels, cls)
            assert ours < best_ec, f"{cls} {objective}: {ours:.1f} against EC {best_ec:.1f}"


def test_default_model_declares_its_small_node_score():
    from ptseg_rs.segment import model_small_score

    assert model_small_score(default_scorer()) == 0.5
    assert model_small_score(None) == 0.0
    # An explicit small_score wins over the model's.
    frame = ptseg_rs.simulate(5, people_groups=2)
    pts, _, _ = ptseg_rs.ground_truth(frame.points, frame.labels, frame.calib).foreground()
    a = ptseg_rs.segment(pts, objective="min")
    b = ptseg_rs.segment(pts, objective="min", small_score=0.5)
    c = ptseg_rs.segment(pts, objective="min", small_score=0.0)
    np.testing.assert_array_equal(a.labels, b.labels)
    assert a.stats["nodes_small"] > 0 and len(c) > 0


def test_a_declared_min_points_is_segments_default(tmp_path):
    onnx = pytest.importorskip("onnx")
    from ptseg_rs.segment import model_min_points

    assert model_min_points(default_scorer()) is None and model_min_points(None) is None
    m = onnx.load(str(default_model_path()))
    prop = m.metadata_props.add()
    prop.key, prop.value = "ptseg.min_points", "4"
    path = tmp_path / "mp4.onnx"
    onnx.save(m, str(path))
    assert model_min_points(ptseg_rs.OnnxScorer(path)) == 4
    frame = ptseg_rs.simulate(5, people_groups=2)
    pts, _, _ = ptseg_rs.ground_truth(frame.points, frame.labels, frame.calib).foreground()
    declared = ptseg_rs.segment(pts, str(path), objective="min", prune=False)
    explicit = ptseg_rs.segment(pts, objective="min", min_points=4, prune=False)
    default = ptseg_rs.segment(pts, objective="min", prune=False)
    np.testing.assert_array_equal(declared.labels, explicit.labels)
    assert declared.stats["scorer_items"] > default.stats["scorer_items"]
    # An explicit min_points wins over the model's.
    again = ptseg_rs.segment(pts, str(path), objective="min", min_points=10, prune=False)
    np.testing.assert_array_equal(again.labels, default.labels)
    for bad in ("0", "x", "2.5", "-3"):
        prop.value = bad
        onnx.save(m, str(path))
        with pytest.raises(ptseg_rs.ModelError, match="ptseg.min_points"):
            ptseg_rs.segment(pts, str(path))


def test_a_small_node_score_out_of_range_is_refused(tmp_path):
    onnx = pytest.importorskip("onnx")
    m = onnx.load(str(default_model_path()))
    for p in m.metadata_props:
        if p.key == "ptseg.small_score":
            p.value = "1.5"
    bad = tmp_path / "bad_small.onnx"
    onnx.save(m, str(bad))
    frame = ptseg_rs.simulate(3)
    pts, _, _ = ptseg_rs.ground_truth(frame.points, frame.labels, frame.calib).foreground()
    with pytest.raises(ptseg_rs.ModelError, match="ptseg.small_score"):
        ptseg_rs.segment(pts, str(bad))
    assert len(ptseg_rs.segment(pts, str(bad), small_score=0.2)) > 0
