"""Recordings: PointCloud2 topics of ROS 1 bags, ROS 2 bags and MCAP files,
read and written with `rosbags` (pure Python; no ROS install needed).

Reading is per message: a message that cannot be decoded becomes a frame
whose `FrameRef.error` says why (the run reports it as failed and goes on);
a recording that cannot be opened, or whose index is damaged, is one
`ParseError` naming the file. `SegmentedBagWriter` writes what `ptseg
segment --out-bag` produces: a labelled PointCloud2, a MarkerArray and a
vision_msgs Detection3DArray per input message, each with the input's header.
"""

from __future__ import annotations

import bisect
import contextlib
import heapq
import math
import os
import shutil
from collections.abc import Iterable, Iterator, Mapping, Sequence
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from .._ptseg_rs import InvalidArgumentError, ParseError
from .frames import FrameRef, FrameSource

__all__ = [
    "STORAGES",
    "VISION_MSGS",
    "BagSource",
    "BagWriter",
    "SegmentedBagWriter",
    "bag_storage",
    "pointcloud2_to_array",
    "segmented_topics",
    "typestore",
    "write_bag",
]

#: Output storages: a ROS 1 ``.bag`` file, or a ROS 2 bag folder in SQLite 3
#: or MCAP.
STORAGES = ("rosbag1", "sqlite3", "mcap")

# sensor_msgs/PointField datatypes.
_DTYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}
_INTENSITY = ("intensity", "reflectance", "i")
_FLOAT32, _INT32 = 7, 5

#: The vision_msgs types `--out-bag` writes, as in ROS 2 Humble's vision_msgs
#: 4.x (rosbags ships no vision_msgs). Registered in the output's typestore;
#: a ROS 1 bag carries these definitions and the md5sums computed from them
#: (its ``std_msgs/Header`` is ROS 1's, with ``seq``).
VISION_MSGS: dict[str, str] = {
    "vision_msgs/msg/ObjectHypothesis": ("# The class and its probability.\nstring class_id\nfloat64 score\n"),
    "vision_msgs/msg/ObjectHypothesisWithPose": (
        "# A class hypothesis with the pose of the object.\n"
        "vision_msgs/ObjectHypothesis hypothesis\n"
        "geometry_msgs/PoseWithCovariance pose\n"
    ),
    "vision_msgs/msg/BoundingBox3D": (
        "# A 3D box: its centre and orientation, and its size along its own axes (m).\n"
        "geometry_msgs/Pose center\n"
        "geometry_msgs/Vector3 size\n"
    ),
    "vision_msgs/msg/Detection3D": (
        "# One 3D detection.\n"
        "std_msgs/Header header\n"
        "vision_msgs/ObjectHypothesisWithPose[] results\n"
        "vision_msgs/BoundingBox3D bbox\n"
        "string id\n"
    ),
    "vision_msgs/msg/Detection3DArray": (
        "# The 3D detections of one input.\nstd_msgs/Header header\nvision_msgs/Detection3D[] detections\n"
    ),
}

_POINTCLOUD2 = "sensor_msgs/msg/PointCloud2"
_MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"
_DETECTIONS = "vision_msgs/msg/Detection3DArray"


def _rosbags() -> Any:
    try:
        import rosbags  # noqa: F401
    except ImportError:
        raise ImportError(
            "reading or writing ROS bags and MCAP files needs the 'rosbags' package: pip install 'ptseg-rs[bag]'"
        ) from None
    import rosbags.highlevel
    import rosbags.rosbag1
    import rosbags.rosbag2
    import rosbags.typesys

    return rosbags


@lru_cache(maxsize=2)
def typestore(ros1: bool = False) -> Any:
    """The rosbags typestore messages are written with: ROS 2 Humble's (or,
    with `ros1`, ROS 1 Noetic's) and the `VISION_MSGS` types."""
    rb = _rosbags()
    ts = rb.typesys.get_typestore(rb.typesys.Stores.ROS1_NOETIC if ros1 else rb.typesys.Stores.ROS2_HUMBLE)
    types: dict[str, Any] = {}
    for name, text in VISION_MSGS.items():
        types.update(rb.typesys.get_types_from_msg(text, name))
    ts.register(types)
    return ts


