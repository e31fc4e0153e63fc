"""The objectness model embedded in the wheel (see MODEL_CARD.md beside it)."""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ..onnx import OnnxScorer

__all__ = ["DEFAULT_MODEL", "default_model_path", "default_scorer"]

DEFAULT_MODEL = "default.onnx"


def default_model_path() -> Path:
    """Path of the embedded default model; ``PTSEG_DEFAULT_MODEL`` overrides it."""
    override = os.environ.get("PTSEG_DEFAULT_MODEL")
    return Path(override) if override else Path(__file__).with_name(DEFAULT_MODEL)


@lru_cache(maxsize=4)
def _scorer(path: str) -> OnnxScorer:
    from ..onnx import OnnxScorer

    return OnnxScorer(path)


def default_scorer() -> OnnxScorer:
    """The embedded model as an :class:`~ptseg_rs.onnx.OnnxScorer`, loaded once
    per process."""
    return _scorer(os.fspath(default_model_path()))
