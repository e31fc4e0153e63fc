"""Recordings: PointCloud2 topics of ROS 1 bags, ROS 2 bags and MCAP files,
read and written with `rosbags` (pure Python; no ROS install needed)."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from .sources import FrameRef, FrameSource

__all__ = ["BagSource", "BagWriter", "pointcloud2_to_array", "write_bag"]

# sensor_msgs/PointField datatypes.
_DTYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}
_INTENSITY = ("intensity", "reflectance", "i")


def _rosbags() -> Any:
    try:
        import rosbags  # noqa: F401
    except ImportError:
        raise ImportError(
            "reading or writing ROS bags and MCAP files needs the 'rosbags' package: pip install 'ptseg-rs[bag]'"
        ) from None
    import rosbags.highlevel
    import rosbags.rosbag2
    import rosbags.typesys

    return rosbags


def pointcloud2_to_array(msg: Any, where: str = "PointCloud2") -> tuple[npt.NDArray[np.float32], int]:
    """The ``(N, 4)`` float32 x, y, z, intensity of a PointCloud2 message
    (intensity 0 when the cloud has none) and how many points were dropped
    for a NaN or infinite coordinate (unorganised drivers mark lost returns
    so). Honours ``point_step``, ``row_step``, field offsets and datatypes,
    and ``is_bigendian``; any other field is ignored."""
    fields = {f.name: f for f in msg.fields}
    missing = [c for c in "xyz" if c not in fields]
    if missing:
        raise ValueError(f"{where}: no field {', '.join(missing)} (fields: {', '.join(fields)})")
    order = ">" if msg.is_bigendian else "<"
    names, formats, offsets = [], [], []
    for name in ("x", "y", "z", *_INTENSITY):
        f = fields.get(name)
        if f is None or (name in _INTENSITY and "w" in names):
            continue
        if f.datatype not in _DTYPES:
            raise ValueError(f"{where}: field {name} has unknown datatype {f.datatype}")
        names.append(name if name in "xyz" else "w")
        formats.append(order + _DTYPES[f.datatype])
        offsets.append(f.offset)
    dtype = np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": msg.point_step})
    data = np.frombuffer(bytes(msg.data) if not isinstance(msg.data, np.ndarray) else msg.data, np.uint8)
    h, w, step, row = int(msg.height), int(msg.width), int(msg.point_step), int(msg.row_step)
    if row < w * step or len(data) < h * row:
        raise ValueError(f"{where}: {len(data)} bytes of data for {h} rows of {row} bytes ({w} points of {step})")
    # Rows may be padded past width * point_step: cut each row to its points.
    rows = data[: h * row].reshape(h, row)[:, : w * step]
    pts = np.ascontiguousarray(rows).reshape(-1).view(dtype)
    out = np.zeros((len(pts), 4), np.float32)
    for k, name in enumerate(("x", "y", "z", "w")):
        if name in names:
            out[:, k] = pts[name]
    finite = np.isfinite(out).all(axis=1)
    dropped = int(len(out) - finite.sum())
    return (np.ascontiguousarray(out[finite]) if dropped else out), dropped


@contextlib.contextmanager
def _open_bag(path: Path) -> Iterator[tuple[list[Any], Callable[..., Iterator[Any]], Callable[[bytes, str], Any]]]:
    """(connections, messages, deserialize) of a recording. ROS 2 bags
    (folders, ``.db3``, ``.mcap``) through the rosbag2 reader: `AnyReader`
    takes any path named ``*.bag`` for ROS 1, folders too."""
    rb = _rosbags()
    ts = _typestore()
    if path.is_file() and path.suffix.lower() == ".bag":
        with rb.highlevel.AnyReader([path], default_typestore=ts) as r:
            yield r.connections, r.messages, r.deserialize
        return
    with rb.rosbag2.Reader(path) as r:
        yield list(r.connections), r.messages, ts.deserialize_cdr


class BagSource(FrameSource):
    """The PointCloud2 messages of one topic of a recording, in log order;
    frame ``k`` has id ``f"{k:06d}"`` and its stamp in ``meta``. No labels."""

    kind = "bag"
    labelled = False

    def __init__(self, path: str | os.PathLike[str], topic: str | None = None) -> None:
        self.path = Path(path)
        with _open_bag(self.path) as (connections, _, _):
            clouds = {
                c.topic: c
                for c in connections
                if c.msgtype in ("sensor_msgs/msg/PointCloud2", "sensor_msgs/PointCloud2")
            }
            if topic is None:
                if len(clouds) != 1:
                    found = ", ".join(sorted(clouds)) or "none"
                    raise ValueError(f"{self.path}: PointCloud2 topics: {found}; pick one with --topic")
                topic = next(iter(clouds))
            if topic not in clouds:
                topics = ", ".join(f"{c.topic} ({c.msgtype})" for c in connections)
                raise ValueError(f"{self.path}: no PointCloud2 topic {topic!r} (topics: {topics})")
            self.count = sum(c.msgcount for c in connections if c.topic == topic)
        self.topic = topic
        super().__init__(f"{self.path}#{topic}")

    def __len__(self) -> int:
        return self.count

    def __iter__(self) -> Iterator[FrameRef]:
        with _open_bag(self.path) as (connections, messages, deserialize):
            conns = [c for c in connections if c.topic == self.topic]
            for k, (conn, stamp, raw) in enumerate(messages(connections=conns)):
                where = f"{self.path}#{self.topic}@{k}"
                msg = deserialize(raw, conn.msgtype)
                points, dropped = pointcloud2_to_array(msg, where)
                meta = {"stamp_ns": int(stamp), "frame_id": msg.header.frame_id, "dropped_nonfinite": dropped}
                yield FrameRef(f"{k:06d}", where, points=points, meta=meta)


def _typestore() -> Any:
    rb = _rosbags()
    return rb.typesys.get_typestore(rb.typesys.Stores.ROS2_HUMBLE)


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
            raise ValueError(f"storage {storage!r}: expected 'sqlite3' or 'mcap'")
        if Path(path).exists():
            raise FileExistsError(f"{path}: exists already; a bag is written to a new folder")
        self.path, self.topic, self.frame_id = Path(path), topic, frame_id
        self.period_ns, self.start_ns, self.count = period_ns, start_ns, 0
        self._ts = _typestore()
        self._msg_t = self._ts.types["sensor_msgs/msg/PointCloud2"]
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
            raise ValueError(f"{self.path}: message {self.count}: expected (N, 3) or (N, 4+) points, got {a.shape}")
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
