"""The command line's progress bar: tqdm on stderr, with rate and ETA."""

from __future__ import annotations

import sys
from typing import TextIO

from tqdm import tqdm


def _isatty(stream: TextIO) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


class Progress:
    """`Progress(total, "segment")` then `.update(done)`; `.close()` ends the bar.

    Shown on a terminal only, unless `enabled` says otherwise (``True``:
    also into a log or pipe, where it is redrawn at most every 10 % of the
    frames; ``False``: never). The text is tqdm's: ``segment:  50%|####  |
    12/24 [00:03<00:03,  3.90 frames/s]``: elapsed, then the time left.
    """

    def __init__(self, total: int, label: str, stream: TextIO | None = None, *, enabled: bool | None = None) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.tty = _isatty(self.stream)
        on = self.tty if enabled is None else enabled
        self._bar = tqdm(
            total=max(total, 0),
            desc=label,
            unit=" frames",
            unit_scale=False,
            file=self.stream,
            disable=not on,
            leave=True,
            ascii=not self.tty,
            dynamic_ncols=self.tty,
            ncols=None if self.tty else 80,
            mininterval=0.1 if self.tty else 0.0,
            miniters=None if self.tty else max(1, total // 10),
            # tqdm's default, with the rate always in frames/s (never s/frame).
            bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}<{remaining}, {rate_noinv_fmt}{postfix}]",
        )

    @property
    def enabled(self) -> bool:
        return not self._bar.disable

    def update(self, done: int) -> None:
        """Moves the bar to `done` frames."""
        if done > self._bar.n:
            self._bar.update(done - self._bar.n)

    def close(self) -> None:
        self._bar.close()
