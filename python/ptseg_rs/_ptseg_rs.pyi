"""Type stubs for the compiled core `ptseg_rs._ptseg_rs`."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from os import PathLike
from pathlib import Path
from typing import Any, Literal, TypedDict, final, overload

import numpy as np
import numpy.typing as npt
from typing_extensions import Unpack

__version__: str

class PtsegError(Exception):
    """Base class of the errors ptseg_rs raises."""

class ParseError(PtsegError, ValueError):
    """A file's content is malformed; file and line are in the message (also a ValueError)."""

class InvalidArgumentError(PtsegError, ValueError):
    """An argument is outside what the function accepts (also a ValueError)."""

class NonFiniteError(InvalidArgumentError):
    """A point cloud holds a NaN or infinite coordinate."""

class ScorerError(PtsegError):
    """An objectness scorer failed or broke its contract."""

class ModelError(PtsegError):
    """An objectness model could not be loaded or has the wrong shape."""

class InternalError(PtsegError):
    """A bug in ptseg_rs: a Rust panic caught at the boundary. Please report it with the message."""

def num_threads() -> int:
    """Number of worker threads Rust work uses (`PTSEG_NUM_THREADS` caps it)."""

def _after_fork_in_child() -> None: ...
def _panic_for_tests(site: str) -> None:
    """Panics on purpose ("here", "detached" or "pool"), for the tests of
    the panic boundary: raises InternalError. Not part of the API."""

# --- KITTI I/O and ground truth ---------------------------------------------

# Imported here rather than at the top so that each section merges on its own.

_Path = str | PathLike[str]

def read_bin(path: _Path) -> npt.NDArray[np.float32]:
    """Read a velodyne `.bin` scan (little-endian float32 x, y, z, reflectance).

    Returns an ``(N, 4)`` float32, C-contiguous array that owns the buffer the
    file was read into (no copy is made). The GIL is released while reading.

    Raises:
        FileNotFoundError: the file does not exist.
        ParseError: the size is not a multiple of 16 bytes (the message gives
            the file and the size); a cloud is never silently truncated.
        NonFiniteError: a value is NaN or infinite (file and point index in
            the message).
    """

def read_bin_bytes(data: bytes) -> npt.NDArray[np.float32]:
    """Read a scan from the bytes of a `.bin` file; errors as `read_bin`,
    with ``<buffer>`` in place of the file name."""

def write_bin(path: _Path, points: npt.ArrayLike) -> None:
    """Write an ``(N, 3)`` or ``(N, 4+)`` array as a `.bin` scan.

    Values are stored as float32 (reflectance 0 for ``(N, 3)``); a scan read
    with `read_bin` is written back byte-identically. The file is written to
    a temporary name and renamed, so it is never half-written.

    Raises:
        InvalidArgumentError: wrong shape or not a float array.
        NonFiniteError: a NaN or infinite value.
        OSError: the file cannot be written.
    """

@final
class Label:
    """One object of a KITTI label file.

    Geometry is in rectified camera coordinates (x right, y down, z forward):
    ``location`` is the bottom centre of the 3D box, ``dimensions`` are
    (height, width, length) in metres, ``rotation_y`` the yaw about the camera
    y axis. Setting a non-finite value raises `InvalidArgumentError`.
    Labels compare equal when every field is equal.
    """

    type: str
    """Class name: Car, Van, Truck, Pedestrian, Person_sitting, Cyclist, Tram, Misc or DontCare."""
    truncated: float
    """Truncation in [0, 1] (object files) or level 0/1/2 (tracking files); -1 for DontCare."""
    occluded: int
    """Occlusion level 0 (visible) .. 3 (unknown); -1 for DontCare."""
    alpha: float
    """Observation angle in [-pi, pi]."""
    bbox: tuple[float, float, float, float]
    """2D box in the left colour image: left, top, right, bottom (pixels)."""
    dimensions: tuple[float, float, float]
    """3D box size: height, width, length (metres)."""
    location: tuple[float, float, float]
    """Bottom centre of the 3D box in rectified camera coordinates (metres)."""
    rotation_y: float
    """Rotation about the camera y axis, in [-pi, pi]."""
    score: float | None
    """Detection confidence (16th field of result files); None in ground truth."""
    track_id: int | None
    """Track id in tracking labels (-1 for DontCare there); None in object labels."""
    @property
    def is_dontcare(self) -> bool:
        """True for DontCare regions: no 3D box, not an object; ground truth skips them."""

    def __new__(
        cls,
        type: str,
        truncated: float = 0.0,
        occluded: int = 0,
        alpha: float = 0.0,
        bbox: Sequence[float] = (0.0, 0.0, 0.0, 0.0),
        dimensions: Sequence[float] = (0.0, 0.0, 0.0),
        location: Sequence[float] = (0.0, 0.0, 0.0),
        rotation_y: float = 0.0,
        score: float | None = None,
        track_id: int | None = None,
    ) -> Label: ...
    def to_line(self) -> str:
        """The label as one line of a `label_2` file (no newline), in KITTI's formatting."""

def read_label(path: _Path) -> list[Label]:
    """Read a `label_2` file: 15 fields a line, 16 with a score. DontCare lines are kept.

    Raises:
        FileNotFoundError: the file does not exist.
        ParseError: a line has another field count, or a field is not a
            (finite) number; the message starts with ``file:line:``.
    """

def write_label(path: _Path, labels: Sequence[Label]) -> None:
    """Write a `label_2` file atomically, in KITTI's formatting (``%.2f``,
    DontCare placeholders as integers); values that need more digits are
    written exactly, so `read_label` gives the same labels back."""

def read_tracking_label(path: _Path) -> list[tuple[int, Label]]:
    """Read a tracking `label_02/SSSS.txt` file as ``(frame, label)`` pairs in
    file order; each line is ``frame track_id`` then the 15 object fields.
    Errors as `read_label`."""

def write_tracking_label(path: _Path, labels: Sequence[tuple[int, Label]]) -> None:
    """Write a tracking label file atomically, in KITTI's formatting (``%f``)."""

