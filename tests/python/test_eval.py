"""The under/over-segmentation protocol against an independent numpy version
and the reference table in DESIGN.md."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import ptseg_rs


def numpy_under_over(labels: np.ndarray, boxes: list[np.ndarray], points: np.ndarray) -> list[tuple[bool, bool, float]]:
    """The protocol written out plainly: skip empty and overlapping boxes,
    match by largest intersection (ties: the smaller segment)."""
    owners = np.zeros(len(labels), int)
    for b in boxes:
        owners[b] += 1
    sizes = np.bincount(labels)
    out = []
    for b in boxes:
        if len(b) == 0 or (owners[b] > 1).any():
            continue
        segs, inter = np.unique(labels[b], return_counts=True)
        best = max(range(len(segs)), key=lambda k: (inter[k], -sizes[segs[k]], -segs[k]))
        i, c = inter[best], sizes[segs[best]]
        rng = float(np.linalg.norm(points[b, :3].astype(np.float64).mean(axis=0)))
        out.append((i < 2 / 3 * c, i < len(b), rng))
    return out


def test_matches_numpy_on_random_labels() -> None:
    rng = np.random.default_rng(0)
    for seed in range(3):
        f = ptseg_rs.simulate(seed)
        truth = ptseg_rs.ground_truth(f.points, f.labels, f.calib)
        labels = rng.integers(0, 40, len(f.points))
        # Make some objects whole so both verdicts occur.
        for k, b in enumerate(truth.box_points[::2]):
            labels[b] = 1000 + k
        ref = numpy_under_over(labels, list(truth.box_points), f.points)
        got = ptseg_rs.evaluate_objects(truth, labels)
        assert [(o["under"], o["over"]) for o in got] == [r[:2] for r in ref]
        np.testing.assert_allclose([o["range"] for o in got], [r[2] for r in ref], rtol=1e-5)
        t = ptseg_rs.error_table(truth, labels)
        assert t.all["objects"] == len(ref)
        assert t.all["under"] == pytest.approx(100 * np.mean([r[0] for r in ref]))
        assert t.near["objects"] == sum(r[2] <= 15.0 for r in ref)


def test_reference_table_with_scikit_learn_ec(kitti_dir: Path) -> None:
    from sklearn.cluster import DBSCAN

    reference = {2.0: (25.9, 3.4), 1.0: (12.1, 17.2), 0.5: (3.4, 53.4), 0.25: (0.0, 84.5)}
    tables = {eps: ptseg_rs.ErrorTable() for eps in reference}
    for frame in ptseg_rs.KittiDataset(kitti_dir):
        points, truth, _ = frame.ground_truth().foreground()
        for eps in reference:
            labels = DBSCAN(eps=eps, min_samples=1).fit(points[:, :3].astype(np.float64)).labels_
            tables[eps] = tables[eps].merged(ptseg_rs.error_table(truth, labels))
    for eps, (under, over) in reference.items():
        t = tables[eps].all
        assert t["objects"] == 58
        assert t["under"] == pytest.approx(under, abs=0.05), eps
        assert t["over"] == pytest.approx(over, abs=0.05), eps


def test_bad_labels() -> None:
    f = ptseg_rs.simulate(0)
    truth = ptseg_rs.ground_truth(f.points, f.labels, f.calib)
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="labels"):
        ptseg_rs.error_table(truth, np.zeros(3, int))
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="labels"):
        ptseg_rs.error_table(truth, -np.ones(len(f.points), int))


def test_oracle_and_gt_objectness_rows(kitti_dir: Path) -> None:
    """DESIGN.md: EC(all)* 8.6 / 3.4, min (GT objectness) 13.8 / 3.4, avg (GT objectness) 0.0 / 12.1."""
    rows = {"oracle": ptseg_rs.ErrorTable(), "min": ptseg_rs.ErrorTable(), "avg": ptseg_rs.ErrorTable()}
    for frame in ptseg_rs.KittiDataset(kitti_dir):
        points, truth, _ = frame.ground_truth().foreground()
        h = ptseg_rs.build_hierarchy(points)
        rows["oracle"] = rows["oracle"].merged(ptseg_rs.oracle_table(h, truth))
        scores = ptseg_rs.node_objectness(h, truth)
        for objective in ("min", "avg"):
            seg = ptseg_rs.search_scores(h, scores, objective)
            rows[objective] = rows[objective].merged(ptseg_rs.error_table(truth, seg.labels))
    expected = {"oracle": (8.6, 3.4), "min": (13.8, 3.4), "avg": (0.0, 12.1)}
    for name, (under, over) in expected.items():
        assert rows[name].all["objects"] == 58
        assert rows[name].all["under"] == pytest.approx(under, abs=0.05), name
        assert rows[name].all["over"] == pytest.approx(over, abs=0.05), name


def test_node_objectness_against_numpy() -> None:
    f = ptseg_rs.simulate(2)
    points, truth, _ = ptseg_rs.ground_truth(f.points, f.labels, f.calib).foreground()
    h = ptseg_rs.build_hierarchy(points)
    scores = ptseg_rs.node_objectness(h, truth)
    plain = ptseg_rs.node_objectness(h, truth, weighted=False)
    inst = truth.point_instance
    shared = np.zeros(len(points), bool)
    shared[truth.shared] = True
    w = (points[:, :3].astype(np.float64) ** 2).sum(axis=1)
    rng = np.random.default_rng(0)
    for node in rng.choice(len(h), size=min(60, len(h)), replace=False):
        idx = h.points(int(node))
        for weights, got in ((w, scores), (np.ones(len(points)), plain)):
            best = 0.0
            for k in range(truth.num_boxes):
                obj = (inst == k) & ~shared
                member = np.zeros(len(points), bool)
                member[idx] = True
                inter = weights[member & obj].sum()
                union = weights[member | obj].sum()
                best = max(best, inter / union if union else 0.0)
            assert got[node] == pytest.approx(best, rel=1e-5, abs=1e-6)


def test_ap_accumulator() -> None:
    f = ptseg_rs.simulate(1)
    points, truth, _ = ptseg_rs.ground_truth(f.points, f.labels, f.calib).foreground()
    perfect = [np.asarray(b, np.int64) for b, e in zip(truth.box_points, truth.empty, strict=True) if not e]
    acc = ptseg_rs.APAccumulator()
    acc.add_frame(truth, perfect, [0.5] * len(perfect))
    r = acc.result()
    assert r["ap"] == pytest.approx(100.0)
    assert set(r["per_threshold"]) == {round(0.5 + 0.05 * k, 2) for k in range(10)}
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="scores"):
        acc.add_frame(truth, perfect, [0.5])
    assert acc.result()["ap"] == pytest.approx(100.0)


def test_detector_baselines_from_ground_truth_boxes(tmp_path: Path) -> None:
    """Perfect detections make a perfect segmentation; shrunken ones lose
    points that Detector++ gives back."""
    f = ptseg_rs.simulate(6)
    points, truth, _ = ptseg_rs.ground_truth(f.points, f.labels, f.calib).foreground()
    dets = []
    for k, lab in enumerate(f.labels):
        h, w, length = lab.dimensions
        dets.append(
            ptseg_rs.Label(
                lab.type, location=lab.location, dimensions=(h, w, length), rotation_y=lab.rotation_y, score=1 - k / 100
            )
        )
    exact = ptseg_rs.error_table(truth, ptseg_rs.detection_labels(points, dets, f.calib)).all
    assert exact["total"] == 0.0
    for d in dets:
        h, w, length = d.dimensions
        d.dimensions = (h, w, length * 0.8)
    plain = ptseg_rs.error_table(truth, ptseg_rs.detection_labels(points, dets, f.calib)).all
    plus = ptseg_rs.error_table(truth, ptseg_rs.detection_labels(points, dets, f.calib, plus=True)).all
    assert plus["total"] < plain["total"]
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="eps"):
        ptseg_rs.detection_labels(points, dets, f.calib, plus=True, eps=-1.0)


def test_ceiling_columns_beside_each_method() -> None:
    from ptseg_rs.report import format_tables, table_rows

    frames = [ptseg_rs.simulate(s, people_groups=2) for s in (1, 2)]
    tables: dict[str, ptseg_rs.ErrorTable] = {}
    ceilings: dict[str, ptseg_rs.ErrorTable] = {}

    def add(into: dict, name: str, table: ptseg_rs.ErrorTable) -> None:
        into[name] = into[name].merged(table) if name in into else table

    for f in frames:
        points, truth, _ = ptseg_rs.ground_truth(f.points, f.labels, f.calib).foreground()
        h = ptseg_rs.build_hierarchy(points, [2.0, 1.0, 0.5, 0.25])
        add(tables, "EC(1)", ptseg_rs.error_table(truth, h.labels(1)))
        gt = ptseg_rs.search_scores(h, ptseg_rs.node_objectness(h, truth), "avg")
        add(tables, "avg (GT objectness)", ptseg_rs.error_table(truth, gt.labels))
        seg = ptseg_rs.segment(points, "geometric", objective="avg")
        add(tables, "ptseg (avg)", ptseg_rs.error_table(truth, seg.labels))
        add(ceilings, "ptseg (avg)", ptseg_rs.error_table(truth, gt.labels))
    rows = {r["method"]: r for r in table_rows(tables, ceilings=ceilings)}
    ours, ec = rows["ptseg (avg)"], rows["EC(1)"]
    gt_row = rows["avg (GT objectness)"]
    # The ceiling of a method is its search on ground-truth objectness, per class.
    assert ours["ceiling_all"] == gt_row["total_all"]
    for c in ("Car", "Pedestrian"):
        assert ours[f"ceiling_{c}"] == gt_row[f"total_{c}"] is not None
        assert ec[f"ceiling_{c}"] is None
    keys = list(ours)
    assert keys.index("ceiling_Car") == keys.index("total_Car") + 1
    # Every format carries the same columns; without ceilings, none.
    md = format_tables(tables, "md", ceilings=ceilings)
    assert "| Pedestrian | Pedestrian ceiling |" in md and "| ceiling |" in md
    csv_head = format_tables(tables, "csv", ceilings=ceilings).splitlines()[0].split(",")
    assert csv_head == keys
    import json

    doc = json.loads(format_tables(tables, "json", ceilings=ceilings))
    assert [list(r) for r in doc["methods"]] == [keys] * 3
    assert not any(k.startswith("ceiling") for k in table_rows(tables)[0])
