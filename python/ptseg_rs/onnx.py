"""An ONNX objectness model as a batch scorer, run by onnxruntime."""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
import numpy.typing as npt

from ._ptseg_rs import MAX_BATCH_FLOATS, MAX_NUM_POINTS, InvalidArgumentError, ModelError, num_threads

__all__ = ["OnnxScorer"]


def _dim(d: Any) -> int | str | None:
    """An ONNX dimension as an int (fixed), a str (named) or None (unknown)."""
    return d if isinstance(d, (int, str)) or d is None else None


#: Segments per onnxruntime call for a model with a dynamic batch.
DEFAULT_CHUNK = 64

#: Chunks per worker in one wave of `OnnxScorer.__call__`.
_WAVE_CHUNKS = 4

#: The element types a model's input and output may have.
_FLOAT_TYPES = ("tensor(float)", "tensor(float16)", "tensor(double)")


def _balanced_chunks(items: int, size: int, workers: int) -> list[tuple[int, int]]:
    """``items`` segments cut into ``(start, len)`` chunks of at most
    ``size``, as even as they come, their count a multiple of ``workers``
    (when there are that many items), so the workers get the same number of
    segments give or take one per chunk (the Rust scorer's rule)."""
    wanted = -(-items // size)  # ceil(items / size)
    count = min(-(-wanted // workers) * workers, items)
    chunks, start = [], 0
    for c in range(count):
        n = items // count + (c < items % count)
        chunks.append((start, n))
        start += n
    return chunks


def _positive_or_none(name: str, value: int | None) -> int | None:
    if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
        raise InvalidArgumentError(f"{name}: expected a positive int or None, got {value!r}")
    return value


def _threads(threads: int | None) -> int | None:
    if threads is not None:
        return _positive_or_none("threads", threads)
    # Read as the Rust core reads it: a value that isn't a positive integer
    # is ignored there too.
    env = os.environ.get("PTSEG_NUM_THREADS", "").strip()
    return int(env) if env.isdigit() and int(env) > 0 else None


def _workers(workers: int | None, threads: int | None, providers: list[str] | None) -> int:
    """Chunks run at once: as given, else one per thread of the Rust core's
    budget on the CPU with the intra-op threads left unset, else one."""
    if workers is not None:
        return _positive_or_none("workers", workers) or 1
    on_cpu = not providers or list(providers) == ["CPUExecutionProvider"]
    return num_threads() if on_cpu and threads is None else 1


def _pad(a: npt.NDArray[Any], size: int) -> npt.NDArray[Any]:
    """``a`` padded to ``size`` items by repeating its first."""
    return np.concatenate([a, np.repeat(a[:1], size - len(a), axis=0)])


class OnnxScorer:
    """An objectness model in an ONNX file, callable on preprocessed batches.

    The model must have one float input of shape ``(batch, P, 3)`` (batch
    dynamic or fixed, ``P`` fixed) and one output of shape ``(batch,)`` or
    ``(batch, 1)`` holding scores in ``[0, 1]``. Loading checks this and raises
    :class:`ModelError` saying what was expected and what was found.

    A PointNet++ model may also declare the farthest-point-sampling and
    ball-query indices it needs as int64 inputs (``fps{l}`` of shape
    ``(batch, S_l)``, ``group{l}_{k}`` of shape ``(batch, S_l, K_k)``; see
    :func:`ptseg_rs.sampling_indices`), with its sampling configuration in the
    model's metadata ``ptseg.sampling`` (JSON ``[[centres, radii, samples],
    ...]``); the float input is then the one named ``points``. The scorer
    computes those indices in Rust for each batch, so the graph itself needs
    only gathers, matrix products and max-pooling.

    A model with a fixed batch size ``b`` is fed in chunks of ``b`` segments,
    the last one padded by repeating its first item.

    By default the chunks of a batch run side by side, one per thread of
    the Rust core's budget (:func:`ptseg_rs.num_threads`), each on one
    onnxruntime thread: the embedded models' layers are too small to split
    well across threads, and on 2 cores a batch of 400 segments took about
    10 ms this way against 22 ms with 2 intra-op threads on one chunk at a
    time (``benches/README.md``). A dynamic batch is cut into chunks of at
    most ``chunk_size`` as even as they come, their count a multiple of the
    workers, so each worker gets the same share (a batch of one chunk or
    less is split too). Scores do not depend on ``workers`` beyond float
    rounding: each segment's score is the same call either way.

    Args:
        path: the ``.onnx`` file.
        providers: onnxruntime execution providers; ``None`` uses the CPU.
        threads: onnxruntime's intra-op threads per chunk; ``None``: one
            when chunks run side by side (``workers`` above one), else
            ``PTSEG_NUM_THREADS`` when set (the Rust core's thread count),
            else onnxruntime's own default (one per physical core).
        workers: chunks run at once, each from its own thread (onnxruntime
            releases the GIL); ``None``: :func:`ptseg_rs.num_threads` on
            the CPU provider when ``threads`` is not given, else 1.
        spin: let idle intra-op threads busy-wait for work. Off by default:
            spinning threads compete with the Rust work and with other
            processes for the cores, and on a loaded 2-core machine a batch
            took about 1.2-1.4x as long with spinning on.
        chunk_size: for a model with a dynamic batch, the most segments per
            onnxruntime call (``None``: the whole batch at once). Scores do
            not depend on it beyond float rounding.

    Attributes:
        num_points: ``P``, the points per segment the model takes.
        batch_size: the fixed batch size, or ``None`` when dynamic.
        workers: how many chunks run at once.
        sampling: the model's sampling configuration (``levels`` of
            :func:`ptseg_rs.sampling_indices`), or ``None`` for a model with
            one input.
        metadata: the model's metadata properties.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        providers: list[str] | None = None,
        *,
        threads: int | None = None,
        workers: int | None = None,
        spin: bool = False,
        chunk_size: int | None = DEFAULT_CHUNK,
    ) -> None:
        import onnxruntime as ort

        self.chunk_size = _positive_or_none("chunk_size", chunk_size)
        self.path = os.fspath(path)
        if not os.path.exists(self.path):
            raise FileNotFoundError(f"ONNX model not found: {self.path}")
        options = ort.SessionOptions()
        # One thread budget for the Rust stages and the model: a Ray worker
        # reserving N CPUs (or a user capping threads) must not get a session
        # that spins up a thread per core.
        self.workers: int = _workers(workers, threads, providers)
        threads = 1 if threads is None and self.workers > 1 else _threads(threads)
        if threads is not None:
            options.intra_op_num_threads = threads
        options.add_session_config_entry("session.intra_op.allow_spinning", "1" if spin else "0")
        try:
            self._session = ort.InferenceSession(self.path, options, providers=providers or ["CPUExecutionProvider"])
        except Exception as e:
            raise ModelError(f"cannot load ONNX model {self.path}: {e}") from e
        inputs, outputs = self._session.get_inputs(), self._session.get_outputs()
        expected = "expected one float input of shape (batch, P, 3) and one output of shape (batch,) or (batch, 1)"
        found = (
            f"found inputs {[(i.name, i.type, i.shape) for i in inputs]} "
            f"and outputs {[(o.name, o.type, o.shape) for o in outputs]}"
        )
        self.metadata: dict[str, str] = dict(self._session.get_modelmeta().custom_metadata_map)
        self.sampling: list[tuple[int, list[float], list[int]]] | None = None
        self._index_inputs: list[str] = []
        if len(outputs) != 1 or not inputs:
            raise ModelError(f"{self.path}: {expected}; {found}")
        if len(inputs) == 1:
            inp = inputs[0]
        else:
            if "ptseg.sampling" not in self.metadata:
                raise ModelError(
                    f"{self.path}: {expected}; {found} (a model with several inputs must list its "
                    "sampling-index inputs in the metadata 'ptseg.sampling')"
                )
            inp = self._sampling_inputs(inputs, found)
        out = outputs[0]
        shape = [_dim(d) for d in inp.shape]
        if inp.type not in _FLOAT_TYPES:
            raise ModelError(f"{self.path}: {expected}; the input is {inp.type}")
        if len(shape) != 3 or shape[2] != 3 or not isinstance(shape[1], int):
            raise ModelError(f"{self.path}: {expected} with P fixed; the input has shape {inp.shape}")
        if not 1 <= shape[1] <= MAX_NUM_POINTS:
            raise ModelError(
                f"{self.path}: the model takes P = {shape[1]} points per segment, "
                f"expected 1 to MAX_NUM_POINTS = {MAX_NUM_POINTS}"
            )
        oshape = [_dim(d) for d in out.shape]
        if len(oshape) not in (1, 2) or (len(oshape) == 2 and oshape[1] != 1):
            raise ModelError(f"{self.path}: {expected}; the output has shape {out.shape}")
        # An integer output would truncate every score to 0 or 1.
        if out.type not in _FLOAT_TYPES:
            raise ModelError(f"{self.path}: {expected}; the output is {out.type}, expected float scores")
        batch, obatch = shape[0], oshape[0]
        if isinstance(batch, int) and isinstance(obatch, int) and batch != obatch:
            raise ModelError(f"{self.path}: {expected}; input batch {batch} but output batch {obatch}")
        # A fixed batch is padded to its size: it must fit one preprocessed batch.
        if isinstance(batch, int) and not 1 <= batch * shape[1] * 3 <= MAX_BATCH_FLOATS:
            raise ModelError(
                f"{self.path}: a fixed batch of {batch} x {shape[1]} points is outside 1 to "
                f"MAX_BATCH_FLOATS = {MAX_BATCH_FLOATS} floats"
            )
        self.num_points: int = shape[1]
        self.batch_size: int | None = batch if isinstance(batch, int) else None
        self._input, self._output = inp.name, out.name
        self._dtype = {"tensor(float16)": np.float16, "tensor(double)": np.float64}.get(inp.type, np.float32)
        self._pool: ThreadPoolExecutor | None = None
        self._pool_pid = 0

    def _sampling_inputs(self, inputs: list[Any], found: str) -> Any:
        """Checks a multi-input model against its ``ptseg.sampling`` metadata;
        returns its ``points`` input."""
        import json

        expected = (
            "expected a float input 'points' of shape (batch, P, 3) plus the int64 sampling inputs "
            "(fps1, group1_0, ...) that the metadata 'ptseg.sampling' describes"
        )
        raw = self.metadata["ptseg.sampling"]
        try:
            levels = [(int(c), [float(r) for r in radii], [int(k) for k in ks]) for c, radii, ks in json.loads(raw)]
        except (ValueError, TypeError) as e:
            raise ModelError(f"{self.path}: cannot read 'ptseg.sampling' = {raw!r}: {e}") from e
        counts = [v for c, _, ks in levels for v in (c, *ks)]
        if any(not 1 <= v <= MAX_NUM_POINTS for v in counts):
            raise ModelError(
                f"{self.path}: 'ptseg.sampling' = {raw!r}: expected centres and samples from 1 to "
                f"MAX_NUM_POINTS = {MAX_NUM_POINTS}"
            )
        want: dict[str, list[int]] = {}
        for li, (c, _, ks) in enumerate(levels, 1):
            want[f"fps{li}"] = [c]
            for k, n in enumerate(ks):
                want[f"group{li}_{k}"] = [c, n]
        by_name = {i.name: i for i in inputs}
        if "points" not in by_name or set(by_name) - {"points"} != set(want):
            raise ModelError(f"{self.path}: {expected}, i.e. points + {sorted(want)}; {found}")
        for name, shape in want.items():
            i = by_name[name]
            dims = [_dim(d) for d in i.shape]
            if i.type != "tensor(int64)" or len(dims) != len(shape) + 1 or dims[1:] != shape:
                detail = f"input {name} is {i.type} {i.shape}, expected (batch, {shape})"
                raise ModelError(f"{self.path}: {expected}; {detail}")
        self.sampling = levels
        self._index_inputs = list(want)
        return by_name["points"]

    def __call__(self, batch: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
        """Scores a ``(B, P, 3)`` batch; returns ``B`` float32 scores."""
        x = np.asarray(batch, dtype=self._dtype)
        if x.ndim != 3 or x.shape[1:] != (self.num_points, 3):
            raise InvalidArgumentError(f"expected a batch of shape (B, {self.num_points}, 3), got {x.shape}")
        fixed = self.batch_size
        # A dynamic batch still runs in chunks: the network's per-batch
        # intermediates (about 130 KB per segment for the embedded models)
        # then stay in cache. A fixed batch size is a chunk that must be full.
        size = fixed if fixed is not None else self.chunk_size
        # A dynamic batch of one chunk is still split over the workers.
        if size is None or (x.shape[0] == size if fixed is not None else self.workers == 1 and x.shape[0] <= size):
            return self._run(x, self._indices(x))
        parts = []
        # In waves of a few chunks per worker: the wave's sampling indices
        # in one call (parallel in Rust; from the workers' threads at once
        # the calls would contend for the same Rust threads), then its
        # chunks side by side. A wave bounds the indices held at once.
        wave = size * self.workers * _WAVE_CHUNKS
        for w0 in range(0, x.shape[0], wave):
            xs = x[w0 : w0 + wave]
            idx = self._indices(xs)
            chunks = []
            if fixed is not None:
                cuts = [(s, min(size, xs.shape[0] - s)) for s in range(0, xs.shape[0], size)]
            else:
                cuts = _balanced_chunks(xs.shape[0], size, self.workers)
            for start, n in cuts:
                take = {k: a[start : start + n] for k, a in idx.items()}
                chunk = xs[start : start + n]
                if fixed is not None and n < size:
                    # An item's indices depend on its own points only.
                    chunk, take = _pad(chunk, size), {k: _pad(a, size) for k, a in take.items()}
                chunks.append((chunk, take, n))
            if len(chunks) > 1:
                parts += self._executor().map(lambda c: self._run(c[0], c[1])[: c[2]], chunks)
            else:
                parts += [self._run(c, t)[:n] for c, t, n in chunks]
        return np.concatenate(parts) if parts else np.zeros(0, np.float32)

    def _executor(self) -> ThreadPoolExecutor:
        # A forked child inherits the pool without its threads: it gets its own.
        if self._pool is None or self._pool_pid != os.getpid():
            self._pool = ThreadPoolExecutor(self.workers, thread_name_prefix="ptseg-onnx")
            self._pool_pid = os.getpid()
        return self._pool

    def _indices(self, x: npt.NDArray[Any]) -> dict[str, npt.NDArray[np.int64]]:
        """The sampling-index inputs of ``x`` (none for a one-input model)."""
        if self.sampling is None:
            return {}
        from ._ptseg_rs import sampling_indices

        idx = sampling_indices(x, self.sampling)
        return {name: idx[name] for name in self._index_inputs}

    def _run(self, x: npt.NDArray[Any], idx: dict[str, npt.NDArray[np.int64]]) -> npt.NDArray[np.float32]:
        (y,) = self._session.run([self._output], {self._input: x, **idx})
        return np.asarray(y, dtype=np.float32).reshape(-1)

    def __repr__(self) -> str:
        return (
            f"OnnxScorer({self.path!r}, num_points={self.num_points}, batch_size={self.batch_size}, "
            f"workers={self.workers})"
        )
