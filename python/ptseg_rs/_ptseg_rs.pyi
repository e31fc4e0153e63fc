"""Type stubs for the compiled core `ptseg_rs._ptseg_rs`."""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import TypedDict

import numpy as np
import numpy.typing as npt

__version__: str

class PtsegError(Exception):
    """Base class of the errors ptseg_rs raises."""

class ParseError(PtsegError):
    """A file's content is malformed (file and line are in the message)."""

class InvalidArgumentError(PtsegError):
    """An argument is outside what the function accepts."""

class NonFiniteError(InvalidArgumentError):
    """A point cloud holds a NaN or infinite coordinate."""

class ScorerError(PtsegError):
    """An objectness scorer failed or broke its contract."""

class ModelError(PtsegError):
    """An objectness model could not be loaded or has the wrong shape."""

def num_threads() -> int:
    """Number of worker threads Rust work uses (`PTSEG_NUM_THREADS` caps it)."""

def _after_fork_in_child() -> None: ...

# --- KITTI I/O and ground truth ---------------------------------------------

# Imported here rather than at the top so that each section merges on its own.
from collections.abc import Iterator, Sequence  # noqa: E402
from os import PathLike  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Literal  # noqa: E402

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

    def __init__(
        self,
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
    ) -> None: ...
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

    def __init__(self, root: _Path, split: _Path | Sequence[str] | None = None) -> None: ...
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

class KittiTrackingDataset:
    """One sequence of a tracking folder: ``velodyne/SSSS/NNNNNN.bin``,
    ``label_02/SSSS.txt`` (optional) and ``calib/SSSS.txt`` (tracking key
    names). Calib and labels are read on opening, scans per frame.
    Indexing takes a frame number; a frame without objects has ``[]`` labels.
    """

    def __init__(self, root: _Path, sequence: str | int) -> None: ...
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

class ErrorTable:
    """Under/over-segmentation counts (the paper's Table I) of one or more frames.

    An object is under-segmented when its best-matching segment C* has
    |C* & G| / |C*| < 2/3 and over-segmented when |C* & G| / |G| < 1; the
    match is the segment with the largest intersection (ties: the smaller).
    Percentages are of the objects judged; "near" means the object's point
    centroid lies within 15 m of the sensor.
    """

    def __init__(self) -> None:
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

def error_table(truth: GroundTruth, labels: npt.ArrayLike, *, ignore_shared: bool = False) -> ErrorTable:
    """The error table of a segmentation of the cloud `truth` describes.

    `labels` holds one non-negative segment id per point. Objects without
    points are skipped, and so are objects whose box shares points with
    another box, unless `ignore_shared` is true: then only the shared points
    are left out (of the objects and of the segments).
    """

def evaluate_objects(truth: GroundTruth, labels: npt.ArrayLike, *, ignore_shared: bool = False) -> list[dict[str, object]]:
    """Per-object verdicts: dicts with keys object, class, range, segment,
    intersection, segment_size, object_size, under, over."""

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
    def labels(self) -> list[Label]:
        """One KITTI label per object (rectified camera coordinates)."""
    @property
    def calib(self) -> Calib:
        """The nominal calibration the labels use."""
    @property
    def seed(self) -> int:
        """The seed the frame was simulated with."""

def simulate(
    seed: int = 0,
    *,
    clutter: bool = False,
    max_slope: float = 0.01,
    min_range: float = 5.0,
    max_range: float = 60.0,
    parked_per_side: int = 8,
    moving_vehicles: int = 4,
    pedestrian_groups: int = 3,
    others: int = 4,
    range_noise: float = 0.02,
    dropout: float = 0.05,
) -> SimulatedFrame:
    """Simulates one sweep of a KITTI-like 64-beam LiDAR (HDL-64E layout, 1.73 m
    high) over a random street: parked rows with small gaps, moving vehicles,
    groups of pedestrians, cyclists, seated persons and misc objects between
    `min_range` and `max_range`; `clutter` adds walls, poles and trees.
    Deterministic for a seed.
    """

def simulate_dataset(
    out: str | os.PathLike[str],
    frames: int,
    seed: int = 0,
    *,
    progress: Callable[[int, int], object] | None = None,
    clutter: bool = False,
    max_slope: float = 0.01,
    min_range: float = 5.0,
    max_range: float = 60.0,
    parked_per_side: int = 8,
    moving_vehicles: int = 4,
    pedestrian_groups: int = 3,
    others: int = 4,
    range_noise: float = 0.02,
    dropout: float = 0.05,
) -> list[str]:
    """Simulates `frames` frames into `out` (velodyne/, label_2/, calib/; ids
    000000, 000001, ...), calling `progress(done, total)` after each frame.
    Files are written atomically. Returns the ids."""

