"""Planning threads with a latest-wins mailbox.

Each ``submit`` bumps a generation counter and *replaces* the pending job: there is never a queue.
A free thread always takes the newest pending job, plans it, and hands the result to
``on_result`` (in that thread, one delivery at a time). A result is delivered only if no newer
generation has been delivered already, so the drawing code never goes back in time. During a
continuous drag one thread plans the first scene, then the latest scene at the moment that plan
finished, and so on: the page gets a new plan as fast as the planner can make them, and the last
one is always the final state. With two threads (two planning processes, ``PlannerPool``) a new
scene starts as soon as either is free: on two cores about twice the plans a second, and an edit
waits for at most half a plan before its own starts.
"""

from __future__ import annotations

import os
import queue
import subprocess
import sys
import threading
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Generic, TypeVar

if TYPE_CHECKING:
    from planner_core.plan import Plan

J = TypeVar("J")
R = TypeVar("R")


@dataclass(frozen=True)
class Job(Generic[J]):
    generation: int
    payload: J
    submitted: float  # time.perf_counter() of the event that caused it [s]
    meta: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Result(Generic[J, R]):
    job: Job[J]
    value: R | None
    error: str | None  # the traceback's last line when the planning function raised
    started: float
    finished: float

    @property
    def generation(self) -> int:
        return self.job.generation

    @property
    def elapsed_ms(self) -> float:
        return (self.finished - self.started) * 1e3


class LatestWorker(Generic[J, R]):
    """Runs ``fn(payload)`` on ``threads`` threads for the newest submitted payload only."""

    def __init__(
        self,
        fn: Callable[[J], R],
        on_result: Callable[[Result[J, R]], None],
        name: str = "planner",
        threads: int = 1,
    ):
        if threads < 1:
            raise ValueError(f"threads must be at least 1, not {threads}")
        self._fn = fn
        self._on_result = on_result
        self._cond = threading.Condition()
        self._deliver = threading.Lock()  # one ``on_result`` at a time, newest generation only
        self._pending: Job[J] | None = None
        self._generation = 0
        self._delivered = 0
        self._running: set[int] = set()  # generations being planned
        self._stop = False
        self.calls = 0  # how many times ``fn`` ran (for tests and the benchmark)
        self._threads = [
            threading.Thread(target=self._loop, name=f"{name}-{k}", daemon=True)
            for k in range(threads)
        ]
        for t in self._threads:
            t.start()

    # ------------------------------------------------------------------ API
    def submit(self, payload: J, *, submitted: float | None = None, **meta: Any) -> int:
        """Replace the pending job by ``payload``; return its generation."""
        with self._cond:
            self._generation += 1
            self._pending = Job(
                self._generation,
                payload,
                time.perf_counter() if submitted is None else submitted,
                meta,
            )
            self._cond.notify_all()
            return self._generation

    @property
    def generation(self) -> int:
        """The newest generation submitted."""
        return self._generation

    @property
    def delivered(self) -> int:
        """The newest generation whose result was handed to ``on_result``."""
        return self._delivered

    @property
    def pending(self) -> bool:
        return self._pending is not None

    def idle(self) -> bool:
        with self._cond:
            return self._pending is None and not self._running

    def wait_idle(self, timeout: float | None = None) -> bool:
        """Block until nothing is pending or running and the newest result was delivered."""
        deadline = None if timeout is None else time.monotonic() + timeout
        with self._cond:
            while self._pending is not None or self._running or self._delivered < self._generation:
                if self._stop:
                    return False
                left = None if deadline is None else deadline - time.monotonic()
                if left is not None and left <= 0:
                    return False
                self._cond.wait(left)
            return True

    def stop(self, timeout: float = 5.0) -> None:
        with self._cond:
            self._stop = True
            self._pending = None
            self._cond.notify_all()
        for t in self._threads:
            if threading.current_thread() is not t:
                t.join(timeout)

    # ------------------------------------------------------------------ thread
    def _next(self) -> Job[J] | None:
        """The newest pending job, once there is one (None: stopping)."""
        with self._cond:
            while self._pending is None and not self._stop:
                self._cond.wait()
            if self._stop:
                return None
            job, self._pending = self._pending, None
            assert job is not None  # the wait above ends on a job or on stop
            self._running.add(job.generation)
            return job

    def _loop(self) -> None:
        while (job := self._next()) is not None:
            started = time.perf_counter()
            value, error = None, None
            try:
                with self._cond:
                    self.calls += 1
                value = self._fn(job.payload)
            except Exception as e:  # the planner should never raise; if it does, say so on the page
                error = f"{type(e).__name__}: {e}"
                with self._cond:
                    stopping = self._stop
                # A call in flight when the studio stops fails as its planning process is closed:
                # nobody will see its result, and a traceback on the way out is only noise.
                if not stopping:
                    traceback.print_exc()
            self._hand_over(Result(job, value, error, started, time.perf_counter()))

    def _hand_over(self, result: Result[J, R]) -> None:
        """Deliver ``result`` unless a newer generation was delivered (or we are stopping), then
        mark its job done. A thread that finishes an older job while another draws a newer one
        waits for the drawing and then drops its result."""
        generation = result.job.generation
        with self._deliver:
            with self._cond:
                deliver = generation > self._delivered and not self._stop
            if deliver:
                try:
                    self._on_result(result)
                except Exception:
                    traceback.print_exc()
            with self._cond:
                if deliver:
                    self._delivered = max(self._delivered, generation)
                self._running.discard(generation)
                self._cond.notify_all()


