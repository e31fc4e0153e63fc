"""The objectness models embedded in the wheel (see MODEL_CARD.md beside
them): ``default.onnx`` for segment clouds (the paper's protocol: the
background already removed), used by `segment`, and ``sweep.onnx`` for
ground-removed whole sweeps, used by `segment_scan`."""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Literal

from .._ptseg_rs import InvalidArgumentError

if TYPE_CHECKING:
    from ..onnx import OnnxScorer

__all__ = ["DEFAULT_MODEL", "MODELS", "ModelKind", "default_model_path", "default_scorer"]

ModelKind = Literal["foreground", "sweep"]

#: The file and the environment variable that overrides it, per kind.
MODELS: dict[str, tuple[str, str]] = {
    "foreground": ("default.onnx", "PTSEG_DEFAULT_MODEL"),
    "sweep": ("sweep.onnx", "PTSEG_SWEEP_MODEL"),
}
DEFAULT_MODEL = MODELS["foreground"][0]


def default_model_path(kind: ModelKind = "foreground") -> Path:
    """Path of the embedded model of `kind`; ``PTSEG_DEFAULT_MODEL``
    (foreground) or ``PTSEG_SWEEP_MODEL`` (sweep) overrides it."""
    if kind not in MODELS:
        raise InvalidArgumentError(f"kind: expected one of {sorted(MODELS)}, got {kind!r}")
    name, env = MODELS[kind]
    override = os.environ.get(env)
    return Path(override) if override else Path(__file__).with_name(name)


@lru_cache(maxsize=4)
def _scorer(path: str) -> OnnxScorer:
    from ..onnx import OnnxScorer

    return OnnxScorer(path)


def default_scorer(kind: ModelKind = "foreground") -> OnnxScorer:
    """The embedded model of `kind` as an :class:`~ptseg_rs.onnx.OnnxScorer`,
    loaded once per process."""
    return _scorer(os.fspath(default_model_path(kind)))
