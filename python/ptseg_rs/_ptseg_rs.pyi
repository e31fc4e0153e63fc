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

from collections.abc import Sequence  # noqa: E402
from typing import Literal  # noqa: E402

class Hierarchy:
    """A Euclidean-clustering hierarchy over a point cloud: a forest of nested
    segments, one level per threshold in ``eps``.

    Node ``k`` covers the points ``order[starts[k]:ends[k]]``; its children
    split that range into consecutive sub-ranges, so every vertex cut of the
    forest is a partition of the cloud. A node whose point set does not change
    over several levels is one node spanning ``first_levels[k]`` to
    ``last_levels[k]``. Parents come before their children. Built by
    :func:`build_hierarchy`; immutable.
    """

    @property
    def num_nodes(self) -> int:
        """Number of nodes (segment candidates)."""
    @property
    def num_points(self) -> int:
        """Number of points of the cloud."""
    @property
    def eps(self) -> tuple[float, ...]:
        """The thresholds, one per level, in metres (descending)."""
    @property
    def order(self) -> npt.NDArray[np.uint32]:
        """The permutation of point indices (read-only, shape (N,)) in which
        every node is the contiguous range ``starts[k]:ends[k]``."""
    @property
    def starts(self) -> npt.NDArray[np.uint32]:
        """First position of each node's points in ``order``, shape (num_nodes,)."""
    @property
    def ends(self) -> npt.NDArray[np.uint32]:
        """One past the last position of each node's points."""
    @property
    def sizes(self) -> npt.NDArray[np.uint32]:
        """Number of points of each node, ``ends - starts``."""
    @property
    def parents(self) -> npt.NDArray[np.int64]:
        """Parent of each node, -1 for a root."""
    @property
    def first_levels(self) -> npt.NDArray[np.uint8]:
        """First level (index into ``eps``) at which each node is a component."""
    @property
    def last_levels(self) -> npt.NDArray[np.uint8]:
        """Last level at which each node's point set is still a component."""
    @property
    def roots(self) -> npt.NDArray[np.uint32]:
        """The root nodes, in order of position."""
    def children(self, node: int) -> npt.NDArray[np.uint32]:
        """The children of ``node``, in order of position (empty for a leaf).

        Raises IndexError for a node out of range."""
    def points(self, node: int) -> npt.NDArray[np.uint32]:
        """The point indices of ``node``: a read-only view into ``order`` (no copy).

        Raises IndexError for a node out of range."""
    def labels(self, level: int) -> npt.NDArray[np.uint32]:
        """Per-point labels at ``level``, shape (N,): each point gets the id of
        the node that is its component at that level. Points of a leaf that
        ends above ``level`` keep that leaf.

        Raises IndexError for a level outside ``0..len(eps)``."""
    def __len__(self) -> int:
        """Number of nodes."""

def build_hierarchy(
    points: npt.ArrayLike,
    eps: Sequence[float] = (2.0, 1.0, 0.5, 0.25),
    *,
    method: Literal["grid", "parry-bvh"] = "grid",
) -> Hierarchy:
    """Builds the Euclidean-clustering hierarchy of a point cloud.

    ``points`` is an (N, 3) or (N, 4+) float array (float32 or float64; only
    x, y, z are used; float64 is rounded to float32). ``eps`` is the list of
    thresholds in metres, positive, finite and strictly descending; level
    ``k`` holds the connected components of the graph "distance <= eps[k]",
    nested inside level ``k - 1``. ``method`` is ``"grid"`` (default, fastest)
    or ``"parry-bvh"``; both give the same hierarchy. Runs without the GIL.

    Raises InvalidArgumentError for a bad ``eps``, ``method`` or array shape,
    NonFiniteError for a NaN or infinite coordinate. An empty cloud gives an
    empty hierarchy.
    """

def euclidean_clusters(
    points: npt.ArrayLike,
    eps: float,
    *,
    method: Literal["grid", "parry-bvh"] = "grid",
) -> npt.NDArray[np.uint32]:
    """Euclidean clustering at one threshold: the connected components of the
    graph "distance <= eps", as labels of shape (N,), numbered in order of
    each component's first point.

    ``points`` as for :func:`build_hierarchy`; ``eps`` must be positive and
    finite. Runs without the GIL.
    """

# --- scoring and search ------------------------------------------------------
