"""Engines: run a per-frame function over a stream of frames, in this
process (`LocalEngine`) or on a Ray cluster (`RayEngine`), with one
interface: ``engine.map(factory, items)`` yields a `Result` per item, in
input order. ``factory()`` builds the per-frame function once per worker
(that is where a model is loaded); a frame whose function raises becomes a
`Result` with ``error`` set, and the other frames go on.
"""

from __future__ import annotations

import os
import time
import traceback
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from typing import Any, Protocol

from .._ptseg_rs import InvalidArgumentError

__all__ = ["Engine", "LocalEngine", "RayEngine", "Result", "make_engine"]

FrameFn = Callable[[Any], Any]
Factory = Callable[[], FrameFn]


@dataclass
class Result:
    """One frame's outcome: ``value`` or ``error`` (``"Type: message"``),
    with the seconds the worker spent on it and which worker it was."""

    id: str
    value: Any = None
    error: str | None = None
    seconds: float = 0.0
    worker: str = ""
    detail: str = field(default="", repr=False)

    @property
    def ok(self) -> bool:
        return self.error is None


def _run_one(fn: FrameFn, item: Any, worker: str) -> Result:
    t0 = time.perf_counter()
    try:
        value = fn(item)
    except Exception as e:
        return Result(
            item.id,
            error=f"{type(e).__name__}: {e}",
            seconds=time.perf_counter() - t0,
            worker=worker,
            detail=traceback.format_exc(),
        )
    return Result(item.id, value=value, seconds=time.perf_counter() - t0, worker=worker)


class Engine(Protocol):
    name: str
    workers: int

    def map(self, factory: Factory, items: Iterable[Any]) -> Iterator[Result]: ...

    def close(self) -> None: ...


class LocalEngine:
    """Frames one after another in this process (the Rust stages still use
    every core through their own thread pool)."""

    name = "local"
    workers = 1

    def map(self, factory: Factory, items: Iterable[Any]) -> Iterator[Result]:
        fn = factory()
        worker = f"local:{os.getpid()}"
        for item in items:
            yield _run_one(fn, item, worker)

    def close(self) -> None:
        pass

    def __enter__(self) -> LocalEngine:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _ray() -> Any:
    try:
        import ray
    except ImportError:
        raise ImportError("--engine ray needs Ray: pip install 'ptseg-rs[ray]'") from None
    return ray