@final
class Calib:
    """A frame's (or tracking sequence's) calibration; matrices are float64 copies."""

    @property
    def P0(self) -> npt.NDArray[np.float64]:
        """Camera 0 projection, (3, 4)."""
    @property
    def P1(self) -> npt.NDArray[np.float64]:
        """Camera 1 projection, (3, 4)."""
    @property
    def P2(self) -> npt.NDArray[np.float64]:
        """Camera 2 (left colour) projection, (3, 4)."""
    @property
    def P3(self) -> npt.NDArray[np.float64]:
        """Camera 3 projection, (3, 4)."""
    @property
    def R0_rect(self) -> npt.NDArray[np.float64]:
        """Rectifying rotation, (3, 3) (``R_rect`` in tracking files)."""
    @property
    def Tr_velo_to_cam(self) -> npt.NDArray[np.float64]:
        """Velodyne to camera 0, (3, 4) (``Tr_velo_cam`` in tracking files)."""
    @property
    def Tr_imu_to_velo(self) -> npt.NDArray[np.float64]:
        """IMU to velodyne, (3, 4) (``Tr_imu_velo`` in tracking files)."""
    @property
    def layout(self) -> Literal["object", "tracking"]:
        """Which key names the file used; `write_calib` writes the same."""
    @property
    def velo_to_rect_matrix(self) -> npt.NDArray[np.float64]:
        """``R0_rect @ Tr_velo_to_cam`` as a homogeneous (4, 4) matrix."""
    def velo_to_rect(self, points: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Velodyne points ``(N, 3)`` or ``(N, 4+)`` to rectified camera
        coordinates, ``(N, 3)`` float64, computed in float64."""
    def __eq__(self, other: object) -> bool: ...

def read_calib(path: _Path) -> Calib:
    """Read a calib file: P0-P3, R0_rect, Tr_velo_to_cam, Tr_imu_to_velo, or
    the tracking names (R_rect, Tr_velo_cam, Tr_imu_velo, no colon).

    Raises:
        FileNotFoundError: the file does not exist.
        ParseError: a key is missing (file and key in the message), repeated,
            or has the wrong number of values or a non-number (file:line).
    """

def write_calib(path: _Path, calib: Calib) -> None:
    """Write a calib file atomically in its layout (``%.12e``, as KITTI does)."""

@final
class GroundTruth:
    """Points inside each 3D box, as the paper evaluates.

    Points are moved into rectified camera coordinates with ``R0_rect @
    Tr_velo_to_cam`` and into each box's frame (translate by ``location``,
    rotate by ``-rotation_y`` about y); a point is inside when
    ``|x| <= l/2``, ``|z| <= w/2`` and ``-h <= y <= 0``, all in float64.
    Boxes are the labels that are not DontCare, in label order. Array
    attributes are new arrays on every access.
    """

    @property
    def boxes(self) -> list[Label]:
        """The boxes (DontCare removed), in label order."""
    @property
    def label_index(self) -> npt.NDArray[np.uint32]:
        """For each box, its position in the labels passed in."""
    @property
    def box_points(self) -> list[npt.NDArray[np.uint32]]:
        """For each box, the ascending indices of the points inside it."""
    @property
    def point_instance(self) -> npt.NDArray[np.int32]:
        """For each point, its box index or -1 for background; a point inside
        several boxes gets the lowest box index (see `shared`)."""
    @property
    def shared(self) -> npt.NDArray[np.uint32]:
        """Ascending indices of the points inside two or more boxes."""
    @property
    def overlapping(self) -> npt.NDArray[np.bool_]:
        """For each box, whether it shares points with another box."""
    @property
    def empty(self) -> npt.NDArray[np.bool_]:
        """For each box, whether it holds no point."""
    @property
    def evaluable(self) -> list[int]:
        """Boxes the paper protocol evaluates: not empty and not overlapping."""
    @property
    def num_points(self) -> int:
        """Points in the cloud this ground truth describes."""
    @property
    def num_boxes(self) -> int:
        """Number of boxes (also ``len()``)."""
    @property
    def num_foreground(self) -> int:
        """Points inside at least one box."""
    @property
    def points(self) -> npt.NDArray[np.float32]:
        """The ``(N, 4)`` cloud this ground truth describes (a copy)."""
    def foreground(self) -> tuple[npt.NDArray[np.float32], GroundTruth, npt.NDArray[np.uint32]]:
        """The points inside any box (original order), their ground truth
        (box indices into the foreground cloud) and, per foreground point,
        its index in the original cloud."""
    def __len__(self) -> int: ...

def ground_truth(points: npt.ArrayLike, labels: Sequence[Label], calib: Calib) -> GroundTruth:
    """Ground truth of a velodyne cloud ``(N, 3)`` or ``(N, 4+)`` for `labels`.

    The points are copied as float32; the work runs with the GIL released.

    Raises:
        InvalidArgumentError: `points` has the wrong shape.
        NonFiniteError: `points` holds a NaN or infinity.
    """

@final
class Frame:
    """One frame of a `KittiDataset` or `KittiTrackingDataset`."""

    @property
    def id(self) -> str:
        """Frame id as in the file name, e.g. ``"000001"``."""
    @property
    def points(self) -> npt.NDArray[np.float32]:
        """The ``(N, 4)`` float32 scan."""
    @property
    def labels(self) -> list[Label] | None:
        """The labels (with track ids in tracking data); None without labels."""
    @property
    def calib(self) -> Calib:
        """The calibration."""
    def ground_truth(self) -> GroundTruth:
        """`ground_truth` of this frame; `InvalidArgumentError` without labels."""

@final
class KittiDataset:
    """An object-detection folder (``training/`` or ``testing/``):
    ``velodyne/NNNNNN.bin``, ``calib/NNNNNN.txt`` and, when labelled,
    ``label_2/NNNNNN.txt``. Frames are read when asked for.

    ``split`` is a split file (one id per line, e.g. ``val.txt``) or a list
    of ids; without it, every scan in ``velodyne/`` in id order. Ids without
    a scan are rejected here (`ParseError` naming the split file and line,
    or `InvalidArgumentError` for a list). Indexing takes a frame id (str)
    or a position (int, negative from the end).
    """

    def __new__(cls, root: _Path, split: _Path | Sequence[str] | None = None) -> KittiDataset: ...
    @property
    def root(self) -> Path:
        """The folder."""
    @property
    def ids(self) -> list[str]:
        """Frame ids in iteration order."""
    @property
    def labelled(self) -> bool:
        """True when the folder has ``label_2/``."""
    def __len__(self) -> int: ...
    def __contains__(self, id: str) -> bool: ...
    def __getitem__(self, key: str | int) -> Frame: ...
    def __iter__(self) -> Iterator[Frame]: ...

@final
class KittiTrackingDataset:
    """One sequence of a tracking folder: ``velodyne/SSSS/NNNNNN.bin``,
    ``label_02/SSSS.txt`` (optional) and ``calib/SSSS.txt`` (tracking key
    names). Calib and labels are read on opening, scans per frame.
    Indexing takes a frame number; a frame without objects has ``[]`` labels.
    """

    def __new__(cls, root: _Path, sequence: str | int) -> KittiTrackingDataset: ...
    @property
    def root(self) -> Path:
        """The folder."""
    @property
    def sequence(self) -> str:
        """The sequence id, e.g. ``"0001"``."""
    @property
    def frames(self) -> list[int]:
        """Frame numbers with a scan, ascending."""
    @property
    def calib(self) -> Calib:
        """The sequence's calibration."""
    @property
    def labelled(self) -> bool:
        """True when the sequence has a label file."""
    def __len__(self) -> int: ...
    def __getitem__(self, frame: int) -> Frame: ...
    def __iter__(self) -> Iterator[Frame]: ...

# --- Euclidean-clustering hierarchy -----------------------------------------

@final
class Hierarchy:
    """A Euclidean-clustering hierarchy over a point cloud: a forest of nested
    segments, one level per threshold in ``eps``.

    Node ``k`` covers the points ``order[starts[k]:ends[k]]``; its children
    split that range into consecutive sub-ranges, so every vertex cut of the
    forest is a partition of the cloud. A node whose point set does not change
    over several levels is one node spanning ``first_levels[k]`` to
    ``last_levels[k]``. Parents come before their children. Built by
    :func:`build_hierarchy`; immutable.
    """

    @property
    def num_nodes(self) -> int:
        """Number of nodes (segment candidates)."""
    @property
    def num_points(self) -> int:
        """Number of points of the cloud."""
    @property
    def eps(self) -> tuple[float, ...]:
        """The thresholds, one per level, in metres (descending)."""
    @property
    def order(self) -> npt.NDArray[np.uint32]:
        """The permutation of point indices (read-only, shape (N,)) in which
        every node is the contiguous range ``starts[k]:ends[k]``."""
    @property
    def starts(self) -> npt.NDArray[np.uint32]:
        """First position of each node's points in ``order``, shape (num_nodes,)."""
    @property
    def ends(self) -> npt.NDArray[np.uint32]:
        """One past the last position of each node's points."""
    @property
    def sizes(self) -> npt.NDArray[np.uint32]:
        """Number of points of each node, ``ends - starts``."""
    @property
    def parents(self) -> npt.NDArray[np.int64]:
        """Parent of each node, -1 for a root."""
    @property
    def first_levels(self) -> npt.NDArray[np.uint8]:
        """First level (index into ``eps``) at which each node is a component."""
    @property
    def last_levels(self) -> npt.NDArray[np.uint8]:
        """Last level at which each node's point set is still a component."""
    @property
    def roots(self) -> npt.NDArray[np.uint32]:
        """The root nodes, in order of position."""
    def children(self, node: int) -> npt.NDArray[np.uint32]:
        """The children of ``node``, in order of position (empty for a leaf).

        Raises IndexError for a node out of range."""
    def points(self, node: int) -> npt.NDArray[np.uint32]:
        """The point indices of ``node``: a read-only view into ``order`` (no copy).

        Raises IndexError for a node out of range."""
    def labels(self, level: int) -> npt.NDArray[np.uint32]:
        """Per-point labels at ``level``, shape (N,): each point gets the id of
        the node that is its component at that level. Points of a leaf that
        ends above ``level`` keep that leaf.

        Raises IndexError for a level outside ``0..len(eps)``."""
    def __len__(self) -> int:
        """Number of nodes."""

