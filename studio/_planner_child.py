"""The planning process of the studio (``python -m studio._planner_child``): reads length-prefixed
pickles ``(scene, kwargs)`` on stdin, answers ``("ok", plan)`` or ``("error", words)`` on stdout.
Started by ``studio.worker.PlannerProcess`` as a plain subprocess, so it never re-runs the
parent's main script (as multiprocessing's "spawn" would)."""

from __future__ import annotations

import os
import pickle
import signal
import struct
import sys

_HEADER = struct.Struct("<Q")


def read_message(stream):
    head = stream.read(_HEADER.size)
    if len(head) < _HEADER.size:
        raise EOFError
    (n,) = _HEADER.unpack(head)
    body = stream.read(n)
    if len(body) < n:
        raise EOFError
    return pickle.loads(body)


def write_message(stream, obj) -> None:
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(_HEADER.pack(len(data)) + data)
    stream.flush()


def main() -> int:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C belongs to the studio, which closes us
    inp = sys.stdin.buffer
    out = os.fdopen(os.dup(sys.stdout.fileno()), "wb")
    os.dup2(
        sys.stderr.fileno(), sys.stdout.fileno()
    )  # stray prints go to stderr, not into the pipe
    from planner_core.pipeline import plan, warm_up
    from planner_core.plan_cache import PlanCache

    warm_up()  # the compiled kernels load while the studio starts, not on the first edit
    cache = PlanCache()  # legs and arm phases an edit left alone are reused (identical plans)
    while True:
        try:
            msg = read_message(inp)
        except (EOFError, OSError):
            return 0
        if msg is None:
            return 0
        scene, kwargs = msg
        try:
            answer: tuple[str, object] = ("ok", plan(scene, cache=cache, **kwargs))
        except Exception as e:  # noqa: BLE001 - reported to the studio in words
            answer = ("error", f"{type(e).__name__}: {e}")
        try:
            write_message(out, answer)
        except (BrokenPipeError, OSError):
            return 0


if __name__ == "__main__":
    sys.exit(main())
