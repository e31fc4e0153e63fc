"""Results as data: the JSON document `ptseg segment` writes per cloud
(`to_dict`) and one row per segment as a pandas DataFrame
(`to_dataframe`), for `Segmentation` and `ScanSegmentation` alike.

`Segmentation.to_dict()`, `ScanSegmentation.to_dict()` and the command
line all go through `to_dict` here, so the file and the call can never
drift apart. The document's schema is ``schemas/segments.schema.json``
beside this module (`SCHEMA_PATH`); README "Results as data" describes it.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from . import _ptseg_rs as core
from ._ptseg_rs import InvalidArgumentError

if TYPE_CHECKING:
    import pandas

    from .scan import ScanSegmentation

__all__ = ["FORMAT", "SCHEMA_PATH", "schema", "segment_dicts", "to_dataframe", "to_dict"]

#: The document's format, its ``"format"`` field: bumped when a field
#: changes meaning or goes away (new fields may come without it).
FORMAT = "ptseg-segments/1"
#: The JSON schema (draft 2020-12) of the document.
SCHEMA_PATH = Path(__file__).parent / "schemas" / "segments.schema.json"


@lru_cache(maxsize=1)
def schema() -> dict[str, Any]:
    """The JSON schema of `to_dict`'s document, parsed."""
    doc: dict[str, Any] = json.loads(SCHEMA_PATH.read_text(encoding="utf-8"))
    return doc


def segment_dicts(geo: core.SegmentGeometry, scores: Sequence[float]) -> list[dict[str, object]]:
    """The JSON entries of the segments: score, counts, boxes, footprint."""
    return [
        {
            "label": int(geo.labels[k]),
            "score": float(scores[geo.labels[k]]),
            "num_points": int(geo.num_points[k]),
            "centroid": geo.centroid[k].tolist(),
            "range": float(geo.range[k]),
            "aabb": {"min": geo.aabb_min[k].tolist(), "max": geo.aabb_max[k].tolist()},
            "box": {
                "center": geo.box_center[k].tolist(),
                "size": geo.box_size[k].tolist(),
                "yaw": float(geo.box_yaw[k]),
            },
            "footprint": geo.footprints[k].tolist(),
        }
        for k in range(len(geo))
    ]


def _labels_block() -> dict[str, int]:
    return {
        "ground_label": core.GROUND_LABEL,
        "cropped_label": core.CROPPED_LABEL,
        "invalid_label": core.INVALID_LABEL,
        "noise_label": core.NOISE_LABEL,
    }


def _counts(stats: dict[str, Any]) -> dict[str, int]:
    """The integer counts of `stats`; timings (``*_s``) are left out, so the
    document is a function of the cloud and the options alone."""
    return {k: int(v) for k, v in stats.items() if isinstance(v, int) and not isinstance(v, bool)}


def _segmentation_dict(seg: core.Segmentation, points: npt.ArrayLike | None) -> dict[str, Any]:
    xyz = seg.points if points is None else np.asarray(points)
    if xyz is None:
        raise InvalidArgumentError(
            "this Segmentation has no points (a search over given scores): pass points=, the cloud it segments"
        )
    labels = seg.labels
    if len(xyz) != len(labels):
        raise InvalidArgumentError(f"points: {len(xyz)} points for a segmentation of {len(labels)}")
    stages = {"input": len(labels), "segments": len(seg), **_counts(dict(seg.stats))}
    return {
        "format": FORMAT,
        "mode": "foreground",
        "raw": False,
        "num_points": len(labels),
        "num_segments": len(seg),
        "objective": seg.objective,
        "objective_value": float(seg.objective_value),
        **_labels_block(),
        "stages": stages,
        "segments": segment_dicts(core.segment_geometry(xyz, labels), seg.scores),
    }


def _scan_dict(res: ScanSegmentation) -> dict[str, Any]:
    estimate = res.height_estimate
    height = {
        "value": None if res.sensor_height is None else float(res.sensor_height),
        "source": res.sensor_height_source,
        "estimate": None if estimate is None else estimate.as_dict(),
    }
    return {
        "format": FORMAT,
        "mode": "sweep",
        "raw": True,
        "num_points": int(res.labels.size),
        "num_segments": len(res),
        "objective": res.segmentation.objective,
        "objective_value": float(res.segmentation.objective_value),
        **_labels_block(),
        "origin": list(res.origin),
        "sensor_height": height,
        "stages": _counts(res.stats),
        "segments": segment_dicts(res.geometry(), res.scores),
    }


def to_dict(result: Any, *, points: npt.ArrayLike | None = None) -> dict[str, Any]:
    """The JSON document of one segmented cloud, as `ptseg segment` writes
    it (less the command line's ``input``, ``meta`` and ``detection``):
    plain Python values, ready for `json.dumps`.

    `result` is a `Segmentation` (its segments' geometry computed from the
    points it segmented, or from `points` when given) or a
    `ScanSegmentation` (in the input frame).
    """
    from .scan import ScanSegmentation

    if isinstance(result, ScanSegmentation):
        if points is not None:
            raise InvalidArgumentError("points: a ScanSegmentation keeps its own points")
        return _scan_dict(result)
    if isinstance(result, core.Segmentation):
        return _segmentation_dict(result, points)
    raise InvalidArgumentError(f"expected a Segmentation or ScanSegmentation, got {type(result).__name__}")


#: The DataFrame's columns, in order.
COLUMNS = (
    "label",
    "num_points",
    "score",
    "centroid_x",
    "centroid_y",
    "centroid_z",
    "range",
    "min_x",
    "min_y",
    "min_z",
    "max_x",
    "max_y",
    "max_z",
    "box_x",
    "box_y",
    "box_z",
    "box_length",
    "box_width",
    "box_height",
    "box_yaw",
    "footprint",
)


def _pandas() -> Any:
    try:
        import pandas
    except ImportError:
        raise ImportError("to_dataframe needs pandas: pip install 'ptseg-rs[pandas]'") from None
    return pandas


def to_dataframe(result: Any, *, points: npt.ArrayLike | None = None) -> pandas.DataFrame:
    """One row per segment (`COLUMNS`: label, points, objectness score,
    centroid, range, axis-aligned bounds, the oriented box's centre, size
    and yaw, and the footprint polygon as a list of (x, y)), from the same
    document as `to_dict`. Needs pandas (the ``pandas`` extra)."""
    pd = _pandas()
    rows = []
    for s in to_dict(result, points=points)["segments"]:
        box = s["box"]
        rows.append(
            (
                s["label"],
                s["num_points"],
                s["score"],
                *s["centroid"],
                s["range"],
                *s["aabb"]["min"],
                *s["aabb"]["max"],
                *box["center"],
                *box["size"],
                box["yaw"],
                s["footprint"],
            )
        )
    frame = pd.DataFrame.from_records(rows, columns=list(COLUMNS))
    return frame.astype({"label": "int64", "num_points": "int64"})