# ----------------------------------------------------------------------------- planning process
CLOSE_WAIT_S = 3.0
"""How long ``PlannerProcess.close`` lets the child finish its plan before killing it [s]."""


class PlannerProcess:
    """``planner_core.pipeline.plan`` in a child process, called like the function itself.

    The studio's own threads (drawing, viser's event loop) hold Python's global lock often; in a
    process of its own the planner runs at full speed on another core. Scenes go and plans come
    back pickled over the child's stdin/stdout (a plan is about a megabyte: a millisecond).
    Calls are serialised (the planning worker makes one at a time). If the child dies, the call
    raises ``RuntimeError`` and the next call starts a new child; after ``max_restarts`` deaths
    the planner runs in this process instead."""

    def __init__(self, max_restarts: int = 3):
        self._lock = threading.Lock()
        self._proc: subprocess.Popen | None = None
        self._restarts = 0
        self._max_restarts = max_restarts
        self._in_process: Callable[..., Plan] | None = None
        self._closed = False
        self._start()

    def _start(self) -> None:
        root = str(Path(__file__).resolve().parent.parent)
        env = dict(os.environ)
        env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
        self._proc = subprocess.Popen(
            [sys.executable, "-m", "studio._planner_child"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            env=env,
            cwd=root,
        )

    def __call__(self, scene, **kwargs):
        from ._planner_child import read_message, write_message

        with self._lock:
            if self._closed:
                raise RuntimeError("the planning process was closed")
            if self._in_process is not None:
                return self._in_process(scene, **kwargs)
            if self._proc is None or self._proc.poll() is not None:
                self._restart()
                if self._in_process is not None:
                    return self._in_process(scene, **kwargs)
            proc = self._proc
            try:
                write_message(proc.stdin, (scene, kwargs))
                status, value = read_message(proc.stdout)
            except (
                EOFError,
                OSError,
                ValueError,
            ) as e:  # ValueError: closed by ``close`` meanwhile
                code = proc.poll()
                if self._proc is proc:
                    self._proc = None
                raise RuntimeError(
                    f"the planning process died (exit code {code}, {type(e).__name__}); "
                    "the next edit starts a new one"
                ) from None
        if status == "error":
            raise RuntimeError(value)
        return value

    @property
    def pid(self) -> int | None:
        p = self._proc
        return p.pid if p is not None and p.poll() is None else None

    def _restart(self) -> None:
        self._kill()
        self._restarts += 1
        if self._restarts > self._max_restarts:
            from planner_core.pipeline import plan

            self._in_process = plan
            return
        self._start()

    def _kill(self) -> None:
        if self._proc is not None and self._proc.poll() is None:
            self._proc.kill()
            self._proc.wait(timeout=5)

    def close(self) -> None:
        """End the child: on end of input it exits once its plan in flight is done, or it is
        killed after ``CLOSE_WAIT_S``. Never waits for a call in flight (that call holds the lock
        until the child answers, which may take a first plan's seconds): it fails instead."""
        self._closed = True
        p, self._proc = self._proc, None
        if p is None:
            return
        assert p.stdin is not None and p.stdout is not None  # both are pipes (``_start``)
        try:
            p.stdin.close()
        except OSError:
            pass
        try:
            p.wait(timeout=CLOSE_WAIT_S)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=5)
        with self._lock:  # a call in flight has read the end of the child's output by now
            p.stdout.close()


class PlannerPool:
    """``n`` planning processes called like one (``PlannerProcess``): each call takes a free one,
    so ``n`` calls run at once, one per process, each process with its own plan cache (plans
    are the same whichever process makes them: the cache is exact)."""

    def __init__(self, n: int, max_restarts: int = 3):
        if n < 1:
            raise ValueError(f"a pool needs at least 1 planning process, not {n}")
        self._procs = [PlannerProcess(max_restarts) for _ in range(n)]
        self._free: queue.SimpleQueue[PlannerProcess] = queue.SimpleQueue()
        for p in self._procs:
            self._free.put(p)

    def __len__(self) -> int:
        return len(self._procs)

    def __call__(self, scene, **kwargs):
        proc = self._free.get()  # at most ``n`` callers (the worker's threads): never waits long
        try:
            return proc(scene, **kwargs)
        finally:
            self._free.put(proc)

    @property
    def pid(self) -> int | None:
        """The first process's id (None when it is not running)."""
        return self._procs[0].pid

    @property
    def pids(self) -> list[int | None]:
        return [p.pid for p in self._procs]

    def close(self) -> None:
        for p in self._procs:
            p.close()
