"""`segment_scan`: a raw sweep to segments, ground removal included."""

from __future__ import annotations

import functools
import os
import time
import warnings
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, Union

import numpy as np
import numpy.typing as npt

from . import _ptseg_rs
from ._warnings import SensorHeightWarning

if TYPE_CHECKING:
    import pandas

__all__ = [
    "CROPPED_LABEL",
    "GROUND_LABEL",
    "INVALID_LABEL",
    "NOISE_LABEL",
    "SCAN_DEFAULTS",
    "ScanSegmentation",
    "segment_scan",
]

#: Label of ground points in `ScanSegmentation.labels`.
GROUND_LABEL: int = _ptseg_rs.GROUND_LABEL
#: Label of points removed by the range or height crop.
CROPPED_LABEL: int = _ptseg_rs.CROPPED_LABEL
#: Label of invalid points: a NaN or infinite coordinate (a missing return).
INVALID_LABEL: int = _ptseg_rs.INVALID_LABEL
#: Label of noise points: segments under ``min_segment_points`` points.
NOISE_LABEL: int = _ptseg_rs.NOISE_LABEL

Model = Union[str, "os.PathLike[str]", Callable[[npt.NDArray[np.float32]], Any], None]

#: `segment_scan` warns about an unreliable sensor-height estimate from
#: this many valid points on (no sweep is smaller).
_WARN_POINTS = 2000


