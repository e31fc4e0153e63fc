"""The driver loop: a source's frames through an engine, with skips for
frames already done, a progress bar, and a throughput summary."""

from __future__ import annotations

import json
import time
from collections import deque
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from typing import Any, Callable, TextIO

from .._progress import Progress
from .engines import Engine, Factory, Result
from .frames import FrameRef
from .outputs import FrameStore

__all__ = ["RunSummary", "run_frames"]


#: Failures listed one by one in the summary; the rest are counted.
SHOW_FAILED = 20


@dataclass
class RunSummary:
    """What a streamed run did and how fast.

    ``done`` frames were computed (and their outputs written) in this run,
    ``skipped`` were done before (see `FrameStore.done`), ``failed`` lists
    ``(frame id, error)`` for frames that could not be read or computed.
    ``computed`` counts the frames the engine ran, failed or not. ``stages``
    sums each per-frame stage time (seconds) over the frames done;
    ``busy_s`` is the workers' total time on frames, so with several workers
    ``busy_s / wall_s`` is the speed-up over one process doing the same
    frames one after another (``speedup``; None for a single worker, where
    it says nothing). ``done_as`` is the word the summary uses for done
    frames ("written" where the frames' product is files)."""

    label: str
    engine: str
    workers: int
    total: int = 0
    computed: int = 0
    done: int = 0
    skipped: int = 0
    failed: list[tuple[str, str]] = field(default_factory=list)
    wall_s: float = 0.0
    busy_s: float = 0.0
    stages: dict[str, float] = field(default_factory=dict)
    done_as: str = "done"

    @property
    def frames_per_s(self) -> float:
        return self.computed / self.wall_s if self.wall_s > 0 else 0.0

    @property
    def speedup(self) -> float | None:
        if self.workers <= 1:
            return None
        return self.busy_s / self.wall_s if self.wall_s > 0 else 0.0

    @property
    def not_read(self) -> int:
        """Frames of the source's length that were neither done, skipped
        nor reported failed (a recording that stopped early)."""
        return max(self.total - self.done - self.skipped - len(self.failed), 0)

    def add_stages(self, stages: dict[str, float]) -> None:
        for k, v in stages.items():
            self.stages[k] = self.stages.get(k, 0.0) + float(v)

    def stage_means_ms(self) -> dict[str, float]:
        n = max(self.done, 1)
        return {k: 1000.0 * v / n for k, v in self.stages.items()}

    def to_dict(self) -> dict[str, Any]:
        return {
            "label": self.label,
            "engine": self.engine,
            "workers": self.workers,
            "frames": self.total,
            "computed": self.computed,
            self.done_as: self.done,
            "skipped": self.skipped,
            "failed": [{"id": i, "error": e} for i, e in self.failed],
            "not_read": self.not_read,
            "wall_s": self.wall_s,
            "busy_s": self.busy_s,
            "frames_per_s": self.frames_per_s,
            "speedup_over_one_process": self.speedup,
            "stage_mean_ms": self.stage_means_ms(),
        }

    def text(self) -> str:
        """The closing lines a command prints (stderr)."""
        counts = f"{self.done} {self.done_as}, {self.skipped} skipped (already done), {len(self.failed)} failed"
        if self.not_read:
            counts += f", {self.not_read} not read"
        workers = f"{self.workers} worker{'s' if self.workers != 1 else ''}"
        lines = [
            f"{self.label}: {self.total} frames: {counts}; {self.wall_s:.2f} s, {self.frames_per_s:.1f} frames/s, "
            f"engine {self.engine} ({workers})"
        ]
        if self.done:
            stages = ", ".join(f"{k.removesuffix('_s')} {v:.1f}" for k, v in self.stage_means_ms().items())
            if stages:
                lines.append(f"  per frame (mean ms): {stages}")
        if self.computed and self.speedup is not None:
            lines.append(
                f"  worker time {self.busy_s:.2f} s over {self.wall_s:.2f} s wall: {self.speedup:.2f}x one process"
            )
        for frame_id, err in self.failed[:SHOW_FAILED]:
            lines.append(f"  failed: frame {frame_id}: {err}")
        if len(self.failed) > SHOW_FAILED:
            lines.append(f"  ... and {len(self.failed) - SHOW_FAILED} more failed frames (--stats lists them all)")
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
    progress: bool | None = None,
    stream: TextIO | None = None,
    done_as: str = "done",
) -> RunSummary:
    """Runs `factory`'s function over `refs` on `engine`.

    With a `store`, a frame whose record matches (see `FrameStore.done`) is
    skipped and `on_skip(ref)` called instead. `on_result(ref, result,
    input_digest)` gets every computed frame, and both callbacks are called
    in input order, skipped and computed frames interleaved as in `refs`,
    so whatever they accumulate does not depend on the engine.

    A frame the source could not read (``ref.error``) is reported failed
    without running; so is an exception of a callback, for its frame. If
    iterating `refs` raises, the frames read so far are finished and the
    error is reported as a failure (id ``"source"``): a damaged input never
    loses the summary. `progress`: a bar on `stream` (stderr), ``None`` for
    a terminal only."""
    summary = RunSummary(label, engine.name, getattr(engine, "workers", 1), total=total, done_as=done_as)
    bar = Progress(total, label, stream, enabled=progress)
    # Frames sent to the engine, in order, and events waiting for an
    # earlier frame's result: ("skip", ref), ("fail", id, error) or
    # ("result", ref, result, digest).
    sent: deque[tuple[int, FrameRef, str]] = deque()
    ready: dict[int, tuple[Any, ...]] = {}
    next_seq = 0
    emitted = 0

    def feed() -> Iterator[FrameRef]:
        it = iter(refs)
        seq = 0
        while True:
            try:
                ref = next(it)
            except StopIteration:
                return
            except Exception as e:
                ready[seq] = ("fail", "source", f"reading stopped: {type(e).__name__}: {e}")
                return
            error = getattr(ref, "error", None)
            if error is not None:
                ready[seq] = ("fail", ref.id, f"ParseError: {error}")
            else:
                digest = ref.digest(truth_digest) if store is not None else ""
                if store is not None and store.done(ref.id, digest):
                    ready[seq] = ("skip", ref)
                else:
                    sent.append((seq, ref, digest))
                    yield ref
            seq += 1

    def flush() -> None:
        nonlocal next_seq, emitted
        while next_seq in ready:
            event = ready.pop(next_seq)
            next_seq += 1
            if event[0] == "skip":
                try:
                    if on_skip is not None:
                        on_skip(event[1])
                except Exception as e:
                    summary.failed.append((event[1].id, f"{type(e).__name__}: {e}"))
                else:
                    summary.skipped += 1
            elif event[0] == "fail":
                summary.failed.append((event[1], event[2]))
            else:
                _, ref, res, digest = event
                summary.computed += 1
                summary.busy_s += res.seconds
                if res.ok:
                    try:
                        if on_result is not None:
                            on_result(ref, res, digest)
                    except Exception as e:
                        summary.failed.append((ref.id, f"{type(e).__name__}: {e}"))
                    else:
                        summary.done += 1
                        if isinstance(res.value, dict) and "stages" in res.value:
                            summary.add_stages(res.value["stages"])
                else:
                    summary.failed.append((res.id, res.error or "failed"))
            emitted += 1
            bar.update(emitted)

    t0 = time.perf_counter()
    try:
        for res in engine.map(factory, feed()):
            seq, ref, digest = sent.popleft()
            ready[seq] = ("result", ref, res, digest)
            flush()
        flush()
    finally:
        bar.close()
    summary.wall_s = time.perf_counter() - t0
    return summary
