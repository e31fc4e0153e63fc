"""Ground truth against an independent float64 numpy implementation of the paper's box test."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import KITTI_FRAMES

import ptseg_rs


def _velo_to_rect(calib_path: Path) -> np.ndarray:
    """R0_rect @ Tr_velo_to_cam (4x4), parsed here from the file's text (either layout)."""
    vals = {}
    for line in calib_path.read_text().splitlines():
        if line.strip():
            key, *nums = line.replace(":", " ", 1).split()
            vals[key] = np.array(nums, dtype=np.float64)
    r0 = np.eye(4)
    r0[:3, :3] = vals.get("R0_rect", vals.get("R_rect")).reshape(3, 3)
    tr = np.eye(4)
    tr[:3, :] = vals.get("Tr_velo_to_cam", vals.get("Tr_velo_cam")).reshape(3, 4)
    return r0 @ tr


def _boxes(lines: list[list[str]]) -> list[tuple[float, ...]]:
    """(h, w, l, x, y, z, ry) of each non-DontCare line given as its 15 object fields."""
    return [tuple(float(v) for v in f[8:15]) for f in lines if f[0] != "DontCare"]


def _numpy_box_points(points: np.ndarray, m: np.ndarray, boxes: list[tuple[float, ...]]) -> list[np.ndarray]:
    """Indices of the points inside each box: rectify, move into the box frame, test the faces."""
    xyz1 = np.c_[points[:, :3].astype(np.float64), np.ones(len(points))]
    rect = xyz1 @ m.T
    out = []
    for h, w, length, x, y, z, ry in boxes:
        d = rect[:, :3] - np.array([x, y, z])
        c, s = np.cos(ry), np.sin(ry)
        x_obj = c * d[:, 0] - s * d[:, 2]
        z_obj = s * d[:, 0] + c * d[:, 2]
        y_obj = d[:, 1]
        inside = (np.abs(x_obj) <= length / 2) & (np.abs(z_obj) <= w / 2) & (y_obj >= -h) & (y_obj <= 0)
        out.append(np.flatnonzero(inside))
    return out


def _check_foreground(points: np.ndarray, gt: ptseg_rs.GroundTruth) -> None:
    fg_points, fg, idx = gt.foreground()
    inst = gt.point_instance
    np.testing.assert_array_equal(idx, np.flatnonzero(inst >= 0))
    np.testing.assert_array_equal(fg_points, points[idx])
    assert fg.num_points == len(idx) == gt.num_foreground
    np.testing.assert_array_equal(fg.point_instance, inst[idx])
    assert (fg.point_instance >= 0).all()
    for k, (orig, sub) in enumerate(zip(gt.box_points, fg.box_points, strict=True)):
        np.testing.assert_array_equal(idx[sub], orig, err_msg=f"box {k}")
    np.testing.assert_array_equal(idx[fg.shared], gt.shared)
    np.testing.assert_array_equal(fg.overlapping, gt.overlapping)
    np.testing.assert_array_equal(fg.empty, gt.empty)
    assert fg.boxes == gt.boxes
    np.testing.assert_array_equal(fg.points, fg_points)


def _check_derived(gt: ptseg_rs.GroundTruth) -> None:
    n = gt.num_points
    member = np.zeros((gt.num_boxes, n), bool)
    for k, pts in enumerate(gt.box_points):
        member[k, pts] = True
    count = member.sum(axis=0)
    expected_inst = np.where(count > 0, member.argmax(axis=0), -1)
    np.testing.assert_array_equal(gt.point_instance, expected_inst)
    np.testing.assert_array_equal(gt.shared, np.flatnonzero(count > 1))
    np.testing.assert_array_equal(gt.empty, member.sum(axis=1) == 0)
    np.testing.assert_array_equal(gt.overlapping, (member & (count > 1)).any(axis=1))
    assert gt.evaluable == [k for k in range(gt.num_boxes) if not gt.empty[k] and not gt.overlapping[k]]


@pytest.mark.parametrize("fid", KITTI_FRAMES)
def test_counts_match_numpy_object_frames(kitti_dir: Path, fid: str) -> None:
    points = np.fromfile(kitti_dir / "velodyne" / f"{fid}.bin", dtype="<f4").reshape(-1, 4)
    lines = [line.split() for line in (kitti_dir / "label_2" / f"{fid}.txt").read_text().splitlines()]
    expected = _numpy_box_points(points, _velo_to_rect(kitti_dir / "calib" / f"{fid}.txt"), _boxes(lines))

    labels = ptseg_rs.read_label(kitti_dir / "label_2" / f"{fid}.txt")
    gt = ptseg_rs.ground_truth(points, labels, ptseg_rs.read_calib(kitti_dir / "calib" / f"{fid}.txt"))
    assert gt.num_points == len(points) and gt.num_boxes == len(expected)
    assert [len(p) for p in gt.box_points] == [len(e) for e in expected]
    for k, (got, exp) in enumerate(zip(gt.box_points, expected, strict=True)):
        assert got.dtype == np.uint32
        np.testing.assert_array_equal(got, exp, err_msg=f"{fid} box {k}")
    assert [b.type for b in gt.boxes] == [f[0] for f in lines if f[0] != "DontCare"]
    assert list(gt.label_index) == [i for i, f in enumerate(lines) if f[0] != "DontCare"]
    _check_derived(gt)
    _check_foreground(points, gt)


