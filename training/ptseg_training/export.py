"""ONNX export (dynamic batch, sampling indices as inputs) and the parity
check between onnxruntime and torch."""

from __future__ import annotations

import json
import os
import warnings
from pathlib import Path

import numpy as np
import torch

from .model import PointNet2, fuse_batchnorm

__all__ = ["export_onnx", "parity_check", "example_inputs"]

OPSET = 17


def example_inputs(model: PointNet2, batch: int = 4, seed: int = 0) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """A random preprocessed-like batch and its sampling indices."""
    import ptseg_rs

    p = model.preset
    rng = np.random.default_rng(seed)
    scale = rng.uniform(0.3, 3.0, size=(batch, 1, 3)).astype(np.float32)
    x = (rng.standard_normal((batch, p.num_points, 3)).astype(np.float32) * scale).astype(np.float32)
    return x, ptseg_rs.sampling_indices(x, p.sampling())


def export_onnx(
    model: PointNet2, path: str | os.PathLike[str], *, metadata: dict[str, str] | None = None, check: bool = True
) -> float | None:
    """Writes ``model`` (BatchNorm folded, eval mode) to ``path``.

    Inputs ``points`` ``(batch, P, 3)`` float32 and the int64 index inputs
    ``fps{l}``/``group{l}_{k}``; output ``score`` ``(batch,)``. The metadata
    ``ptseg.sampling`` (JSON ``[[centres, radii, samples], ...]``) tells
    ``ptseg_rs.OnnxScorer`` which indices to compute. With ``check``, runs
    :func:`parity_check` and returns its max abs difference.
    """
    import onnx

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    model = model.cpu().eval()
    fused = fuse_batchnorm(model)
    p = model.preset
    names = p.input_names()
    x, idx = example_inputs(model, batch=3)
    args = tuple([torch.from_numpy(x)] + [torch.from_numpy(idx[n]) for n in names[1:]])
    dynamic = {n: {0: "batch"} for n in names}
    dynamic["score"] = {0: "batch"}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        torch.onnx.export(
            fused,
            args,
            str(path),
            input_names=names,
            output_names=["score"],
            dynamic_axes=dynamic,
            opset_version=OPSET,
            do_constant_folding=True,
            dynamo=False,
        )
    m = onnx.load(str(path))
    meta = {
        "ptseg.sampling": json.dumps(p.sampling()),
        "ptseg.num_points": str(p.num_points),
        "ptseg.preset": json.dumps(p.to_dict()),
        **(metadata or {}),
    }
    for k, v in meta.items():
        prop = m.metadata_props.add()
        prop.key, prop.value = k, v
    m.producer_name = "ptseg-training"
    onnx.checker.check_model(m)
    onnx.save(m, str(path))
    return parity_check(model, path) if check else None


def parity_check(model: PointNet2, path: str | os.PathLike[str], *, batch: int = 16, tol: float = 1e-4) -> float:
    """Runs the same batch through torch (unfused, eval) and onnxruntime, and
    through ``ptseg_rs.OnnxScorer``; raises when they differ by more than
    ``tol``. Returns the max abs difference."""
    import onnxruntime as ort

    import ptseg_rs

    model = model.cpu().eval()
    x, idx = example_inputs(model, batch=batch, seed=1)
    names = model.preset.input_names()
    with torch.no_grad():
        ref = model(torch.from_numpy(x), *[torch.from_numpy(idx[n]) for n in names[1:]]).numpy()
    sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    feeds = {"points": x, **{n: idx[n] for n in names[1:]}}
    (got,) = sess.run(None, feeds)
    via_scorer = ptseg_rs.OnnxScorer(path)(x)
    diff = float(max(np.abs(np.asarray(got).reshape(-1) - ref).max(), np.abs(via_scorer - ref).max()))
    if not diff <= tol:
        raise AssertionError(f"onnxruntime and torch differ by {diff:.2e} (> {tol:g}) on {path}")
    return diff