_BASE_DTYPES = {
    "bool": np.bool_,
    "byte": np.uint8,
    "char": np.uint8,
    "int8": np.int8,
    "uint8": np.uint8,
    "int16": np.int16,
    "uint16": np.uint16,
    "int32": np.int32,
    "uint32": np.uint32,
    "int64": np.int64,
    "uint64": np.uint64,
    "float32": np.float32,
    "float64": np.float64,
}


def _default(ts: Any, desc: tuple[int, Any]) -> Any:
    kind, arg = int(desc[0]), desc[1]
    if kind == 1:  # a base type
        name = arg[0]
        if name in ("string", "bounded_string"):
            return ""
        return False if name == "bool" else 0.0 if name.startswith("float") else 0
    if kind == 2:  # a message
        return _message(ts, arg)
    (sub_kind, sub), count = arg
    if int(sub_kind) == 1 and sub[0] in _BASE_DTYPES:
        return np.zeros(count if kind == 3 else 0, _BASE_DTYPES[sub[0]])
    return [_default(ts, (sub_kind, sub)) for _ in range(count if kind == 3 else 0)]


def _message(ts: Any, typename: str, **values: Any) -> Any:
    """A `typename` message of `ts` with `values`, every other field at its
    zero value: the same call builds a Marker of ROS 1 and of ROS 2 (whose
    fields differ), a Header with or without ``seq``."""
    fields = ts.fielddefs[typename][1]
    names = {name for name, _ in fields}
    unknown = set(values) - names
    if unknown:
        raise InvalidArgumentError(f"{typename} has no field {', '.join(sorted(unknown))}")
    args = {name: values[name] if name in values else _default(ts, desc) for name, desc in fields}
    return ts.types[typename](**args)


def pointcloud2_to_array(msg: Any, where: str = "PointCloud2") -> tuple[npt.NDArray[np.float32], int]:
    """The float32 x, y, z, intensity of a PointCloud2 message (intensity 0
    when the cloud has none), every point kept in message order, and how
    many have a NaN or infinite coordinate (drivers mark lost returns so).
    An unorganised cloud (``height`` 1) is ``(N, 4)``, an organised one
    ``(height, width, 4)``, as `read_points` keeps an organised PCD:
    anything computed per point lines up with the message, and
    `segment_scan` labels the invalid points ``INVALID_LABEL``. Honours
    ``point_step``, ``row_step``, field offsets and datatypes, and
    ``is_bigendian``; any other field is ignored. Every size the message
    claims is checked against its data before anything is allocated, so a
    damaged message is a `ParseError`, never a large allocation."""
    fields = {f.name: f for f in msg.fields}
    missing = [c for c in "xyz" if c not in fields]
    if missing:
        raise ParseError(f"{where}: no field {', '.join(missing)} (fields: {', '.join(fields)})")
    h, w, step, row = int(msg.height), int(msg.width), int(msg.point_step), int(msg.row_step)
    order = ">" if msg.is_bigendian else "<"
    names, formats, offsets = [], [], []
    for name in ("x", "y", "z", *_INTENSITY):
        f = fields.get(name)
        if f is None or (name in _INTENSITY and "w" in names):
            continue
        if f.datatype not in _DTYPES:
            raise ParseError(f"{where}: field {name} has unknown datatype {f.datatype}")
        fmt = np.dtype(order + _DTYPES[f.datatype])
        if int(f.offset) + fmt.itemsize > step:
            raise ParseError(f"{where}: field {name} at offset {f.offset} does not fit a point of {step} bytes")
        names.append(name if name in "xyz" else "w")
        formats.append(fmt)
        offsets.append(int(f.offset))
    data = np.frombuffer(bytes(msg.data) if not isinstance(msg.data, np.ndarray) else msg.data, np.uint8)
    if row < w * step or len(data) < h * row:
        raise ParseError(f"{where}: {len(data)} bytes of data for {h} rows of {row} bytes ({w} points of {step})")
    dtype = np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": step})
    # Rows may be padded past width * point_step: cut each row to its points.
    rows = data[: h * row].reshape(h, row)[:, : w * step]
    pts = np.ascontiguousarray(rows).reshape(-1).view(dtype)
    out = np.zeros((len(pts), 4), np.float32)
    for k, name in enumerate(("x", "y", "z", "w")):
        if name in names:
            out[:, k] = pts[name]
    invalid = int(len(out) - np.isfinite(out[:, :3]).all(axis=1).sum())
    return (out.reshape(h, w, 4) if h > 1 else out), invalid