class ScanSegmentation:
    """The result of `segment_scan`: every input point has a label.

    Attributes:
        labels: int64, one per input point in input order: ``(N,)`` for an
            ``(N, C)`` input, ``(H, W)`` for an organised ``(H, W, C)`` one;
            ``k >= 0`` for segment ``k``, ``GROUND_LABEL`` (-1) for ground,
            ``CROPPED_LABEL`` (-2) for points outside the range/height crop,
            ``INVALID_LABEL`` (-3) for points with a NaN or infinite
            coordinate, ``NOISE_LABEL`` (-4) for points of segments under
            ``min_segment_points``.
        segments: per segment, the ``int64`` indices of its points in the
            input (flat indices for an organised input:
            ``np.unravel_index(segment, labels.shape)`` gives the pixels).
        scores: ``(S,)`` float32 objectness of each segment.
        segment_ids: ``(S,)`` int64, each segment's index in
            ``segmentation``: a segment whose points all settled (see
            `segment_scan`'s ``settle_height``) is in ``segmentation`` only,
            so the numbers differ after it.
        origin: the sensor position subtracted before any float32 work.
        stats: per-stage point counts (``input``, ``invalid``,
            ``cropped_range``, ``cropped_height``, ``ground``, ``kept``,
            ``segments``; ``input == invalid + cropped_range +
            cropped_height + ground + kept``; ``reattached`` of the kept
            points were given back by re-attachment, and ``settled`` of them
            went to the ground after the search, ``GROUND_LABEL`` in
            ``labels``) and timings in seconds
            (``prepare_s`` for re-centring, crop and ground removal, split
            into ``crop_s``, ``sensor_height_s``, ``ground_fit_s``,
            ``reattach_s`` and ``surface_s``; ``settle_s`` for settling,
            the surface included; the
            search's ``hierarchy_s``,
            ``preprocess_s``, ``scoring_s``, ``search_s``, and ``total_s``
            for the whole call), plus the search's node counters,
            ``noise_segments`` and ``noise_points``, ``sensor_height`` (the
            height the ground was fitted with) and
            ``sensor_height_estimated`` (True when estimated from the sweep).
        segmentation: the search's own `Segmentation` of the kept points
            (settled points still in their segments).
        kept: ``(K,)`` int64 input indices (flat) of the kept points, the
            points the search segmented, ascending: point ``j`` of
            ``segmentation`` (and of its ``hierarchy``) is input point
            ``kept[j]``.
        sensor_height: the sensor height (m) the ground model used, ``None``
            with ``ground=False``.
        sensor_height_source: ``"given"`` (the argument), ``"estimated"``
            (from the sweep), ``"default"`` (1.73 m: no reliable ground
            plane was found to estimate from) or ``None`` (no ground removal).
        height_estimate: the `SensorHeightEstimate` when one was made.
    """

    def __init__(
        self,
        prepared: Any,
        seg: Any,
        total_s: float,
        shape: tuple[int, ...] | None = None,
        settled: tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], npt.NDArray[np.int64]] | None = None,
    ) -> None:
        kept = prepared.kept
        # The prepared scan is segment_scan's own and goes with this call:
        # its label array (a fresh int64 array) is filled in place.
        labels = np.asarray(prepared.labels, dtype=np.int64)
        kept_labels = np.asarray(seg.labels, dtype=np.int64)
        scores = np.asarray(seg.scores, dtype=np.float32)
        self._settled = np.zeros(len(kept_labels), dtype=bool)
        if settled is not None and len(settled[0]):
            # `_ptseg_rs.settle_points`' answer: the settled points, the
            # labels renumbered past the segments that settled whole (as
            # Rust's ScanSegmentation), and each segment's search index.
            points, kept_labels, self.segment_ids = settled
            self._settled[points] = True
            scores = scores[self.segment_ids]
        else:
            self.segment_ids: npt.NDArray[np.int64] = np.arange(len(scores), dtype=np.int64)
        self._kept_labels = kept_labels
        labels[kept] = kept_labels
        self.labels: npt.NDArray[np.int64] = labels if shape is None else labels.reshape(shape)
        self.scores: npt.NDArray[np.float32] = scores
        self.origin: tuple[float, float, float] = prepared.origin
        self.segmentation = seg
        self.kept: npt.NDArray[np.int64] = np.asarray(kept, dtype=np.int64)
        self._kept_points = prepared.kept_points
        stats: dict[str, float] = dict(prepared.counts)
        stats["segments"] = len(scores)
        stats["settled"] = int(self._settled.sum())
        stats["prepare_s"] = prepared.ground_s
        # The split of prepare_s: re-centring and crops, the sensor-height
        # estimate, the ground model's fit, re-attachment.
        stats.update(prepared.times)
        stats.update(seg.stats)
        stats["total_s"] = total_s
        self.sensor_height: float | None = prepared.sensor_height
        self.height_estimate: _ptseg_rs.SensorHeightEstimate | None = prepared.height_estimate
        estimate = self.height_estimate
        if self.sensor_height is None:
            self.sensor_height_source: str | None = None
        elif estimate is None:
            self.sensor_height_source = "given"
        else:
            self.sensor_height_source = "estimated" if estimate.reliable else "default"
        if self.sensor_height is not None:
            stats["sensor_height"] = float(self.sensor_height)
            stats["sensor_height_estimated"] = self.sensor_height_source == "estimated"
        self.stats = stats

    @functools.cached_property
    def segments(self) -> list[npt.NDArray[np.int64]]:
        """Per segment, the ``int64`` input indices of its points (built on
        first use: a sweep's few hundred arrays cost about half a
        millisecond, which a caller of ``labels`` alone need not pay)."""
        kept = self.kept
        search = self.segmentation.segments
        if not self._settled.any():
            return [kept[np.asarray(s, dtype=np.int64)] for s in search]
        out = []
        for s in self.segment_ids:
            idx = np.asarray(search[s], dtype=np.int64)
            out.append(kept[idx[~self._settled[idx]]])
        return out

    def __len__(self) -> int:
        return len(self.scores)

    @property
    def ground_mask(self) -> npt.NDArray[np.bool_]:
        """``(N,)`` true for ground points."""
        return self.labels == GROUND_LABEL

    def geometry(self, method: str = "lshape") -> _ptseg_rs.SegmentGeometry:
        """Boxes, footprints, centroids and ranges of the segments, in the
        input frame (computed in the re-centred frame, then shifted back)."""
        return _ptseg_rs.segment_geometry(
            self._kept_points, self._kept_labels, method=method, origin=(0.0, 0.0, 0.0), offset=self.origin
        )

    def to_dict(self) -> dict[str, Any]:
        """The result as `ptseg segment` writes it per cloud (see
        `ptseg_rs.export.to_dict` and ``schemas/segments.schema.json``)."""
        from .export import to_dict

        return to_dict(self)

    def to_dataframe(self) -> pandas.DataFrame:
        """One row per segment (label, points, score, centroid, range,
        bounds, oriented box, footprint) as a pandas DataFrame; needs the
        ``pandas`` extra."""
        from .export import to_dataframe

        return to_dataframe(self)

    def __repr__(self) -> str:
        return f"ScanSegmentation(points={len(self.labels)}, segments={len(self)}, ground={self.stats['ground']})"


#: `segment_scan`'s defaults, read from the extension module (Rust's
#: ``ScanOptions::default()`` and ``SegmentOptions::sweep()``), never restated.
SCAN_DEFAULTS: dict[str, Any] = dict(_ptseg_rs.SCAN_DEFAULTS)
_D = SCAN_DEFAULTS


