"""Type stubs for the compiled core `ptseg_rs._ptseg_rs`."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__version__: str

class PtsegError(Exception):
    """Base class of the errors ptseg_rs raises."""

class ParseError(PtsegError):
    """A file's content is malformed (file and line are in the message)."""

class InvalidArgumentError(PtsegError):
    """An argument is outside what the function accepts."""

class NonFiniteError(InvalidArgumentError):
    """A point cloud holds a NaN or infinite coordinate."""

class ScorerError(PtsegError):
    """An objectness scorer failed or broke its contract."""

class ModelError(PtsegError):
    """An objectness model could not be loaded or has the wrong shape."""

def num_threads() -> int:
    """Number of worker threads Rust work uses (`PTSEG_NUM_THREADS` caps it)."""

def _after_fork_in_child() -> None: ...

# --- KITTI I/O and ground truth ---------------------------------------------

# --- Euclidean-clustering hierarchy -----------------------------------------

# --- scoring and search ------------------------------------------------------

from collections.abc import Callable, Sequence  # noqa: E402

OBJECTIVES: list[str]
"""Names of the search objectives: "min", "avg", "avg-exact", "sum"."""

class Segmentation:
    """The result of `segment`: every point in exactly one segment."""

    @property
    def labels(self) -> npt.NDArray[np.int64]:
        """Per-point segment index, shape (N,); segment k is `segments[k]`."""
    @property
    def segments(self) -> list[npt.NDArray[np.int64]]:
        """The point indices of each segment, in label order."""
    @property
    def node_ids(self) -> npt.NDArray[np.int64]:
        """The hierarchy node id of each segment, shape (S,)."""
    @property
    def scores(self) -> npt.NDArray[np.float32]:
        """The objectness of each segment, shape (S,)."""
    @property
    def objective(self) -> str:
        """The objective that was optimised."""
    @property
    def objective_value(self) -> float:
        """Its value on this segmentation (0.0 for an empty cloud)."""
    @property
    def exact_value(self) -> float | None:
        """For avg/avg-exact with compare_exact: the exact optimum of the mean."""
    @property
    def greedy_optimal(self) -> bool | None:
        """For avg/avg-exact with compare_exact: whether the greedy reached the optimum."""
    @property
    def stats(self) -> dict[str, int | float]:
        """Counters (nodes, nodes_searched, nodes_scored, nodes_pruned, nodes_small,
        scorer_calls, scorer_items) and timings in seconds (hierarchy_s,
        preprocess_s, scoring_s, search_s, total_s)."""
    def __len__(self) -> int:
        """Number of segments."""

def preprocess(
    points: npt.ArrayLike,
    segments: Sequence[npt.ArrayLike],
    *,
    num_points: int = 1024,
    votes: int = 1,
    seed: int = 0,
    keys: Sequence[int] | None = None,
) -> npt.NDArray[np.float32]:
    """Preprocesses segments exactly as the pipeline does before scoring.

    Each segment (a 1-d array of point indices) is centred on its mean,
    rotated about z by -atan2(mean_y, mean_x) and resampled with replacement
    to `num_points` points, `votes` times. Returns float32 of shape
    (len(segments) * votes, num_points, 3), item i * votes + v being vote v
    of segment i. Segment i is sampled with the stream keyed by `keys[i]`
    (default: i; the pipeline uses the hierarchy node id), so the output
    depends only on (seed, key, points), never on the thread count.
    """

def segment(
    points: npt.ArrayLike,
    scorer: Callable[[npt.NDArray[np.float32]], object] | None = None,
    *,
    eps: Sequence[float] | None = None,
    objective: str = "avg",
    min_points: int = 10,
    small_score: float = 0.0,
    num_points: int = 1024,
    votes: int = 1,
    seed: int = 0,
    clip_scores: bool = False,
    compare_exact: bool = True,
    batch_size: int | None = None,
    prune: bool = True,
    scorer_num_points: int | None = None,
) -> Segmentation:
    """The pipeline behind `ptseg_rs.segment` (which documents the options);
    `scorer` must be a callable or None (geometric scorer)."""
