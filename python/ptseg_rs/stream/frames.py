"""What a source yields: `FrameRef` (where a frame lives, small enough to
send to a worker), `LoadedFrame` (the frame in memory) and the
`FrameSource` base class every source derives from."""

from __future__ import annotations

import hashlib
import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from .. import _ptseg_rs as core
from .._ptseg_rs import InvalidArgumentError, ParseError

__all__ = ["FrameRef", "FrameSource", "LoadedFrame"]


@dataclass(frozen=True, eq=False)
class FrameRef:
    """Where one frame lives. Small and picklable: this is what travels to
    workers. Exactly one of ``velodyne`` (a cloud file), ``tracking`` (root,
    sequence, frame number) and ``points`` (decoded from a recording) is set,
    unless ``error`` says why the frame could not be read (a damaged message
    of a recording): the runner then reports it as failed without running
    it, and `load` raises that error. ``semantic`` is the frame's per-point
    label file in the SemanticKITTI layout (``labels/NNNNNN.label``), its
    ground truth in place of ``label`` and ``calib``.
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
    error: str | None = None
    semantic: str | None = None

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
            files += [f for f in (self.label, self.calib, self.semantic) if f]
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
        if self.error is not None:
            raise ParseError(self.error)
        labels = calib = None
        if self.tracking is not None:
            root, seq, number = self.tracking
            frame = tracking_dataset(root, seq)[number]
            points = frame.points
            if truth:
                if frame.labels is None:
                    raise InvalidArgumentError(f"frame {self.id} ({self.origin}): sequence {seq} has no label_02 file")
                labels, calib = frame.labels, frame.calib
            return LoadedFrame(self.id, self.origin, points, labels, calib, dict(self.meta))
        if self.points is not None:
            points = self.points
        elif self.velodyne is not None:
            points = read_cloud(Path(self.velodyne))
        else:
            raise InvalidArgumentError(f"frame {self.id}: no points and no file")
        if truth and self.semantic is not None:
            if not os.path.isfile(self.semantic):
                raise InvalidArgumentError(f"frame {self.id} ({self.origin}): no label file {self.semantic}")
            instances = core.read_semantic_label(self.semantic, len(points))
            return LoadedFrame(self.id, self.origin, points, None, None, dict(self.meta), instances)
        if truth:
            if not self.label or not os.path.isfile(self.label):
                raise InvalidArgumentError(f"frame {self.id} ({self.origin}): no label file {self.label or '(none)'}")
            if not self.calib or not os.path.isfile(self.calib):
                raise InvalidArgumentError(f"frame {self.id} ({self.origin}): no calib file {self.calib or '(none)'}")
            labels, calib = core.read_label(self.label), core.read_calib(self.calib)
        return LoadedFrame(self.id, self.origin, points, labels, calib, dict(self.meta))


@dataclass
class LoadedFrame:
    """One frame in memory; the same face as `ptseg_rs.Frame` (``id``,
    ``points``, ``labels``, ``calib``, ``ground_truth()``). ``instances``
    holds the per-point SemanticKITTI labels of a frame read with them."""

    id: str
    origin: str
    points: npt.NDArray[np.float32]
    labels: list[core.Label] | None
    calib: core.Calib | None
    meta: dict[str, Any]
    instances: npt.NDArray[np.uint32] | None = None

    def ground_truth(self) -> core.GroundTruth:
        """`ptseg_rs.ground_truth` of the frame (labels and calib needed)."""
        if self.labels is None or self.calib is None:
            raise InvalidArgumentError(f"frame {self.id} ({self.origin}): no labels or calib for ground truth")
        return core.ground_truth(self.points, self.labels, self.calib)

    def sweep_truth(
        self, floor: float = core.FLOOR_HEIGHT, min_points: int = core.MIN_TRIMMED_POINTS
    ) -> core.SweepTruth:
        """`ptseg_rs.sweep_truth` of the frame: its per-point instances when
        it has them, else its boxes (labels and calib needed)."""
        if self.instances is not None:
            return core.sweep_truth(self.points, instances=self.instances, floor=floor, min_points=min_points)
        if self.labels is None or self.calib is None:
            raise InvalidArgumentError(f"frame {self.id} ({self.origin}): no labels or calib for ground truth")
        return core.sweep_truth(self.points, boxes=self.labels, calib=self.calib, floor=floor, min_points=min_points)


def load_npy(path: str | os.PathLike[str]) -> npt.NDArray[Any]:
    """`numpy.load` of a plain array (no pickles), its errors as
    `ParseError` naming the file."""
    try:
        return np.load(path, allow_pickle=False)
    except (ValueError, EOFError) as e:
        raise ParseError(f"{path}: not a readable .npy array ({e})") from None


def read_cloud(path: Path) -> npt.NDArray[np.float32]:
    """A cloud file as ptseg reads it: `.bin` and `.npy` as stored, every
    other format through `read_points`."""
    suffix = path.suffix.lower()
    if suffix == ".bin":
        return core.read_bin(path)
    if suffix == ".npy":
        return load_npy(path)
    return core.read_points(path)


@lru_cache(maxsize=4)
def tracking_dataset(root: str, sequence: str) -> core.KittiTrackingDataset:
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
