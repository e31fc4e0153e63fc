"""The simulator: determinism, KITTI layout, labels that recover the ids."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import ptseg_rs


def test_deterministic_per_seed() -> None:
    a, b, c = ptseg_rs.simulate(3), ptseg_rs.simulate(3), ptseg_rs.simulate(4)
    np.testing.assert_array_equal(a.points, b.points)
    np.testing.assert_array_equal(a.instance, b.instance)
    assert a.labels == b.labels
    assert a.points.shape != c.points.shape or not np.array_equal(a.points, c.points)


def test_kitti_like_sweep() -> None:
    f = ptseg_rs.simulate(0, clutter=True)
    assert f.points.dtype == np.float32 and f.points.shape[1] == 4
    assert 60_000 < len(f.points) < 200_000
    r = np.hypot(f.points[:, 0], f.points[:, 1])
    assert r.max() <= 120.0 and r.min() >= 2.4
    assert 0.0 <= f.points[:, 3].min() and f.points[:, 3].max() <= 1.0
    classes = {label.type for label in f.labels}
    assert {"Car", "Pedestrian"} <= classes
    # Ground dominates, as in a real sweep.
    assert (f.instance == -1).mean() > 0.5


def test_boxes_recover_instance_ids() -> None:
    for seed in range(3):
        f = ptseg_rs.simulate(seed, clutter=seed == 1, max_slope=0.02)
        truth = ptseg_rs.ground_truth(f.points, f.labels, f.calib)
        np.testing.assert_array_equal(truth.point_instance, f.instance)


def test_dataset_in_kitti_layout(tmp_path: Path) -> None:
    calls: list[tuple[int, int]] = []
    ids = ptseg_rs.simulate_dataset(tmp_path, 2, seed=5, progress=lambda d, t: calls.append((d, t)))
    assert ids == ["000000", "000001"]
    assert calls == [(1, 2), (2, 2)]
    for sub in ("velodyne", "label_2", "calib"):
        assert sorted(p.stem for p in (tmp_path / sub).iterdir()) == ids
    ds = ptseg_rs.KittiDataset(tmp_path)
    frame = ds["000001"]
    truth = frame.ground_truth()
    assert truth.point_instance.max() >= 0
    again = ptseg_rs.simulate_dataset(tmp_path / "again", 2, seed=5)
    assert again == ids
    for i in ids:
        a = (tmp_path / "velodyne" / f"{i}.bin").read_bytes()
        assert a == (tmp_path / "again" / "velodyne" / f"{i}.bin").read_bytes()


@pytest.mark.parametrize(
    "kwargs",
    [{"dropout": 1.5}, {"max_range": 1.0}, {"range_noise": float("nan")}, {"max_slope": -0.1}],
)
def test_bad_settings(kwargs: dict[str, float]) -> None:
    with pytest.raises(ptseg_rs.InvalidArgumentError):
        ptseg_rs.simulate(0, **kwargs)


def test_unknown_option_is_named() -> None:
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="clutterr"):
        ptseg_rs.simulate(0, clutterr=True)  # type: ignore[call-arg]
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="others"):
        ptseg_rs.simulate(0, others="many")  # type: ignore[typeddict-item]


def test_roadside_adds_hedges_fences_and_close_objects() -> None:
    plain, road = ptseg_rs.simulate(6, roadside=False), ptseg_rs.simulate(6, roadside=True)
    np.testing.assert_array_equal(plain.points, ptseg_rs.simulate(6).points)
    assert plain.points.shape != road.points.shape or not np.array_equal(plain.points, road.points)
    truth = ptseg_rs.ground_truth(road.points, road.labels, road.calib)
    np.testing.assert_array_equal(truth.point_instance, road.instance)
    # Objects are only added: cars bumper to bumper, pedestrians beside them.
    n = len(plain.labels)
    assert road.labels[:n] == plain.labels
    added = {label.type for label in road.labels[n:]}
    assert {"Car", "Pedestrian"} <= added
    # Hedges (vegetation 70) and fences (51) are unlabelled background.
    classes = road.semantic & 0xFFFF
    for c in (51, 70):
        hit = classes == c
        assert hit.sum() > 100 and (road.instance[hit] == -1).all()
    assert not np.isin(plain.semantic & 0xFFFF, [51, 70]).any()


@pytest.mark.parametrize("value", ["yes", 2.5, [True]])
def test_roadside_takes_a_bool(value: object) -> None:
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="roadside"):
        ptseg_rs.simulate(0, roadside=value)  # type: ignore[typeddict-item]


def test_curbs_raise_the_sidewalk_and_keep_ids() -> None:
    flat = ptseg_rs.simulate(8)
    curbs = ptseg_rs.simulate(8, curbs=True, bumps=2)
    truth = ptseg_rs.ground_truth(curbs.points, curbs.labels, curbs.calib)
    np.testing.assert_array_equal(truth.point_instance, curbs.instance)
    # The same street with raised sidewalks: its highest ground returns sit
    # about a curb (0.15 m) higher.
    high = [np.percentile(f.points[f.instance == -1, 2], 99) for f in (flat, curbs)]
    assert high[1] > high[0] + 0.08


def test_crowds_add_pedestrians_that_clustering_merges() -> None:
    plain, crowded = ptseg_rs.simulate(9), ptseg_rs.simulate(9, crowds=2)
    truth = ptseg_rs.ground_truth(crowded.points, crowded.labels, crowded.calib)
    np.testing.assert_array_equal(truth.point_instance, crowded.instance)
    n = len(plain.labels)
    # The rest of the street is unchanged; only pedestrians are added.
    assert crowded.labels[:n] == plain.labels
    added = crowded.labels[n:]
    assert len(added) >= 8 and {label.type for label in added} == {"Pedestrian"}
    # The point of a crowd: at 1 m, clustering joins several of its members.
    fg = crowded.instance >= n
    ids = crowded.instance[fg]
    labels = ptseg_rs.euclidean_clusters(crowded.points[fg], 1.0)
    members = [len(set(ids[labels == c].tolist())) for c in np.unique(labels)]
    assert max(members) >= 3


def test_people_groups_add_people_close_together() -> None:
    plain, grouped = ptseg_rs.simulate(9), ptseg_rs.simulate(9, people_groups=5)
    truth = ptseg_rs.ground_truth(grouped.points, grouped.labels, grouped.calib)
    np.testing.assert_array_equal(truth.point_instance, grouped.instance)
    n = len(plain.labels)
    # Groups come after every other object: the rest of the street is unchanged.
    assert grouped.labels[:n] == plain.labels
    added = grouped.labels[n:]
    assert len(added) >= 8
    assert {label.type for label in added} <= {"Pedestrian", "Cyclist", "Person_sitting", "Misc"}
    ranges = [np.hypot(label.location[0], label.location[2]) for label in added]
    assert 3.0 < min(ranges) and max(ranges) < 45.0
    # Members stand closer than the finest clustering threshold keeps apart
    # at range: at 0.5 m clustering joins some of them.
    fg = grouped.instance >= n
    ids = grouped.instance[fg]
    labels = ptseg_rs.euclidean_clusters(grouped.points[fg], 0.5)
    assert max(len(set(ids[labels == c].tolist())) for c in np.unique(labels)) >= 2


def test_bodies_option() -> None:
    art, caps = ptseg_rs.simulate(2), ptseg_rs.simulate(2, bodies="capsules")
    assert art.points.shape != caps.points.shape or not np.array_equal(art.points, caps.points)
    assert len(art.labels) == len(caps.labels)
    for a, c in zip(art.labels, caps.labels, strict=True):
        assert a.type == c.type and a.location == c.location
        if a.type in ("Car", "Van", "Truck", "Tram", "Misc"):
            assert a.dimensions == c.dimensions
        else:
            # People's boxes are tightened around their articulated bodies.
            assert all(x <= y + 1e-9 for x, y in zip(a.dimensions, c.dimensions, strict=True))
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="bodies"):
        ptseg_rs.simulate(0, bodies="sticks")  # type: ignore[typeddict-item]