def render_bev_image(
    points: npt.ArrayLike,
    labels: npt.ArrayLike | None = None,
    *,
    boxes: list[Label] | None = None,
    calib: Calib | None = None,
    size: int = 800,
    extent: float = 40.0,
) -> npt.NDArray[np.uint8]:
    """A top-down picture (x up, y left; `extent` metres each side of the
    sensor) as an (size, size, 3) uint8 array. Points are coloured by label
    (negative labels grey); `boxes` (with `calib`) are outlined in white."""

def write_png(path: str | os.PathLike[str], image: npt.NDArray[np.uint8]) -> None:
    """Writes an (H, W, 3) uint8 image as PNG, atomically."""

# --- raw scans ---------------------------------------------------------------

def read_points(path: str | os.PathLike[str]) -> npt.NDArray[np.float64]:
    """A point cloud file as float64, shape (N, 4) (x, y, z, intensity) or
    (N, 3) when the file has no intensity field.

    The format follows the extension: .bin (KITTI), .npy, .pcd (ascii,
    binary, binary_compressed), .ply (ascii, binary little/big endian),
    .las/.laz (through the `las` crate; intensity is the raw 16-bit count,
    coordinates are stored to the millimetre). Rows with NaN or infinite coordinates are skipped with a
    RuntimeWarning that says how many. Errors name the file: ParseError for
    malformed content, InvalidArgumentError for an unknown extension,
    FileNotFoundError for a missing file.
    """

def write_points(
    path: str | os.PathLike[str],
    points: npt.ArrayLike,
    *,
    binary: bool = True,
    double: bool = False,
    intensity: bool = True,
) -> None:
    """Writes an (N, 3) or (N, 4+) array in the format of the extension
    (.bin is always float32 with intensity); `double` stores float64
    coordinates, `binary=False` writes ascii PCD/PLY."""

class GroundResult:
    """The result of `remove_ground`."""

    @property
    def mask(self) -> npt.NDArray[np.bool_]:
        """(N,) true for ground points."""
    @property
    def height(self) -> npt.NDArray[np.float32]:
        """(N,) signed height of each point above the plane that judged it (m)."""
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
    def bins(self) -> dict[str, object]:
        """The per-bin ground model: arrays zone, ring, sector, points, ground
        (int64, shape (B,)), plane and step ((B, 4) nx, ny, nz, d in the
        sensor frame, NaN where none), flatness (B,), mean ((B, 3) centroid
        of the plane's inliers) and status (list of "empty", "too_few",
        "ground", "not_upright", "too_high", "degenerate")."""
    def height_at(self, xy: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Ground height under each (x, y) row (input frame), shape (M,)."""

def remove_ground(
    points: npt.ArrayLike,
    *,
    origin: tuple[float, float, float] | None = None,
    sensor_height: float | None = None,
    zone_edges: list[float] | None = None,
    rings_per_zone: list[int] | None = None,
    sectors_per_zone: list[int] | None = None,
    distance: float | None = None,
    seed_margin: float | None = None,
    uprightness: float | None = None,
    max_step: float | None = None,
    elevation: list[float] | None = None,
    flatness: list[float] | None = None,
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

    `points` is (N, 3) or (N, 4+), float32 or float64, with the sensor at
    `origin` (default: (0, 0, 0) for clouds within 1 km of the origin, else
    their bounding-box centre rounded to metres; pass the sensor position
    for map-frame clouds). Coordinates are re-centred in float64 first.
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

class SegmentGeometry:
    """Per-segment geometry, in the input frame; S segments."""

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
    """Boxes, footprints, centroids and ranges of the segments of `labels`
    (segment k = the points labelled k; negative labels belong to none).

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

class PreparedScan:
    """A sweep after re-centring, crops and ground removal."""

    @property
    def origin(self) -> tuple[float, float, float]:
        """The subtracted origin (the sensor position in the input frame)."""
    @property
    def labels(self) -> npt.NDArray[np.int64]:
        """(N,) GROUND_LABEL, CROPPED_LABEL, or 0 for kept points."""
    @property
    def kept(self) -> npt.NDArray[np.int64]:
        """(K,) indices of the kept points, ascending."""
    @property
    def kept_points(self) -> npt.NDArray[np.float32]:
        """(K, 3) the kept points, re-centred (origin subtracted)."""
    @property
    def counts(self) -> dict[str, int]:
        """input, skipped, cropped_range, cropped_height, ground, kept."""
    @property
    def ground_s(self) -> float:
        """Seconds spent re-centring, cropping and removing the ground."""

def prepare_scan(
    points: npt.ArrayLike,
    *,
    origin: tuple[float, float, float] | None = None,
    ground: bool = True,
    min_range: float = 0.0,
    max_range: float = ...,
    min_z: float = ...,
    max_z: float = ...,
    sensor_height: float | None = None,
    distance: float | None = None,
    max_step: float | None = None,
) -> PreparedScan:
    """Re-centres `points` on `origin` in float64, crops them, and removes
    the ground (zone-wise model with the given overrides; see
    `remove_ground`). Every point is counted in exactly one stage."""
