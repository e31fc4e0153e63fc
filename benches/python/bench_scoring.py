"""The scoring stage of `segment_scan` alone: how `OnnxScorer` spends the
cores on the batches the pipeline hands it.

The batches are the ones `segment_scan` (sweep defaults, embedded sweep
model) scores on the 8 shared KITTI sweeps, collected once. Then each
variant scores every batch, `--repeat` rounds, the variants interleaved
batch by batch, so a change in the machine's load hits them all alike.
Printed: microseconds per scored segment (sampling indices and onnxruntime
together) and the ratio to the default, plus the sampling indices alone.

* `default`: chunks of 64 side by side, one worker per thread of the Rust
  core's budget, one onnxruntime thread each;
* `one chunk at a time`: `workers=1`, onnxruntime's own intra-op threads
  (the scorer before side-by-side chunks);
* `one chunk at a time, 1 thread`: `workers=1, threads=1`;
* `chunk N`: the default with chunks of N segments;
* `chunks cut by size alone`: the default's chunks before they were
  balanced over the workers (full chunks of 64 and one short one, so on 2
  workers one worker may get a chunk more than the other).

    .venv/bin/python benches/python/bench_scoring.py [--kitti DIR] [--repeat N] [--model PATH]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

import ptseg_rs
from ptseg_rs.models import default_model_path

ROOT = Path(__file__).resolve().parents[2]
SHARED = Path(os.environ.get("PTSEG_SHARED", ROOT.parent / "shared"))


class Recorder:
    """A scorer that keeps a copy of every batch it is handed."""

    def __init__(self, scorer: ptseg_rs.OnnxScorer) -> None:
        self.scorer = scorer
        self.num_points = scorer.num_points
        self.metadata = scorer.metadata
        self.batches: list[np.ndarray] = []

    def __call__(self, x: np.ndarray) -> Any:
        self.batches.append(np.array(x))
        return self.scorer(x)


class SizeCut:
    """A scorer whose chunks are cut by the chunk size alone, not balanced
    over the workers (the scorer's rule before balancing)."""

    def __init__(self, scorer: ptseg_rs.OnnxScorer) -> None:
        self.scorer = scorer

    def __call__(self, x: np.ndarray) -> Any:
        import ptseg_rs.onnx as onnx

        balanced = onnx._balanced_chunks
        onnx._balanced_chunks = lambda n, size, _w: [(s, min(size, n - s)) for s in range(0, n, size)]
        try:
            return self.scorer(x)
        finally:
            onnx._balanced_chunks = balanced


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kitti", default=str(SHARED / "data" / "kitti" / "training"))
    ap.add_argument("--repeat", type=int, default=8)
    ap.add_argument("--model", default=None, help="an .onnx model (default: the embedded sweep model)")
    args = ap.parse_args()
    kitti = Path(args.kitti)
    if not kitti.is_dir():
        print(f"SKIPPED: {kitti} not found")
        return
    path = args.model or default_model_path("sweep")
    recorder = Recorder(ptseg_rs.OnnxScorer(path))
    for frame in ptseg_rs.KittiDataset(kitti):
        ptseg_rs.segment_scan(frame.points, recorder)
    batches = recorder.batches
    variants = {
        "default": ptseg_rs.OnnxScorer(path),
        "one chunk at a time": ptseg_rs.OnnxScorer(path, workers=1),
        "one chunk at a time, 1 thread": ptseg_rs.OnnxScorer(path, workers=1, threads=1),
        "chunk 32": ptseg_rs.OnnxScorer(path, chunk_size=32),
        "chunk 128": ptseg_rs.OnnxScorer(path, chunk_size=128),
        "chunks cut by size alone": SizeCut(ptseg_rs.OnnxScorer(path)),
    }
    sampling = variants["default"].sampling
    spent = dict.fromkeys([*variants, "sampling indices alone"], 0.0)
    reference = [variants["default"](x) for x in batches]
    for _ in range(args.repeat):
        for x, want in zip(batches, reference, strict=True):
            for name, scorer in variants.items():
                t0 = time.perf_counter()
                got = scorer(x)
                spent[name] += time.perf_counter() - t0
                if not np.allclose(got, want, atol=1e-5):
                    raise SystemExit(f"{name}: scores differ from the default's")
            if sampling is not None:
                t0 = time.perf_counter()
                ptseg_rs.sampling_indices(x, sampling)
                spent["sampling indices alone"] += time.perf_counter() - t0
    segments = args.repeat * sum(len(x) for x in batches)
    w = variants["default"].workers
    print(
        f"model {Path(path).name}: {len(batches)} batches, {sum(len(x) for x in batches)} segments, "
        f"{os.cpu_count()} CPUs, default {w} workers, load {os.getloadavg()[0]:.1f}"
    )
    for name, s in spent.items():
        ratio = s / spent["default"]
        print(f"{name}: {1e6 * s / segments:.1f} us per segment ({ratio:.2f}x the default)")


if __name__ == "__main__":
    main()
