"""KITTI I/O: zero-copy scans, byte-identical round trips, typed errors naming file and line."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import KITTI_FRAMES

import ptseg_rs

CAR = "Car 0.00 0 1.85 387.63 181.54 423.81 203.12 1.67 1.87 3.69 -16.53 2.39 58.49 1.57"


def _calib_values(path: Path) -> dict[str, np.ndarray]:
    """The calib file's numbers by key, parsed here without ptseg_rs."""
    out = {}
    for line in path.read_text().splitlines():
        if line.strip():
            key, _, rest = line.replace(":", " ", 1).partition(" ")
            out[key] = np.array(rest.split(), dtype=np.float64)
    return out


# --- velodyne .bin ---------------------------------------------------------------


def test_read_bin_is_zero_copy_float32(kitti_dir: Path) -> None:
    path = kitti_dir / "velodyne" / "000001.bin"
    arr = ptseg_rs.read_bin(path)
    assert arr.dtype == np.float32
    assert arr.shape == (120_268, 4)
    assert arr.flags.c_contiguous
    # The array views the Rust buffer the file was read into: numpy did not
    # allocate (and fill) a copy of its own.
    assert not arr.flags.owndata
    assert arr.base is not None
    assert arr.flags.writeable
    np.testing.assert_array_equal(arr, np.fromfile(path, dtype="<f4").reshape(-1, 4))
    assert ptseg_rs.read_bin(str(path)).shape == arr.shape


def test_bin_round_trip_byte_identical(kitti_dir: Path, tmp_path: Path) -> None:
    for fid in KITTI_FRAMES:
        src = kitti_dir / "velodyne" / f"{fid}.bin"
        raw = src.read_bytes()
        arr = ptseg_rs.read_bin(src)
        out = tmp_path / f"{fid}.bin"
        ptseg_rs.write_bin(out, arr)
        assert out.read_bytes() == raw, fid
        np.testing.assert_array_equal(ptseg_rs.read_bin_bytes(raw), arr)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(f"{f}.bin" for f in KITTI_FRAMES), "temp files left"