def bag_storage(path: str | os.PathLike[str]) -> str:
    """What a recording is stored as: ``"rosbag1"`` (a ``.bag`` file),
    ``"mcap"`` (an ``.mcap`` file or a ROS 2 folder of them) or
    ``"sqlite3"`` (a ``.db3`` file or a ROS 2 folder of them)."""
    p = Path(path)
    if p.is_file():
        suffix = p.suffix.lower()
        return {".bag": "rosbag1", ".mcap": "mcap", ".db3": "sqlite3"}.get(suffix, "sqlite3")
    return "mcap" if any(p.glob("*.mcap")) else "sqlite3"


_KIND = {"rosbag1": "ROS 1 bag", "sqlite3": "ROS 2 bag", "mcap": "MCAP recording"}


def _unreadable(path: Path, e: BaseException) -> ParseError:
    kind = _KIND[bag_storage(path)] if path.exists() else "recording"
    text = str(e) or type(e).__name__
    return ParseError(f"{path}: cannot read the {kind}: {text}")


class _Recording:
    """An open recording; every error of the reader (rosbags raises its own
    errors, and also `AssertionError`, `MemoryError`, `struct.error`, ... on
    damaged files) comes out as one `ParseError` naming the file."""

    def __init__(self, path: Path) -> None:
        rb = _rosbags()
        self.path = path
        self.storage = bag_storage(path)
        try:
            if self.storage == "rosbag1" and path.is_file():
                self._reader: Any = rb.highlevel.AnyReader([path], default_typestore=typestore())
                self._reader.open()
                self.deserialize = self._reader.deserialize
            else:
                self._reader = rb.rosbag2.Reader(path)
                self._reader.open()
                self.deserialize = typestore().deserialize_cdr
            self.connections = list(self._reader.connections)
        except (FileNotFoundError, PermissionError):
            raise
        except Exception as e:
            raise _unreadable(path, e) from None

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self._reader.close()

    def __enter__(self) -> _Recording:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def messages(self, connections: Sequence[Any], start: int | None = None) -> Iterator[Any]:
        return iter(self._reader.messages(connections=connections, start=start))

    def index_times(self, connections: Sequence[Any]) -> list[int] | None:
        """The log times of `connections`' messages in reading order, when the
        file's index lists them (ROS 1); else None."""
        readers = getattr(self._reader, "readers", None)
        if self.storage != "rosbag1" or not readers:
            return None
        try:
            indexes = readers[0].indexes
            return [entry.time for entry in heapq.merge(*(indexes[c.id] for c in connections))]
        except (AttributeError, KeyError, TypeError):
            return None