def build_hierarchy(
    points: npt.ArrayLike,
    eps: Sequence[float] = (2.0, 1.0, 0.5, 0.25),
    *,
    method: Literal["grid", "parry-bvh"] = "grid",
    z_scale: float = 1.0,
) -> Hierarchy:
    """Builds the Euclidean-clustering hierarchy of a point cloud.

    ``points`` is an (N, 3) or (N, 4+) float array (float32 or float64; only
    x, y, z are used; float64 is rounded to float32). ``eps`` is the list of
    thresholds in metres, positive, finite and strictly descending; level
    ``k`` holds the connected components of the graph "distance <= eps[k]",
    nested inside level ``k - 1``. ``method`` is ``"grid"`` (default, fastest)
    or ``"parry-bvh"``; both give the same hierarchy. ``z_scale`` (positive,
    finite) scales z for the connectivity only: the levels are the Euclidean
    clusterings of ``(x, y, z_scale * z)`` (each scaled z rounded to
    float32), the single-linkage dendrogram of ``sqrt(dx² + dy² + (z_scale
    dz)²)``; 1 is plain Euclidean distance, `segment_scan` uses
    ``SWEEP_Z_SCALE``. Runs without the GIL.

    Raises InvalidArgumentError for a bad ``eps``, ``z_scale``, ``method`` or
    array shape, NonFiniteError for a NaN or infinite coordinate. An empty
    cloud gives an empty hierarchy.
    """

def euclidean_clusters(
    points: npt.ArrayLike,
    eps: float,
    *,
    method: Literal["grid", "parry-bvh"] = "grid",
) -> npt.NDArray[np.uint32]:
    """Euclidean clustering at one threshold: the connected components of the
    graph "distance <= eps", as labels of shape (N,), numbered in order of
    each component's first point.

    ``points`` as for :func:`build_hierarchy`; ``eps`` must be positive and
    finite. Runs without the GIL.
    """

# --- scoring and search ------------------------------------------------------

# --- evaluation, simulator, pictures ----------------------------------------

class _Counts(TypedDict):
    objects: int
    under: float
    over: float
    total: float

class _ClassRow(TypedDict):
    all: _Counts
    near: _Counts

@final
class ErrorTable:
    """Under/over-segmentation counts (the paper's Table I) of one or more frames.

    An object is under-segmented when its best-matching segment C* has
    |C* & G| / |C*| < 2/3 and over-segmented when |C* & G| / |G| < 1; the
    match is the segment with the largest intersection (ties: the smaller).
    Percentages are of the objects judged; "near" means the object's point
    centroid lies within 15 m of the sensor.
    """

    def __new__(cls) -> ErrorTable:
        """An empty table, to merge frames into."""
    @property
    def all(self) -> _Counts:
        """Counts and percentages over all objects."""
    @property
    def near(self) -> _Counts:
        """Counts and percentages over objects within 15 m."""
    @property
    def per_class(self) -> dict[str, _ClassRow]:
        """The same per class name."""
    @property
    def class_mean_total(self) -> tuple[float, float]:
        """Mean total error over the classes present, (all, near)."""
    def merged(self, other: ErrorTable) -> ErrorTable:
        """A new table with both tables' objects (frames are summed, not averaged)."""
    def __reduce__(self) -> tuple[Callable[..., ErrorTable], tuple[object, ...]]:
        """Pickling (tables evaluated in other processes merge exactly)."""
    @classmethod
    def _from_state(cls, state: object) -> ErrorTable: ...

def error_table(truth: GroundTruth, labels: npt.ArrayLike, *, ignore_shared: bool = False) -> ErrorTable:
    """The error table of a segmentation of the cloud `truth` describes.

    `labels` holds one non-negative segment id per point. Objects without
    points are skipped, and so are objects whose box shares points with
    another box, unless `ignore_shared` is true: then only the shared points
    are left out (of the objects and of the segments).
    """

def evaluate_objects(
    truth: GroundTruth, labels: npt.ArrayLike, *, ignore_shared: bool = False
) -> list[dict[str, object]]:
    """Per-object verdicts: dicts with keys object, class, range, segment,
    intersection, segment_size, object_size, under, over."""

@final
class SimulatedFrame:
    """One simulated sweep of a street scene.

    `instance[i]` is the index into `labels` of the object point i hit, or -1
    for the ground and unlabelled clutter. The labels' boxes contain exactly
    their object's points, so `ground_truth(points, labels, calib)` recovers
    `instance`.
    """

    @property
    def points(self) -> npt.NDArray[np.float32]:
        """(N, 4) x, y, z, reflectance in the velodyne frame."""
    @property
    def instance(self) -> npt.NDArray[np.int32]:
        """(N,) object index per point, -1 for background."""
    @property
    def semantic(self) -> npt.NDArray[np.uint32]:
        """(N,) the per-point labels `simulate_dataset(..., semantic=True)`
        writes (SemanticKITTI layout, ``class | instance << 16``): car 10,
        van as other-vehicle 20, truck 18, tram as on-rails 16, walking and
        seated persons 30, cyclist as bicyclist 31, each with instance id
        ``instance + 1``; misc objects other-object 99, the ground road 40,
        clutter by shape (walls building 50, curbs' sidewalks 48, poles 80,
        trunks 71, tree crowns and roadside hedges vegetation 70, roadside
        fences 51, road bumps road 40), all with instance 0."""
    @property
    def labels(self) -> list[Label]:
        """One KITTI label per object (rectified camera coordinates)."""
    @property
    def calib(self) -> Calib:
        """The nominal calibration the labels use."""
    @property
    def seed(self) -> int:
        """The seed the frame was simulated with."""

# --- whole sweeps: the protocol beyond the paper -----------------------------

#: Object points at most this high (m) above the box's bottom face (or the
#: instance's lowest point) leave the floor-trimmed evaluation.
FLOOR_HEIGHT: float
#: Points an object needs after the floor trim to be judged.
MIN_TRIMMED_POINTS: int

@final
class SweepTruth:
    """The objects of one whole sweep under the whole-sweep protocol
    (DESIGN.md), built by `sweep_truth`.

    Two modes: floor-trimmed (the main figure; ``strict=False``): every
    object point at most `floor` above its box's bottom face (or its
    instance's lowest point) leaves the evaluation, on both sides (it is in
    no object and counts in no segment's size), and an object needs
    `min_points` points left; strict (``strict=True``): every point, objects
    with at least one. Objects with a judged point inside another object
    are skipped. The range of an object is that of its judged points'
    centroid.
    """

    @property
    def num_points(self) -> int:
        """Points of the sweep."""
    @property
    def classes(self) -> list[str]:
        """Each object's class: KITTI's name for boxes, the learning map's
        thing class (car, bicycle, motorcycle, truck, other-vehicle, person,
        bicyclist, motorcyclist) for instances."""
    @property
    def object_points(self) -> list[npt.NDArray[np.uint32]]:
        """Each object's point indices, ascending."""
    @property
    def heights(self) -> list[npt.NDArray[np.float64]]:
        """Each object's point heights above its floor (m)."""
    @property
    def floor(self) -> float:
        """The floor trim (m)."""
    @property
    def min_points(self) -> int:
        """Points an object needs after the trim."""
    def judged(self, *, strict: bool = False) -> list[tuple[int, npt.NDArray[np.uint32], float]]:
        """The objects a mode judges: (object index, judged points, range)."""
    def in_cloud(self, *, strict: bool = False) -> npt.NDArray[np.bool_]:
        """(N,) whether each point is in the mode's evaluation cloud."""
    def counts(self, *, strict: bool = False) -> dict[str, int]:
        """Objects judged and skipped: {"judged", "too_small", "overlapping"}."""
    def __len__(self) -> int:
        """Number of objects, judged or not."""

def sweep_truth(
    points: npt.ArrayLike,
    *,
    boxes: Sequence[Label] | None = None,
    calib: Calib | None = None,
    instances: npt.ArrayLike | None = None,
    floor: float = 0.2,
    min_points: int = 10,
) -> SweepTruth:
    """The objects of a whole sweep: KITTI `boxes` (with `calib`; each box
    that is not DontCare, its points on the full sweep, heights above its
    bottom face), or `instances`, per-point labels in the SemanticKITTI
    layout (uint32 ``class | instance << 16``; every instance id above 0 of
    a thing class, moving variants with their static class; heights above
    the instance's lowest point). InvalidArgumentError for labels not one
    per point or with class ids SemanticKITTI does not define."""

def sweep_error_table(truth: SweepTruth, labels: npt.ArrayLike, *, strict: bool = False) -> ErrorTable:
    """The under/over-segmentation table of a labelling of the whole sweep:
    one label per point, ``k >= 0`` segment k, any negative label (ground -1,
    cropped -2, invalid -3, unassigned) no segment: never an object's match,
    never a merge, and an object losing a point to it is over-segmented.
    Matching as `error_table`: C* has the largest intersection (ties: the
    smaller segment, then the lower label); under when |C* & G| / |C*| < 2/3,
    over when |C* & G| / |G| < 1; floor-trimmed unless `strict`."""

