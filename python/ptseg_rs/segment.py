"""`segment`: the whole pipeline, hierarchy to segmentation, in one call."""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable, Sequence
from typing import Any, Union

import numpy as np
import numpy.typing as npt

from . import _ptseg_rs
from ._ptseg_rs import InvalidArgumentError, ModelError, Segmentation
from ._warnings import WholeSweepWarning
from .models import ModelKind

__all__ = ["OBJECTIVES", "load_model", "segment"]

OBJECTIVES: tuple[str, ...] = tuple(_ptseg_rs.OBJECTIVES)

Scorer = Callable[[npt.NDArray[np.float32]], Any]
Model = Union[str, "os.PathLike[str]", Scorer, None]


def _is_geometric(model: object) -> bool:
    return isinstance(model, str) and model == "geometric"


# The metadata key of a model's score for nodes under `min_points`.
SMALL_SCORE_KEY = "ptseg.small_score"
# The metadata key of the smallest node a model was trained to score.
MIN_POINTS_KEY = "ptseg.min_points"


def model_small_score(model: object) -> float:
    """The score a model declares for the nodes too small to give it
    (metadata ``ptseg.small_score``, see the model card), else 0.0."""
    meta = getattr(model, "metadata", None)
    raw = meta.get(SMALL_SCORE_KEY) if isinstance(meta, dict) else None
    if raw is None:
        return 0.0
    try:
        value = float(raw)
    except ValueError:
        value = float("nan")
    if not 0.0 <= value <= 1.0:
        raise ModelError(f"model metadata {SMALL_SCORE_KEY} = {raw!r}: expected a score in [0, 1]")
    return value


def model_min_points(model: object) -> int | None:
    """The smallest node a model declares it scores (metadata
    ``ptseg.min_points``: it was trained on nodes of that many points or
    more), else None."""
    meta = getattr(model, "metadata", None)
    raw = meta.get(MIN_POINTS_KEY) if isinstance(meta, dict) else None
    if raw is None:
        return None
    try:
        value = int(raw)
    except ValueError:
        value = 0
    if value < 1 or str(value) != str(raw).strip():
        raise ModelError(f"model metadata {MIN_POINTS_KEY} = {raw!r}: expected a whole number of points >= 1")
    return value


def small_node_options(model: object, min_points: int | None, small_score: float | None) -> tuple[int, float]:
    """The ``min_points`` and ``small_score`` `segment` runs `model` with:
    each as given, else as the model declares it (`model_min_points`,
    `model_small_score`), else ``DEFAULT_MIN_POINTS`` and 0.0."""
    if min_points is None:
        declared = model_min_points(model)
        min_points = declared if declared is not None else _ptseg_rs.DEFAULT_MIN_POINTS
    if small_score is None:
        small_score = model_small_score(model)
    return min_points, small_score


def load_model(model: Model, kind: ModelKind = "foreground") -> Any:
    """The scorer `model` names, loaded: ``None`` is the embedded model of
    `kind` (``"foreground"`` or ``"sweep"``, see `ptseg_rs.models`), a path
    an :class:`~ptseg_rs.onnx.OnnxScorer`; ``"geometric"`` and callables
    are returned as they are. Loading a loaded model returns it unchanged, so
    callers that score many clouds (a worker of a dataset run) load once."""
    if model is None:
        from .models import default_scorer

        return default_scorer(kind)
    if isinstance(model, (str, os.PathLike)) and not _is_geometric(model):
        from .onnx import OnnxScorer

        return OnnxScorer(model)
    return model