class BagSource(FrameSource):
    """The PointCloud2 messages of one topic of a recording, in log order;
    frame ``k`` has id ``f"{k:06d}"``, and in ``meta`` its log time
    (``stamp_ns``), its header's stamp (``header_stamp_ns``) and frame id.
    No labels.

    A message that cannot be decoded is a frame with ``error`` set, and the
    ones after it are read on. Where the reader itself fails mid-file (a
    damaged chunk), a ROS 1 bag is read on past the damaged messages (its
    index says where each one is); a ROS 2 bag or MCAP file stops there, the
    rest counted as one failed frame."""

    kind = "bag"
    labelled = False

    def __init__(self, path: str | os.PathLike[str], topic: str | None = None) -> None:
        self.path = Path(path)
        with _Recording(self.path) as rec:
            self.storage = rec.storage
            connections = rec.connections
            clouds = {c.topic: c for c in connections if c.msgtype in (_POINTCLOUD2, "sensor_msgs/PointCloud2")}
            if topic is None:
                if len(clouds) != 1:
                    found = ", ".join(sorted(clouds)) or "none"
                    raise InvalidArgumentError(f"{self.path}: PointCloud2 topics: {found}; pick one with --topic")
                topic = next(iter(clouds))
            if topic not in clouds:
                topics = ", ".join(f"{c.topic} ({c.msgtype})" for c in connections)
                raise InvalidArgumentError(f"{self.path}: no PointCloud2 topic {topic!r} (topics: {topics})")
            self.count = sum(int(c.msgcount) for c in connections if c.topic == topic)
        self.topic = topic
        super().__init__(f"{self.path}#{topic}")

    def __len__(self) -> int:
        return self.count

    def _where(self, k: int) -> str:
        return f"{self.path}#{self.topic}@{k}"

    def _decode(self, rec: _Recording, k: int, conn: Any, stamp: int, raw: Any) -> FrameRef:
        where = self._where(k)
        try:
            msg = rec.deserialize(raw, conn.msgtype)
            points, invalid = pointcloud2_to_array(msg, where)
            header = msg.header
            header_ns = int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)
            frame_id = str(header.frame_id)
        except ParseError as e:
            return FrameRef(f"{k:06d}", where, error=str(e))
        except Exception as e:
            return FrameRef(f"{k:06d}", where, error=f"{where}: not a readable PointCloud2 message: {_text(e)}")
        meta = {"stamp_ns": int(stamp), "header_stamp_ns": header_ns, "frame_id": frame_id}
        # Kept and labelled INVALID_LABEL (-3), not dropped.
        meta["nonfinite"] = invalid
        if points.ndim == 3:
            meta["shape"] = [int(points.shape[0]), int(points.shape[1])]
        return FrameRef(f"{k:06d}", where, points=points, meta=meta)

    def __iter__(self) -> Iterator[FrameRef]:
        with _Recording(self.path) as rec:
            conns = [c for c in rec.connections if c.topic == self.topic]
            times = rec.index_times(conns)
            k, start = 0, None
            while True:
                try:
                    messages = rec.messages(conns, start)
                except Exception as e:
                    raise _unreadable(self.path, e) from None
                failure: Exception | None = None
                while True:
                    try:
                        conn, stamp, raw = next(messages)
                    except StopIteration:
                        break
                    except Exception as e:
                        failure = e
                        break
                    yield self._decode(rec, k, conn, stamp, raw)
                    k += 1
                if failure is None:
                    break
                err = f"{self._where(k)}: damaged recording: {_text(failure)}"
                if times is None or k >= len(times):
                    rest = max(self.count - k - 1, 0)
                    stop = f"{err}; reading stopped here, the {rest} messages after it not read"
                    yield FrameRef(f"{k:06d}", self._where(k), error=stop)
                    return
                # Every message logged at the damaged one's time is lost;
                # the reader resumes after it.
                t = times[k]
                end = bisect.bisect_right(times, t, lo=k)
                for i in range(k, end):
                    yield FrameRef(f"{i:06d}", self._where(i), error=err)
                k, start = end, t + 1
            if k < self.count:
                yield FrameRef(
                    f"{k:06d}",
                    self._where(k),
                    error=f"{self.path}: the recording ends after {k} of the {self.count} messages its index lists",
                )


def _text(e: BaseException) -> str:
    return f"{type(e).__name__}: {e}" if str(e) else type(e).__name__


