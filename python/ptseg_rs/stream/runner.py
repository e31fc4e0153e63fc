"""The driver loop: a source's frames through an engine, with skips for
frames already done, a progress bar, and a throughput summary."""

from __future__ import annotations

import json
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from typing import Any, TextIO

from .._progress import Progress
from .engines import Engine, Factory, Result
from .outputs import FrameStore
from .sources import FrameRef

__all__ = ["RunSummary", "run_frames"]


@dataclass
class RunSummary:
    """What a streamed run did and how fast.

    ``stages`` sums each per-frame stage time (seconds) over the frames
    computed in this run; ``busy_s`` is the workers' total time on frames,
    so ``busy_s / wall_s`` is the speed-up over doing the same frames in one
    process, one after another."""

    label: str
    engine: str
    workers: int
    total: int = 0
    computed: int = 0
    skipped: int = 0
    failed: list[tuple[str, str]] = field(default_factory=list)
    wall_s: float = 0.0
    busy_s: float = 0.0
    stages: dict[str, float] = field(default_factory=dict)

    @property
    def frames_per_s(self) -> float:
        return self.computed / self.wall_s if self.wall_s > 0 else 0.0

    @property
    def speedup(self) -> float:
        return self.busy_s / self.wall_s if self.wall_s > 0 else 0.0

    def add_stages(self, stages: dict[str, float]) -> None:
        for k, v in stages.items():
            self.stages[k] = self.stages.get(k, 0.0) + float(v)

    def to_dict(self) -> dict[str, Any]:
        ok = max(self.computed - len(self.failed), 1)
        return {
            "label": self.label,
            "engine": self.engine,
            "workers": self.workers,
            "frames": self.total,
            "computed": self.computed,
            "skipped": self.skipped,
            "failed": [{"id": i, "error": e} for i, e in self.failed],
            "wall_s": self.wall_s,
            "busy_s": self.busy_s,
            "frames_per_s": self.frames_per_s,
            "speedup_over_one_process": self.speedup,
            "stage_mean_ms": {k: 1000.0 * v / ok for k, v in self.stages.items()},
        }

    def text(self) -> str:
        """The closing lines a command prints (stderr)."""
        lines = [
            f"{self.label}: {self.total} frames: {self.computed - len(self.failed)} done, {self.skipped} skipped "
            f"(finished before), {len(self.failed)} failed; {self.wall_s:.2f} s, {self.frames_per_s:.1f} frames/s, "
            f"engine {self.engine} ({self.workers} worker{'s' if self.workers != 1 else ''})"
        ]
        if self.computed:
            ok = max(self.computed - len(self.failed), 1)
            stages = ", ".join(f"{k.removesuffix('_s')} {1000.0 * v / ok:.1f}" for k, v in self.stages.items())
            if stages:
                lines.append(f"  per frame (mean ms): {stages}")
            lines.append(
                f"  worker time {self.busy_s:.2f} s over {self.wall_s:.2f} s wall: {self.speedup:.2f}x one process"
            )
        for frame_id, err in self.failed:
            lines.append(f"  failed: frame {frame_id}: {err}")
        return "\n".join(lines)

    def write_json(self, path: str) -> None:
        with open(path, "w") as f:
            json.dump(self.to_dict(), f, indent=1)


def run_frames(
    label: str,
    refs: Iterable[FrameRef],
    total: int,
    factory: Factory,
    engine: Engine,
    *,
    store: FrameStore | None = None,
    truth_digest: bool = False,
    on_result: Callable[[FrameRef, Result, str], None] | None = None,
    on_skip: Callable[[FrameRef], None] | None = None,
    progress: bool = True,
    stream: TextIO | None = None,
) -> RunSummary:
    """Runs `factory`'s function over `refs` on `engine`.

    With a `store`, a frame whose record matches (see `FrameStore.done`) is
    skipped and `on_skip(ref)` called instead. `on_result(ref, result,
    input_digest)` gets every computed frame, and both callbacks are called
    in input order, skipped and computed frames interleaved as in `refs`,
    so whatever they accumulate does not depend on the engine."""
    summary = RunSummary(label, engine.name, getattr(engine, "workers", 1), total=total)
    bar = Progress(total, label, stream) if progress else None
    # Frames sent to the engine, in order, and events waiting for an
    # earlier frame's result: ("skip", ref) or ("result", ref, result, digest).
    sent: deque[tuple[int, FrameRef, str]] = deque()
    ready: dict[int, tuple[Any, ...]] = {}
    next_seq = 0
    emitted = 0

    def feed() -> Iterator[FrameRef]:
        for seq, ref in enumerate(refs):
            digest = ref.digest(truth_digest) if store is not None else ""
            if store is not None and store.done(ref.id, digest):
                ready[seq] = ("skip", ref)
                continue
            sent.append((seq, ref, digest))
            yield ref

    def flush() -> None:
        nonlocal next_seq, emitted
        while next_seq in ready:
            event = ready.pop(next_seq)
            next_seq += 1
            if event[0] == "skip":
                summary.skipped += 1
                if on_skip is not None:
                    on_skip(event[1])
            else:
                _, ref, res, digest = event
                summary.computed += 1
                summary.busy_s += res.seconds
                if res.ok:
                    if isinstance(res.value, dict) and "stages" in res.value:
                        summary.add_stages(res.value["stages"])
                    if on_result is not None:
                        try:
                            on_result(ref, res, digest)
                        except Exception as e:
                            summary.failed.append((ref.id, f"{type(e).__name__}: {e}"))
                else:
                    summary.failed.append((res.id, res.error or "failed"))
            emitted += 1
            if bar is not None:
                bar.update(emitted)

    t0 = time.perf_counter()
    for res in engine.map(factory, feed()):
        seq, ref, digest = sent.popleft()
        ready[seq] = ("result", ref, res, digest)
        flush()
    flush()
    summary.wall_s = time.perf_counter() - t0
    if bar is not None:
        bar.close()
    return summary
