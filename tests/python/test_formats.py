"""Point-cloud files: round trips of every format, and errors that name the file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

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
    pts = _cloud(True)  # reflectance in [0, 1]
    ptseg_rs.write_points(tmp_path / f"c.{ext}", pts)
    back = ptseg_rs.read_points(tmp_path / f"c.{ext}")
    np.testing.assert_allclose(back[:, :3], pts[:, :3], rtol=0, atol=5e-4 + 1e-9)
    # One intensity convention: LAS scales [0, 1] to its 16-bit count and back.
    np.testing.assert_allclose(back[:, 3], pts[:, 3], rtol=0, atol=0.5 / 65535 + 1e-7)
    # Raw counts (values above 1) are stored unscaled, read as a fraction.
    pts[:, 3] = np.arange(len(pts)) * 7.0
    ptseg_rs.write_points(tmp_path / f"r.{ext}", pts)
    np.testing.assert_allclose(ptseg_rs.read_points(tmp_path / f"r.{ext}")[:, 3], pts[:, 3] / 65535, rtol=1e-6)


def test_kitti_bin(tmp_path: Path) -> None:
    pts = _cloud(True).astype(np.float32) - np.array([4e5, -2e5, 0, 0], np.float32)
    ptseg_rs.write_bin(tmp_path / "k.bin", pts)
    np.testing.assert_array_equal(ptseg_rs.read_points(tmp_path / "k.bin"), pts.astype(np.float64))


def test_nan_rows_are_kept_in_place(tmp_path: Path) -> None:
    path = tmp_path / "organised.pcd"
    path.write_text(
        "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 3\nHEIGHT 1\nPOINTS 3\nDATA ascii\n"
        "1 2 3\nnan nan nan\n4 5 6\n"
    )
    pts = ptseg_rs.read_points(path)
    np.testing.assert_array_equal(pts, [[1, 2, 3], [np.nan] * 3, [4, 5, 6]])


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


# --- issue 17: outputs aligned with inputs --------------------------------------------------


def _labelled(n: int = 200, seed: int = 1) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    rng = np.random.default_rng(seed)
    pts = np.column_stack([rng.uniform(-30, 30, (n, 3)), rng.random(n)])
    labels = rng.integers(-3, 40, n)
    fields = {"ring": (np.arange(n) % 32).astype(np.uint16), "time": rng.random(n).astype(np.float32)}
    return pts, labels, fields


@pytest.mark.parametrize("mode", ["ascii", "binary", "binary_compressed"])
def test_labelled_pcd_read_by_pypcd4(tmp_path: Path, mode: str) -> None:
    pypcd4 = pytest.importorskip("pypcd4")
    pts, labels, fields = _labelled()
    path = tmp_path / "l.pcd"
    ptseg_rs.write_points(
        path, pts, labels=labels, fields=fields, binary=mode != "ascii", compressed=mode == "binary_compressed"
    )
    pc = pypcd4.PointCloud.from_path(path)
    assert pc.fields == ("x", "y", "z", "intensity", "label", "ring", "time")
    np.testing.assert_array_equal(pc.numpy(("label",))[:, 0], labels)
    np.testing.assert_array_equal(pc.numpy(("ring",))[:, 0], fields["ring"])
    np.testing.assert_array_equal(pc.numpy(("x", "y", "z"))[:, :3], pts[:, :3].astype(np.float32))
    ours = ptseg_rs.read_points(path, fields="all")
    assert ours["label"].dtype == np.int32 and ours["ring"].dtype == np.uint16
    np.testing.assert_array_equal(ours["label"], labels)
    np.testing.assert_array_equal(ours["time"], fields["time"])
    # And what pypcd4 writes, read here.
    theirs = tmp_path / "theirs.pcd"
    cols = [*pts.T.astype(np.float32), labels.astype(np.uint32), fields["ring"]]
    out = pypcd4.PointCloud.from_points(
        cols, ("x", "y", "z", "intensity", "label", "ring"), (np.float32,) * 4 + (np.uint32, np.uint16)
    )
    out.save(theirs, encoding=pypcd4.Encoding(mode))
    back = ptseg_rs.read_points(theirs, fields="all")
    np.testing.assert_array_equal(back["label"], labels.astype(np.uint32))
    np.testing.assert_array_equal(back["ring"], fields["ring"])
    np.testing.assert_array_equal(ptseg_rs.read_points(theirs), pts.astype(np.float32).astype(np.float64))


@pytest.mark.parametrize("ext", ["las", "laz"])
def test_labelled_las_read_by_laspy(tmp_path: Path, ext: str) -> None:
    laspy = pytest.importorskip("laspy")
    if ext == "laz":
        pytest.importorskip("lazrs")
    pts, labels, fields = _labelled()
    pts[:, :3] += [4e5, -3e5, 0.0]
    path = tmp_path / f"l.{ext}"
    ptseg_rs.write_points(path, pts, labels=labels, fields=fields)
    las = laspy.read(path)
    assert las.header.version.minor == 4
    np.testing.assert_array_equal(np.asarray(las["label"]), labels)
    np.testing.assert_array_equal(np.asarray(las["ring"]), fields["ring"])
    np.testing.assert_allclose(np.asarray(las["time"]), fields["time"])
    np.testing.assert_allclose(np.column_stack([las.x, las.y, las.z]), pts[:, :3], rtol=0, atol=5e-4 + 1e-9)
    np.testing.assert_allclose(np.asarray(las.intensity) / 65535, pts[:, 3], rtol=0, atol=0.5 / 65535 + 1e-9)
    ours = ptseg_rs.read_points(path, fields=["label", "ring", "intensity"])
    np.testing.assert_array_equal(ours["label"], labels)
    np.testing.assert_allclose(ours["intensity"], pts[:, 3], rtol=0, atol=0.5 / 65535 + 1e-7)
    # And files laspy writes, with extra bytes of its own, read back here.
    out = laspy.create(point_format=6, file_version="1.4")
    out.add_extra_dim(laspy.ExtraBytesParams(name="label", type=np.int32))
    out.x, out.y, out.z = pts[:, 0], pts[:, 1], pts[:, 2]
    out.intensity = np.round(pts[:, 3] * 65535).astype(np.uint16)
    out.label = labels.astype(np.int32)
    theirs = tmp_path / f"theirs.{ext}"
    out.write(theirs)
    back = ptseg_rs.read_points(theirs, fields="all")
    np.testing.assert_array_equal(back["label"], labels)
    np.testing.assert_allclose(back["x"], pts[:, 0], atol=0.01)
    assert "gps_time" in back


def _ply_vertices(path: Path) -> np.ndarray:
    """A binary little-endian PLY's vertices, parsed with numpy alone (an
    independent reader)."""
    raw = path.read_bytes()
    head, _, body = raw.partition(b"end_header\n")
    types = {"char": "i1", "uchar": "u1", "short": "<i2", "ushort": "<u2", "int": "<i4", "uint": "<u4"}
    types.update({"float": "<f4", "double": "<f8"})
    props = [line.split()[1:] for line in head.decode().splitlines() if line.startswith("property")]
    return np.frombuffer(body, np.dtype([(name, types[t]) for t, name in props]))


def test_labelled_ply(tmp_path: Path) -> None:
    pts, labels, fields = _labelled()
    path = tmp_path / "l.ply"
    ptseg_rs.write_points(path, pts, labels=labels, fields=fields, double=True)
    v = _ply_vertices(path)
    np.testing.assert_array_equal(v["label"], labels)
    np.testing.assert_array_equal(v["ring"], fields["ring"])
    np.testing.assert_array_equal(np.column_stack([v["x"], v["y"], v["z"]]), pts[:, :3])
    ptseg_rs.write_points(tmp_path / "a.ply", pts, labels=labels, binary=False)
    np.testing.assert_array_equal(ptseg_rs.read_points(tmp_path / "a.ply", fields=["label"])["label"], labels)


def test_npy_and_bin_refuse_labels_and_keep_columns(tmp_path: Path) -> None:
    pts, labels, _ = _labelled()
    for ext in ("npy", "bin"):
        with pytest.raises(ptseg_rs.InvalidArgumentError, match=r"\.pcd, \.ply or \.las"):
            ptseg_rs.write_points(tmp_path / f"x.{ext}", pts, labels=labels)
    # A fifth column is written, not dropped: in .npy as a column, elsewhere as field c4.
    wide = np.column_stack([pts, np.arange(len(pts), dtype=np.float64)])
    ptseg_rs.write_points(tmp_path / "w.npy", wide, double=True)
    want = wide.copy()
    want[:, 3] = want[:, 3].astype(np.float32)  # intensity is float32
    np.testing.assert_array_equal(np.load(tmp_path / "w.npy"), want)
    ptseg_rs.write_points(tmp_path / "w.pcd", wide)
    np.testing.assert_array_equal(ptseg_rs.read_points(tmp_path / "w.pcd", fields=["c4"])["c4"], wide[:, 4])


def _organised_scan(nan_share: float = 0.2, seed: int = 3) -> np.ndarray:
    """A 32 x 1024 organised sweep (float32 x, y, z, intensity) with NaN
    pixels where the returns are missing."""
    frame = ptseg_rs.simulate(seed)
    pts = frame.points[np.argsort(np.arctan2(frame.points[:, 1], frame.points[:, 0]), kind="stable")]
    grid = pts[np.linspace(0, len(pts) - 1, 32 * 1024).astype(int)].reshape(32, 1024, 4).copy()
    holes = np.random.default_rng(seed).random((32, 1024)) < nan_share
    grid[holes, :3] = np.nan
    return grid


def test_organised_nan_cloud_keeps_alignment_through_segment_scan(tmp_path: Path) -> None:
    grid = _organised_scan()
    path = tmp_path / "organised.pcd"
    ptseg_rs.write_points(path, grid)
    head = path.read_bytes()[:400]
    assert b"WIDTH 1024\nHEIGHT 32\n" in head
    f = ptseg_rs.read_points(path, fields="all")
    assert f["x"].shape == (32, 1024)
    cloud = np.stack([f["x"], f["y"], f["z"], f["intensity"]], axis=-1)
    np.testing.assert_array_equal(cloud, grid)
    flat = ptseg_rs.read_points(path)
    assert flat.shape == (32 * 1024, 4)
    seg = ptseg_rs.segment_scan(cloud, model="geometric")
    assert seg.labels.shape == (32, 1024)
    invalid = np.isnan(grid[..., 0])
    np.testing.assert_array_equal(seg.labels == ptseg_rs.INVALID_LABEL, invalid)
    assert seg.stats["invalid"] == invalid.sum()
    assert seg.stats["input"] == 32 * 1024
    # The valid pixels get the labels they get without the holes.
    alone = ptseg_rs.segment_scan(grid[~invalid], model="geometric")
    np.testing.assert_array_equal(seg.labels[~invalid], alone.labels)
    pixels = np.unravel_index(seg.segments[0], seg.labels.shape)
    assert (seg.labels[pixels] == 0).all()
    # segment (foreground, the paper's protocol) still refuses NaN, and says where to go.
    with pytest.raises(ptseg_rs.NonFiniteError, match="segment_scan"):
        ptseg_rs.segment(flat, model="geometric")


# --- issue 18: hardening ---------------------------------------------------------------------


def test_writers_refuse_values_past_float32(tmp_path: Path) -> None:
    pts = np.array([[1.0, 2.0, 3.0], [1e39, 0.0, 0.0]])
    for ext in ("pcd", "ply", "npy"):
        with pytest.raises(ptseg_rs.InvalidArgumentError, match="point 1: coordinate 1e39 does not fit float32"):
            ptseg_rs.write_points(tmp_path / f"b.{ext}", pts)
        assert not (tmp_path / f"b.{ext}").exists()
        ptseg_rs.write_points(tmp_path / f"b.{ext}", pts, double=True)
        assert ptseg_rs.read_points(tmp_path / f"b.{ext}")[1, 0] == 1e39
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="intensity"):
        ptseg_rs.write_points(tmp_path / "i.pcd", np.array([[0.0, 0, 0, 1e39]]))


def test_transposed_arrays_are_refused_with_a_hint(tmp_path: Path) -> None:
    pts = _cloud(True)
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="looks transposed"):
        ptseg_rs.write_points(tmp_path / "t.pcd", pts.T)
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="looks transposed"):
        ptseg_rs.segment(pts.T, model="geometric")
    np.save(tmp_path / "t.npy", pts.T)
    with pytest.raises(ptseg_rs.ParseError, match="looks transposed"):
        ptseg_rs.read_points(tmp_path / "t.npy")


def test_huge_sparse_bin_is_a_clear_error(tmp_path: Path) -> None:
    """A 64 GB sparse .bin: MemoryError naming the file, under an address-space
    limit that makes the outcome the same on any machine."""
    import subprocess
    import sys

    path = tmp_path / "sparse.bin"
    with open(path, "wb") as f:
        f.truncate(64 << 30)
    code = (
        "import resource, sys\n"
        "resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))\n"
        "import ptseg_rs\n"
        "for read in (ptseg_rs.read_bin, ptseg_rs.read_points, ptseg_rs.read_label, ptseg_rs.read_calib):\n"
        "    try:\n"
        "        read(sys.argv[1])\n"
        "    except MemoryError as e:\n"
        "        print('MemoryError', e)\n"
    )
    r = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert len(lines) == 4 and all("sparse.bin" in line for line in lines), r.stdout
    assert all("cannot allocate" in line for line in lines[:2]), r.stdout


_FORMATS = [
    ("pcd", {"binary": False}),
    ("pcd", {}),
    ("pcd", {"compressed": True}),
    ("ply", {"binary": False}),
    ("ply", {}),
    ("npy", {}),
    ("las", {}),
    ("laz", {}),
]


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(0, 40),
    seed=st.integers(0, 2**32 - 1),
    fmt=st.sampled_from(range(len(_FORMATS))),
    double=st.booleans(),
    holes=st.booleans(),
)
def test_round_trips_keep_every_row_and_field(
    tmp_path_factory: pytest.TempPathFactory, n: int, seed: int, fmt: int, double: bool, holes: bool
) -> None:
    """Property: what write_points writes, read_points reads back, row for
    row: coordinates (to float32, float64 or LAS's millimetre), NaN rows in
    place, intensity (LAS: within 1/65535), labels and named fields exactly."""
    ext, opts = _FORMATS[fmt]
    rng = np.random.default_rng(seed)
    pts = np.column_stack([rng.uniform(-1e4, 1e4, (n, 3)), rng.random(n)])
    if holes and ext not in ("las", "laz") and n:
        pts[rng.random(n) < 0.3, :3] = np.nan
    labels = rng.integers(-3, 2**31 - 1, n)
    fields = {"ring": rng.integers(0, 64, n).astype(np.uint8), "t": rng.standard_normal(n)}
    path = tmp_path_factory.mktemp("rt") / f"c.{ext}"
    extra = {} if ext == "npy" else {"labels": labels, "fields": fields}
    ptseg_rs.write_points(path, pts, double=double, **opts, **extra)
    back = ptseg_rs.read_points(path)
    assert back.shape == (n, 4)
    want = pts[:, :3] if double else pts[:, :3].astype(np.float32).astype(np.float64)
    if ext in ("las", "laz"):
        np.testing.assert_allclose(back[:, :3], pts[:, :3], rtol=0, atol=5e-4 + 1e-9)
        np.testing.assert_allclose(back[:, 3], pts[:, 3], rtol=0, atol=0.5 / 65535 + 1e-7)
    else:
        np.testing.assert_array_equal(back[:, :3], want)
        np.testing.assert_array_equal(back[:, 3], pts[:, 3].astype(np.float32))
    if extra:
        f = ptseg_rs.read_points(path, fields=["label", "ring", "t"])
        np.testing.assert_array_equal(f["label"], labels)
        np.testing.assert_array_equal(f["ring"], fields["ring"])
        np.testing.assert_array_equal(f["t"], fields["t"])


@pytest.mark.parametrize("ext", ["las", "laz", "pcd", "ply", "npy", "bin"])
def test_full_disk_leaves_no_file(tmp_path: Path, ext: str) -> None:
    """A write that fails (a full disk, here a file-size limit) raises OSError
    naming the file and leaves neither it nor a temporary file behind."""
    import subprocess
    import sys

    code = (
        "import resource, signal, sys\n"
        "import numpy as np, ptseg_rs\n"
        "signal.signal(signal.SIGXFSZ, signal.SIG_IGN)\n"
        "resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))\n"
        "pts = np.random.default_rng(0).random((5000, 4))\n"
        "try:\n"
        "    ptseg_rs.write_points(sys.argv[1], pts)\n"
        "except OSError as e:\n"
        "    print('OSError', e)\n"
    )
    path = tmp_path / f"c.{ext}"
    r = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("OSError") and path.name in r.stdout, r.stdout
    assert list(tmp_path.iterdir()) == []


def _pcd_head(count: str, data: str, points: int, fields: str = "x y z") -> bytes:
    k = len(fields.split())
    return (
        f"VERSION 0.7\nFIELDS {fields}\nSIZE {' '.join(['4'] * k)}\nTYPE {' '.join(['F'] * k)}\nCOUNT {count}\n"
        f"WIDTH {points}\nHEIGHT 1\nPOINTS {points}\nDATA {data}\n"
    ).encode()


def _r18_cases(tmp_path: Path) -> list[tuple[str, bytes, str]]:
    las = tmp_path / "seed.las"
    ptseg_rs.write_points(las, _cloud(True))
    lying = bytearray(las.read_bytes())
    lying[107:111] = (0xFFFFFFF0).to_bytes(4, "little")
    cases = [("count.las", bytes(lying), "promises 4294967280 points")]
    for data in ("ascii", "binary", "binary_compressed"):
        cases.append((f"count0-{data}.pcd", _pcd_head("1 1 0", data, 1) + bytes(24), "COUNT 0"))
        cases.append((f"countmax-{data}.pcd", _pcd_head("1 1 18446744073709551615", data, 1), "COUNT"))
    huge = _pcd_head("1 1 1 1000000000000", "ascii", 1, "x y z w") + b"1 2 3 4\n"
    cases.append(("counthuge.pcd", huge, "truncated"))
    lzf = _pcd_head("1 1 1", "binary_compressed", 100_000_000) + (16).to_bytes(4, "little")
    lzf += (1_200_000_000).to_bytes(4, "little") + bytes(16)
    cases.append(("lzf.pcd", lzf, "cannot expand"))
    cases.append(("points.pcd", _pcd_head("1 1 1", "binary", 100_000_000), "truncated"))
    return cases


def test_r18_lying_headers_are_parse_errors(tmp_path: Path) -> None:
    """Issue 18: each header that used to abort, panic or over-allocate is a
    ParseError naming the file, found in bounded time."""
    import time

    for name, data, want in _r18_cases(tmp_path):
        path = tmp_path / name
        path.write_bytes(data)
        t = time.perf_counter()
        with pytest.raises(ptseg_rs.ParseError, match=rf"{name}.*{want}"):
            ptseg_rs.read_points(path)
        assert time.perf_counter() - t < 2.0, name
    # PLY: 10^18 rows of an element without properties are skipped at once.
    ply = tmp_path / "junk.ply"
    ply.write_bytes(
        b"ply\nformat binary_little_endian 1.0\nelement junk 1000000000000000000\nelement vertex 1\n"
        b"property float x\nproperty float y\nproperty float z\nend_header\n" + bytes(12)
    )
    t = time.perf_counter()
    assert ptseg_rs.read_points(ply).shape == (1, 3)
    assert time.perf_counter() - t < 1.0