class BagWriter:
    """A new ROS 2 bag folder (``storage`` ``"sqlite3"`` or ``"mcap"``) that
    clouds are written to one by one as PointCloud2 messages on `topic`:
    float32 fields x, y, z, intensity, little-endian, dense, one every
    `period_ns` from `start_ns`. A context manager; the folder must not
    exist."""

    def __init__(
        self,
        path: str | os.PathLike[str],
        topic: str = "/points",
        *,
        frame_id: str = "velodyne",
        period_ns: int = 100_000_000,
        start_ns: int = 0,
        storage: str = "sqlite3",
    ) -> None:
        rb = _rosbags()
        plugins = {"sqlite3": rb.rosbag2.StoragePlugin.SQLITE3, "mcap": rb.rosbag2.StoragePlugin.MCAP}
        if storage not in plugins:
            raise InvalidArgumentError(f"storage {storage!r}: expected 'sqlite3' or 'mcap'")
        if Path(path).exists():
            raise FileExistsError(f"{path}: exists already; a bag is written to a new folder")
        self.path, self.topic, self.frame_id = Path(path), topic, frame_id
        self.period_ns, self.start_ns, self.count = period_ns, start_ns, 0
        self._ts = typestore()
        self._msg_t = self._ts.types[_POINTCLOUD2]
        field_t = self._ts.types["sensor_msgs/msg/PointField"]
        self._fields = [
            field_t(name=n, offset=4 * k, datatype=7, count=1) for k, n in enumerate(("x", "y", "z", "intensity"))
        ]
        self._writer = rb.rosbag2.Writer(self.path, version=9, storage_plugin=plugins[storage])
        self._conn: Any = None

    def __enter__(self) -> BagWriter:
        self._writer.open()
        self._conn = self._writer.add_connection(self.topic, self._msg_t.__msgtype__, typestore=self._ts)
        return self

    def __exit__(self, *exc: object) -> None:
        self._writer.close()

    def write(self, points: npt.ArrayLike) -> None:
        """Appends one cloud ``(N, 3)`` or ``(N, 4+)`` (x, y, z[, intensity])."""
        a = np.asarray(points, np.float32)
        if a.ndim != 2 or a.shape[1] < 3:
            raise ParseError(f"{self.path}: message {self.count}: expected (N, 3) or (N, 4+) points, got {a.shape}")
        cloud = np.zeros((len(a), 4), "<f4")
        cloud[:, : min(a.shape[1], 4)] = a[:, :4]
        header_t = self._ts.types["std_msgs/msg/Header"]
        time_t = self._ts.types["builtin_interfaces/msg/Time"]
        stamp = self.start_ns + self.count * self.period_ns
        msg = self._msg_t(
            header=header_t(stamp=time_t(sec=stamp // 10**9, nanosec=stamp % 10**9), frame_id=self.frame_id),
            height=1,
            width=len(cloud),
            fields=self._fields,
            is_bigendian=False,
            point_step=16,
            row_step=16 * len(cloud),
            data=cloud.reshape(-1).view(np.uint8),
            is_dense=True,
        )
        self._writer.write(self._conn, stamp, self._ts.serialize_cdr(msg, self._msg_t.__msgtype__))
        self.count += 1


def write_bag(
    path: str | os.PathLike[str],
    frames: Iterable[npt.ArrayLike],
    topic: str = "/points",
    *,
    storage: str = "sqlite3",
    **options: Any,
) -> int:
    """Writes clouds as PointCloud2 messages on `topic` of a new ROS 2 bag
    folder `path` (see `BagWriter` for the message layout and `options`).
    Returns the number of messages."""
    with BagWriter(path, topic, storage=storage, **options) as w:
        for pts in frames:
            w.write(pts)
        return w.count


def segmented_topics(topic: str) -> dict[str, str]:
    """The output topics of input `topic`, with their message types:
    ``<topic>/segmented`` (PointCloud2), ``<topic>/segments/markers``
    (MarkerArray), ``<topic>/segments/detections`` (Detection3DArray)."""
    base = topic.rstrip("/") or ""
    return {
        f"{base}/segmented": _POINTCLOUD2,
        f"{base}/segments/markers": _MARKER_ARRAY,
        f"{base}/segments/detections": _DETECTIONS,
    }


def _yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    return 0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)


class SegmentedBagWriter:
    """A new recording of segmentations, one input message at a time
    (`write`): on ``<topic>/segmented`` the cloud as a PointCloud2 with
    float32 x, y, z, intensity and int32 label (a segment's index, or
    ``GROUND_LABEL`` -1, ``CROPPED_LABEL`` -2, ``INVALID_LABEL`` -3 and
    ``NOISE_LABEL`` -4), every point of the input where it was: an
    organised input stays ``height`` x ``width``, its NaN points included
    (``is_dense`` false when there are any); on ``<topic>/segments/markers`` a MarkerArray: a
    DELETEALL (so RViz drops the previous frame's boxes), then one CUBE per
    segment (its oriented box, the segment's colour, ``marker_lifetime_s``);
    on ``<topic>/segments/detections`` a vision_msgs Detection3DArray: per
    segment the box (centre pose with the yaw as a quaternion, size), one
    result with ``score`` = its objectness (class ``"object"``), and ``id``
    = its label. Every message has the input's header stamp and frame id,
    and is logged at the input's log time.

    ``storage``: ``"rosbag1"`` (a ``.bag`` file) or ``"sqlite3"`` /
    ``"mcap"`` (a ROS 2 bag folder). The recording is written under a
    temporary name beside `path` and moved there by `close`, so a run that
    stops half-way leaves no partial recording under the final name. A
    context manager; `path` must not exist.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        topic: str,
        *,
        storage: str = "sqlite3",
        marker_lifetime_s: float = 1.0,
    ) -> None:
        rb = _rosbags()
        if storage not in STORAGES:
            raise InvalidArgumentError(f"--out-storage {storage!r}: expected one of {', '.join(STORAGES)}")
        self.path, self.storage = Path(path), storage
        if self.path.exists():
            raise FileExistsError(f"{self.path}: exists already; a recording is written to a new path")
        self.topics = segmented_topics(topic)
        self.count = 0
        self.ros1 = storage == "rosbag1"
        self._ts = typestore(ros1=self.ros1)
        self._lifetime = (int(marker_lifetime_s), int(round((marker_lifetime_s % 1) * 1e9)))
        self._tmp = self.path.parent / f".{self.path.name}.{os.getpid()}.ptseg-tmp"
        shutil.rmtree(self._tmp, ignore_errors=True)
        self._tmp.mkdir(parents=True)
        inner = self._tmp / self.path.name
        if self.ros1:
            self._writer: Any = rb.rosbag1.Writer(inner)
        else:
            plugin = rb.rosbag2.StoragePlugin.MCAP if storage == "mcap" else rb.rosbag2.StoragePlugin.SQLITE3
            self._writer = rb.rosbag2.Writer(inner, version=9, storage_plugin=plugin)
        self._inner = inner
        try:
            self._writer.open()
            self._conns = {t: self._writer.add_connection(t, m, typestore=self._ts) for t, m in self.topics.items()}
        except BaseException:
            shutil.rmtree(self._tmp, ignore_errors=True)
            raise
        self._open = True

    def __enter__(self) -> SegmentedBagWriter:
        return self

    def __exit__(self, exc_type: object, *exc: object) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    def close(self) -> None:
        """Finishes the recording and moves it to `path`."""
        if not self._open:
            return
        self._open = False
        try:
            self._writer.close()
            os.replace(self._inner, self.path)
        finally:
            shutil.rmtree(self._tmp, ignore_errors=True)

    def abort(self) -> None:
        """Drops the recording: nothing is left at `path`."""
        if not self._open:
            return
        self._open = False
        with contextlib.suppress(Exception):
            self._writer.close()
        shutil.rmtree(self._tmp, ignore_errors=True)

    def _serialize(self, msg: Any, typename: str) -> Any:
        return self._ts.serialize_ros1(msg, typename) if self.ros1 else self._ts.serialize_cdr(msg, typename)

    def _header(self, stamp_ns: int, frame_id: str) -> Any:
        ts = self._ts
        stamp = _message(ts, "builtin_interfaces/msg/Time", sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9)
        values: dict[str, Any] = {"stamp": stamp, "frame_id": frame_id}
        if self.ros1:
            values["seq"] = self.count & 0xFFFFFFFF
        return _message(ts, "std_msgs/msg/Header", **values)

    def _pose(self, center: Sequence[float], yaw: float) -> Any:
        ts = self._ts
        qx, qy, qz, qw = _yaw_quaternion(yaw)
        cx, cy, cz = (float(v) for v in center)
        return _message(
            ts,
            "geometry_msgs/msg/Pose",
            position=_message(ts, "geometry_msgs/msg/Point", x=cx, y=cy, z=cz),
            orientation=_message(ts, "geometry_msgs/msg/Quaternion", x=qx, y=qy, z=qz, w=qw),
        )

    def write(
        self,
        log_ns: int,
        header_stamp_ns: int,
        frame_id: str,
        points: npt.ArrayLike,
        labels: npt.ArrayLike,
        segments: Sequence[Mapping[str, Any]],
    ) -> None:
        """Writes one input message's segmentation: its points ``(N, 3+)``,
        their labels ``(N,)``, and the segments as `ptseg segment` writes
        them in its JSON (``label``, ``score``, ``box``: ``center``, ``size``,
        ``yaw``), logged at `log_ns` with header (`header_stamp_ns`,
        `frame_id`)."""
        if not self._open:
            raise InvalidArgumentError(f"{self.path}: the recording is closed")
        ts = self._ts
        pts = np.asarray(points, np.float32)
        lab = np.asarray(labels, np.int64)
        organised = pts.ndim == 3
        if pts.ndim not in (2, 3) or pts.shape[-1] < 3 or lab.shape != pts.shape[:-1]:
            raise InvalidArgumentError(f"{self.path}: {lab.shape} labels for points {pts.shape}")
        height, width = pts.shape[:2] if organised else (1, len(pts))
        pts, lab = pts.reshape(-1, pts.shape[-1]), lab.reshape(-1)
        header = self._header(int(header_stamp_ns), frame_id)
        cloud_topic, markers_topic, detections_topic = list(self.topics)
        cloud = np.zeros(len(pts), np.dtype([("xyzi", "<f4", 4), ("label", "<i4")]))
        cloud["xyzi"][:, : min(pts.shape[1], 4)] = pts[:, :4]
        cloud["label"] = lab.astype(np.int32)
        field = ts.types["sensor_msgs/msg/PointField"]
        names = ("x", "y", "z", "intensity", "label")
        fields = [
            field(name=n, offset=4 * k, datatype=_INT32 if n == "label" else _FLOAT32, count=1)
            for k, n in enumerate(names)
        ]
        msg = _message(
            ts,
            _POINTCLOUD2,
            header=header,
            height=height,
            width=width,
            fields=fields,
            is_bigendian=False,
            point_step=cloud.itemsize,
            row_step=cloud.itemsize * width,
            data=cloud.view(np.uint8).reshape(-1),
            is_dense=bool(np.isfinite(pts[:, :3]).all()),
        )
        self._writer.write(self._conns[cloud_topic], int(log_ns), self._serialize(msg, _POINTCLOUD2))

        from .._ptseg_rs import label_colors

        colors = label_colors(np.array([int(s["label"]) for s in segments], np.int64)).astype(np.float64) / 255.0
        lifetime = _message(ts, "builtin_interfaces/msg/Duration", sec=self._lifetime[0], nanosec=self._lifetime[1])
        marker_t = "visualization_msgs/msg/Marker"
        markers = [_message(ts, marker_t, header=header, ns="ptseg", id=0, action=3)]
        detections = []
        for s, rgb in zip(segments, colors, strict=True):
            box, label = s["box"], int(s["label"])
            pose = self._pose(box["center"], float(box["yaw"]))
            size = [float(v) for v in box["size"]]
            markers.append(
                _message(
                    ts,
                    marker_t,
                    header=header,
                    ns="ptseg",
                    id=label,
                    type=1,
                    action=0,
                    pose=pose,
                    # RViz rejects a zero-size cube: flat segments are drawn 1 cm thick.
                    scale=_message(
                        ts, "geometry_msgs/msg/Vector3", **dict(zip("xyz", (max(v, 0.01) for v in size), strict=True))
                    ),
                    color=_message(ts, "std_msgs/msg/ColorRGBA", r=rgb[0], g=rgb[1], b=rgb[2], a=0.5),
                    lifetime=lifetime,
                )
            )
            hypothesis = _message(ts, "vision_msgs/msg/ObjectHypothesis", class_id="object", score=float(s["score"]))
            result = _message(
                ts,
                "vision_msgs/msg/ObjectHypothesisWithPose",
                hypothesis=hypothesis,
                pose=_message(ts, "geometry_msgs/msg/PoseWithCovariance", pose=pose),
            )
            bbox = _message(
                ts,
                "vision_msgs/msg/BoundingBox3D",
                center=pose,
                size=_message(ts, "geometry_msgs/msg/Vector3", **dict(zip("xyz", size, strict=True))),
            )
            detections.append(
                _message(ts, "vision_msgs/msg/Detection3D", header=header, results=[result], bbox=bbox, id=str(label))
            )
        array = _message(ts, _MARKER_ARRAY, markers=markers)
        self._writer.write(self._conns[markers_topic], int(log_ns), self._serialize(array, _MARKER_ARRAY))
        dets = _message(ts, _DETECTIONS, header=header, detections=detections)
        self._writer.write(self._conns[detections_topic], int(log_ns), self._serialize(dets, _DETECTIONS))
        self.count += 1
