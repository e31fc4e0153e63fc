"""Damaged ROS 1, ROS 2 (sqlite3) and MCAP inputs: a bad message is a
failed frame, a bad file a one-line error."""

from __future__ import annotations

import json
import shutil
import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import ptseg_rs
from ptseg_rs.cli import main

pytest.importorskip("rosbags")

from rosbags.rosbag1 import Writer as Writer1  # noqa: E402
from rosbags.rosbag2 import StoragePlugin  # noqa: E402
from rosbags.rosbag2 import Writer as Writer2  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

from ptseg_rs.stream import open_source  # noqa: E402
from ptseg_rs.stream.bags import pointcloud2_to_array  # noqa: E402

TOPIC = "/lidar/points"
STORAGES = ["rosbag1", "sqlite3", "mcap"]


def _cloud(seed: int, nan: bool = False) -> np.ndarray:
    """A small sweep: a ground grid at -1.73 m and three boxes on it."""
    rng = np.random.default_rng(seed)
    g = np.stack(np.meshgrid(np.linspace(-15, 15, 40), np.linspace(-15, 15, 40)), -1).reshape(-1, 2)
    parts = [np.column_stack([g, np.full(len(g), -1.73)])]
    for cx, cy in ((5.0, 2.0), (-6.0, -4.0), (2.0, -8.0)):
        parts.append(rng.uniform([cx - 1, cy - 0.5, -1.6], [cx + 1, cy + 0.5, 0.0], (150, 3)))
    xyz = np.concatenate(parts).astype(np.float32)
    pts = np.column_stack([xyz, rng.uniform(0, 1, len(xyz)).astype(np.float32)])
    if nan:
        pts[7, 1] = np.nan
    return pts


