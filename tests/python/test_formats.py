"""Point-cloud files: round trips of every format, and errors that name the file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import ptseg_rs


def _cloud(intensity: bool) -> np.ndarray:
    rng = np.random.default_rng(4)
    xyz = rng.uniform(-50, 50, (300, 3)) + np.array([4e5, -2e5, 0.0])
    if not intensity:
        return xyz
    return np.column_stack([xyz, rng.uniform(0, 1, 300)])


@pytest.mark.parametrize("ext", ["npy", "pcd", "ply"])
@pytest.mark.parametrize("binary", [True, False])
@pytest.mark.parametrize("double", [True, False])
@pytest.mark.parametrize("intensity", [True, False])
def test_round_trip(tmp_path: Path, ext: str, binary: bool, double: bool, intensity: bool) -> None:
    pts = _cloud(intensity)
    path = tmp_path / f"c.{ext}"
    ptseg_rs.write_points(path, pts, binary=binary, double=double)
    back = ptseg_rs.read_points(path)
    assert back.dtype == np.float64 and back.shape == pts.shape
    want = pts.copy()
    if not double:
        want[:, :3] = want[:, :3].astype(np.float32)
    if intensity:
        want[:, 3] = want[:, 3].astype(np.float32)
    np.testing.assert_array_equal(back, want)


def test_numpy_files_written_by_numpy(tmp_path: Path) -> None:
    pts = _cloud(True)
    for dtype in (np.float32, np.float64):
        path = tmp_path / f"n-{np.dtype(dtype).name}.npy"
        np.save(path, pts.astype(dtype))
        want = pts.astype(dtype).astype(np.float64)
        want[:, 3] = want[:, 3].astype(np.float32)  # intensity is float32
        np.testing.assert_array_equal(ptseg_rs.read_points(path), want)
    # Fortran order, extra columns past intensity are ignored.
    wide = np.asfortranarray(np.column_stack([pts, np.ones(len(pts))]))
    np.save(tmp_path / "f.npy", wide)
    back = ptseg_rs.read_points(tmp_path / "f.npy")
    np.testing.assert_array_equal(back[:, :3], pts[:, :3])
    np.testing.assert_array_equal(back[:, 3], pts[:, 3].astype(np.float32))
    # Our writer's file is one numpy reads.
    ptseg_rs.write_points(tmp_path / "w.npy", pts, double=True)
    np.testing.assert_array_equal(np.load(tmp_path / "w.npy")[:, :3], pts[:, :3])


@pytest.mark.parametrize("ext", ["las", "laz"])
def test_las_round_trip(tmp_path: Path, ext: str) -> None:
    pts = _cloud(True)
    pts[:, 3] = np.arange(len(pts)) * 7.0  # LAS intensity: raw 16-bit counts
    ptseg_rs.write_points(tmp_path / f"c.{ext}", pts)
    back = ptseg_rs.read_points(tmp_path / f"c.{ext}")
    np.testing.assert_allclose(back[:, :3], pts[:, :3], rtol=0, atol=5e-4 + 1e-9)
    np.testing.assert_array_equal(back[:, 3], pts[:, 3])


def test_kitti_bin(tmp_path: Path) -> None:
    pts = _cloud(True).astype(np.float32) - np.array([4e5, -2e5, 0, 0], np.float32)
    ptseg_rs.write_bin(tmp_path / "k.bin", pts)
    np.testing.assert_array_equal(ptseg_rs.read_points(tmp_path / "k.bin"), pts.astype(np.float64))


def test_nan_rows_are_skipped_with_a_warning(tmp_path: Path) -> None:
    path = tmp_path / "organised.pcd"
    path.write_text(
        "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 3\nHEIGHT 1\nPOINTS 3\nDATA ascii\n"
        "1 2 3\nnan nan nan\n4 5 6\n"
    )
    with pytest.warns(RuntimeWarning, match="skipped 1 points"):
        pts = ptseg_rs.read_points(path)
    np.testing.assert_array_equal(pts, [[1, 2, 3], [4, 5, 6]])


def test_errors_name_the_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad_header.pcd"
    bad.write_text("FIELDS x y z\nSIZE 4 4\nTYPE F F F\nPOINTS 1\nDATA ascii\n1 2 3\n")
    with pytest.raises(ptseg_rs.ParseError, match="bad_header.pcd"):
        ptseg_rs.read_points(bad)
    with pytest.raises(ptseg_rs.InvalidArgumentError, match=r"scan\.e57.*unsupported"):
        ptseg_rs.read_points(tmp_path / "scan.e57")
    with pytest.raises(FileNotFoundError, match="missing.ply"):
        ptseg_rs.read_points(tmp_path / "missing.ply")
    for ext in ("npy", "pcd", "ply"):
        path = tmp_path / f"truncated.{ext}"
        ptseg_rs.write_points(path, _cloud(True))
        path.write_bytes(path.read_bytes()[:-5])
        with pytest.raises(ptseg_rs.ParseError, match=rf"truncated\.{ext}.*truncated"):
            ptseg_rs.read_points(path)
    with pytest.raises(ptseg_rs.InvalidArgumentError):
        ptseg_rs.write_points(tmp_path / "x.npy", np.zeros((3, 2)))


def _lzf_expand(data: bytes) -> bytes:
    """liblzf's decoder, written from the format's description (an
    independent check of the Rust encoder)."""
    out = bytearray()
    i = 0
    while i < len(data):
        ctrl = data[i]
        i += 1
        if ctrl < 32:
            out += data[i : i + ctrl + 1]
            i += ctrl + 1
            continue
        length = ctrl >> 5
        if length == 7:
            length += data[i]
            i += 1
        start = len(out) - ((ctrl & 0x1F) << 8) - data[i] - 1
        i += 1
        for k in range(length + 2):
            out.append(out[start + k])
    return bytes(out)


@pytest.mark.parametrize("double", [False, True])
def test_binary_compressed_pcd(tmp_path: Path, double: bool) -> None:
    rng = np.random.default_rng(4)
    pts = np.column_stack(
        [rng.uniform(-40, 40, 5000), np.repeat(np.arange(50) * 0.5, 100), np.full(5000, -1.7), rng.random(5000)]
    ).astype(np.float32)
    path, plain = tmp_path / "c.pcd", tmp_path / "p.pcd"
    ptseg_rs.write_points(path, pts, compressed=True, double=double)
    ptseg_rs.write_points(plain, pts, double=double)
    np.testing.assert_array_equal(ptseg_rs.read_points(path), ptseg_rs.read_points(plain))
    raw = path.read_bytes()
    head, _, body = raw.partition(b"DATA binary_compressed\n")
    assert b"FIELDS x y z intensity" in head and body
    packed, unpacked = np.frombuffer(body[:8], "<u4")
    assert len(body) == 8 + packed and packed < 0.75 * unpacked
    columns = np.frombuffer(_lzf_expand(body[8:]), "<f8" if double else "<f4").reshape(4, -1)
    want = pts.astype(np.float64) if double else pts
    np.testing.assert_array_equal(columns.T[:, :3], want[:, :3])
    np.testing.assert_allclose(columns.T[:, 3], pts[:, 3], rtol=1e-6)