def test_counts_match_numpy_tracking(tracking_dir: Path) -> None:
    m = _velo_to_rect(tracking_dir / "calib" / "0001.txt")
    by_frame: dict[int, list[list[str]]] = {}
    for line in (tracking_dir / "label_02" / "0001.txt").read_text().splitlines():
        f = line.split()
        by_frame.setdefault(int(f[0]), []).append(f[2:])
    ds = ptseg_rs.KittiTrackingDataset(tracking_dir, "0001")
    total_boxes = total_in = non_empty = 0
    for frame in ds:
        points = np.fromfile(tracking_dir / "velodyne" / "0001" / f"{frame.id}.bin", dtype="<f4").reshape(-1, 4)
        expected = _numpy_box_points(points, m, _boxes(by_frame.get(int(frame.id), [])))
        gt = frame.ground_truth()
        assert [len(p) for p in gt.box_points] == [len(e) for e in expected], frame.id
        for got, exp in zip(gt.box_points, expected, strict=True):
            np.testing.assert_array_equal(got, exp)
        _check_derived(gt)
        _check_foreground(points, gt)
        total_boxes += gt.num_boxes
        total_in += sum(len(p) for p in gt.box_points)
        non_empty += int((~gt.empty).sum())
    assert (total_boxes, non_empty, total_in) == (247, 246, 78_108)


def _cube(cls: str, x: float) -> ptseg_rs.Label:
    return ptseg_rs.Label(cls, dimensions=(2.0, 2.0, 4.0), location=(x, 0.0, 0.0))


def test_overlap_shared_dontcare(tmp_path: Path) -> None:
    eye = " ".join(["1 0 0 0 0 1 0 0 0 0 1 0"])
    text = "".join(f"{k}: {eye}\n" for k in ["P0", "P1", "P2", "P3"])
    text += f"R0_rect: 1 0 0 0 1 0 0 0 1\nTr_velo_to_cam: {eye}\nTr_imu_to_velo: {eye}\n"
    (tmp_path / "calib.txt").write_text(text)
    calib = ptseg_rs.read_calib(tmp_path / "calib.txt")
    points = np.array([[0, -1, 0], [1.5, -1, 0], [10, 0, 0], [3.5, -1, 0], [50, -1, 0]], np.float32)
    labels = [_cube("Car", 0), _cube("DontCare", 0), _cube("Van", 3), _cube("Car", 30)]
    gt = ptseg_rs.ground_truth(points, labels, calib)
    assert [list(p) for p in gt.box_points] == [[0, 1], [1, 3], []]
    assert list(gt.point_instance) == [0, 0, -1, 1, -1]
    assert list(gt.shared) == [1]
    assert list(gt.overlapping) == [True, True, False] and gt.overlapping.dtype == np.bool_
    assert list(gt.empty) == [False, False, True]
    assert gt.evaluable == [] and len(gt) == 3
    assert list(gt.label_index) == [0, 2, 3]
    assert gt.points.shape == (5, 4) and not gt.points[:, 3].any()
    _check_foreground(gt.points, gt)


def test_ground_truth_errors(kitti_dir: Path) -> None:
    calib = ptseg_rs.read_calib(kitti_dir / "calib" / "000001.txt")
    labels = ptseg_rs.read_label(kitti_dir / "label_2" / "000001.txt")
    with pytest.raises(ptseg_rs.InvalidArgumentError):
        ptseg_rs.ground_truth(np.zeros((4, 2)), labels, calib)
    bad = np.zeros((4, 4), np.float32)
    bad[3, 0] = np.nan
    with pytest.raises(ptseg_rs.NonFiniteError, match="point 3"):
        ptseg_rs.ground_truth(bad, labels, calib)
    with pytest.raises(TypeError):
        ptseg_rs.ground_truth(np.zeros((4, 4)), ["Car"], calib)  # type: ignore[list-item]
    empty = ptseg_rs.ground_truth(np.zeros((0, 4), np.float32), labels, calib)
    assert empty.num_points == 0 and list(empty.empty) == [True] * 3