def sweep_outcomes(truth: SweepTruth, labels: npt.ArrayLike, *, strict: bool = False) -> list[dict[str, object]]:
    """Per-object verdicts of `sweep_error_table`: dicts with keys object,
    class, range, segment (None when no judged point is in a segment),
    intersection, segment_size, object_size, lost (judged points labelled
    negative), under, over."""

class _CeilingCounts(TypedDict):
    objects: int
    lost: int
    split: int
    impure: int

class _CeilingBreakdown(TypedDict):
    all: _CeilingCounts
    near: _CeilingCounts

@final
class SweepCeiling:
    """The ceiling of a candidate set on one sweep (`sweep_ceiling`)."""

    @property
    def table(self) -> ErrorTable:
        """The ceiling as an error table, to sit beside the methods: "under"
        counts the objects whose smallest holding node is less than 2/3
        theirs, "over" those no node holds (lost or split); the total is the
        ceiling."""
    @property
    def counts(self) -> _CeilingBreakdown:
        """Objects out of reach by cause, all and within 15 m: lost (points
        outside every node: ground, crop), split (under several roots),
        impure (no node pure enough)."""
    @property
    def outcomes(self) -> list[dict[str, object]]:
        """Per judged object: object, class, range, object_size, lost, node
        (the smallest node holding it, or None), node_size (its points in the
        evaluation cloud), reachable, miss (None, "lost", "split", "impure")."""
    def __len__(self) -> int:
        """Objects judged."""

def sweep_ceiling(
    truth: SweepTruth, hierarchy: Hierarchy, indices: npt.ArrayLike, *, strict: bool = False
) -> SweepCeiling:
    """Which objects a candidate set can reach. `hierarchy` is built over the
    sweep points `indices` (hierarchy point j is sweep point indices[j]; the
    rest, such as the ground, is in no node). An object is reachable when
    some node holds all its judged points and at least 2/3 of the node's
    points in the evaluation cloud are its own; the share of objects out of
    reach bounds any scorer and any search on that hierarchy."""

# --- SemanticKITTI labels ----------------------------------------------------

#: SemanticKITTI's raw class ids and names (semantic-kitti.yaml, labels:).
SEMANTIC_KITTI_CLASSES: dict[int, str]
#: The learning map's thing classes, in its order (training ids 1-8).
THING_CLASSES: tuple[str, ...]

def read_semantic_label(path: str | os.PathLike[str], num_points: int) -> npt.NDArray[np.uint32]:
    """A SemanticKITTI .label file (one little-endian uint32 per point:
    class in the lower 16 bits, instance id in the upper 16) for a scan of
    `num_points` points. FileNotFoundError for a missing file; ParseError
    naming the file for a size other than 4 * num_points bytes, or for class
    ids SemanticKITTI does not define (it lists them, the first's point and
    the known ids)."""

def write_semantic_label(path: str | os.PathLike[str], labels: npt.ArrayLike) -> None:
    """Writes per-point labels (each in 0..2^32) as a .label file, atomically."""

def thing_class(class_id: int) -> str | None:
    """The thing class (learning-map name) of a raw SemanticKITTI class id:
    10 and 252 car, 11 bicycle, 15 motorcycle, 18 and 258 truck, 13, 16, 20,
    256, 257 and 259 other-vehicle, 30 and 254 person, 31 and 253 bicyclist,
    32 and 255 motorcyclist; None for stuff and unknown ids."""

def node_objectness(hierarchy: Hierarchy, truth: GroundTruth, *, weighted: bool = True) -> npt.NDArray[np.float32]:
    """Ground-truth objectness of every node of `hierarchy` (built on the cloud
    `truth` describes): the node's best IoU with an object, each point weighted
    by its squared range x^T x when `weighted` (the paper's Eq. 9), else counted
    (Eq. 8). The training target of objectness models; as scores, the ceiling
    of any model ("GT objectness")."""

def oracle_table(hierarchy: Hierarchy, truth: GroundTruth, *, ignore_shared: bool = False) -> ErrorTable:
    """The EC(all)* oracle: the protocol's matching against the pool of every
    hierarchy node, so each object takes the smallest node holding most of it.
    The chosen nodes may overlap: an unreachable bound, not a segmentation."""

def worst_case_iou(truth: GroundTruth, labels: npt.ArrayLike) -> float | None:
    """The worst-case IoU of one frame (Eq. 11 before the mean over frames):
    the smallest, over segments, of the segment's best IoU with an object.
    None when there is no segment."""

def detection_labels(
    points: npt.ArrayLike, detections: Sequence[Label], calib: Calib, *, plus: bool = False, eps: float = 1.0
) -> npt.NDArray[np.int64]:
    """Per-point segment labels from 3D detections (KITTI result labels; the
    16th field is the score; DontCare is ignored), the paper's "Detector"
    baseline: boxes claim their points in descending score order, and every
    leftover point goes to one more segment. With `plus` ("Detector++"), the
    leftovers are clustered by Euclidean clustering at `eps` and each cluster
    within `eps` of detected points joins the nearest detection; the others
    stay segments of their own. Labels are dense, detections first."""

def search_scores(
    hierarchy: Hierarchy, scores: npt.NDArray[np.float32], objective: str = "avg", *, segment_cost: float = 0.0
) -> Segmentation:
    """Searches `hierarchy` with given per-node scores in [0, 1] (one per node,
    e.g. from `node_objectness`) as `segment` does with a model's;
    `segment_cost` as for `segment` (the sum objective only)."""

class _APResult(TypedDict):
    ap: float
    per_threshold: dict[float, float]
    per_class: dict[str, float]

@final
class APAccumulator:
    """Instance-segmentation AP over IoU 0.5:0.05:0.95, frame by frame.

    Predictions of all frames are ranked by score. At each threshold a
    prediction is a true positive when it matches a still unmatched object
    with IoU >= the threshold, ignored when it instead matches an object the
    protocol skips (empty, or sharing points with another box), a false
    positive otherwise. AP is the 101-point interpolated area under the
    precision-recall curve (COCO), averaged over thresholds, in percent. Per
    class, a prediction belongs to the class of the object it shares most
    points with.
    """

    def __new__(cls, *, ignore_shared: bool = False) -> APAccumulator: ...
    def add_frame(self, truth: GroundTruth, segments: Sequence[npt.NDArray[np.int64]], scores: Sequence[float]) -> None:
        """Adds one frame: its segments (point-index arrays) and their scores."""
    def merge(self, other: APAccumulator) -> None:
        """Appends `other`'s frames after this one's: the same as having added
        them here in that order, so frames evaluated in other processes merge
        into the AP of the whole set. `InvalidArgumentError` when the two
        differ in ``ignore_shared``."""
    def __getstate__(self) -> object: ...
    def __setstate__(self, state: object) -> None: ...
    def result(self) -> _APResult:
        """AP overall, per threshold and per class, in percent."""

