"""A dependency-free progress bar for the command line (stderr, TTY-aware)."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class Progress:
    """`Progress(total, "simulate")` then `.update(done)`; `.close()` ends the line.

    On a terminal the bar redraws in place; elsewhere (CI logs, pipes) it
    prints a line at every 10 % so logs stay short.
    """

    def __init__(self, total: int, label: str, stream: TextIO | None = None) -> None:
        self.total = max(total, 1)
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.tty = self.stream.isatty()
        self.start = time.perf_counter()
        self._last_decile = -1

    def update(self, done: int, _total: int | None = None) -> None:
        frac = min(done / self.total, 1.0)
        elapsed = time.perf_counter() - self.start
        rate = done / elapsed if elapsed > 0 else 0.0
        text = f"{self.label}: {done}/{self.total} ({rate:.1f}/s)"
        if self.tty:
            width = 30
            fill = int(frac * width)
            self.stream.write(f"\r{self.label}: [{'#' * fill}{'.' * (width - fill)}] {text[len(self.label) + 2 :]}")
            self.stream.flush()
        elif int(frac * 10) > self._last_decile:
            self._last_decile = int(frac * 10)
            self.stream.write(text + "\n")

    def close(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()
