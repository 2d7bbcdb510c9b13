"""What a soak of the studio measures (``studio.soak``): its figures, the server's exceptions (every
traceback printed and every error logged while it runs) and the memory of a process."""

from __future__ import annotations

import logging
import sys
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


@dataclass
class SoakFigures:
    """The figures of one soak: counts of edits and of what went wrong, memory [MB] (the peak is
    Linux's ``VmHWM``, the samples ``VmRSS``), duration [s]."""

    clients: int
    edits: int
    by_kind: dict[str, int] = field(default_factory=dict)
    refused: int = 0  # edits the studio refused (the invalid ones, and moves out of the room)
    missed_drags: int = 0  # drags that missed every gizmo and turned the camera instead
    lost: int = 0  # events the studio never handled
    driver_errors: int = 0  # a page that did not let the edit be made (an element never ready)
    notes: list[str] = field(default_factory=list)  # the first few of what went wrong, in words
    invalid_accepted: int = 0
    reconnects: int = 0
    exceptions: int = 0
    first_exception: str = ""
    plans_drawn: int = 0
    server_peak_mb: float = float("nan")
    server_rss_mb: list[float] = field(default_factory=list)  # sampled during the run
    child_peak_mb: float = float("nan")
    converged: bool = False
    final_status: str = ""
    seconds: float = 0.0

    def table(self) -> str:
        rss = self.server_rss_mb
        kinds = ", ".join(f"{k} {v}" for k, v in sorted(self.by_kind.items()))
        rows = [
            ("clients", self.clients),
            ("edits", f"{self.edits} ({kinds})"),
            ("refused", self.refused),
            ("drags that missed", self.missed_drags),
            ("lost events", self.lost),
            ("page errors", self.driver_errors),
            ("invalid edits accepted", self.invalid_accepted),
            ("page reconnects", self.reconnects),
            ("server exceptions", self.exceptions),
            ("plans drawn", self.plans_drawn),
            (
                "peak memory, server",
                f"{self.server_peak_mb:.0f} MB (RSS {rss[0]:.0f} -> {rss[-1]:.0f} MB)"
                if rss
                else f"{self.server_peak_mb:.0f} MB",
            ),
            ("peak memory, planning child", f"{self.child_peak_mb:.0f} MB"),
            ("every page converged", f"{self.converged} ({self.final_status})"),
            ("took", f"{self.seconds:.0f} s"),
        ]
        return "\n".join(f"{k:>28}  {v}" for k, v in rows)

    @property
    def clean(self) -> bool:
        return self.converged and not (
            self.lost or self.invalid_accepted or self.exceptions or self.driver_errors
        )


# ----------------------------------------------------------------------------- what went wrong
class ErrorsSeen(logging.Handler):
    """Counts tracebacks written to standard error (viser's callbacks, the studio's threads) and
    error records logged anywhere, and passes both on. While it is installed it is the root
    logger's handler (printing warnings and errors) and ``sys.stderr``."""

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.count, self.first = 0, ""
        self._lock = threading.Lock()
        self._stderr = sys.stderr
        self._collecting = False  # the first traceback's lines are being kept

    def emit(self, record: logging.LogRecord) -> None:
        if record.levelno >= logging.ERROR:
            self._seen(
                self.format(record) if record.exc_info else f"{record.name}: {record.getMessage()}"
            )
        self._stderr.write(self.format(record) + "\n")

    def _seen(self, text: str) -> None:
        with self._lock:
            self.count += 1
            if not self.first:
                self.first, self._collecting = text, True

    # standard error, as a file (tracebacks are printed a line per write)
    def write(self, text: str) -> int:
        if "Traceback (most recent call last)" in text:
            self._seen(text)
        elif self._collecting:
            with self._lock:
                self.first += text
                self._collecting = len(self.first) < 4000
        return self._stderr.write(text)

    def flush(self) -> None:
        self._stderr.flush()

    def __getattr__(self, name: str) -> Any:  # the rest of a file (fileno, isatty, encoding)
        return getattr(self._stderr, name)

    def __enter__(self) -> "ErrorsSeen":
        sys.stderr = self  # type: ignore[assignment]
        logging.getLogger().addHandler(self)
        return self

    def __exit__(self, *exc) -> None:
        logging.getLogger().removeHandler(self)
        sys.stderr = self._stderr


def memory_mb(pid: int | str, key: str) -> float:
    """``VmHWM`` (peak) or ``VmRSS`` of a process [MB] from /proc (Linux); NaN elsewhere."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith(key + ":"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float("nan")