class _SimOptions(TypedDict, total=False):
    """Keyword options of `simulate` and `simulate_dataset` (defaults in brackets)."""

    sensor: str
    """The lidar, one of `SENSOR_PRESETS` ["hdl64e"]: "hdl64e" (KITTI's
    Velodyne HDL-64E, 64 beams +2 to -24.9 degrees, 0.18 degree firings,
    120 m), "hdl32e" (32 beams +10.67 to -30.67 degrees, 0.16 degrees,
    100 m), "vlp16" (16 beams +-15 degrees, 0.2 degrees, 100 m), "os1-64"
    and "os1-128" (Ouster, 64 or 128 beams evenly over +-22.5 degrees,
    1,024 columns, 120 m), each with its datasheet's range noise.
    `range_noise` and `dropout` override the preset's."""
    sensor_height: float
    """Mount height of the sensor above the ground (m), in [0.1, 10] [1.73]."""

    clutter: bool
    """Add walls, poles and trees, for raw-scan use [False]."""
    curbs: bool
    """Raise the sidewalks 0.15 m behind a curb; objects on them rise too [False]."""
    bumps: int
    """Gentle road bumps (8-15 cm high, about 6 m across) away from the objects [0]."""
    roadside: bool
    """Hedges and fences 0.1-0.5 m behind parked cars, cars parked bumper to
    bumper (0.2-0.8 m apart), pedestrians 0.2-0.6 m beside parked cars and
    cyclists [False]."""
    max_slope: float
    """Largest ground slope dz/dx and dz/dy, in [0, 0.1] [0.01]."""
    min_range: float
    """Objects are placed from this range (m) [5.0] ..."""
    max_range: float
    """... to this range (m), at most 200 [60.0]."""
    parked_per_side: int
    """Parked cars, vans and trucks per side of the road, at most [8]."""
    moving_vehicles: int
    """Vehicles on the road, trams among them [4]."""
    pedestrian_groups: int
    """Groups of one to three pedestrians walking side by side [3]."""
    others: int
    """Cyclists, seated persons and misc objects [4]."""
    crowds: int
    """Crowds of 4 to 16 pedestrians a few tens of centimetres apart, on a
    sidewalk or crossing the road [0]."""
    people_groups: int
    """Groups of people 5-40 m away, 0.16-0.6 m apart body to body: side by
    side, in a ring, queueing at a crossing, a cyclist stopped among
    pedestrians, a person walking a bicycle or pushing a pram (a Misc
    object) with company, two cyclists abreast, seated persons in a row;
    added after every other object [0]."""
    bodies: Literal["articulated", "capsules"]
    """How people are built: "articulated" (torso, head, arms, legs apart
    when walking; children; bags, umbrellas; cyclists on bicycles with tyre
    rings and frame tubes; seated persons on chairs; boxes tight around
    them) or "capsules" (the first simulator's, which reproduces its scenes
    bit for bit) ["articulated"]."""
    range_noise: float
    """Standard deviation of the range error (m), clamped at 3 sigma [0.02]."""
    dropout: float
    """Probability that a return is lost [0.05]."""

#: The simulator's sensors (`simulate(..., sensor=...)`), the default first.
SENSOR_PRESETS: list[str]

def simulate(seed: int = 0, **options: Unpack[_SimOptions]) -> SimulatedFrame:
    """Simulates one sweep of a LiDAR (by default KITTI's: HDL-64E layout,
    1.73 m high; `sensor` and `sensor_height` pick another preset and mount)
    over a random street: parked rows with small gaps, moving vehicles,
    groups of pedestrians, cyclists, seated persons and misc objects between
    `min_range` and `max_range`. Deterministic for a seed. Unknown or
    out-of-range options raise InvalidArgumentError naming the option.
    """

def simulate_dataset(
    out: str | os.PathLike[str],
    frames: int,
    seed: int = 0,
    *,
    progress: Callable[[int, int], object] | None = None,
    semantic: bool = False,
    **options: Unpack[_SimOptions],
) -> list[str]:
    """Simulates `frames` frames into `out` (velodyne/, label_2/, calib/; ids
    000000, 000001, ...), calling `progress(done, total)` after each frame.
    With `semantic`, also labels/NNNNNN.label: per-point labels in the
    SemanticKITTI layout (`SimulatedFrame.semantic`). Frame i uses a seed
    derived from (`seed`, i). Files are written atomically. Returns the ids."""

def frame_seed(seed: int, index: int) -> int:
    """The seed `simulate_dataset` uses for frame `index` of a dataset
    simulated with `seed`: ``simulate(frame_seed(seed, i), **options)`` is
    frame ``i``, so frames can be simulated one at a time, in any process."""

def render_bev_image(
    points: npt.ArrayLike,
    labels: npt.ArrayLike | None = None,
    *,
    boxes: list[Label] | None = None,
    calib: Calib | None = None,
    outlines: Sequence[npt.NDArray[np.float64]] | None = None,
    outline_labels: npt.ArrayLike | None = None,
    size: int = 800,
    extent: float = 40.0,
    decorate: bool = False,
    title: str | None = None,
    names: dict[int, str] | None = None,
    segment_name: str = "segment",
) -> npt.NDArray[np.uint8]:
    """A top-down picture (x up, y left; `extent` metres each side of the
    sensor) as an (size, size, 3) uint8 array. Points are coloured by label,
    segments over the negative labels' greys (ground -1 and unlabelled
    points mid grey, cropped -2 dark, noise -4 light, any other negative
    label, a background, between); `boxes` (with `calib`) are outlined in white;
    `outlines[k]`, a (K, 2) polygon in velodyne x, y (e.g. a footprint from
    `segment_geometry`), is drawn in the colour of the points labelled
    `outline_labels[k]` (default k; negative: white). Lines are clipped to
    the image, so an outline far outside costs no more than one inside;
    edges with a NaN or infinite end are skipped.

    `decorate` adds a scale bar with its length (bottom left), the sensor as
    an arrow along its heading (+x), and a legend (top right): the number of
    segments (``f"{n} {segment_name}s"``) with swatches of their colours,
    each negative label present, named by `names` (default: -1 "ground",
    -2 "cropped", -4 "noise (small segments)", others "background"), the
    truth boxes when drawn, the sensor. `title` is written at the top left."""

def write_png(path: str | os.PathLike[str], image: npt.NDArray[np.uint8]) -> None:
    """Writes an (H, W, 3) uint8 image as PNG, atomically."""

def label_colors(labels: npt.ArrayLike) -> npt.NDArray[np.uint8]:
    """Each point's colour, (N, 3) uint8, as `render_bev_image` and the 3-D
    view draw it: segment ``k`` in a distinct bright hue (golden-angle
    steps), negative labels grey."""

def box_corners(label: Label, calib: Calib) -> npt.NDArray[np.float32]:
    """The eight corners of `label`'s 3D box in the velodyne frame, (8, 3)
    float32: the bottom face first (the two front corners, then the two
    back ones), then the top face in the same order. `InvalidArgumentError`
    for a DontCare label or a singular calibration."""

OBJECTIVES: list[str]
#: Hierarchy thresholds (m), strictly descending: the paper's four levels.
DEFAULT_EPS: tuple[float, ...]
#: Nodes with fewer points are not scored (`segment`'s ``min_points``).
DEFAULT_MIN_POINTS: int
#: Points per preprocessed segment when the scorer does not say.
DEFAULT_NUM_POINTS: int
#: The factor on z of `segment`'s connectivity (1: Euclidean distance).
DEFAULT_Z_SCALE: float
#: `segment_scan`'s hierarchy thresholds (m, on the z-scaled coordinates).
SWEEP_EPS: tuple[float, ...]
#: `segment_scan`'s factor on z of the connectivity.
SWEEP_Z_SCALE: float
#: `segment_scan`'s objective.
SWEEP_OBJECTIVE: str
#: `segment_scan`'s size gate on a node's xy box diagonal (m).
SWEEP_MAX_EXTENT: float
#: `segment_scan`'s size gate on a node's height (m).
SWEEP_MAX_HEIGHT: float
#: `segment_scan`'s ``min_points``.
SWEEP_MIN_POINTS: int
#: `segment_scan`'s score sharing ratio (0: none).
SWEEP_SHARE_RATIO: float
#: `segment_scan`'s cost per segment of the sum objective.
SWEEP_SEGMENT_COST: float
#: `segment_scan`'s reach (m) for fragments to join a larger segment.
SWEEP_FRAGMENT_RADIUS: float
#: `segment_scan`'s bases: kept points less than this above the ground (m) link only through higher ones (0: none).
SWEEP_BASE_HEIGHT: float
#: `segment_scan`'s reach (m) for a base to find the raised point it follows.
SWEEP_BASE_RADIUS: float
#: `segment_scan`'s reach (m) for a base to join the raised points it touches.
SWEEP_BASE_GLUE: float
#: Settling: points of a background segment less than this above the local ground surface (m) are ground (0: none).
SWEEP_SETTLE_HEIGHT: float
#: Settling: a segment scoring below this is background.
SWEEP_SETTLE_SCORE: float
#: Settling: a segment whose xy box has a longer diagonal (m) is background.
SWEEP_SETTLE_EXTENT: float
#: Ground re-attachment: least height above the plane of a candidate (m).
REATTACH_HEIGHT: float
#: Ground re-attachment: reach to a non-ground point (m); 0 disables it.
REATTACH_RADIUS: float
#: Ground re-attachment, floor rule: least height above the local floor (m).
REATTACH_FLOOR_HEIGHT: float
#: Ground re-attachment, floor rule: reach to a non-ground point (m); 0 disables it.
REATTACH_FLOOR_RADIUS: float
#: Side (m) of the cells over which the local floor is the lowest ground point (3 x 3 of them).
FLOOR_CELL: float
#: `segment_scan`'s defaults by keyword (Rust's ScanOptions::default() and
#: SegmentOptions::sweep()).
SCAN_DEFAULTS: dict[str, Any]
#: Most points per preprocessed segment (`num_points`, a model's P).
MAX_NUM_POINTS: int
#: Most resamplings per segment (`votes`).
MAX_VOTES: int
#: Most floats in one preprocessed batch (1 GiB): `preprocess` refuses more.
MAX_BATCH_FLOATS: int
#: Most floats `segment` hands a scorer in one call (48 MiB: 4096 segments
#: of 1024 points) unless `batch_size` asks for fewer.
SCORER_BATCH_FLOATS: int
"""Names of the search objectives: "min", "avg", "avg-exact", "sum"."""

