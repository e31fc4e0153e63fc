"""Frame sources: whole datasets and recordings as lazy streams of frames.

A source yields small `FrameRef` records (an id and where the frame's bytes
live); `FrameRef.load` reads one frame when a worker gets to it, so a run
holds a bounded number of clouds whatever the dataset's size. Recordings
(ROS 1 / ROS 2 bags, MCAP) are read sequentially by the driver, so their
refs carry the decoded points inline.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from .. import _ptseg_rs as core

__all__ = [
    "BAG_SUFFIXES",
    "CLOUD_SUFFIXES",
    "RAW_SUFFIXES",
    "FrameRef",
    "FrameSource",
    "LoadedFrame",
    "open_source",
]

CLOUD_SUFFIXES = (".bin", ".npy")
RAW_SUFFIXES = (".bin", ".npy", ".pcd", ".ply", ".las", ".laz")
BAG_SUFFIXES = (".bag", ".mcap", ".db3")


@dataclass(frozen=True, eq=False)
class FrameRef:
    """Where one frame lives. Small and picklable: this is what travels to
    workers. Exactly one of ``velodyne`` (a cloud file), ``tracking`` (root,
    sequence, frame number) and ``points`` (decoded from a recording) is set.
    """

    id: str
    #: Human-readable origin for messages (a path, or ``bag#topic@index``).
    origin: str
    velodyne: str | None = None
    label: str | None = None
    calib: str | None = None
    tracking: tuple[str, str, int] | None = None
    points: npt.NDArray[np.float32] | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    def input_files(self, truth: bool) -> list[str]:
        """The files this frame is read from (labels and calib with `truth`)."""
        if self.tracking is not None:
            root, seq, _ = self.tracking
            files = [self.velodyne or ""]
            if truth:
                files += [os.path.join(root, "label_02", f"{seq}.txt"), os.path.join(root, "calib", f"{seq}.txt")]
            return [f for f in files if f and os.path.isfile(f)]
        files = [self.velodyne] if self.velodyne else []
        if truth:
            files += [f for f in (self.label, self.calib) if f]
        return [f for f in files if os.path.isfile(f)]

    def digest(self, truth: bool = False) -> str:
        """sha256 of the frame's input content (the cloud's bytes; with
        `truth`, its labels and calib too), so a re-run can tell a finished
        frame from one whose input changed under the same name."""
        h = hashlib.sha256()
        if self.points is not None:
            h.update(b"points")
            h.update(np.ascontiguousarray(self.points, dtype="<f4").tobytes())
        for f in self.input_files(truth):
            h.update(os.path.basename(f).encode())
            with open(f, "rb") as fh:
                for block in iter(lambda: fh.read(1 << 20), b""):
                    h.update(block)
        return h.hexdigest()

    def load(self, truth: bool = False) -> LoadedFrame:
        """Reads the frame; with `truth`, its labels and calib as well (an
        error naming the frame when it has none)."""
        labels = calib = None
        if self.tracking is not None:
            root, seq, number = self.tracking
            frame = _tracking_dataset(root, seq)[number]
            points = frame.points
            if truth:
                if frame.labels is None:
                    raise ValueError(f"frame {self.id} ({self.origin}): sequence {seq} has no label_02 file")
                labels, calib = frame.labels, frame.calib
            return LoadedFrame(self.id, self.origin, points, labels, calib, dict(self.meta))
        if self.points is not None:
            points = self.points
        elif self.velodyne is not None:
            points = _read_cloud(Path(self.velodyne))
        else:
            raise ValueError(f"frame {self.id}: no points and no file")
        if truth:
            if not self.label or not os.path.isfile(self.label):
                raise ValueError(f"frame {self.id} ({self.origin}): no label file {self.label or '(none)'}")
            if not self.calib or not os.path.isfile(self.calib):
                raise ValueError(f"frame {self.id} ({self.origin}): no calib file {self.calib or '(none)'}")
            labels, calib = core.read_label(self.label), core.read_calib(self.calib)
        return LoadedFrame(self.id, self.origin, points, labels, calib, dict(self.meta))


@dataclass
class LoadedFrame:
    """One frame in memory; the same face as `ptseg_rs.Frame` (``id``,
    ``points``, ``labels``, ``calib``, ``ground_truth()``)."""

    id: str
    origin: str
    points: npt.NDArray[np.float32]
    labels: list[core.Label] | None
    calib: core.Calib | None
    meta: dict[str, Any]

    def ground_truth(self) -> core.GroundTruth:
        """`ptseg_rs.ground_truth` of the frame (labels and calib needed)."""
        if self.labels is None or self.calib is None:
            raise ValueError(f"frame {self.id} ({self.origin}): no labels or calib for ground truth")
        return core.ground_truth(self.points, self.labels, self.calib)


def _read_cloud(path: Path) -> npt.NDArray[np.float32]:
    suffix = path.suffix.lower()
    if suffix == ".bin":
        return core.read_bin(path)
    if suffix == ".npy":
        return np.load(path)
    return core.read_points(path)


@lru_cache(maxsize=4)
def _tracking_dataset(root: str, sequence: str) -> core.KittiTrackingDataset:
    # A worker serves many frames of one sequence: open (and parse its label
    # file) once per process, not once per frame.
    return core.KittiTrackingDataset(root, sequence)


class FrameSource:
    """A lazily read sequence of `FrameRef`. ``labelled`` says whether frames
    have labels and calib (what `ptseg eval` needs); ``len()`` is known up
    front for every kind."""

    kind: str = ""
    labelled: bool = False

    def __init__(self, description: str) -> None:
        self.description = description

    def __iter__(self) -> Iterator[FrameRef]:
        raise NotImplementedError

    def __len__(self) -> int:
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.description!r}, frames={len(self)})"


class KittiObjectSource(FrameSource):
    """A KITTI object folder (``velodyne/``, ``calib/``, ``label_2/``),
    optionally restricted by a split file or a list of ids."""

    kind = "kitti"

    def __init__(self, root: str | os.PathLike[str], split: str | os.PathLike[str] | Sequence[str] | None = None):
        root = Path(root)
        # The Rust dataset validates the split (ids without a scan are errors
        # naming the split file and line); only its id list is kept.
        split_arg = os.fspath(split) if isinstance(split, (str, os.PathLike)) else split
        ds = core.KittiDataset(root, split=split_arg)
        self.root, self.ids, self.labelled = root, list(ds.ids), bool(ds.labelled)
        where = f"{root} (split {split_arg})" if isinstance(split_arg, str) else str(root)
        super().__init__(where)

    def __len__(self) -> int:
        return len(self.ids)

    def __iter__(self) -> Iterator[FrameRef]:
        for i in self.ids:
            velo = self.root / "velodyne" / f"{i}.bin"
            yield FrameRef(
                i,
                str(velo),
                velodyne=str(velo),
                label=str(self.root / "label_2" / f"{i}.txt") if self.labelled else None,
                calib=str(self.root / "calib" / f"{i}.txt"),
            )


class KittiTrackingSource(FrameSource):
    """One sequence of a KITTI tracking folder (``velodyne/SSSS/``,
    ``label_02/SSSS.txt``, ``calib/SSSS.txt``)."""

    kind = "tracking"

    def __init__(self, root: str | os.PathLike[str], sequence: str | int | None = None) -> None:
        root = Path(root)
        if sequence is None:
            seqs = tracking_sequences(root)
            if len(seqs) != 1:
                raise ValueError(f"{root}: tracking folder with sequences {seqs}: pick one with --sequence")
            sequence = seqs[0]
        ds = _tracking_dataset(str(root), str(sequence))
        self.root, self.sequence, self.frames, self.labelled = root, ds.sequence, list(ds.frames), ds.labelled
        folder = root / "velodyne" / self.sequence
        self._files = {int(p.stem): p for p in folder.glob("*.bin")}
        super().__init__(f"{root} (sequence {self.sequence})")

    def __len__(self) -> int:
        return len(self.frames)

    def __iter__(self) -> Iterator[FrameRef]:
        for f in self.frames:
            velo = self._files[f]
            yield FrameRef(
                f"{self.sequence}_{velo.stem}",
                str(velo),
                velodyne=str(velo),
                tracking=(str(self.root), self.sequence, f),
            )


def tracking_sequences(root: Path) -> list[str]:
    """The sequence folders under ``root/velodyne`` (tracking layout)."""
    velo = root / "velodyne"
    return sorted(p.name for p in velo.iterdir() if p.is_dir()) if velo.is_dir() else []


class CloudFilesSource(FrameSource):
    """Cloud files (``.bin``, ``.npy``; with ``raw``, also ``.pcd``, ``.ply``,
    ``.las``, ``.laz``) given one by one or as folders of them; the frame id
    is the file's stem. No labels."""

    kind = "files"

    def __init__(self, inputs: Sequence[str | os.PathLike[str]], suffixes: Sequence[str] = CLOUD_SUFFIXES) -> None:
        paths: list[Path] = []
        for item in inputs:
            p = Path(item)
            if p.is_dir():
                paths += sorted(q for q in p.iterdir() if q.suffix.lower() in suffixes and q.is_file())
            elif p.exists():
                paths.append(p)
            else:
                raise FileNotFoundError(f"{p}: no such file or folder")
        if not paths:
            raise ValueError(f"no {' or '.join(suffixes)} input found in {', '.join(map(str, inputs))}")
        seen: dict[str, Path] = {}
        for p in paths:
            if p.stem in seen:
                raise ValueError(f"{p} and {seen[p.stem]} have the same frame id {p.stem!r} (outputs would clash)")
            seen[p.stem] = p
        self.paths = paths
        super().__init__(", ".join(map(str, inputs)))

    def __len__(self) -> int:
        return len(self.paths)

    def __iter__(self) -> Iterator[FrameRef]:
        for p in self.paths:
            yield FrameRef(p.stem, str(p), velodyne=str(p))