def segment_scan(
    points: npt.ArrayLike,
    model: Model = None,
    *,
    origin: Sequence[float] | None = _D["origin"],
    ground: bool = _D["ground"],
    sensor_height: float | None = _D["sensor_height"],
    ground_distance: float = _D["ground_distance"],
    max_step: float = _D["max_step"],
    reattach_height: float = _D["reattach_height"],
    reattach_radius: float = _D["reattach_radius"],
    reattach_floor_height: float = _D["reattach_floor_height"],
    reattach_floor_radius: float = _D["reattach_floor_radius"],
    min_range: float = _D["min_range"],
    max_range: float = _D["max_range"],
    min_z: float = _D["min_z"],
    max_z: float = _D["max_z"],
    eps: Sequence[float] = _D["eps"],
    z_scale: float = _D["z_scale"],
    objective: str = _D["objective"],
    min_points: int = _D["min_points"],
    max_extent: float = _D["max_extent"],
    max_height: float = _D["max_height"],
    share_ratio: float = _D["share_ratio"],
    segment_cost: float | None = None,
    fragment_radius: float = _D["fragment_radius"],
    base_height: float = _D["base_height"],
    base_radius: float = _D["base_radius"],
    base_glue: float = _D["base_glue"],
    settle_height: float = _D["settle_height"],
    settle_score: float = _D["settle_score"],
    settle_extent: float = _D["settle_extent"],
    **segment_options: Any,
) -> ScanSegmentation:
    """Segments a raw LiDAR sweep: re-centring, crops, ground removal (with
    re-attachment of object bases), then the hierarchy, objectness and
    search of `segment` on what is left.

    The defaults are the sweep defaults (``SCAN_DEFAULTS``, Rust's
    ``ScanOptions::default()`` and ``SegmentOptions::sweep()``), not
    `segment`'s: the anisotropic hierarchy ``SWEEP_EPS`` on ``(x, y,
    SWEEP_Z_SCALE * z)``, ``objective=SWEEP_OBJECTIVE`` (the sum less
    ``SWEEP_SEGMENT_COST`` per segment) and the size gates.

    Args:
        points: ``(N, 3)`` or ``(N, 4+)`` array, float32 or float64 (use
            float64 for map-frame coordinates: they are re-centred in float64
            before anything is narrowed to float32), or an organised
            ``(H, W, 3|4+)`` one (labels come back ``(H, W)``). Rows with a
            NaN or infinite coordinate are labelled ``INVALID_LABEL``.
        model: ``None`` for the embedded sweep model (``sweep.onnx``,
            trained on ground-removed sweeps as well as on segment clouds;
            see MODEL_CARD.md), else as for `segment`: ``"geometric"``, an
            ``.onnx`` path or a callable.
        origin: the sensor position in the input frame. Default: ``(0, 0,
            0)`` for clouds whose per-axis median point is within 1 km of the
            origin, else that median rounded to metres, so a stray far point
            moves nothing (pass the sensor position for map-frame clouds:
            ground removal assumes the sensor at the origin).
        ground: remove the ground (zone-wise model, see `remove_ground`).
        sensor_height: the sensor's height above the ground (m). ``None``
            (the default) estimates it from the sweep
            (`estimate_sensor_height`: the lowest dense plane below the
            sensor) and warns (`SensorHeightWarning`) when the estimate is
            unreliable (clouds of 2,000 points or more); without any ground
            plane to estimate from, the ground model falls back to 1.73 m
            (KITTI's mount).
        ground_distance, max_step: the ground model's inlier distance and
            curb step (m).
        reattach_height, reattach_radius: re-attachment (m): a ground point
            more than ``reattach_height`` above its bin's plane and within
            ``reattach_radius`` of a non-ground point goes back to the
            objects; ``reattach_radius=0`` turns it off.
        reattach_floor_height, reattach_floor_radius: re-attachment's second
            rule (m): a ground point more than ``reattach_floor_height``
            above the local floor (the lowest ground point of the 3 x 3
            cells of ``FLOOR_CELL`` around it) and within
            ``reattach_floor_radius`` of a non-ground point goes back too;
            ``reattach_floor_radius=0`` turns it off.
        min_range, max_range: xy range crop around the origin (m).
        min_z, max_z: height crop (m, relative to the origin).
        eps, z_scale, objective, min_points, max_extent, max_height,
            share_ratio: as for `segment`, with the sweep defaults.
        fragment_radius: as for `segment`, with the sweep default: a
            segment under ``min_points`` points joins the segment of its
            nearest point within ``SWEEP_FRAGMENT_RADIUS`` (m) that belongs
            to a larger one.
        base_height, base_radius, base_glue: as for `segment`, on the kept
            points' heights above the ground model (``SWEEP_BASE_HEIGHT``,
            ``SWEEP_BASE_RADIUS``, ``SWEEP_BASE_GLUE``; without ground removal there are no
            heights and no bases).
        settle_height, settle_score, settle_extent: settling, after the
            search (``SWEEP_SETTLE_HEIGHT``, ``SWEEP_SETTLE_SCORE``,
            ``SWEEP_SETTLE_EXTENT``; with ground removal only): a segment
            scoring below ``settle_score``, or whose xy box has a diagonal
            over ``settle_extent`` m, is background, and its points less than
            ``settle_height`` m above the local ground surface (the lower of
            their bin's plane and the mean height of the ground in the 5 x 5
            m around them) are labelled ground. The zone model's planes miss
            grass and verges 0.13-0.3 m above them; the search tells the
            grass under a hedge from a car's base. ``settle_height=0`` turns
            it off.
        segment_cost: as for `segment`; ``None`` (the default) takes
            ``SWEEP_SEGMENT_COST`` with ``objective="sum"`` and 0 with the
            others. With ``objective="sum"``, nodes under ``min_points``
            score 0 unless ``small_score`` is passed (a model's declared
            small-node score is for the paper's objectives: above the cost,
            every fragment would pay for its own split).
        **segment_options: passed to `segment` (``votes``, ``seed``,
            ``min_segment_points``, ...; ``keep_hierarchy=True`` keeps the
            candidate set as ``segmentation.hierarchy``, over the points
            ``kept``).

    Returns:
        A `ScanSegmentation`, one label per input point in input order;
        ground points are labelled ``GROUND_LABEL`` (-1), cropped points
        ``CROPPED_LABEL`` (-2), invalid ones ``INVALID_LABEL`` (-3), noise
        ``NOISE_LABEL`` (-4), and ``stats`` says how many points each stage
        removed (``reattached``: how many of the kept points re-attachment
        gave back) and which sensor height the ground model used.
    """
    from .segment import load_model, segment

    t0 = time.perf_counter()
    # The rule is checked before any work (Rust's Settle::validate).
    none = np.zeros(0, dtype=np.float32)
    _ptseg_rs.settle_points(
        np.zeros((0, 3), np.float32), none, none, none, height=settle_height, score=settle_score, extent=settle_extent
    )
    shape = None
    arr = np.asarray(points)
    if arr.ndim == 3:
        shape = arr.shape[:2]
        arr = arr.reshape(-1, arr.shape[2])
    prepared = _ptseg_rs.prepare_scan(
        arr,
        origin=None if origin is None else tuple(float(v) for v in origin),
        ground=ground,
        min_range=min_range,
        max_range=max_range,
        min_z=min_z,
        max_z=max_z,
        sensor_height=sensor_height,
        distance=ground_distance,
        max_step=max_step,
        reattach_height=reattach_height,
        reattach_radius=reattach_radius,
        reattach_floor_height=reattach_floor_height,
        reattach_floor_radius=reattach_floor_radius,
        estimate_sensor_height=ground and sensor_height is None,
        surface=ground and settle_height > 0,
    )
    estimate = prepared.height_estimate
    # Clouds too small to be a sweep (tests, fragments) are not warned about.
    if estimate is not None and not estimate.reliable and estimate.points >= _WARN_POINTS:
        if estimate.height is None:
            what = f"{estimate.doubt}: the ground model assumes 1.73 m"
        else:
            h = estimate.height
            what = (
                f"the sensor height estimated from the sweep, {h:.2f} m, is unreliable ({estimate.doubt}): "
                "the ground model assumes 1.73 m"
            )
        warnings.warn(f"{what}; pass sensor_height= (m)", SensorHeightWarning, stacklevel=2)
    if segment_cost is None:
        segment_cost = _D["segment_cost"] if objective == "sum" else 0.0
    if objective == "sum":
        # Under a cost per segment a small node that scores more than the
        # cost pays for its own split: a model's small-node score for the
        # paper's objectives (default.onnx declares 0.5) would shatter a
        # sweep into fragments.
        segment_options.setdefault("small_score", 0.0)
    segment_options.setdefault("warn_sweep", False)
    seg = segment(
        prepared.kept_points,
        load_model(model, "sweep"),
        eps=eps,
        z_scale=z_scale,
        objective=objective,
        min_points=min_points,
        max_extent=max_extent,
        max_height=max_height,
        share_ratio=share_ratio,
        segment_cost=segment_cost,
        fragment_radius=fragment_radius,
        # Bases off: no heights to hand over and check.
        heights=prepared.kept_heights if base_height > 0 and base_radius > 0 else None,
        base_height=base_height,
        base_radius=base_radius,
        base_glue=base_glue,
        **segment_options,
    )
    settled = None
    t_settle = time.perf_counter()
    if settle_height > 0 and prepared.kept_surface_heights is not None:
        settled = _ptseg_rs.settle_points(
            prepared.kept_points,
            prepared.kept_surface_heights,
            seg.labels,
            seg.scores,
            height=settle_height,
            score=settle_score,
            extent=settle_extent,
        )
    settle_s = time.perf_counter() - t_settle
    result = ScanSegmentation(prepared, seg, time.perf_counter() - t0, shape, settled)
    result.stats["settle_s"] = result.stats.get("surface_s", 0.0) + settle_s
    return result
