"""Ground removal: simulated sloped streets, the model's shape, precision far from the origin, and
segment_scan's ground (settling included) on the real semantic scans."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from conftest import SHARED, shared_or_skip

import ptseg_rs


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("slope", [0.0, 0.04])
def test_recall_and_precision_on_sloped_streets(seed: int, slope: float) -> None:
    # Thresholds: recall >= 0.95 of low background, <= 1 % of object points.
    frame = ptseg_rs.simulate(seed, clutter=True, max_slope=slope)
    g = ptseg_rs.remove_ground(frame.points)
    # Truth without the simulator's plane (not exposed to Python): low
    # background = instance -1 and within 0.3 m of the lowest background
    # return of its 5 m cell (the road, or the raised sidewalk's edge).
    pts, inst = frame.points, frame.instance
    cell = np.floor(pts[:, :2] / 5.0).astype(np.int64)
    key = cell[:, 0] * 100_000 + cell[:, 1]
    bg = inst < 0
    order = np.argsort(key[bg], kind="stable")
    keys_bg, z_bg = key[bg][order], pts[bg, 2][order]
    uniq, first = np.unique(keys_bg, return_index=True)
    low = np.minimum.reduceat(z_bg, first)
    low_of = dict(zip(uniq.tolist(), low.tolist(), strict=True))
    base = np.array([low_of.get(k, np.inf) for k in key.tolist()])
    truth = bg & (pts[:, 2] < base + 0.3)
    recall = (g.mask & truth).sum() / truth.sum()
    eaten = g.mask[inst >= 0].mean()
    assert recall >= 0.95, recall
    assert eaten <= 0.01, eaten
    assert g.mask.dtype == np.bool_ and g.mask.shape == (len(pts),)
    assert g.height.shape == (len(pts),)
    assert np.all(g.height[g.mask] < 0.31)


def test_model_and_height_at() -> None:
    frame = ptseg_rs.simulate(2, clutter=True)
    g = ptseg_rs.remove_ground(frame.points)
    bins = g.bins
    n = 2 * 16 + 4 * 32 + 4 * 54 + 4 * 32
    assert bins["plane"].shape == (n, 4) and len(bins["status"]) == n
    assert set(bins["status"]) <= {"empty", "too_few", "ground", "not_upright", "too_high", "degenerate"}
    assert (bins["ground"] <= bins["points"]).all()
    ok = np.array(bins["status"]) == "ground"
    assert ok.sum() > 100 and np.isfinite(bins["plane"][ok]).all()
    h = g.height_at(np.array([[8.0, 0.0], [-10.0, 3.0]]))
    assert np.all(np.abs(h + 1.73) < 0.2), h
    nx, ny, nz, d = g.global_plane
    assert nz > 0.99 and abs(d - 1.73) < 0.1


def test_far_from_origin_is_the_same_mask() -> None:
    frame = ptseg_rs.simulate(3, clutter=True)
    near = ptseg_rs.remove_ground(frame.points)
    shift = np.array([4e5, -2.5e5, 120.0])
    far_pts = frame.points[:, :3].astype(np.float64) + shift
    far = ptseg_rs.remove_ground(far_pts, origin=tuple(shift))
    np.testing.assert_array_equal(near.mask, far.mask)
    assert far.origin == tuple(shift)


def test_bad_arguments() -> None:
    pts = np.zeros((10, 3), np.float32)
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="zone_edges"):
        ptseg_rs.remove_ground(pts, zone_edges=[5.0, 1.0])
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="points"):
        ptseg_rs.remove_ground(np.zeros((4, 2)))
    with pytest.raises(ptseg_rs.NonFiniteError):
        ptseg_rs.remove_ground(np.array([[0.0, np.nan, 0.0]]))
    assert ptseg_rs.remove_ground(np.zeros((0, 3))).num_ground == 0


def test_crop_mask() -> None:
    pts = np.array([[1.0, 0, 0], [10, 0, 0], [5, 0, 9], [5, 0, 0]])
    keep = ptseg_rs.crop_mask(pts, min_range=2, max_range=8, min_z=-3, max_z=3)
    np.testing.assert_array_equal(keep, [False, False, False, True])
    with pytest.raises(ptseg_rs.InvalidArgumentError):
        ptseg_rs.crop_mask(pts, min_range=5, max_range=1)


def test_real_frames(kitti_dir) -> None:
    for fid in ["000001", "000021"]:
        pts = ptseg_rs.read_bin(kitti_dir / "velodyne" / f"{fid}.bin")
        g = ptseg_rs.remove_ground(pts)
        share = g.num_ground / len(pts)
        assert 0.3 < share < 0.75, (fid, share)


def test_prepare_scan_counts_every_point() -> None:
    frame = ptseg_rs.simulate(4, clutter=True)
    shift = np.array([4e5, -3e5, 7.0])
    pts = frame.points[:, :3].astype(np.float64) + shift
    p = ptseg_rs.prepare_scan(pts, origin=tuple(shift), max_range=50.0, max_z=0.5)
    c = p.counts
    assert c["input"] == len(pts) and c["invalid"] == 0
    assert c["cropped_range"] + c["cropped_height"] + c["ground"] + c["kept"] == len(pts)
    assert min(c["cropped_range"], c["cropped_height"], c["ground"], c["kept"]) > 0
    assert (p.labels == ptseg_rs.GROUND_LABEL).sum() == c["ground"]
    assert (p.labels == ptseg_rs.CROPPED_LABEL).sum() == c["cropped_range"] + c["cropped_height"]
    np.testing.assert_array_equal(p.kept, np.flatnonzero(p.labels == 0))
    # Re-centred in float64, then narrowed: the sensor-frame float32 values
    # (to float64's resolution at 4e5 m, 6e-11 m, for coordinates near 0).
    np.testing.assert_allclose(p.kept_points, frame.points[p.kept, :3], rtol=0, atol=1e-9)
    assert p.origin == tuple(shift) and p.ground_s > 0


def test_unknown_ground_option_is_named() -> None:
    pts = np.zeros((10, 3), np.float32)
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="sensor_heigth"):
        ptseg_rs.remove_ground(pts, sensor_heigth=1.7)  # type: ignore[call-arg]
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="distance"):
        ptseg_rs.prepare_scan(pts, distance="far")  # type: ignore[typeddict-item]


def test_reattachment_is_counted_and_can_be_turned_off() -> None:
    frame = ptseg_rs.simulate(3, clutter=True, curbs=True)
    on = ptseg_rs.remove_ground(frame.points)
    off = ptseg_rs.remove_ground(frame.points, reattach_radius=0.0, reattach_floor_radius=0.0)
    assert off.reattached == 0 and on.reattached > 0
    assert off.num_ground == on.num_ground + on.reattached
    # Only points the fit called ground come back, and each meets a rule:
    # above its plane, or above the local floor (the floor rule alone).
    back = off.mask & ~on.mask
    assert back.sum() == on.reattached and not (on.mask & ~off.mask).any()
    plane = ptseg_rs.remove_ground(frame.points, reattach_floor_radius=0.0)
    floor = ptseg_rs.remove_ground(frame.points, reattach_radius=0.0)
    assert 0 < floor.reattached < on.reattached
    by_plane = off.mask & ~plane.mask
    assert (off.height[by_plane] > ptseg_rs.REATTACH_HEIGHT).all()
    assert not (back & ~by_plane & ~(off.mask & ~floor.mask)).any()
    # Few: the bases of objects, walls and poles (the Rust tests measure the
    # road recall against the simulator's plane).
    assert on.reattached < 0.01 * off.num_ground
    # A higher threshold gives back fewer.
    assert ptseg_rs.remove_ground(frame.points, reattach_height=0.2).reattached < on.reattached
    assert sum(on.bins["ground"]) <= on.num_ground


def test_segment_scan_ground_recall_on_the_real_scans() -> None:
    # The ground classes (road, parking, sidewalk, terrain of SemanticKITTI;
    # grass, concrete, puddle, mud of RELLIS-3D) that segment_scan labels
    # ground, with settling (the bar: 0.99) and without (the zone model and
    # re-attachment alone: 96.1, 98.1 and 97.7 %).
    base = shared_or_skip(SHARED / "data" / "semantic", "the shared semantic scans")
    scans = []
    for name, origin in (("000700", (0.06, -99.8, 0.0)), ("000750", (0.0, 0.0, 0.0))):
        pts = np.load(base / "semantickitti" / f"{name}_points.npy").astype(np.float32)
        lab = np.load(base / "semantickitti" / f"{name}_labels.npy").reshape(-1)
        scans.append((name, pts[:, :3] - np.asarray(origin, np.float32), np.isin(lab, (9, 10, 11, 17)), {}))
    pts = np.fromfile(base / "rellis3d" / "000104.bin", np.float32).reshape(-1, 4)
    lab = np.fromfile(base / "rellis3d" / "000104.label", np.uint32) & 0xFFFF
    valid = np.abs(pts[:, :3]).sum(axis=1) > 0
    scans.append(("RELLIS-3D", pts[valid, :3], np.isin(lab[valid], (3, 23, 31, 33)), {"sensor_height": 1.25}))
    for name, xyz, truth, kw in scans:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ptseg_rs.SensorHeightWarning)
            on = ptseg_rs.segment_scan(xyz, **kw).ground_mask[truth].mean()
            off = ptseg_rs.segment_scan(xyz, settle_height=0.0, **kw).ground_mask[truth].mean()
        assert on >= 0.99 and on > off, (name, on, off)
