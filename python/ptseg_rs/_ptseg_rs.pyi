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