class RayEngine:
    """Frames as calls on a pool of Ray actors, each of which builds the
    per-frame function once (the model is loaded once per worker).

    Args:
        address: ``ray.init(address=...)``: ``None`` starts a local Ray
            instance (or joins the one ``RAY_ADDRESS`` names), ``"auto"``
            joins a running cluster, ``"ray://host:10001"`` a remote one.
        num_cpus: CPUs of a local instance started here (``None``: all).
        cpus_per_task: CPUs each worker reserves; its Rust thread pool is
            sized to match (``PTSEG_NUM_THREADS``).
        workers: actors to start (``None``: the cluster's CPUs divided by
            `cpus_per_task`).
        max_in_flight: frames submitted or finished but not yet yielded, at
            most (``None``: twice the workers). Bounds memory: a slow frame
            holds back at most this many results.
        init_kwargs: more ``ray.init`` arguments.
    """

    name = "ray"

    def __init__(
        self,
        address: str | None = None,
        *,
        num_cpus: int | None = None,
        cpus_per_task: float = 1.0,
        workers: int | None = None,
        max_in_flight: int | None = None,
        init_kwargs: dict[str, Any] | None = None,
    ) -> None:
        ray = _ray()
        if cpus_per_task <= 0:
            raise InvalidArgumentError(f"--cpus-per-task: expected > 0, got {cpus_per_task}")
        self._ray = ray
        self._started = False
        if not ray.is_initialized():
            kwargs: dict[str, Any] = {"include_dashboard": False, "logging_level": "warning"}
            if num_cpus is not None:
                kwargs["num_cpus"] = num_cpus
            kwargs.update(init_kwargs or {})
            ray.init(address=address, **kwargs)
            self._started = True
        self.cpus_per_task = cpus_per_task
        cluster = float(ray.cluster_resources().get("CPU", 1.0))
        self.workers = workers if workers is not None else max(1, int(cluster // cpus_per_task))
        if self.workers < 1:
            raise InvalidArgumentError(f"--workers: expected >= 1, got {self.workers}")
        self.max_in_flight = max_in_flight if max_in_flight is not None else 2 * self.workers
        threads = str(max(1, int(cpus_per_task)))
        self._actor_options = {
            "num_cpus": cpus_per_task,
            "runtime_env": {"env_vars": {"PTSEG_NUM_THREADS": threads, "OMP_NUM_THREADS": threads}},
        }

    def _new_actor(self, factory: Factory) -> Any:
        return _actor_class(self._ray).options(**self._actor_options).remote(factory)

    def map(self, factory: Factory, items: Iterable[Any]) -> Iterator[Result]:
        ray = self._ray
        ref_factory = ray.put(factory)
        actors = [self._new_actor(ref_factory) for _ in range(self.workers)]
        # One call at a time per actor: a crashing frame then takes no other
        # frame's result down with it (a reply not yet sent is lost).
        idle: deque[Any] = deque(actors)
        dead: set[int] = set()
        pending: dict[Any, tuple[int, Any, Any]] = {}
        finished: dict[int, Result] = {}
        # Frames whose worker died get one more try on a fresh worker: a
        # lost node or a transient kill should not fail a frame.
        retry: deque[tuple[int, Any]] = deque()
        retried: set[int] = set()
        it = iter(enumerate(items))
        exhausted, next_out, deaths = False, 0, 0
        try:
            while True:
                while idle and (retry or not exhausted) and len(pending) + len(finished) < self.max_in_flight:
                    if retry:
                        i, item = retry.popleft()
                    else:
                        try:
                            i, item = next(it)
                        except StopIteration:
                            exhausted = True
                            break
                    actor = idle.popleft()
                    while id(actor) in dead:
                        if not idle:
                            self._replace(ref_factory, actors, idle)
                        actor = idle.popleft()
                    pending[actor.run.remote(item)] = (i, actor, item)
                while next_out in finished:
                    yield finished.pop(next_out)
                    next_out += 1
                if not pending:
                    if exhausted and not retry:
                        return
                    continue
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    i, actor, item = pending.pop(ref)
                    try:
                        finished[i] = ray.get(ref)
                        idle.append(actor)
                        deaths = 0
                    except Exception as e:
                        # The worker died (killed, out of memory): retry the
                        # frame once, then report it; replace the worker, go
                        # on; unless workers die before finishing anything (a
                        # factory that cannot load its model, say), which no
                        # frame will survive.
                        deaths += 1
                        if deaths > self.workers + 2:
                            raise RuntimeError(
                                f"Ray workers keep dying ({deaths} in a row, last on frame {item.id}): "
                                f"{type(e).__name__}: {e}"
                            ) from e
                        if i in retried:
                            finished[i] = Result(item.id, error=f"worker failed: {type(e).__name__}: {e}")
                        else:
                            retried.add(i)
                            retry.append((i, item))
                        if id(actor) not in dead:
                            dead.add(id(actor))
                            self._replace(ref_factory, actors, idle)
        finally:
            for actor in actors:
                ray.kill(actor)

    def _replace(self, factory: Any, actors: list[Any], idle: deque[Any]) -> None:
        actor = self._new_actor(factory)
        actors.append(actor)
        idle.append(actor)

    def close(self) -> None:
        if self._started and self._ray.is_initialized():
            self._ray.shutdown()
            self._started = False

    def __enter__(self) -> RayEngine:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


_ACTOR: Any = None


def _actor_class(ray: Any) -> Any:
    global _ACTOR
    if _ACTOR is None:

        class FrameWorker:
            def __init__(self, factory: Factory) -> None:
                self.fn = factory()
                self.name = f"ray:{os.getpid()}"

            def run(self, item: Any) -> Result:
                return _run_one(self.fn, item, self.name)

        _ACTOR = ray.remote(FrameWorker)
    return _ACTOR


def make_engine(
    name: str = "local",
    *,
    address: str | None = None,
    num_cpus: int | None = None,
    cpus_per_task: float = 1.0,
    workers: int | None = None,
) -> LocalEngine | RayEngine:
    """The engine `--engine` names: ``"local"`` or ``"ray"``."""
    if name == "local":
        return LocalEngine()
    if name == "ray":
        return RayEngine(address, num_cpus=num_cpus, cpus_per_task=cpus_per_task, workers=workers)
    raise InvalidArgumentError(f"--engine {name!r}: expected 'local' or 'ray'")