def _pointcloud2(ts: Any, ros1: bool, k: int, points: np.ndarray, header_ns: int, frame_id: str) -> Any:
    t = ts.types
    stamp = t["builtin_interfaces/msg/Time"](sec=header_ns // 10**9, nanosec=header_ns % 10**9)
    header = t["std_msgs/msg/Header"](**({"seq": k} if ros1 else {}), stamp=stamp, frame_id=frame_id)
    fields = [
        t["sensor_msgs/msg/PointField"](name=n, offset=4 * i, datatype=7, count=1)
        for i, n in enumerate(("x", "y", "z", "intensity"))
    ]
    return t["sensor_msgs/msg/PointCloud2"](
        header=header,
        height=1,
        width=len(points),
        fields=fields,
        is_bigendian=False,
        point_step=16,
        row_step=16 * len(points),
        data=np.ascontiguousarray(points, "<f4").reshape(-1).view(np.uint8),
        is_dense=False,
    )


def _log_ns(k: int) -> int:
    return 1_700_000_000_000_000_000 + k * 100_000_000


def _header_ns(k: int) -> int:
    # The sensor's stamp, not the log time: the output must keep this one.
    return _log_ns(k) - 7_000_000 - k


def write_input(path: Path, storage: str, clouds: list[np.ndarray], raw: dict[int, bytes] | None = None) -> Path:
    """A recording of `clouds` on TOPIC, message k logged at `_log_ns(k)` with
    header stamp `_header_ns(k)` and frame id ``lidar{k % 2}``; ``raw[k]``
    replaces message k's serialised bytes. Returns what to pass as input."""
    ros1 = storage == "rosbag1"
    ts = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    msgtype = "sensor_msgs/msg/PointCloud2"
    if ros1:
        writer: Any = Writer1(path)
    else:
        plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        writer = Writer2(path, version=9, storage_plugin=plugin)
    with writer:
        conn = writer.add_connection(TOPIC, msgtype, typestore=ts)
        for k, pts in enumerate(clouds):
            msg = _pointcloud2(ts, ros1, k, pts, _header_ns(k), f"lidar{k % 2}")
            data = ts.serialize_ros1(msg, msgtype) if ros1 else ts.serialize_cdr(msg, msgtype)
            writer.write(conn, _log_ns(k), (raw or {}).get(k, data))
    return path


def _bag_path(tmp: Path, storage: str, name: str = "in") -> Path:
    return tmp / (f"{name}.bag" if storage == "rosbag1" else name)


def _storage_file(path: Path, storage: str) -> Path:
    """The file holding the messages (a ROS 2 bag is a folder)."""
    if storage == "rosbag1":
        return path
    return next(path.glob("*.mcap" if storage == "mcap" else "*.db3"))


def _bad_sizes(storage: str) -> bytes:
    """A PointCloud2 that claims 2^31 rows of 2^31 bytes over 16 bytes of data."""
    ros1 = storage == "rosbag1"
    ts = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    msg = _pointcloud2(ts, ros1, 2, _cloud(0)[:1], _header_ns(2), "lidar0")
    msg.height, msg.row_step = 2**31, 2**31
    t = "sensor_msgs/msg/PointCloud2"
    return bytes(ts.serialize_ros1(msg, t) if ros1 else ts.serialize_cdr(msg, t))


def _garbage(storage: str) -> bytes:
    rng = np.random.default_rng(3)
    head = b"" if storage == "rosbag1" else b"\x00\x01\x00\x00"
    return head + rng.integers(0, 256, 300, dtype=np.uint8).tobytes()


@pytest.mark.parametrize("storage", STORAGES)
def test_a_bad_message_in_the_middle_is_a_failed_frame(storage: str, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    clouds = [_cloud(k) for k in range(6)]
    bag = write_input(_bag_path(tmp_path, storage), storage, clouds, raw={2: _bad_sizes(storage), 4: _garbage(storage)})
    out = tmp_path / "out"
    assert main(["segment", str(bag), "--raw", "--model", "geometric", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "segment: 6 frames: 4 written, 0 skipped (already done), 2 failed" in err
    assert f"failed: frame 000002: ParseError: {bag}#{TOPIC}@2: 16 bytes of data for 2147483648 rows" in err
    assert f"failed: frame 000004: ParseError: {bag}#{TOPIC}@4: not a readable PointCloud2 message" in err
    assert "Traceback" not in err
    assert sorted(p.name for p in out.glob("*.npy")) == [f"{k:06d}.npy" for k in (0, 1, 3, 5)]
    # The frames after the bad ones are the right messages.
    doc = json.loads((out / "000003.json").read_text())
    assert doc["input"].endswith(f"{TOPIC}@3") and doc["meta"]["header_stamp_ns"] == _header_ns(3)
    assert doc["meta"]["stamp_ns"] == _log_ns(3) and doc["meta"]["frame_id"] == "lidar1"


@pytest.mark.parametrize("storage", STORAGES)
def test_a_truncated_recording_is_one_line(storage: str, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    bag = write_input(_bag_path(tmp_path, storage), storage, [_cloud(k) for k in range(4)])
    f = _storage_file(bag, storage)
    data = f.read_bytes()
    f.write_bytes(data[: len(data) // 2])
    assert main(["segment", str(bag), "--out", str(tmp_path / "out"), "--model", "geometric"]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"ptseg segment: error: {bag}: cannot read the ") and err.count("\n") == 1, err
    if storage == "mcap":
        assert "File end magic is invalid" in err


@pytest.mark.parametrize("storage", STORAGES)
def test_garbage_bytes_anywhere_never_raise(storage: str, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    """Garbage over 64 bytes at 12 places of the file: a one-line error, or
    a summary whose counts add up, never a traceback."""
    clean = write_input(_bag_path(tmp_path, storage, "clean"), storage, [_cloud(k) for k in range(2)])
    size = _storage_file(clean, storage).stat().st_size
    rng = np.random.default_rng(11)
    outcomes = set()
    for i, at in enumerate(np.linspace(0, size - 64, 12).astype(int)):
        bag = _bag_path(tmp_path, storage, f"g{i}")
        (shutil.copytree if clean.is_dir() else shutil.copy)(clean, bag)
        f = _storage_file(bag, storage)
        data = bytearray(f.read_bytes())
        data[at : at + 64] = rng.integers(0, 256, 64, dtype=np.uint8).tobytes()
        f.write_bytes(bytes(data))
        rc = main(["segment", str(bag), "--out", str(tmp_path / f"o{i}"), "--model", "geometric"])
        err = capsys.readouterr().err
        assert rc in (0, 1) and "Traceback" not in err
        if err.startswith("ptseg segment: error: "):
            assert err.count("\n") == 1 and rc == 1
            outcomes.add("error")
            continue
        written, skipped, failed = (int(v) for v in _counts(err))
        assert written + failed >= 1 and skipped == 0 and rc == (1 if failed else 0)
        outcomes.add("failed frames" if failed else "read")
    assert "error" in outcomes and "read" in outcomes


def _counts(err: str) -> tuple[str, str, str]:
    import re

    m = re.search(r"(\d+) written, (\d+) skipped \(already done\), (\d+) failed", err)
    assert m is not None, err
    return m.group(1), m.group(2), m.group(3)


def test_ros1_reads_on_past_a_damaged_record(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    """A message record whose header is damaged stops rosbags' reader; the
    ROS 1 index says where the next message is, so reading goes on there."""
    bag = write_input(tmp_path / "in.bag", "rosbag1", [_cloud(k) for k in range(5)])
    data = bytearray(bag.read_bytes())
    # The third message record: op=0x02 (message data), then conn, time.
    sec, nsec = divmod(_log_ns(2), 10**9)
    at = data.index(b"time=" + struct.pack("<LL", sec, nsec))
    op = data.rindex(b"op=\x02", 0, at)
    data[op + 3] = 0x07
    bag.write_bytes(bytes(data))
    refs = list(open_source(bag))
    assert [r.id for r in refs] == [f"{k:06d}" for k in range(5)]
    assert [r.error is None for r in refs] == [True, True, False, True, True]
    assert "damaged recording" in (refs[2].error or "")
    np.testing.assert_array_equal(refs[3].points, _cloud(3))
    assert main(["segment", str(bag), "--out", str(tmp_path / "out"), "--model", "geometric"]) == 1
    assert "4 written, 0 skipped (already done), 1 failed" in capsys.readouterr().err


def test_pointcloud2_sizes_are_checked_before_allocating() -> None:
    ts = get_typestore(Stores.ROS2_HUMBLE)
    pts = _cloud(0)[:4]
    msg = _pointcloud2(ts, False, 0, pts, 0, "x")
    np.testing.assert_array_equal(pointcloud2_to_array(msg)[0], pts)
    for field, value, message in (
        ("height", 2**32 - 1, "bytes of data for 4294967295 rows"),
        ("width", 2**32 - 1, "points of 16"),
        ("point_step", 2, "does not fit a point of 2 bytes"),
        ("point_step", 0, "does not fit a point of 0 bytes"),
    ):
        bad = _pointcloud2(ts, False, 0, pts, 0, "x")
        setattr(bad, field, value)
        with pytest.raises(ptseg_rs.ParseError, match=message):
            pointcloud2_to_array(bad, "cloud 7")
    bad.fields[3].offset = 14
    bad.point_step = 16
    with pytest.raises(ptseg_rs.ParseError, match="field intensity at offset 14"):
        pointcloud2_to_array(bad)


def test_mcap_stops_at_a_damaged_chunk_and_counts_the_rest(tmp_path: Path) -> None:
    """A damaged record inside an MCAP chunk stops rosbags' reader: the
    frames before it are read, it is one failed frame, the rest not read."""
    from ptseg_rs.stream import LocalEngine, run_frames

    # Clouds over 1 MiB: one chunk each.
    clouds = [np.tile(_cloud(k), (35, 1)) for k in range(5)]
    bag = write_input(tmp_path / "in", "mcap", clouds)
    f = _storage_file(bag, "mcap")
    data = bytearray(f.read_bytes())
    # Message 2's record: opcode 0x05, u64 length, u16 channel, u32 sequence,
    # log time, publish time (a chunk's header has the two times side by side too).
    times = struct.pack("<QQ", _log_ns(2), _log_ns(2))
    i = data.find(times)
    while data[i - 15] != 0x05:
        i = data.find(times, i + 1)
    data[i - 14 : i - 6] = struct.pack("<Q", 2**62)
    f.write_bytes(bytes(data))
    src = open_source(bag)
    refs = list(src)
    assert len(src) == 5 and [r.id for r in refs] == ["000000", "000001", "000002"]
    np.testing.assert_array_equal(refs[1].points, clouds[1])
    assert refs[2].error is not None and "reading stopped here, the 2 messages after it not read" in refs[2].error
    summary = run_frames("read", src, len(src), lambda: lambda ref: {"stages": {}}, LocalEngine(), progress=False)
    assert summary.done == 2 and summary.not_read == 2
    assert "5 frames: 2 done, 0 skipped (already done), 1 failed, 2 not read" in summary.text()
