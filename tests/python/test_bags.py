"""Recordings in and out: damaged ROS 1, ROS 2 (sqlite3) and MCAP inputs (a
bad message is a failed frame, a bad file a one-line error), and `ptseg
segment BAG --out-bag OUT` read back with rosbags."""

from __future__ import annotations

import hashlib
import json
import math
import shutil
import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import ptseg_rs
from ptseg_rs.cli import main

pytest.importorskip("rosbags")

from rosbags.highlevel import AnyReader  # noqa: E402
from rosbags.rosbag1 import Writer as Writer1  # noqa: E402
from rosbags.rosbag2 import StoragePlugin  # noqa: E402
from rosbags.rosbag2 import Writer as Writer2  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

from ptseg_rs.stream import open_source  # noqa: E402
from ptseg_rs.stream.bags import pointcloud2_to_array  # noqa: E402

TOPIC = "/lidar/points"
OUT_TOPICS = {
    f"{TOPIC}/segmented": "sensor_msgs/msg/PointCloud2",
    f"{TOPIC}/segments/markers": "visualization_msgs/msg/MarkerArray",
    f"{TOPIC}/segments/detections": "vision_msgs/msg/Detection3DArray",
}
#: The md5sums ROS 1 itself gives these types (`rosmsg md5`).
ROS1_MD5 = {
    "sensor_msgs/msg/PointCloud2": "1158d486dd51d683ce2f1be655c3c181",
    "visualization_msgs/msg/MarkerArray": "d155b9ce5188fbaf89745847fd5882d7",
}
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
    # An (H, W, 4) cloud is written organised, H rows of W points.
    height, width = points.shape[:2] if points.ndim == 3 else (1, len(points))
    return t["sensor_msgs/msg/PointCloud2"](
        header=header,
        height=height,
        width=width,
        fields=fields,
        is_bigendian=False,
        point_step=16,
        row_step=16 * width,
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


def read_back(path: Path) -> dict[str, list[tuple[int, Any]]]:
    """Every message of a recording, deserialised with the definitions it
    carries (no typestore of ours), by topic: (log time, message)."""
    out: dict[str, list[tuple[int, Any]]] = {}
    with AnyReader([path]) as r:
        for conn, t, raw in r.messages():
            out.setdefault(conn.topic, []).append((t, r.deserialize(raw, conn.msgtype)))
        types = {c.topic: c.msgtype for c in r.connections}
    assert types == OUT_TOPICS
    return out


def _stamp_ns(header: Any) -> int:
    return int(header.stamp.sec) * 10**9 + int(header.stamp.nanosec)


def _cloud_fields(msg: Any, height: int = 1) -> np.ndarray:
    names = [(f.name, f.offset, f.datatype) for f in msg.fields]
    assert names == [("x", 0, 7), ("y", 4, 7), ("z", 8, 7), ("intensity", 12, 7), ("label", 16, 5)]
    assert msg.point_step == 20 and msg.height == height and not msg.is_bigendian
    assert msg.row_step == 20 * msg.width
    dt = np.dtype([("xyzi", "<f4", 4), ("label", "<i4")])
    return np.frombuffer(bytes(msg.data), dt)


@pytest.mark.parametrize("storage", STORAGES)
def test_out_bag_has_a_labelled_cloud_and_boxes_per_input_message(storage: str, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    clouds = [_cloud(1), _cloud(2, nan=True), _cloud(3)]
    bag = write_input(_bag_path(tmp_path, storage), storage, clouds)
    # The bare .mcap file as input, too.
    src = _storage_file(bag, storage) if storage == "mcap" else bag
    out, out_bag = tmp_path / "out", _bag_path(tmp_path, storage, "segmented")
    args = ["segment", str(src), "--raw", "--model", "geometric", "--out", str(out), "--out-bag", str(out_bag)]
    assert main(args) == 0
    stdout = capsys.readouterr().out
    assert f"wrote 3 segmented messages to {out_bag} ({storage})" in stdout
    # Same storage as the input.
    assert out_bag.is_file() == (storage == "rosbag1")
    if storage != "rosbag1":
        assert any(out_bag.glob("*.mcap" if storage == "mcap" else "*.db3"))
    assert not list(tmp_path.glob(".*.ptseg-tmp"))

    msgs = read_back(out_bag)
    assert {t: len(v) for t, v in msgs.items()} == {t: 3 for t in OUT_TOPICS}
    for k, cloud in enumerate(clouds):
        doc = json.loads((out / f"{k:06d}.json").read_text())
        labels = np.load(out / f"{k:06d}.npy")
        segments = doc["segments"]
        (t_c, pc), (t_m, markers), (t_d, dets) = (msgs[t][k] for t in OUT_TOPICS)
        # Logged at the input's log time; every header the input's.
        assert t_c == t_m == t_d == _log_ns(k)
        headers = [pc.header, dets.header] + [m.header for m in markers.markers] + [d.header for d in dets.detections]
        for h in headers:
            assert _stamp_ns(h) == _header_ns(k) and h.frame_id == f"lidar{k % 2}"

        # The cloud as read, every point where it was (the NaN one labelled
        # invalid), the labels of the .npy.
        rec = _cloud_fields(pc)
        finite = np.isfinite(cloud).all(axis=1)
        kept = cloud[finite]
        np.testing.assert_array_equal(rec["xyzi"], cloud)
        np.testing.assert_array_equal(rec["label"], labels)
        assert pc.is_dense == bool(finite.all()) and doc["meta"]["nonfinite"] == (~finite).sum()
        assert (rec["label"][~finite] == ptseg_rs.INVALID_LABEL).all()
        assert (rec["label"] == ptseg_rs.GROUND_LABEL).sum() >= 1500
        assert rec["label"].max() == len(segments) - 1

        # DELETEALL first, then one cube per segment: its oriented box.
        assert markers.markers[0].action == 3
        cubes = markers.markers[1:]
        assert len(cubes) == len(dets.detections) == len(segments) >= 3
        for cube, det, seg in zip(cubes, dets.detections, segments, strict=True):
            box = seg["box"]
            assert cube.type == 1 and cube.action == 0 and cube.id == seg["label"] and cube.ns == "ptseg"
            assert cube.lifetime.sec == 1 and 0 < cube.color.a < 1
            pos = cube.pose.position
            np.testing.assert_allclose([pos.x, pos.y, pos.z], box["center"])
            q = cube.pose.orientation
            assert (q.x, q.y) == (0.0, 0.0)
            assert math.isclose(2 * math.atan2(q.z, q.w), box["yaw"], abs_tol=1e-12)
            np.testing.assert_allclose([cube.scale.x, cube.scale.y, cube.scale.z], np.maximum(box["size"], 0.01))
            assert det.id == str(seg["label"])
            b = det.bbox
            np.testing.assert_allclose([b.size.x, b.size.y, b.size.z], box["size"])
            np.testing.assert_allclose([b.center.position.x, b.center.position.y], box["center"][:2])
            assert b.center.orientation == q
            (result,) = det.results
            assert result.hypothesis.class_id == "object" and result.hypothesis.score == seg["score"]
        # The boxes are the oriented L-shape boxes of segment_geometry.
        geo = ptseg_rs.segment_geometry(kept, labels[finite])
        np.testing.assert_allclose([s["box"]["yaw"] for s in segments], geo.box_yaw, atol=1e-9)


@pytest.mark.parametrize("storage", ["rosbag1", "mcap"])
def test_organised_clouds_keep_their_shape_and_nan_points(storage: str, tmp_path: Path) -> None:
    """An organised PointCloud2 (a spinning lidar's rings x columns, lost
    returns as NaN) stays organised: the .npy labels are (H, W), NaN points
    INVALID_LABEL, and the --out-bag cloud has the input's height and width
    with every point where it was, as read_points keeps an organised PCD."""
    # The lowest beams of a simulated sweep (the simulator lists them last), as 16 x 1000.
    pts = ptseg_rs.simulate(3).points[-16 * 1000 :].reshape(16, 1000, 4).copy()
    pts[3, 10:40, :3] = np.nan
    pts[7, 500, 0] = np.inf
    bag = write_input(_bag_path(tmp_path, storage), storage, [pts])
    out, out_bag = tmp_path / "out", _bag_path(tmp_path, storage, "segmented")
    args = ["segment", str(bag), "--model", "geometric", "--out", str(out), "--out-bag", str(out_bag)]
    assert main(args) == 0
    labels = np.load(out / "000000.npy")
    doc = json.loads((out / "000000.json").read_text())
    assert labels.shape == (16, 1000) and doc["meta"]["shape"] == [16, 1000] and doc["meta"]["nonfinite"] == 31
    bad = ~np.isfinite(pts[..., :3]).all(axis=-1)
    assert (labels[bad] == ptseg_rs.INVALID_LABEL).all() and (labels[~bad] != ptseg_rs.INVALID_LABEL).all()
    np.testing.assert_array_equal(np.fromfile(out / "000000.label", np.uint32), labels.reshape(-1).astype(np.uint32))
    (_, pc), *_ = read_back(out_bag)[f"{TOPIC}/segmented"]
    rec = _cloud_fields(pc, height=16)
    assert pc.width == 1000 and not pc.is_dense
    np.testing.assert_array_equal(rec["xyzi"], pts.reshape(-1, 4))
    np.testing.assert_array_equal(rec["label"], labels.reshape(-1))
    # The same labels as segment_scan on the organised array itself.
    want = ptseg_rs.segment_scan(pts, "geometric").labels
    np.testing.assert_array_equal(labels, want)


def _md5_ros1(msgdef: str, typename: str) -> str:
    """ROS 1's md5sum of `typename` from a connection's message definition
    (genmsg's rule: constants, then fields with each non-builtin type
    replaced by its own md5sum, arrays of them too), computed here
    independently of rosbags."""
    sep = "\n" + "=" * 80 + "\n"
    blocks = msgdef.split(sep)
    texts = {typename: blocks[0]}
    for block in blocks[1:]:
        head, _, body = block.partition("\n")
        assert head.startswith("MSG: ")
        texts[head[5:].strip()] = body
    builtin = {"bool", "byte", "char", "string", "time", "duration", "float32", "float64"}
    builtin |= {f"{s}int{n}" for s in ("", "u") for n in (8, 16, 32, 64)}

    def md5(name: str) -> str:
        package = name.split("/")[0]
        lines = []
        for line in texts[name].splitlines():
            line = line.split("#")[0].strip()
            if not line:
                continue
            typ, rest = line.split(None, 1)
            if "=" in rest:
                cname, value = rest.split("=", 1)
                lines.append(f"{typ} {cname.strip()}={value.strip()}")
                continue
            bare = typ.split("[")[0]
            if bare in builtin:
                lines.append(f"{typ} {rest.strip()}")
                continue
            sub = "std_msgs/Header" if bare == "Header" else bare if "/" in bare else f"{package}/{bare}"
            lines.append(f"{md5(sub)} {rest.strip()}")
        return hashlib.md5("\n".join(lines).encode()).hexdigest()

    short = typename.replace("/msg/", "/")
    texts[short] = texts.pop(typename)
    return md5(short)


def test_ros1_out_bag_carries_definitions_and_md5sums(tmp_path: Path) -> None:
    """A ROS 2 input written as ROS 1 (--out-storage): every connection's
    md5sum is the one its definition gives by ROS 1's rule; the standard
    types' are ROS 1's own."""
    bag = write_input(tmp_path / "in", "sqlite3", [_cloud(4), _cloud(5)])
    out_bag = tmp_path / "seg.bag"
    args = ["segment", str(bag), "--raw", "--model", "geometric", "--out", str(tmp_path / "o")]
    assert main([*args, "--out-bag", str(out_bag), "--out-storage", "rosbag1"]) == 0
    from rosbags.rosbag1 import Reader as Reader1

    with Reader1(out_bag) as r:
        conns = {c.msgtype: c for c in r.connections}
        assert {c.topic for c in r.connections} == set(OUT_TOPICS)
        for msgtype, conn in conns.items():
            assert conn.digest == _md5_ros1(conn.msgdef.data, msgtype), msgtype
            if msgtype in ROS1_MD5:
                assert conn.digest == ROS1_MD5[msgtype]
        vision = conns["vision_msgs/msg/Detection3DArray"].msgdef.data
        assert "MSG: vision_msgs/ObjectHypothesis\nstring class_id\nfloat64 score\n" in vision
        assert "MSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n" in vision
    # AnyReader checks each md5sum against the definition before it reads.
    msgs = read_back(out_bag)
    assert [len(v) for v in msgs.values()] == [2, 2, 2]
    assert [m.header.seq for _, m in msgs[f"{TOPIC}/segmented"]] == [0, 1]


def test_out_bag_after_a_finished_run_and_its_errors(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    bag = write_input(tmp_path / "in", "mcap", [_cloud(6), _cloud(7)])
    out = tmp_path / "out"
    plain = ["segment", str(bag), "--foreground", "--model", "geometric", "--out", str(out)]
    assert main(plain) == 0
    capsys.readouterr()
    # Every frame is done: the recording is written from the files on disk.
    assert main([*plain, "--out-bag", str(tmp_path / "seg")]) == 0
    captured = capsys.readouterr()
    assert f"{out}: all 2 clouds already done, nothing written" in captured.out
    assert "0 written, 2 skipped (already done), 0 failed" in captured.err
    msgs = read_back(tmp_path / "seg")
    assert [len(v) for v in msgs.values()] == [3 - 1] * 3
    # With --foreground every point is in a segment.
    labels = _cloud_fields(msgs[f"{TOPIC}/segmented"][1][1])["label"]
    np.testing.assert_array_equal(labels, np.load(out / "000001.npy"))
    assert labels.min() == 0

    # An existing output, a non-recording input, --out-storage alone: one line each.
    for extra, message in (
        (["--out-bag", str(tmp_path / "seg")], "exists already"),
        (["--out-storage", "mcap"], "give --out-bag too"),
    ):
        assert main([*plain, *extra]) == 1
        err = capsys.readouterr().err
        assert err.startswith("ptseg segment: error: ") and message in err and err.count("\n") == 1
    ptseg_rs.write_bin(tmp_path / "a.bin", _cloud(1))
    assert main(["segment", str(tmp_path / "a.bin"), "--out", str(out), "--out-bag", str(tmp_path / "x")]) == 1
    assert "--out-bag needs a recording as input" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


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
    out, out_bag = tmp_path / "out", _bag_path(tmp_path, storage, "seg")
    args = ["segment", str(bag), "--raw", "--model", "geometric", "--out", str(out), "--out-bag", str(out_bag)]
    assert main(args) == 1
    err = capsys.readouterr().err
    assert "segment: 6 frames: 4 written, 0 skipped (already done), 2 failed" in err
    assert f"failed: frame 000002: ParseError: {bag}#{TOPIC}@2: 16 bytes of data for 2147483648 rows" in err
    assert f"failed: frame 000004: ParseError: {bag}#{TOPIC}@4: not a readable PointCloud2 message" in err
    assert "Traceback" not in err
    assert sorted(p.name for p in out.glob("*.npy")) == [f"{k:06d}.npy" for k in (0, 1, 3, 5)]
    msgs = read_back(out_bag)
    for topic in OUT_TOPICS:
        assert [t for t, _ in msgs[topic]] == [_log_ns(k) for k in (0, 1, 3, 5)]
    # The frames after the bad ones are the right messages.
    np.testing.assert_array_equal(_cloud_fields(msgs[f"{TOPIC}/segmented"][2][1])["xyzi"], clouds[3])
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


@pytest.mark.parametrize("storage", STORAGES)
def test_segmented_writer_leaves_nothing_when_a_run_stops(storage: str, tmp_path: Path) -> None:
    from ptseg_rs.stream import SegmentedBagWriter

    path = _bag_path(tmp_path, storage, "seg")
    segments = [{"label": 0, "score": 0.5, "box": {"center": [1.0, 2.0, 0.5], "size": [4.0, 2.0, 0.0], "yaw": 0.3}}]
    with pytest.raises(KeyboardInterrupt):
        with SegmentedBagWriter(path, TOPIC, storage=storage) as w:
            w.write(5, 4, "lidar", np.zeros((2, 4), np.float32), np.array([0, -1]), segments)
            raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []
    with SegmentedBagWriter(path, TOPIC, storage=storage) as w:
        w.write(5, 4, "lidar", np.zeros((2, 4), np.float32), np.array([0, -1]), segments)
        with pytest.raises(ValueError, match="labels for points"):
            w.write(6, 4, "lidar", np.zeros((2, 4), np.float32), np.array([0]), segments)
    msgs = read_back(path)
    assert [len(v) for v in msgs.values()] == [1, 1, 1]
    (_, markers), (_, dets) = msgs[f"{TOPIC}/segments/markers"][0], msgs[f"{TOPIC}/segments/detections"][0]
    assert markers.markers[1].scale.z == 0.01 and dets.detections[0].bbox.size.z == 0.0
    assert [p.name for p in tmp_path.iterdir()] == [path.name]