@final
class Segmentation:
    """The result of `segment`: every point in exactly one segment, or noise
    (`min_segment_points`)."""

    @property
    def labels(self) -> npt.NDArray[np.int64]:
        """Per-point segment index, shape (N,); segment k is `segments[k]`;
        NOISE_LABEL (-4) for points of segments under `min_segment_points`."""
    @property
    def points(self) -> npt.NDArray[np.float32] | None:
        """The (N, 3) points segmented (a copy); None for a search over given
        scores (`search_scores`)."""
    @property
    def segments(self) -> list[npt.NDArray[np.int64]]:
        """The point indices of each segment, in label order."""
    @property
    def hierarchy(self) -> Hierarchy | None:
        """The hierarchy the search ran on (the candidate set), when
        `segment` was called with ``keep_hierarchy=True``; else None."""
    @property
    def node_ids(self) -> npt.NDArray[np.int64]:
        """The hierarchy node id of each segment, shape (S,)."""
    @property
    def scores(self) -> npt.NDArray[np.float32]:
        """The objectness of each segment, shape (S,)."""
    @property
    def objective(self) -> str:
        """The objective that was optimised."""
    @property
    def objective_value(self) -> float:
        """Its value on this segmentation (0.0 for an empty cloud)."""
    @property
    def exact_value(self) -> float | None:
        """For avg/avg-exact with compare_exact: the exact optimum of the mean."""
    @property
    def greedy_optimal(self) -> bool | None:
        """For avg/avg-exact with compare_exact: whether the greedy reached the optimum."""
    @property
    def stats(self) -> dict[str, int | float]:
        """Counters (nodes, nodes_searched, nodes_scored, nodes_pruned, nodes_small,
        scorer_calls, scorer_items, noise_segments, noise_points,
        fragments_absorbed, fragment_points) and timings in seconds
        (hierarchy_s, preprocess_s, scoring_s, search_s, total_s)."""
    def to_dict(self, *, points: npt.ArrayLike | None = None) -> dict[str, object]:
        """The result as `ptseg segment` writes it per cloud: mode, objective,
        counts and timings, and per segment its label, score, points,
        centroid, range, bounds, oriented box and footprint
        (`ptseg_rs.export.to_dict`; schema `ptseg_rs/schemas/segments.schema.json`).
        The geometry is computed from the points segmented, or from `points`
        (needed for a `search_scores` result)."""
    def to_dataframe(self, *, points: npt.ArrayLike | None = None) -> object:
        """One row per segment of `to_dict`'s document as a pandas DataFrame
        (`ptseg_rs.export.COLUMNS`); ImportError naming the ``pandas`` extra
        without pandas."""
    def __len__(self) -> int:
        """Number of segments."""

def preprocess(
    points: npt.ArrayLike,
    segments: Sequence[npt.ArrayLike],
    *,
    num_points: int = 1024,
    votes: int = 1,
    seed: int = 0,
    keys: Sequence[int] | None = None,
) -> npt.NDArray[np.float32]:
    """Preprocesses segments exactly as the pipeline does before scoring.

    Each segment (a 1-d array of point indices) is centred on its mean,
    rotated about z by -atan2(mean_y, mean_x) and resampled with replacement
    to `num_points` points, `votes` times. Returns float32 of shape
    (len(segments) * votes, num_points, 3), item i * votes + v being vote v
    of segment i. Segment i is sampled with the stream keyed by `keys[i]`
    (default: i; the pipeline uses the hierarchy node id), so the output
    depends only on (seed, key, points), never on the thread count.

    `num_points` is at most `MAX_NUM_POINTS`, `votes` at most `MAX_VOTES`,
    and the whole output at most `MAX_BATCH_FLOATS` floats and the memory
    available: a larger request is an `InvalidArgumentError`, raised
    before anything is allocated. Indices are integers (whole-number floats
    are accepted, 0.5 is refused).
    """

def sampling_indices(
    points: npt.ArrayLike, levels: Sequence[tuple[int, Sequence[float], Sequence[int]]]
) -> dict[str, npt.NDArray[np.int64]]:
    """PointNet++ farthest-point-sampling and ball-query indices of a
    preprocessed batch `points` (B, P, 3), for the set-abstraction `levels`
    `(centres, radii, samples)`: `fps{l}` (B, centres) and `group{l}_{k}`
    (B, centres, samples[k]), l from 1, indices into the level's input points
    (level 1: the P points; level l + 1: the centres of level l). FPS starts at
    index 0; a ball holds the first points in index order strictly within the
    radius, padded with the first. Deterministic, in parallel over items.
    """

def segment(
    points: npt.ArrayLike,
    scorer: Callable[[npt.NDArray[np.float32]], object] | None = None,
    *,
    eps: Sequence[float] | None = None,
    objective: str = "avg",
    min_points: int = 10,
    small_score: float = 0.0,
    num_points: int = 1024,
    votes: int = 1,
    seed: int = 0,
    clip_scores: bool = False,
    compare_exact: bool = True,
    batch_size: int | None = None,
    prune: bool = True,
    scorer_num_points: int | None = None,
    keep_hierarchy: bool = False,
    min_segment_points: int = 0,
    z_scale: float = 1.0,
    max_extent: float = ...,
    max_height: float = ...,
    share_ratio: float = 0.0,
    segment_cost: float = 0.0,
    fragment_radius: float = 0.0,
    heights: npt.ArrayLike | None = None,
    base_height: float = 0.0,
    base_radius: float = 0.0,
    base_glue: float = 0.0,
) -> Segmentation:
    """The pipeline behind `ptseg_rs.segment` (which documents the options);
    `scorer` must be a callable or None (geometric scorer)."""

# --- raw scans ---------------------------------------------------------------

@overload
def read_points(path: str | os.PathLike[str], fields: None = None) -> npt.NDArray[np.float64]:
    """A point cloud file: every row of the file, in file order (see the
    overload with `fields` for the details)."""

@overload
def read_points(
    path: str | os.PathLike[str], fields: Literal["all"] | Sequence[str]
) -> dict[str, npt.NDArray[np.generic]]:
    """A point cloud file: every row of the file, in file order.

    With ``fields=None``: a float64 array of shape (N, 4) (x, y, z,
    intensity) or (N, 3) when the file has no intensity field. Rows with a
    NaN or infinite coordinate (the missing returns of an organised cloud)
    are kept where they are, so anything computed per point lines up with
    the file (`segment_scan` labels them INVALID_LABEL).

    With ``fields="all"`` (or a list of names): a dict of every field (or
    those named) as numpy arrays of the field's own dtype, shape (N,), or
    (N, count) for a PCD field of COUNT > 1; for an organised cloud (PCD
    with HEIGHT > 1, an (H, W, C) .npy) shape (H, W) (or (H, W, count)).
    Fields: PCD fields as declared (padding "_" left out), PLY vertex
    properties, LAS dimensions (x, y, z, intensity, return_number,
    number_of_returns, classification, user_data, synthetic, key_point,
    withheld, scan_angle, point_source_id, gps_time, red, green, blue,
    nir as the point format has them) and extra bytes by name,
    .npy columns as x, y, z, intensity, c4, c5, ..., .bin as x, y, z,
    intensity (float32).

    The format follows the extension: .bin (KITTI), .npy, .pcd (ascii,
    binary, binary_compressed), .ply (ascii, binary little/big endian),
    .las/.laz (through the `las` crate; coordinates are stored to the
    millimetre).

    Intensity, in every format, is a float as the sensor reports it
    (KITTI reflectance in [0, 1]); PCD, PLY and .npy store it as given,
    LAS stores a 16-bit count and is read as count / 65535 (see
    `write_points`).

    Every count a file states is checked against the file's size before
    anything is allocated. Errors name the file: ParseError for malformed
    content (a header whose counts the file cannot hold included),
    InvalidArgumentError for an unknown extension or field name,
    FileNotFoundError for a missing file, MemoryError for a file too large
    to hold in memory.
    """

