"""The whole-sweep protocol (`sweep_truth`, `sweep_error_table`,
`sweep_ceiling`) against the independent numpy oracle of
`raw_protocol_ref.py`, on simulated scenes in the SemanticKITTI layout and
on the shared KITTI sweeps; the SemanticKITTI label reader and its errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import raw_protocol_ref as ref
from conftest import SHARED, shared_or_skip

import ptseg_rs
from ptseg_rs.stream import open_source
from ptseg_rs.stream.sources import KittiObjectSource, SemanticKittiSource

HELD_OUT = ["000007", "000010", "000021", "000114", "004139"]


def _labellings(points: np.ndarray, rng: np.random.Generator) -> dict[str, tuple[np.ndarray, object]]:
    """Labellings of a whole sweep, negative labels included, and the
    segment_scan result whose hierarchy the ceiling is taken on."""
    res = ptseg_rs.segment_scan(points, "geometric", keep_hierarchy=True)
    prepared = ptseg_rs.prepare_scan(points)
    out: dict[str, tuple[np.ndarray, object]] = {"segment_scan": (res.labels, res)}
    for eps in (0.5, 1.0):
        labels = prepared.labels.copy()
        labels[prepared.kept] = ptseg_rs.euclidean_clusters(prepared.kept_points, eps)
        out[f"ground + EC({eps})"] = (labels, None)
    # Few labels, so segments are large and ties and merges occur; some
    # points of every kind of "no segment".
    noisy = rng.integers(-3, 6, len(points))
    out["random"] = (noisy, None)
    out["whole sweep EC(1)"] = (ptseg_rs.euclidean_clusters(points, 1.0).astype(np.int64), None)
    return out


def _check_against_oracle(points: np.ndarray, truth: ptseg_rs.SweepTruth, objs: list[ref.Obj], seed: int) -> None:
    assert truth.classes == [o.cls for o in objs]
    for got, want in zip(truth.object_points, objs, strict=True):
        np.testing.assert_array_equal(got, want.idx)
    for got, want in zip(truth.heights, objs, strict=True):
        np.testing.assert_allclose(got, want.height, rtol=0, atol=1e-9)
    for mode in ref.MODES:
        strict = mode == "strict"
        mask, judged = ref.eval_set(objs, points, mode)
        np.testing.assert_array_equal(truth.in_cloud(strict=strict), mask)
        assert [j[0] for j in truth.judged(strict=strict)] == [j.obj for j in judged]
    rng = np.random.default_rng(seed)
    for name, (labels, res) in _labellings(points, rng).items():
        for mode in ref.MODES:
            strict = mode == "strict"
            want = ref.evaluate(objs, points, labels, mode)
            got = ptseg_rs.sweep_outcomes(truth, labels, strict=strict)
            keys = ("object", "segment", "intersection", "segment_size", "object_size", "lost", "under", "over")
            assert [{k: g[k] for k in keys} for g in got] == [{k: w[k] for k in keys} for w in want], (name, mode)
            np.testing.assert_allclose([g["range"] for g in got], [w["range"] for w in want], rtol=1e-6)
            _check_table(ptseg_rs.sweep_error_table(truth, labels, strict=strict), ref.table(want))
            if res is not None:
                h = res.segmentation.hierarchy
                levels = [h.labels(k) for k in range(len(h.eps))]
                want_c = ref.ceiling(objs, points, levels, res.kept, mode)
                c = ptseg_rs.sweep_ceiling(truth, h, res.kept, strict=strict)
                assert [o["miss"] for o in c.outcomes] == [w["miss"] for w in want_c], mode
                assert [o["lost"] for o in c.outcomes] == [w["lost"] for w in want_c], mode
                _check_table(c.table, ref.table(want_c))
                counts = c.counts["all"]
                assert counts["objects"] == len(want_c)
                for miss in ("lost", "split", "impure"):
                    assert counts[miss] == sum(w["miss"] == miss for w in want_c)


def _check_table(t: ptseg_rs.ErrorTable, want: dict) -> None:
    def counts(c: dict) -> tuple[int, int, int]:
        n = c["objects"]
        return (n, round(c["under"] * n / 100), round(c["over"] * n / 100))

    assert counts(t.all) == want["all"]
    assert counts(t.near) == want["near"]
    assert {c: (counts(r["all"]), counts(r["near"])) for c, r in t.per_class.items()} == want["cls"]


def test_matches_the_oracle_on_simulated_semantic_scenes(tmp_path: Path) -> None:
    """360-degree scenes with clutter, their labels written and read back
    in the SemanticKITTI layout."""
    ids = ptseg_rs.simulate_dataset(tmp_path, 3, seed=41, semantic=True, clutter=True)
    judged = 0
    for k, i in enumerate(ids):
        points = ptseg_rs.read_bin(tmp_path / "velodyne" / f"{i}.bin")
        packed = ptseg_rs.read_semantic_label(tmp_path / "labels" / f"{i}.label", len(points))
        np.testing.assert_array_equal(packed, ptseg_rs.simulate(ptseg_rs.frame_seed(41, k), clutter=True).semantic)
        truth = ptseg_rs.sweep_truth(points, instances=packed)
        objs = ref.instance_objects(points, packed)
        assert len(objs) > 10
        _check_against_oracle(points, truth, objs, k)
        judged += len(truth.judged())
    assert judged > 40


def test_matches_the_oracle_on_simulated_boxes() -> None:
    frame = ptseg_rs.simulate(7, clutter=True)
    truth = ptseg_rs.sweep_truth(frame.points, boxes=frame.labels, calib=frame.calib)
    _check_against_oracle(frame.points, truth, ref.kitti_objects(frame.points, frame.labels, frame.calib), 7)


def test_matches_the_oracle_on_the_shared_kitti_sweeps(kitti_dir: Path) -> None:
    judged = {"trimmed": 0, "strict": 0}
    held = {"trimmed": 0, "strict": 0}
    for k, frame in enumerate(ptseg_rs.KittiDataset(kitti_dir)):
        labels = frame.labels or []
        truth = ptseg_rs.sweep_truth(frame.points, boxes=labels, calib=frame.calib)
        # The boxes' points are those of the paper protocol's ground truth.
        gt = frame.ground_truth()
        for a, b in zip(truth.object_points, gt.box_points, strict=True):
            np.testing.assert_array_equal(a, b)
        _check_against_oracle(frame.points, truth, ref.kitti_objects(frame.points, labels, frame.calib), k)
        for mode in judged:
            n = len(truth.judged(strict=mode == "strict"))
            judged[mode] += n
            held[mode] += n if frame.id in HELD_OUT else 0
    # The object counts of the research behind the protocol (DESIGN.md).
    assert judged == {"trimmed": 54, "strict": 58}
    assert held == {"trimmed": 49, "strict": 52}


def test_not_a_segment_rules() -> None:
    """Hand-made: a ground-labelled object point over-segments, unassigned
    points never merge two objects, the floor is left out."""
    points = np.array([[5.0 + 0.1 * i, 0.0, 0.0 if i in (0, 12) else 1.0] for i in range(24)], np.float32)
    packed = np.zeros(24, np.uint32)
    packed[:12] = 10 | (1 << 16)  # car 1: points 0..11, point 0 its floor
    packed[12:24] = 30 | (2 << 16)  # person 2: 12..23, point 12 its floor
    truth = ptseg_rs.sweep_truth(points, instances=packed)
    assert truth.classes == ["car", "person"] and [len(j[1]) for j in truth.judged()] == [11, 11]
    whole = np.repeat([0, 1], 12)
    assert ptseg_rs.sweep_error_table(truth, whole).all["total"] == 0.0
    # Both floors labelled ground: fine trimmed, over strict.
    floors = whole.copy()
    floors[[0, 12]] = ptseg_rs.GROUND_LABEL
    assert ptseg_rs.sweep_error_table(truth, floors).all["total"] == 0.0
    assert ptseg_rs.sweep_error_table(truth, floors, strict=True).all["over"] == 100.0
    # Every point unassigned (-5): no merge, every object over-segmented.
    t = ptseg_rs.sweep_error_table(truth, np.full(24, -5))
    assert (t.all["under"], t.all["over"]) == (0.0, 100.0)
    out = ptseg_rs.sweep_outcomes(truth, np.full(24, -5))
    assert out[0]["segment"] is None and out[0]["lost"] == 11
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="one label per point"):
        ptseg_rs.sweep_error_table(truth, whole[:5])
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="boxes= and calib="):
        ptseg_rs.sweep_truth(points)
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="known ids"):
        ptseg_rs.sweep_truth(points, instances=np.full(24, 3, np.uint32))


def test_label_reader_errors_name_the_file(tmp_path: Path) -> None:
    path = tmp_path / "000000.label"
    labels = np.array([40, 10 | 3 << 16, 252 | 3 << 16], np.uint32)
    ptseg_rs.write_semantic_label(path, labels)
    np.testing.assert_array_equal(ptseg_rs.read_semantic_label(path, 3), labels)
    assert path.read_bytes() == labels.astype("<u4").tobytes()
    with pytest.raises(ptseg_rs.ParseError, match=r"000000.label.*4 labels \(16 bytes\), got 3 labels"):
        ptseg_rs.read_semantic_label(path, 4)
    with pytest.raises(FileNotFoundError, match="missing.label"):
        ptseg_rs.read_semantic_label(tmp_path / "missing.label", 3)
    ptseg_rs.write_semantic_label(path, [40, 7, 1000 | 1 << 16])
    with pytest.raises(ptseg_rs.ParseError, match=r"class id\(s\) 7, 1000 .*first at point 1.*known ids: 0, 1, 10"):
        ptseg_rs.read_semantic_label(path, 3)
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="labels"):
        ptseg_rs.write_semantic_label(path, [-1])
    assert ptseg_rs.thing_class(258) == "truck" and ptseg_rs.thing_class(44) is None
    assert ptseg_rs.SEMANTIC_KITTI_CLASSES[71] == "trunk" and len(ptseg_rs.THING_CLASSES) == 8


#: The SemanticKITTI learning map's training ids back to raw ids (the
#: shared scans store training ids).
LEARNING_TO_RAW = [0, 10, 11, 15, 18, 20, 30, 31, 32, 40, 44, 48, 49, 50, 51, 70, 71, 72, 80, 81]


def _semantic_folder(tmp_path: Path) -> Path:
    """The shared SemanticKITTI scans (semantic classes, no instances) as a
    SemanticKITTI-layout folder, in a temporary folder (never the repo)."""
    src = shared_or_skip(SHARED / "data" / "semantic" / "semantickitti", "SemanticKITTI scans")
    root = tmp_path / "semantic"
    (root / "velodyne").mkdir(parents=True)
    (root / "labels").mkdir()
    for i in ("000700", "000750"):
        xyz = np.load(src / f"{i}_points.npy")
        train = np.load(src / f"{i}_labels.npy").reshape(-1)
        points = np.concatenate([xyz, np.zeros((len(xyz), 1), np.float32)], axis=1)
        ptseg_rs.write_bin(root / "velodyne" / f"{i}.bin", points)
        ptseg_rs.write_semantic_label(root / "labels" / f"{i}.label", np.asarray(LEARNING_TO_RAW)[train])
    return root


def test_real_semantic_scans_read_with_their_stuff_classes(tmp_path: Path) -> None:
    root = _semantic_folder(tmp_path)
    src = open_source(root)
    assert isinstance(src, SemanticKittiSource) and src.labelled and len(src) == 2
    for r in src:
        frame = r.load(truth=True)
        assert frame.instances is not None and len(frame.instances) == len(frame.points)
        classes = set(np.unique(frame.instances & 0xFFFF).tolist())
        assert {40, 48, 50, 70, 80} <= classes and 10 in classes
        # No instance ids: things without instances are no objects.
        assert len(frame.sweep_truth()) == 0


def test_real_rellis_labels_are_refused_with_the_known_ids(tmp_path: Path) -> None:
    """RELLIS-3D's .label is the SemanticKITTI layout with RELLIS's own
    class ids (3 grass, 4 tree, ...): a clear error, not a misread."""
    src = shared_or_skip(SHARED / "data" / "semantic" / "rellis3d", "RELLIS-3D scan")
    points = ptseg_rs.read_bin(src / "000104.bin")
    with pytest.raises(ptseg_rs.ParseError, match=r"000104.label: unknown SemanticKITTI class id\(s\) 3, 4"):
        ptseg_rs.read_semantic_label(src / "000104.label", len(points))


def test_sources_for_the_semantic_layout(tmp_path: Path) -> None:
    ptseg_rs.simulate_dataset(tmp_path, 2, seed=3, semantic=True)
    # Beside label_2/, boxes stay the default; instances=True reads labels/.
    assert isinstance(open_source(tmp_path), KittiObjectSource)
    sem = open_source(tmp_path, instances=True)
    assert isinstance(sem, SemanticKittiSource) and [r.id for r in sem] == ["000000", "000001"]
    ref_ = next(iter(sem))
    assert ref_.digest(truth=True) != ref_.digest(truth=False)
    split = tmp_path / "ids.txt"
    split.write_text("000001\n")
    assert [r.id for r in open_source(tmp_path, instances=True, split=split)] == ["000001"]
    split.write_text("000009\n")
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="000009"):
        open_source(tmp_path, instances=True, split=split)
    (tmp_path / "labels" / "000001.label").unlink()
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="no label file"):
        list(sem)[1].load(truth=True)


def test_simulated_semantic_classes() -> None:
    frame = ptseg_rs.simulate(5, clutter=True, curbs=True)
    sem, inst = frame.semantic & 0xFFFF, frame.semantic >> 16
    assert {40, 48, 50, 10} <= set(np.unique(sem).tolist())
    objects = frame.instance >= 0
    np.testing.assert_array_equal(inst[~objects], 0)
    things = objects & (sem != 99)
    np.testing.assert_array_equal(inst[things], frame.instance[things] + 1)
    kitti_to_semantic = {"Car": 10, "Van": 20, "Truck": 18, "Tram": 16, "Pedestrian": 30, "Cyclist": 31}
    for k, label in enumerate(frame.labels):
        if label.type in kitti_to_semantic and (frame.instance == k).any():
            assert set(sem[frame.instance == k].tolist()) == {kitti_to_semantic[label.type]}
