"""Progress of long work (``bench``, ``demos``): a one-line bar on standard error while it is a
terminal, nothing otherwise (a log or a pipe gets no carriage returns), each step logged at INFO
all the same (``-v`` shows them where no bar is drawn). The command line decides whether a bar may
be drawn at all (``-q`` turns it off); this module configures no logging.
"""

from __future__ import annotations

import logging
import sys
import time
from typing import TextIO

log = logging.getLogger(__name__)
BAR_WIDTH = 24


class Progress:
    """``total`` steps of ``label``; ``step(what)`` after each one, ``close()`` (or the ``with``
    block's end) clears the bar. ``enabled`` False: never a bar, only the log lines."""

    def __init__(self, total: int, label: str, enabled: bool = True, stream: TextIO | None = None):
        self.total, self.label, self.done = max(int(total), 1), label, 0
        self._stream = stream
        self._t0 = time.perf_counter()
        self._drawn = False
        self.enabled = enabled and self._is_terminal()

    @property
    def stream(self) -> TextIO:
        return (
            self._stream if self._stream is not None else sys.stderr
        )  # as it is now (tests redirect it)

    def _is_terminal(self) -> bool:
        try:
            return self.stream.isatty()
        except (AttributeError, ValueError):
            return False

    def step(self, what: str = "") -> None:
        self.done = min(self.done + 1, self.total)
        elapsed = time.perf_counter() - self._t0
        log.info("%s: %d/%d %s (%.1f s)", self.label, self.done, self.total, what, elapsed)
        if not self.enabled:
            return
        filled = BAR_WIDTH * self.done // self.total
        line = (
            f"\r{self.label} [{'#' * filled}{'.' * (BAR_WIDTH - filled)}] {self.done}/{self.total} "
            f"{elapsed:5.1f} s {what}"
        )[:120]
        self.stream.write(line.ljust(121))
        self.stream.flush()
        self._drawn = True

    def close(self) -> None:
        if self._drawn:
            self.stream.write("\r" + " " * 121 + "\r")
            self.stream.flush()
            self._drawn = False

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