def segment(
    points: npt.ArrayLike,
    model: Model = None,
    *,
    eps: Sequence[float] = _ptseg_rs.DEFAULT_EPS,
    objective: str = "avg",
    min_points: int | None = None,
    small_score: float | None = None,
    num_points: int | None = None,
    votes: int = 1,
    seed: int = 0,
    clip_scores: bool = False,
    compare_exact: bool = True,
    batch_size: int | None = None,
    prune: bool = True,
    keep_hierarchy: bool = False,
    min_segment_points: int = 0,
    warn_sweep: bool = True,
    z_scale: float = _ptseg_rs.DEFAULT_Z_SCALE,
    max_extent: float = float("inf"),
    max_height: float = float("inf"),
    share_ratio: float = 0.0,
    segment_cost: float = 0.0,
    fragment_radius: float = 0.0,
    heights: npt.ArrayLike | None = None,
    base_height: float = 0.0,
    base_radius: float = 0.0,
    base_glue: float = 0.0,
) -> Segmentation:
    """Segments a point cloud: hierarchy, objectness, tree search.

    Builds the Euclidean-clustering hierarchy with thresholds ``eps``, scores
    its nodes with ``model`` and returns the vertex cut that optimises
    ``objective``. All Rust work runs with the GIL released; a Python model is
    called with the GIL held, once per batch, each node at most once.

    Args:
        points: ``(N, 3)`` or ``(N, 4+)`` float array (x, y, z[, reflectance]).
        model: the objectness scorer. A path to an ``.onnx`` file (loaded as
            :class:`~ptseg_rs.onnx.OnnxScorer`), any callable taking a float32
            array ``(B, P, 3)`` of preprocessed segments and returning ``B``
            scores in ``[0, 1]`` (shape ``(B,)`` or ``(B, 1)``), ``None``
            for the learned PointNet++ model embedded in the wheel
            (``ptseg_rs/models/default.onnx``, see its MODEL_CARD.md), or
            ``"geometric"`` for the built-in geometric scorer (a size-prior
            fit, no learned model).
        eps: hierarchy thresholds in metres, strictly descending.
        objective: ``"min"`` (worst case, exact, with early exit: scores
            only what it needs), ``"avg"`` (the paper's greedy), ``"avg-exact"``
            (exact maximiser of the mean) or ``"sum"`` (exact; less
            ``segment_cost`` per segment).
        min_points: nodes with fewer points are not given to the model; they
            get ``small_score`` and are never split further. 0 or 1 disables.
            ``None`` takes the one the model declares (ONNX metadata
            ``ptseg.min_points``), else ``DEFAULT_MIN_POINTS`` (10).
        small_score: the fixed score of such small nodes, in ``[0, 1]``;
            ``None`` takes the one the model declares (ONNX metadata
            ``ptseg.small_score``), else 0.0.
        num_points: points per segment ``P``; ``None`` takes the model's own
            ``num_points`` attribute when it has one, else ``DEFAULT_NUM_POINTS``
            (1024).
        votes: resamplings per segment (at most ``MAX_VOTES``); the model
            scores each and the scores are averaged.
        seed: seed of the resampling (results depend on it, never on the
            thread count).
        clip_scores: clip model scores outside ``[0, 1]`` instead of raising
            :class:`ScorerError` (NaN always raises).
        compare_exact: for ``"avg"`` and ``"avg-exact"``, also run the other
            and fill ``exact_value`` and ``greedy_optimal``.
        batch_size: most segments per model call (``None``: as many as fit
            in ``SCORER_BATCH_FLOATS``, 4096 of 1024 points, a limit that
            always applies; Ctrl-C is seen between calls).
        prune: for ``"min"``, use the early exit (``False`` scores every node).
        keep_hierarchy: keep the hierarchy the search ran on, as
            ``Segmentation.hierarchy`` (the candidate set: `sweep_ceiling`
            measures what it can reach).
        min_segment_points: segments of the result with fewer points are
            labelled ``NOISE_LABEL`` (-4; DBSCAN-style noise), counted in
            ``stats`` (``noise_segments``, ``noise_points``) and left out
            of ``segments``. 0 (the default) keeps every segment, as the
            paper's protocol needs.
        warn_sweep: warn (`WholeSweepWarning`) when the cloud clearly
            holds ground (`estimate_sensor_height(points).has_ground`): a
            whole sweep, whose ground and walls this would join into one
            segment; `segment_scan` removes the ground first.
        z_scale: the factor on z of the hierarchy's connectivity: levels are
            the Euclidean clusterings of ``(x, y, z_scale * z)``, the
            single-linkage dendrogram of ``sqrt(dx² + dy² + (z_scale dz)²)``;
            features keep the original coordinates. 1 (the paper's) is plain
            Euclidean distance; `segment_scan` uses ``SWEEP_Z_SCALE``.
        max_extent, max_height: size gates (m): a node whose axis-aligned
            xy box has a longer diagonal than ``max_extent``, or whose z
            extent exceeds ``max_height``, scores 0 without being shown to
            the model (counted in ``stats["nodes_gated"]``). ``inf`` (the
            default) turns a gate off; `segment_scan` uses
            ``SWEEP_MAX_EXTENT`` and ``SWEEP_MAX_HEIGHT``.
        share_ratio: score sharing, in ``[0, 1]``: a node holding at least
            this share of the points of the nearest ancestor the model
            scored takes that ancestor's score instead of being shown to the
            model (``stats["nodes_shared"]``); 0 (the default) shares
            nothing; `segment_scan` uses ``SWEEP_SHARE_RATIO``.
        segment_cost: for ``objective="sum"``, the cost of a segment, in
            ``[0, 1]``: the search maximises the sum over segments of
            ``score - segment_cost``, so a split must raise the total score
            by that much per extra segment. 0 (the default) is the plain
            sum, which over-segments; `segment_scan` uses
            ``SWEEP_SEGMENT_COST``. Other objectives take none (a non-zero
            value is an `InvalidArgumentError`).
        fragment_radius: after the search, a segment under ``min_points``
            points joins the segment of its nearest point within this
            distance (m) that belongs to a larger segment (counted in
            ``stats["fragments_absorbed"]`` and ``["fragment_points"]``);
            the joined segment keeps its score. 0 (the default) keeps the
            search's segments, as the paper's protocol needs;
            `segment_scan` uses ``SWEEP_FRAGMENT_RADIUS``.
        heights, base_height, base_radius: bases. ``heights`` is ``(N,)``,
            each point's height above the ground (m; ``remove_ground(...)
            .height`` of the points kept); a point less than
            ``base_height`` high is a base, which links only through the
            raised points: it follows its nearest raised point within
            ``base_radius`` (m, on ``(x, y, z_scale * z)``) into all of
            that point's nodes, and the bases with none in reach are
            clustered among themselves. ``base_glue`` (m, at most
            ``base_radius``; 0 by default): a base also joins the nodes of
            every raised point within this distance, so the pieces of one
            object that only its base connects stay one. A strip of ground-level points
            (a curb, grass, an object's re-attached base) then no longer
            joins a car to the pole beside it. ``None`` or a 0 turns bases
            off (the default); `segment_scan` passes its kept points'
            heights with ``SWEEP_BASE_HEIGHT`` and ``SWEEP_BASE_RADIUS``.

    Returns:
        A :class:`Segmentation`; for an empty cloud, an empty one.

    Raises:
        InvalidArgumentError: bad points, eps, objective or option values.
        NonFiniteError: a NaN or infinite coordinate.
        ScorerError: the model broke its contract (count, NaN, range).
        ModelError: an ONNX file of the wrong shape.
        Exception: whatever the model itself raised, unchanged.
    """
    if segment_cost != 0.0 and objective != "sum":
        raise InvalidArgumentError(
            f"segment_cost applies to objective 'sum' only, got objective {objective!r} "
            f"with segment_cost {segment_cost}"
        )
    if warn_sweep:
        _warn_if_sweep(points)
    scorer_np: int | None = None
    model = load_model(model)
    if _is_geometric(model):
        model = None  # the Rust core's built-in scorer
    if model is not None:
        np_attr = getattr(model, "num_points", None)
        scorer_np = np_attr if isinstance(np_attr, int) else None
    if num_points is None:
        num_points = scorer_np if scorer_np is not None else _ptseg_rs.DEFAULT_NUM_POINTS
    min_points, small_score = small_node_options(model, min_points, small_score)
    return _ptseg_rs.segment(
        points,
        model,
        eps=[float(e) for e in eps],
        objective=objective,
        min_points=min_points,
        small_score=small_score,
        num_points=num_points,
        votes=votes,
        seed=seed,
        clip_scores=clip_scores,
        compare_exact=compare_exact,
        batch_size=batch_size,
        prune=prune,
        scorer_num_points=scorer_np,
        keep_hierarchy=keep_hierarchy,
        min_segment_points=min_segment_points,
        z_scale=z_scale,
        max_extent=max_extent,
        max_height=max_height,
        share_ratio=share_ratio,
        segment_cost=segment_cost,
        fragment_radius=fragment_radius,
        heights=heights,
        base_height=base_height,
        base_radius=base_radius,
        base_glue=base_glue,
    )


#: Clouds smaller than this are not checked for ground (no sweep is).
_SWEEP_CHECK_POINTS = 2000


def _warn_if_sweep(points: npt.ArrayLike) -> None:
    arr = np.asarray(points)
    if arr.ndim != 2 or arr.shape[0] < _SWEEP_CHECK_POINTS or arr.shape[1] < 3 or arr.dtype.kind not in "fiu":
        return  # too small to be a sweep, or not points: `segment` says what is wrong
    if not np.isfinite(arr[:, :3]).all():
        return  # `segment` refuses it, naming segment_scan
    e = _ptseg_rs.estimate_sensor_height(arr)
    if e.has_ground:
        warnings.warn(
            f"{len(arr)} points that look like a whole sweep: {100 * e.ground_share:.0f} % of them lie in a ground "
            f"plane {e.height:.2f} m below the sensor; segment expects a cloud without background (ground and walls "
            "would become one segment): use segment_scan, which removes the ground first (warn_sweep=False "
            "silences this)",
            WholeSweepWarning,
            stacklevel=3,
        )