def write_points(
    path: str | os.PathLike[str],
    points: npt.ArrayLike,
    *,
    labels: npt.ArrayLike | None = None,
    fields: dict[str, npt.ArrayLike] | None = None,
    binary: bool = True,
    double: bool = False,
    intensity: bool = True,
    compressed: bool = False,
) -> None:
    """Writes an (N, 3), (N, 4+) or organised (H, W, 3|4+) array in the
    format of the extension, atomically (a temporary file renamed into
    place: never half a file under the name).

    Columns: x, y, z, intensity, then any further column as a float field
    c4, c5, ... `labels` (one int per point, int32 range) is written as a
    field named ``label`` (PCD ``I 4``, PLY ``int label``, LAS 1.4 extra
    bytes ``label`` int32), `fields` as further named fields (name -> one
    value per point, any integer, bool or float dtype; in PCD also (N, k)
    for COUNT k; PLY has no 64-bit integers); CloudCompare, Open3D,
    pypcd4 and laspy read them back by name. An organised array is written
    WIDTH x HEIGHT in PCD and as (H, W, C) in .npy, flat in PLY and LAS.
    NaN rows are written as they are (LAS, which stores scaled integers,
    refuses them with NonFiniteError).

    .npy writes the plain float array (labels and named fields are refused
    with InvalidArgumentError: save them with numpy, or pick .pcd, .ply,
    .las); .bin is always float32 x, y, z, intensity.

    `double` stores float64 coordinates (a value past float32's range
    without it is an InvalidArgumentError, not an inf), `binary=False`
    writes ascii PCD/PLY, `compressed=True` writes PCD as `DATA
    binary_compressed` (LZF, as PCL does; other formats ignore it).

    LAS intensity: when every intensity lies in [0, 1] it is scaled to
    round(i * 65535); otherwise the values are taken for raw counts and
    written rounded and clipped to [0, 65535], unscaled (read back as
    count / 65535). A [0, 1] reflectance survives a round trip within
    1 / 65535. LAS coordinates are stored at millimetre scale from an offset
    at the cloud's minimum, at a coarser power-of-ten scale for clouds wider
    than about 2,147 km.
    """

