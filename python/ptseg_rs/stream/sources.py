"""Frame sources: whole datasets and recordings as lazy streams of frames.

A source yields small `FrameRef` records (an id and where the frame's bytes
live); `FrameRef.load` reads one frame when a worker gets to it, so a run
holds a bounded number of clouds whatever the dataset's size. Recordings
(ROS 1 / ROS 2 bags, MCAP) are read sequentially by the driver, so their
refs carry the decoded points inline.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from pathlib import Path

from .. import _ptseg_rs as core
from .._ptseg_rs import InvalidArgumentError
from .bags import BagSource
from .frames import FrameRef, FrameSource, tracking_dataset

__all__ = [
    "BAG_SUFFIXES",
    "CLOUD_SUFFIXES",
    "RAW_SUFFIXES",
    "CloudFilesSource",
    "KittiObjectSource",
    "KittiTrackingSource",
    "SemanticKittiSource",
    "open_source",
]

CLOUD_SUFFIXES = (".bin", ".npy")
RAW_SUFFIXES = (".bin", ".npy", ".pcd", ".ply", ".las", ".laz")
BAG_SUFFIXES = (".bag", ".mcap", ".db3")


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
                raise InvalidArgumentError(f"{root}: tracking folder with sequences {seqs}: pick one with --sequence")
            sequence = seqs[0]
        ds = tracking_dataset(str(root), str(sequence))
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


class SemanticKittiSource(FrameSource):
    """A folder in the SemanticKITTI layout (one sequence's folder):
    ``velodyne/NNNNNN.bin`` scans and, when labelled, ``labels/NNNNNN.label``
    per-point labels (uint32: class in the lower 16 bits, instance id in the
    upper 16), optionally restricted by a split file or a list of ids.
    Frames are the scans; a frame whose label file is missing, of the wrong
    length or with unknown class ids fails on its own when it is loaded."""

    kind = "semantic"

    def __init__(self, root: str | os.PathLike[str], split: str | os.PathLike[str] | Sequence[str] | None = None):
        root = Path(root)
        velo = root / "velodyne"
        if not velo.is_dir():
            raise FileNotFoundError(f"{root}: no velodyne/ folder (SemanticKITTI layout: velodyne/, labels/)")
        ids = sorted(p.stem for p in velo.glob("*.bin") if p.is_file())
        where = str(root)
        if split is not None:
            if isinstance(split, (str, os.PathLike)):
                lines = Path(split).read_text().splitlines()
                wanted = [line.strip() for line in lines if line.strip()]
                where = f"{root} (split {os.fspath(split)})"
            else:
                wanted = list(split)
            known = set(ids)
            missing = [i for i in wanted if i not in known]
            if missing:
                raise InvalidArgumentError(f"{where}: split ids without a scan in {velo}: {missing[:10]}")
            ids = wanted
        if not ids:
            raise InvalidArgumentError(f"{velo}: no .bin scans")
        self.root, self.ids, self.labelled = root, ids, (root / "labels").is_dir()
        super().__init__(where)

    def __len__(self) -> int:
        return len(self.ids)

    def __iter__(self) -> Iterator[FrameRef]:
        for i in self.ids:
            velo = self.root / "velodyne" / f"{i}.bin"
            semantic = str(self.root / "labels" / f"{i}.label") if self.labelled else None
            yield FrameRef(i, str(velo), velodyne=str(velo), semantic=semantic)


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
            raise InvalidArgumentError(f"no {' or '.join(suffixes)} input found in {', '.join(map(str, inputs))}")
        seen: dict[str, Path] = {}
        for p in paths:
            if p.stem in seen:
                raise InvalidArgumentError(
                    f"{p} and {seen[p.stem]} have the same frame id {p.stem!r} (outputs would clash)"
                )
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
    instances: bool | None = None,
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
    - a folder in the SemanticKITTI layout (``velodyne/`` and ``labels/``
      inside, no ``label_2/``), optionally with ``split``; with
      ``instances=True`` any folder with ``velodyne/`` is read so (its
      ``labels/`` as the ground truth, even beside ``label_2/``), with
      ``instances=False`` never;
    - else cloud files and folders of them (several inputs allowed).
    """
    items = [inputs] if isinstance(inputs, (str, os.PathLike)) else list(inputs)
    if not items:
        raise InvalidArgumentError("no input given")
    if len(items) == 1:
        p = Path(items[0])
        if is_bag(p) and p.exists():
            return BagSource(p, topic)
        if p.is_file() and p.suffix.lower() == ".txt":
            if split is not None:
                raise InvalidArgumentError(f"{p}: a split file as input and --split {split} too: give one")
            for root in (p.parent, p.parent / "training", p.parent.parent / "training"):
                if (root / "velodyne").is_dir():
                    return KittiObjectSource(root, p)
            raise InvalidArgumentError(
                f"split file {p}: no KITTI folder (velodyne/) beside it; give the folder and --split {p}"
            )
        if p.is_dir() and (p / "velodyne").is_dir():
            semantic = (p / "labels").is_dir() and not (p / "label_2").is_dir()
            if instances or (instances is None and semantic):
                if sequence is not None:
                    raise InvalidArgumentError(f"{p}: --sequence {sequence} given, but this is a SemanticKITTI folder")
                return SemanticKittiSource(p, split)
            if tracking_sequences(p) and not any((p / "velodyne").glob("*.bin")):
                return KittiTrackingSource(p, sequence)
            if sequence is not None:
                raise InvalidArgumentError(f"{p}: --sequence {sequence} given, but this is a KITTI object folder")
            return KittiObjectSource(p, split)
    if split is not None:
        raise InvalidArgumentError(
            f"--split needs a KITTI object folder (velodyne/ inside), got {', '.join(map(str, items))}"
        )
    return CloudFilesSource(items, suffixes)