def test_write_bin_generated(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    pts = rng.uniform(-80, 80, size=(1000, 4)).astype(np.float32)
    ptseg_rs.write_bin(tmp_path / "a.bin", pts)
    assert (tmp_path / "a.bin").read_bytes() == pts.astype("<f4").tobytes()
    # (N, 3) and float64 input: reflectance 0, values rounded to float32.
    ptseg_rs.write_bin(tmp_path / "b.bin", pts[:, :3].astype(np.float64))
    back = ptseg_rs.read_bin(tmp_path / "b.bin")
    np.testing.assert_array_equal(back[:, :3], pts[:, :3])
    assert not back[:, 3].any()
    ptseg_rs.write_bin(tmp_path / "empty.bin", np.zeros((0, 4), np.float32))
    assert ptseg_rs.read_bin(tmp_path / "empty.bin").shape == (0, 4)


def test_bin_errors(tmp_path: Path) -> None:
    ragged = tmp_path / "ragged.bin"
    ragged.write_bytes(b"\0" * 36)
    with pytest.raises(ptseg_rs.ParseError, match=r"ragged\.bin.*36 bytes.*multiple of 16"):
        ptseg_rs.read_bin(ragged)
    with pytest.raises(ptseg_rs.ParseError, match=r"<buffer>.*17 bytes"):
        ptseg_rs.read_bin_bytes(b"\0" * 17)
    with pytest.raises(FileNotFoundError, match="missing.bin"):
        ptseg_rs.read_bin(tmp_path / "missing.bin")
    for k, bad in enumerate([np.nan, np.inf, -np.inf]):
        pts = np.ones((3, 4), np.float32)
        pts[2, 1] = bad
        path = tmp_path / f"bad{k}.bin"
        path.write_bytes(pts.tobytes())
        with pytest.raises(ptseg_rs.NonFiniteError, match=rf"bad{k}\.bin.*point 2"):
            ptseg_rs.read_bin(path)
        with pytest.raises(ptseg_rs.NonFiniteError, match="point 2"):
            ptseg_rs.read_bin_bytes(pts.tobytes())
        with pytest.raises(ptseg_rs.NonFiniteError):
            ptseg_rs.write_bin(tmp_path / "never.bin", pts)
    assert not (tmp_path / "never.bin").exists()
    with pytest.raises(ptseg_rs.InvalidArgumentError, match=r"\(5, 2\)"):
        ptseg_rs.write_bin(tmp_path / "never.bin", np.zeros((5, 2)))
    with pytest.raises(ptseg_rs.InvalidArgumentError):
        ptseg_rs.write_bin(tmp_path / "never.bin", np.zeros(8))
    with pytest.raises(FileNotFoundError):
        ptseg_rs.write_bin(tmp_path / "no" / "dir.bin", np.zeros((1, 4)))


# --- labels ----------------------------------------------------------------------


def test_labels_round_trip_byte_identical(kitti_dir: Path, tmp_path: Path) -> None:
    for fid in KITTI_FRAMES:
        src = kitti_dir / "label_2" / f"{fid}.txt"
        labels = ptseg_rs.read_label(src)
        assert len(labels) == len(src.read_text().splitlines())
        out = tmp_path / f"{fid}.txt"
        ptseg_rs.write_label(out, labels)
        assert out.read_bytes() == src.read_bytes(), fid
        assert ptseg_rs.read_label(out) == labels
        assert "".join(lab.to_line() + "\n" for lab in labels) == src.read_text()


def test_label_fields(kitti_dir: Path) -> None:
    labels = ptseg_rs.read_label(kitti_dir / "label_2" / "000001.txt")
    truck = labels[0]
    assert truck.type == "Truck" and not truck.is_dontcare
    assert truck.truncated == 0.0 and truck.occluded == 0 and truck.alpha == -1.57
    assert truck.bbox == (599.41, 156.40, 629.75, 189.25)
    assert truck.dimensions == (2.85, 2.63, 12.34)
    assert truck.location == (0.47, 1.49, 69.44)
    assert truck.rotation_y == -1.56
    assert truck.score is None and truck.track_id is None
    assert [lab.is_dontcare for lab in labels] == [False] * 3 + [True] * 4
    assert labels[3].location == (-1000.0, -1000.0, -1000.0)


def test_label_construct_and_values_survive(tmp_path: Path) -> None:
    lab = ptseg_rs.Label("Car", dimensions=(1.5, 1.6, 3.9), location=(1.0, 1.7, 20.0), rotation_y=1 / 3, score=0.98765)
    lab.alpha = -0.123456789
    ptseg_rs.write_label(tmp_path / "d.txt", [lab])
    (back,) = ptseg_rs.read_label(tmp_path / "d.txt")
    assert back == lab
    assert back.rotation_y == 1 / 3 and back.score == 0.98765
    with pytest.raises(ptseg_rs.InvalidArgumentError):
        ptseg_rs.Label("Car", location=(0.0, float("nan"), 0.0))
    with pytest.raises(ptseg_rs.InvalidArgumentError):
        ptseg_rs.Label("two words")
    with pytest.raises(ptseg_rs.InvalidArgumentError):
        lab.rotation_y = float("inf")
    assert "Car" in repr(lab)


def test_label_errors(tmp_path: Path) -> None:
    fourteen = CAR.rsplit(" ", 1)[0]
    short = tmp_path / "short.txt"
    short.write_text(f"{CAR}\n\n{fourteen}\n")
    with pytest.raises(ptseg_rs.ParseError, match=r"short\.txt:3: expected 15 fields.*got 14"):
        ptseg_rs.read_label(short)
    word = tmp_path / "word.txt"
    word.write_text(CAR + "\n" + CAR.replace("58.49", "far") + "\n")
    with pytest.raises(ptseg_rs.ParseError, match=r'word\.txt:2: field 14 \(location z\).*"far"'):
        ptseg_rs.read_label(word)
    nan = tmp_path / "nan.txt"
    nan.write_text(CAR.replace("1.85", "nan"))
    with pytest.raises(ptseg_rs.ParseError, match=r"nan\.txt:1:"):
        ptseg_rs.read_label(nan)
    with pytest.raises(FileNotFoundError):
        ptseg_rs.read_label(tmp_path / "none.txt")
    assert issubclass(ptseg_rs.ParseError, ptseg_rs.PtsegError)


# --- calib -----------------------------------------------------------------------


def test_calib_values_and_round_trip(kitti_dir: Path, tmp_path: Path) -> None:
    for fid in KITTI_FRAMES:
        src = kitti_dir / "calib" / f"{fid}.txt"
        calib = ptseg_rs.read_calib(src)
        assert calib.layout == "object"
        ref = _calib_values(src)
        for key in ["P0", "P1", "P2", "P3", "Tr_velo_to_cam", "Tr_imu_to_velo"]:
            np.testing.assert_array_equal(getattr(calib, key), ref[key].reshape(3, 4))
        np.testing.assert_array_equal(calib.R0_rect, ref["R0_rect"].reshape(3, 3))
        out = tmp_path / f"{fid}.txt"
        ptseg_rs.write_calib(out, calib)
        assert out.read_bytes() == src.read_bytes(), fid
        assert ptseg_rs.read_calib(out) == calib


def test_velo_to_rect(kitti_dir: Path) -> None:
    calib = ptseg_rs.read_calib(kitti_dir / "calib" / "000010.txt")
    r0 = np.eye(4)
    r0[:3, :3] = calib.R0_rect
    tr = np.eye(4)
    tr[:3, :] = calib.Tr_velo_to_cam
    np.testing.assert_allclose(calib.velo_to_rect_matrix, r0 @ tr, rtol=0, atol=1e-15)
    pts = ptseg_rs.read_bin(kitti_dir / "velodyne" / "000010.bin")[:1000]
    rect = calib.velo_to_rect(pts)
    assert rect.shape == (1000, 3) and rect.dtype == np.float64
    ref = (np.c_[pts[:, :3].astype(np.float64), np.ones(1000)] @ (r0 @ tr).T)[:, :3]
    np.testing.assert_allclose(rect, ref, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(calib.velo_to_rect(pts[:, :3]), rect)
    with pytest.raises(ptseg_rs.InvalidArgumentError):
        calib.velo_to_rect(np.zeros((3, 2)))


def test_calib_errors(kitti_dir: Path, tmp_path: Path) -> None:
    text = (kitti_dir / "calib" / "000001.txt").read_text()
    for key in ["P2", "R0_rect", "Tr_velo_to_cam", "Tr_imu_to_velo"]:
        cut = tmp_path / f"no_{key}.txt"
        cut.write_text("".join(line + "\n" for line in text.splitlines() if not line.startswith(key + ":")))
        with pytest.raises(ptseg_rs.ParseError, match=rf"no_{key}\.txt: missing key {key}"):
            ptseg_rs.read_calib(cut)
    bad = tmp_path / "bad.txt"
    bad.write_text(text.replace("R0_rect: 9.999239000000e-01", "R0_rect: x"))
    with pytest.raises(ptseg_rs.ParseError, match=r"bad\.txt:5: key R0_rect"):
        ptseg_rs.read_calib(bad)
    with pytest.raises(FileNotFoundError):
        ptseg_rs.read_calib(tmp_path / "none.txt")


# --- folders ---------------------------------------------------------------------


def test_dataset(kitti_dir: Path, tmp_path: Path) -> None:
    ds = ptseg_rs.KittiDataset(kitti_dir)
    assert ds.ids == KITTI_FRAMES and len(ds) == 8 and ds.labelled
    assert "000021" in ds and "123456" not in ds
    frame = ds["000021"]
    assert frame.id == "000021"
    assert frame.points.shape == (125_260, 4) and not frame.points.flags.owndata
    assert frame.labels is not None and len(frame.labels) == 10
    assert frame.calib.layout == "object"
    assert ds[5].id == "000021" and ds[-1].id == "004139"
    assert [f.id for f in ds] == KITTI_FRAMES
    with pytest.raises(IndexError):
        ds[8]
    with pytest.raises(FileNotFoundError):
        ds["123456"]
    with pytest.raises(ptseg_rs.InvalidArgumentError):
        ds["../x"]

    split = tmp_path / "val.txt"
    split.write_text("000114\n\n000002\n")
    assert ptseg_rs.KittiDataset(kitti_dir, split).ids == ["000114", "000002"]
    assert ptseg_rs.KittiDataset(kitti_dir, str(split)).ids == ["000114", "000002"]
    assert ptseg_rs.KittiDataset(kitti_dir, ["000007"]).ids == ["000007"]
    split.write_text("000114\n999999\n")
    with pytest.raises(ptseg_rs.ParseError, match=r"val\.txt:2:.*999999"):
        ptseg_rs.KittiDataset(kitti_dir, split)
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="999999"):
        ptseg_rs.KittiDataset(kitti_dir, ["999999"])
    with pytest.raises(FileNotFoundError):
        ptseg_rs.KittiDataset(tmp_path / "nowhere")


def test_dataset_without_labels(kitti_dir: Path, tmp_path: Path) -> None:
    (tmp_path / "velodyne").mkdir()
    (tmp_path / "calib").mkdir()
    ptseg_rs.write_bin(tmp_path / "velodyne" / "000003.bin", np.ones((10, 4), np.float32))
    (tmp_path / "calib" / "000003.txt").write_bytes((kitti_dir / "calib" / "000001.txt").read_bytes())
    ds = ptseg_rs.KittiDataset(tmp_path)
    assert not ds.labelled
    frame = ds["000003"]
    assert frame.labels is None and frame.points.shape == (10, 4)
    with pytest.raises(ptseg_rs.InvalidArgumentError):
        frame.ground_truth()


def test_tracking(tracking_dir: Path, tmp_path: Path) -> None:
    ds = ptseg_rs.KittiTrackingDataset(tracking_dir, "0001")
    assert ds.frames == list(range(31)) and len(ds) == 31 and ds.sequence == "0001"
    assert ptseg_rs.KittiTrackingDataset(tracking_dir, 1).frames == ds.frames
    assert ds.calib.layout == "tracking"
    objects = [lab for frame in ds for lab in (frame.labels or []) if not lab.is_dontcare]
    assert len(objects) == 247
    assert {lab.type for lab in objects} == {"Car", "Van"}
    assert all(lab.track_id is not None and lab.track_id >= 0 for lab in objects)
    assert ds[5].id == "000005"
    with pytest.raises(IndexError):
        ds[31]

    src = tracking_dir / "label_02" / "0001.txt"
    pairs = ptseg_rs.read_tracking_label(src)
    assert len(pairs) == len(src.read_text().splitlines())
    ptseg_rs.write_tracking_label(tmp_path / "0001.txt", pairs)
    assert (tmp_path / "0001.txt").read_bytes() == src.read_bytes()
    calib_src = tracking_dir / "calib" / "0001.txt"
    ptseg_rs.write_calib(tmp_path / "calib.txt", ptseg_rs.read_calib(calib_src))
    assert (tmp_path / "calib.txt").read_bytes() == calib_src.read_bytes()
    ref = _calib_values(calib_src)
    np.testing.assert_array_equal(ds.calib.R0_rect, ref["R_rect"].reshape(3, 3))
    np.testing.assert_array_equal(ds.calib.Tr_velo_to_cam, ref["Tr_velo_cam"].reshape(3, 4))

    bad = tmp_path / "bad.txt"
    bad.write_text(src.read_text().splitlines()[0].rsplit(" ", 1)[0] + "\n")
    with pytest.raises(ptseg_rs.ParseError, match=r"bad\.txt:1: expected 17 fields"):
        ptseg_rs.read_tracking_label(bad)
    with pytest.raises(FileNotFoundError):
        ptseg_rs.KittiTrackingDataset(tracking_dir, "0002")