def is_bag(path: Path) -> bool:
    """A ROS 1 bag, an MCAP file, or a ROS 2 bag folder (``metadata.yaml``)."""
    if path.is_dir():
        return (path / "metadata.yaml").is_file()
    return path.suffix.lower() in BAG_SUFFIXES


def open_source(
    inputs: str | os.PathLike[str] | Sequence[str | os.PathLike[str]],
    *,
    split: str | os.PathLike[str] | Sequence[str] | None = None,
    sequence: str | int | None = None,
    topic: str | None = None,
    suffixes: Sequence[str] = CLOUD_SUFFIXES,
) -> FrameSource:
    """The frame source an input names:

    - a ROS 1 ``.bag``, an ``.mcap`` file or a ROS 2 bag folder: its
      PointCloud2 ``topic`` (the only one when not given);
    - a KITTI object folder (``velodyne/`` inside), optionally with ``split``
      (a split file or a list of ids);
    - a KITTI tracking folder (``velodyne/SSSS/``) with ``sequence`` (the only
      one when not given);
    - a split file (``.txt``) whose KITTI folder is beside it (its parent, or
      ``training/`` in it or in the folder above);
    - else cloud files and folders of them (several inputs allowed).
    """
    items = [inputs] if isinstance(inputs, (str, os.PathLike)) else list(inputs)
    if not items:
        raise ValueError("no input given")
    if len(items) == 1:
        p = Path(items[0])
        if is_bag(p) and p.exists():
            from .bags import BagSource

            return BagSource(p, topic)
        if p.is_file() and p.suffix.lower() == ".txt":
            if split is not None:
                raise ValueError(f"{p}: a split file as input and --split {split} too: give one")
            for root in (p.parent, p.parent / "training", p.parent.parent / "training"):
                if (root / "velodyne").is_dir():
                    return KittiObjectSource(root, p)
            raise ValueError(f"split file {p}: no KITTI folder (velodyne/) beside it; give the folder and --split {p}")
        if p.is_dir() and (p / "velodyne").is_dir():
            if tracking_sequences(p) and not any((p / "velodyne").glob("*.bin")):
                return KittiTrackingSource(p, sequence)
            if sequence is not None:
                raise ValueError(f"{p}: --sequence {sequence} given, but this is a KITTI object folder")
            return KittiObjectSource(p, split)
    if split is not None:
        raise ValueError(f"--split needs a KITTI object folder (velodyne/ inside), got {', '.join(map(str, items))}")
    return CloudFilesSource(items, suffixes)
