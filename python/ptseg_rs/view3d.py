"""An interactive 3-D view of a cloud as one self-contained HTML file: WebGL,
no network, no external script. Points are coloured by segment (the colours
of the bird's-eye pictures), KITTI boxes are drawn as white wireframes, and
several colourings of the same cloud (a segmentation, the ground truth) can
be switched in the page. The page itself is `view3d.html` beside this
module, with the title and the data filled in."""

from __future__ import annotations

import base64
import html
import json
import os
import re
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt

from . import _ptseg_rs as core
from ._ptseg_rs import InvalidArgumentError
from .stream.outputs import atomic_write

__all__ = ["write_html"]

# The twelve edges of a box from `box_corners` (bottom 0-3, top 4-7), as
# corner indices in pairs.
_EDGES = np.array([0, 1, 1, 2, 2, 3, 3, 0, 4, 5, 5, 6, 6, 7, 7, 4, 0, 4, 1, 5, 2, 6, 3, 7])


def _b64(a: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(a).tobytes()).decode("ascii")


def _layers(labels: npt.ArrayLike | Mapping[str, npt.ArrayLike] | None, n: int) -> dict[str, np.ndarray]:
    if labels is None:
        return {"points": np.full(n, -1, np.int64)}
    named = labels if isinstance(labels, Mapping) else {"segments": labels}
    if not named:
        raise InvalidArgumentError("labels: give at least one colouring")
    out = {}
    for name, lab in named.items():
        arr = np.asarray(lab)
        if arr.ndim != 1 or len(arr) != n or not np.issubdtype(arr.dtype, np.integer):
            raise InvalidArgumentError(
                f"labels {name!r}: expected {n} integer labels, got shape {arr.shape} of {arr.dtype}"
            )
        out[str(name)] = arr.astype(np.int64)
    return out


def write_html(
    path: str | os.PathLike[str],
    points: npt.ArrayLike,
    labels: npt.ArrayLike | Mapping[str, npt.ArrayLike] | None = None,
    *,
    boxes: Sequence[core.Label] | None = None,
    calib: core.Calib | None = None,
    title: str = "ptseg",
) -> Path:
    """Writes a 3-D view of `points` ((N, 3+) in the velodyne frame) to
    `path`, atomically, and returns the path.

    `labels` colours the points: one (N,) integer array, or a mapping from a
    name to such an array for several colourings to switch between (keys 1,
    2, ... or the buttons); negative labels are grey. `boxes` (with the
    frame's `calib`) are drawn as wireframes; DontCare labels are skipped.
    In the page: drag to orbit, shift-drag or right-drag to pan, wheel to
    zoom, +/- for the point size, b for the boxes, r to reset the view.
    """
    xyz = np.asarray(points, dtype=np.float32)
    if xyz.ndim != 2 or xyz.shape[1] < 3:
        raise InvalidArgumentError(f"points: expected an (N, 3+) array, got shape {xyz.shape}")
    xyz = np.ascontiguousarray(xyz[:, :3])
    if len(xyz) == 0:
        raise InvalidArgumentError("points: the cloud is empty")
    bad = ~np.isfinite(xyz).all(axis=1)
    if bad.any():
        raise InvalidArgumentError(
            f"points: {int(bad.sum())} of {len(xyz)} points are not finite (the first is row {int(np.argmax(bad))})"
        )
    layers = _layers(labels, len(xyz))
    edges = np.zeros((0, 3), np.float32)
    if boxes:
        if calib is None:
            raise InvalidArgumentError("boxes need the frame's calib")
        corners = [core.box_corners(b, calib) for b in boxes if not b.is_dontcare]
        if corners:
            edges = np.concatenate([c[_EDGES] for c in corners])
    data = {
        "title": title,
        "count": len(xyz),
        "points": _b64(xyz),
        "layers": [
            {"name": name, "colors": _b64(core.label_colors(lab)), "segments": int(len(np.unique(lab[lab >= 0])))}
            for name, lab in layers.items()
        ],
        "edges": _b64(edges),
        "boxes": len(edges) // 24,
    }
    template = (Path(__file__).parent / "view3d.html").read_text(encoding="utf-8")
    fills = {"__TITLE__": html.escape(title), "__DATA__": _script_json(data)}
    # One pass over the template: a title holding "__DATA__" stays text.
    page = re.sub("__TITLE__|__DATA__", lambda m: fills[m.group(0)], template)
    atomic_write(path, page.encode("utf-8"))
    return Path(path)


def _script_json(data: object) -> str:
    """`data` as JSON that is inert inside a ``<script>`` element: ``<``,
    ``>`` and ``&`` are written as ``\\u003c``-style escapes (so neither
    ``</script>`` nor ``<!--`` can end or change the element, whatever a
    title or layer name holds), and ``ensure_ascii`` escapes U+2028 and
    U+2029 with every other non-ASCII character. JSON.parse reads the
    escapes back as the same characters."""
    text = json.dumps(data, ensure_ascii=True)
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")
