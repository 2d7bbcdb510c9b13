"""What the studio says outside the page's panels: the toasts every browser sees (a save, a refused
edit, a failed export) and the log lines it keeps off the terminal.

viser 1.x has no server-wide notification: each ``ClientHandle`` has ``add_notification``. The
``Notifier`` sends to every browser connected at the time and never raises: a browser that
disconnects while a toast is being sent must not turn a save into a traceback.
"""

from __future__ import annotations

import logging
import threading
from typing import Any

log = logging.getLogger(__name__)


class Notifier:
    """Toasts to every connected browser. ``server`` may be None (not started yet): nothing is sent.

    ``key``: a toast that replaces the previous one of the same key in each browser (refusals while
    a number is typed key by key: one toast, the latest message)."""

    def __init__(self, server: Any = None):
        self.server = server
        self.sent = 0  # toasts handed to browsers (tests read it)
        self._keyed: dict[tuple[int, str], Any] = {}  # (client id, key) -> its shown toast
        self._lock = threading.Lock()

    def send(
        self,
        title: str,
        body: str,
        seconds: float | None = 5.0,
        color: str | None = None,
        key: str | None = None,
    ) -> int:
        """Show ``title`` / ``body`` for ``seconds`` [s] (None: until closed); return how many
        browsers it was sent to."""
        if self.server is None:
            return 0
        try:
            clients = dict(self.server.get_clients())
        except Exception:  # noqa: BLE001 - a server stopping; a toast is never worth a traceback
            log.debug("no clients to notify", exc_info=True)
            return 0
        n = 0
        with self._lock:
            for cid in [k for k in self._keyed if k[0] not in clients]:
                del self._keyed[cid]  # browsers gone since
            for cid, client in clients.items():
                try:
                    old = self._keyed.pop((cid, key), None) if key is not None else None
                    if old is not None:
                        old.remove()
                    h = client.add_notification(
                        title, body, auto_close_seconds=seconds, color=color
                    )
                except Exception:  # noqa: BLE001 - this browser went away; the others still get it
                    log.debug("toast to client %s failed", cid, exc_info=True)
                    continue
                if key is not None:
                    self._keyed[(cid, key)] = h
                n += 1
            self.sent += n
        return n


# ----------------------------------------------------------------------------- quiet logs
WEBSOCKETS_LOGGER = "websockets.server"
ABORTED_HANDSHAKE = "opening handshake failed"


def _aborted(exc: BaseException | None) -> bool:
    """True when ``exc`` was caused, at any depth, by the peer closing the connection (EOF) or
    resetting it before its request was complete."""
    seen = 0
    while exc is not None and seen < 20:
        if isinstance(exc, (EOFError, ConnectionResetError, ConnectionAbortedError)):
            return True
        exc, seen = exc.__cause__ or exc.__context__, seen + 1
    return False


class AbortedHandshakes(logging.Filter):
    """Drops websockets' "opening handshake failed" record when the peer closed before sending a
    whole request (a port scan, a health check, a browser giving up). Every other record passes,
    other handshake failures (a malformed request) too. ``dropped`` counts what it dropped."""

    def __init__(self) -> None:
        super().__init__()
        self.dropped = 0

    def filter(self, record: logging.LogRecord) -> bool:
        if record.msg == ABORTED_HANDSHAKE and record.exc_info and _aborted(record.exc_info[1]):
            self.dropped += 1
            return False
        return True


def quiet_aborted_handshakes() -> AbortedHandshakes:
    """Install the filter on websockets' server logger once per process; return it."""
    logger = logging.getLogger(WEBSOCKETS_LOGGER)
    for f in logger.filters:
        if isinstance(f, AbortedHandshakes):
            return f
    f = AbortedHandshakes()
    logger.addFilter(f)
    return f