@final
class GroundResult:
    """The result of `remove_ground`."""

    @property
    def mask(self) -> npt.NDArray[np.bool_]:
        """(N,) true for ground points."""
    @property
    def height(self) -> npt.NDArray[np.float32]:
        """(N,) signed height of each point (m) above its bin's accepted plane (or
        curb layer), else above the global plane."""
    @property
    def origin(self) -> tuple[float, float, float]:
        """The sensor position that was subtracted before fitting."""
    @property
    def num_ground(self) -> int:
        """Number of ground points."""
    @property
    def global_plane(self) -> tuple[float, float, float, float]:
        """(nx, ny, nz, d) of the fallback plane n.p + d = 0 (sensor frame)."""
    @property
    def reattached(self) -> int:
        """Points the planes called ground and re-attachment gave back (not
        ground in `mask`)."""
    @property
    def bins(self) -> dict[str, object]:
        """The per-bin ground model: arrays zone, ring, sector, points, ground
        (int64, shape (B,)), plane and step ((B, 4) nx, ny, nz, d in the
        sensor frame, NaN where none), flatness (B,), mean ((B, 3) centroid
        of the plane's inliers) and status (list of "empty", "too_few",
        "ground", "not_upright", "too_high", "degenerate")."""
    def height_at(self, xy: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Ground height under each (x, y) row (input frame), shape (M,)."""

class _GroundOptions(TypedDict, total=False):
    """Ground-model options of `remove_ground` and `prepare_scan` (None keeps the default)."""

    sensor_height: float | None
    zone_edges: list[float] | None
    rings_per_zone: list[int] | None
    sectors_per_zone: list[int] | None
    distance: float | None
    seed_margin: float | None
    uprightness: float | None
    max_step: float | None
    elevation: list[float] | None
    flatness: list[float] | None
    reattach_height: float | None
    reattach_radius: float | None
    reattach_floor_height: float | None
    reattach_floor_radius: float | None

def remove_ground(
    points: npt.ArrayLike,
    *,
    origin: tuple[float, float, float] | None = None,
    **ground: Unpack[_GroundOptions],
) -> GroundResult:
    """Zone-wise ground removal in the spirit of Patchwork++.

    The xy plane around the sensor is cut into concentric zones of rings and
    sectors; each bin fits a plane (PCA) to seeds drawn from its lowest
    points, and is accepted when the plane is upright and, near the sensor,
    low or very flat; far away, a bin must not stand more than 0.3 m above
    its inner neighbour unless very flat. A bin straddling a curb may add a
    second, higher layer (`max_step`, 0 disables it). Points outside the
    zones, in sparse bins, or in bins whose seeds lie on a line are judged
    against a global plane. Defaults are Patchwork++'s KITTI
    parameters with a 1.73 m sensor height: zone_edges [2.7, 12.36, 22.03,
    41.35, 80], rings [2, 4, 4, 4], sectors [16, 32, 54, 32], distance and
    seed_margin 0.125 m, uprightness 0.707, max_step 0.25 m.

    Then re-attachment gives object bases back: a ground point more than
    `reattach_height` (0.1 m) above the plane that judged it and within
    `reattach_radius` (0.7 m, 3-D) of a non-ground point becomes non-ground,
    and so does one more than `reattach_floor_height` (0.25 m) above the local
    floor (the lowest ground point of the 3 x 3 cells of `FLOOR_CELL`, 0.5 m,
    around it) and within `reattach_floor_radius` (0.35 m) of a non-ground point
    (one pass: only points that were non-ground vouch); the planes near an
    object are pulled up by its underside, which takes its lowest points.
    `reattach_radius=0` and `reattach_floor_radius=0` turn the rules off.

    `points` is (N, 3) or (N, 4+), float32 or float64, with the sensor at
    `origin` (default: (0, 0, 0) for clouds whose per-axis median point is
    within 1 km of the origin, else that median rounded to metres, so one
    stray far point moves nothing; pass the sensor position for map-frame
    clouds). Coordinates are re-centred in float64 first.
    """

def crop_mask(
    points: npt.ArrayLike,
    *,
    min_range: float = 0.0,
    max_range: float = ...,
    min_z: float = ...,
    max_z: float = ...,
    origin: tuple[float, float, float] | None = None,
) -> npt.NDArray[np.bool_]:
    """(N,) true for points kept by the crop: xy range from `origin` in
    [min_range, max_range] and z - origin_z in [min_z, max_z]."""

@final
class SegmentGeometry:
    """Per-segment geometry, in the input frame; S segments, one per
    distinct non-negative label, in ascending order of label."""

    @property
    def labels(self) -> npt.NDArray[np.int64]:
        """(S,) the label of each segment."""
    @property
    def num_points(self) -> npt.NDArray[np.int64]:
        """(S,) points per segment."""
    @property
    def centroid(self) -> npt.NDArray[np.float64]:
        """(S, 3) mean of the points."""
    @property
    def range(self) -> npt.NDArray[np.float64]:
        """(S,) distance of the centroid from the sensor (origin), 3D."""
    @property
    def aabb_min(self) -> npt.NDArray[np.float64]:
        """(S, 3) smallest x, y, z."""
    @property
    def aabb_max(self) -> npt.NDArray[np.float64]:
        """(S, 3) largest x, y, z."""
    @property
    def box_center(self) -> npt.NDArray[np.float64]:
        """(S, 3) centre of the oriented box."""
    @property
    def box_size(self) -> npt.NDArray[np.float64]:
        """(S, 3) length (along yaw) >= width, and height."""
    @property
    def box_yaw(self) -> npt.NDArray[np.float64]:
        """(S,) heading of the length axis about z, in [-pi/2, pi/2)."""
    @property
    def footprints(self) -> list[npt.NDArray[np.float64]]:
        """Per segment, the (K, 2) convex hull of the xy projection,
        counter-clockwise (K is 1 or 2 for degenerate segments, 0 if empty)."""
    def __len__(self) -> int:
        """Number of segments."""

def segment_geometry(
    points: npt.ArrayLike,
    labels: npt.ArrayLike,
    *,
    method: str = "lshape",
    origin: tuple[float, float, float] | None = None,
    offset: tuple[float, float, float] | None = None,
) -> SegmentGeometry:
    """Boxes, footprints, centroids and ranges of the segments of `labels`:
    one per distinct non-negative label (its points), in ascending order of
    label, the labels themselves in `.labels`; negative labels belong to
    none. Labels are integers (a float array of whole numbers is accepted;
    0.5 is an `InvalidArgumentError`).

    `method` "lshape" fits oriented boxes by L-shape fitting (Zhang et al.
    2017, closeness criterion over headings in 1 degree steps; what a LiDAR
    sees of a vehicle), "min_area" takes the minimum-area rectangle around
    the convex hull. Degenerate segments (1-3 points, duplicates, collinear)
    give zero-size, finite boxes. Geometry is computed after subtracting
    `origin` (see `remove_ground`) and reported in the input frame, shifted
    further by `offset` when given.
    """

GROUND_LABEL: int
"""Label of ground points in a raw-scan segmentation (-1)."""
CROPPED_LABEL: int
"""Label of points removed by the range or height crop (-2)."""
INVALID_LABEL: int
"""Label of points with a NaN or infinite coordinate (-3): missing returns."""
NOISE_LABEL: int
"""Label of noise points (-4): segments under `min_segment_points` points."""

@final
class SensorHeightEstimate:
    """What `estimate_sensor_height` found: the ground plane under the
    sensor, how sure it is, and whether the cloud holds ground at all."""

    @property
    def height(self) -> float | None:
        """Height of the sensor above the ground plane under it (m); None when
        no plane was found below the sensor."""
    @property
    def plane(self) -> tuple[float, float, float, float] | None:
        """(nx, ny, nz, d) of the ground plane n.p + d = 0 (sensor frame)."""
    @property
    def confidence(self) -> float:
        """In [0, 1]: the plane's support times its coverage (0 without a plane)."""
    @property
    def reliable(self) -> bool:
        """A plane on at least 12 cells, in a quarter of the directions or
        more, confidence >= 0.2 and residual <= 5 cm."""
    @property
    def doubt(self) -> str | None:
        """Why the estimate is not reliable, in words; None when it is."""
    @property
    def has_ground(self) -> bool:
        """Whether the cloud holds ground (a whole sweep): a plane with at
        least 20 % of the points from 1 to 40 m in its band (+-0.1 m), on at
        least 48 cells in a third of the directions or more."""
    @property
    def ground_share(self) -> float:
        """Share of the points from 1 to 40 m (xy) in the ground band."""
    @property
    def ground_points(self) -> int:
        """Points in the ground band (1 to 40 m)."""
    @property
    def range_points(self) -> int:
        """Finite points from 1 to 40 m (xy), any height."""
    @property
    def points(self) -> int:
        """Finite points looked at."""
    @property
    def cells(self) -> int:
        """Cells of the polar grid (14 rings from 1 to 40 m, 36 sectors) with at least 3 points below the sensor."""
    @property
    def inlier_cells(self) -> int:
        """Of which on the plane."""
    @property
    def coverage(self) -> float:
        """Share of the 36 sectors holding an inlier cell."""
    @property
    def support(self) -> float:
        """Share of the cells' weight (1 / range) on the plane."""
    @property
    def residual(self) -> float:
        """RMS distance (m) of the band's points to the plane."""
    def as_dict(self) -> dict[str, object]:
        """Every field above as plain values (the command line's JSON)."""

def estimate_sensor_height(
    points: npt.ArrayLike, *, origin: tuple[float, float, float] | None = None
) -> SensorHeightEstimate:
    """The sensor's height above the ground, from the sweep itself, and the
    cheap test of whether a cloud holds ground (`has_ground`).

    The lowest dense plane under the sensor: per cell of a polar grid (14
    geometric rings from 1 to 40 m, 36 sectors) the point at its 10th
    height percentile, a seeded RANSAC over those (planes within 15 degrees
    of horizontal, 0.1 to 6 m below the sensor, inliers within 0.1 m
    weighted by 1 / range, so the ground under the sensor outweighs far
    sidewalks, car roofs and slopes), then two PCA refinements on every
    point within 0.1 m of the plane. Rows with a NaN or infinite coordinate
    are ignored; `origin` is the sensor position (default as
    `remove_ground`). Within 2 cm on simulated sweeps of every preset
    sensor at 0.5 to 2.5 m, curbs and slopes included; 1.69-1.78 m on the
    real KITTI sweeps (1.73 m mount), 1.31 m on the RELLIS-3D scan (about
    1.25 m)."""

@final
class PreparedScan:
    """A sweep after re-centring, crops and ground removal."""

    @property
    def origin(self) -> tuple[float, float, float]:
        """The subtracted origin (the sensor position in the input frame)."""
    @property
    def labels(self) -> npt.NDArray[np.int64]:
        """(N,) INVALID_LABEL, GROUND_LABEL, CROPPED_LABEL, or 0 for kept points."""
    @property
    def kept(self) -> npt.NDArray[np.int64]:
        """(K,) indices of the kept points, ascending."""
    @property
    def kept_points(self) -> npt.NDArray[np.float32]:
        """(K, 3) the kept points, re-centred (origin subtracted)."""
    @property
    def kept_heights(self) -> npt.NDArray[np.float32] | None:
        """(K,) the kept points' heights above the ground model (m), or None
        without ground removal."""
    @property
    def kept_surface_heights(self) -> npt.NDArray[np.float32] | None:
        """(K,) the kept points' heights above the local ground surface (m; inf
        where none is known), what settling measures; None without ground
        removal or without `surface=True`."""
    @property
    def counts(self) -> dict[str, int]:
        """input, invalid, cropped_range, cropped_height, ground, kept (input is
        their sum), and reattached: how many of the kept points re-attachment
        gave back."""
    @property
    def ground_s(self) -> float:
        """Seconds spent re-centring, cropping and removing the ground."""
    @property
    def sensor_height(self) -> float | None:
        """The sensor height (m) the ground model used; None without ground removal."""
    @property
    def height_estimate(self) -> SensorHeightEstimate | None:
        """The estimate, when `estimate_sensor_height=True` asked for one."""
    @property
    def times(self) -> dict[str, float]:
        """The split of `ground_s` (seconds): crop_s (re-centring, crops),
        sensor_height_s (the sensor-height estimate), ground_fit_s (the
        ground model), reattach_s (re-attachment), surface_s (the local
        ground surface settling measures from)."""

def prepare_scan(
    points: npt.ArrayLike,
    *,
    origin: tuple[float, float, float] | None = None,
    ground: bool = True,
    min_range: float = 0.0,
    max_range: float = ...,
    min_z: float = ...,
    max_z: float = ...,
    estimate_sensor_height: bool = False,
    surface: bool = False,
    **ground_options: Unpack[_GroundOptions],
) -> PreparedScan:
    """Re-centres `points` on `origin` in float64, crops them, and removes
    the ground (zone-wise model with the given overrides; see
    `remove_ground`). With `estimate_sensor_height`, the sensor height is
    estimated from the cropped sweep (`estimate_sensor_height`) and replaces
    `sensor_height`, which is kept when the estimate is not reliable. With
    `surface`, the kept points' heights above the local ground surface are
    measured too (`kept_surface_heights`, what settling needs). Rows with a
    NaN or infinite coordinate are labelled INVALID_LABEL and take no part.
    Every point is counted in exactly one stage. Unknown options raise
    InvalidArgumentError naming them."""

def settle_points(
    points: npt.ArrayLike,
    heights: npt.ArrayLike,
    labels: npt.ArrayLike,
    scores: npt.ArrayLike,
    *,
    height: float,
    score: float,
    extent: float,
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """The points settling labels ground after the search (see `segment_scan`):
    indices into `points` ((K, 3), the segmented points), ascending, of the
    points whose `labels` segment (negative: none) is background (its
    `scores` entry below `score`, or its xy box's diagonal over `extent` m)
    and whose `heights` (`PreparedScan.kept_surface_heights`) are below
    `height` m. Returns `(settled, labels, segment_ids)`: those indices, the
    points' labels after settling (GROUND_LABEL for a settled point,
    NOISE_LABEL for a negative label, else the index among the segments that
    keep a point) and, per such segment, its index among `scores`."""

def _segment_scan_rust_defaults(points: npt.ArrayLike) -> npt.NDArray[np.int64]:
    """Rust's `segment_scan` with Rust's defaults and the geometric scorer (for tests)."""
