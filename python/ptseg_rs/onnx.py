"""An ONNX objectness model as a batch scorer, run by onnxruntime."""

from __future__ import annotations

import os
from typing import Any

import numpy as np
import numpy.typing as npt

from ._ptseg_rs import ModelError

__all__ = ["OnnxScorer"]


def _dim(d: Any) -> int | str | None:
    """An ONNX dimension as an int (fixed), a str (named) or None (unknown)."""
    return d if isinstance(d, (int, str)) or d is None else None


class OnnxScorer:
    """An objectness model in an ONNX file, callable on preprocessed batches.

    The model must have one float input of shape ``(batch, P, 3)`` (batch
    dynamic or fixed, ``P`` fixed) and one output of shape ``(batch,)`` or
    ``(batch, 1)`` holding scores in ``[0, 1]``. Loading checks this and raises
    :class:`ModelError` saying what was expected and what was found.

    A model with a fixed batch size ``b`` is fed in chunks of ``b`` segments,
    the last one padded by repeating its first item.

    Args:
        path: the ``.onnx`` file.
        providers: onnxruntime execution providers; ``None`` uses the CPU.

    Attributes:
        num_points: ``P``, the points per segment the model takes.
        batch_size: the fixed batch size, or ``None`` when dynamic.
    """

    def __init__(self, path: str | os.PathLike[str], providers: list[str] | None = None) -> None:
        import onnxruntime as ort

        self.path = os.fspath(path)
        if not os.path.exists(self.path):
            raise FileNotFoundError(f"ONNX model not found: {self.path}")
        try:
            self._session = ort.InferenceSession(self.path, providers=providers or ["CPUExecutionProvider"])
        except Exception as e:
            raise ModelError(f"cannot load ONNX model {self.path}: {e}") from e
        inputs, outputs = self._session.get_inputs(), self._session.get_outputs()
        expected = "expected one float input of shape (batch, P, 3) and one output of shape (batch,) or (batch, 1)"
        found = (
            f"found inputs {[(i.name, i.type, i.shape) for i in inputs]} "
            f"and outputs {[(o.name, o.type, o.shape) for o in outputs]}"
        )
        if len(inputs) != 1 or len(outputs) != 1:
            raise ModelError(f"{self.path}: {expected}; {found}")
        inp, out = inputs[0], outputs[0]
        shape = [_dim(d) for d in inp.shape]
        if inp.type not in ("tensor(float)", "tensor(float16)", "tensor(double)"):
            raise ModelError(f"{self.path}: {expected}; the input is {inp.type}")
        if len(shape) != 3 or shape[2] != 3 or not isinstance(shape[1], int):
            raise ModelError(f"{self.path}: {expected} with P fixed; the input has shape {inp.shape}")
        oshape = [_dim(d) for d in out.shape]
        if len(oshape) not in (1, 2) or (len(oshape) == 2 and oshape[1] != 1):
            raise ModelError(f"{self.path}: {expected}; the output has shape {out.shape}")
        batch, obatch = shape[0], oshape[0]
        if isinstance(batch, int) and isinstance(obatch, int) and batch != obatch:
            raise ModelError(f"{self.path}: {expected}; input batch {batch} but output batch {obatch}")
        self.num_points: int = shape[1]
        self.batch_size: int | None = batch if isinstance(batch, int) else None
        self._input, self._output = inp.name, out.name
        self._dtype = {"tensor(float16)": np.float16, "tensor(double)": np.float64}.get(inp.type, np.float32)

    def __call__(self, batch: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
        """Scores a ``(B, P, 3)`` batch; returns ``B`` float32 scores."""
        x = np.asarray(batch, dtype=self._dtype)
        if x.ndim != 3 or x.shape[1:] != (self.num_points, 3):
            raise ValueError(f"expected a batch of shape (B, {self.num_points}, 3), got {x.shape}")
        b = self.batch_size
        if b is None or x.shape[0] == b:
            return self._run(x)
        parts = []
        for start in range(0, x.shape[0], b):
            chunk = x[start : start + b]
            n = chunk.shape[0]
            if n < b:
                chunk = np.concatenate([chunk, np.repeat(chunk[:1], b - n, axis=0)])
            parts.append(self._run(chunk)[:n])
        return np.concatenate(parts) if parts else np.zeros(0, np.float32)

    def _run(self, x: npt.NDArray[Any]) -> npt.NDArray[np.float32]:
        (y,) = self._session.run([self._output], {self._input: x})
        return np.asarray(y, dtype=np.float32).reshape(-1)

    def __repr__(self) -> str:
        return f"OnnxScorer({self.path!r}, num_points={self.num_points}, batch_size={self.batch_size})"
