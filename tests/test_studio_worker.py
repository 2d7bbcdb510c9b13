"""The planning worker (studio.worker): latest wins, never a queue, results in order, errors as
data."""

from __future__ import annotations

import threading
import time

import pytest

from studio.worker import LatestWorker


class Recorder:
    def __init__(self, delay: float = 0.0):
        self.delay = delay
        self.seen: list = []
        self.results: list = []
        self.lock = threading.Lock()

    def fn(self, x):
        with self.lock:
            self.seen.append(x)
        time.sleep(self.delay)
        if x == "boom":
            raise ValueError("bad payload")
        return x * 10

    def on_result(self, r):
        with self.lock:
            self.results.append(r)


def test_latest_wins_and_nothing_queues():
    rec = Recorder(delay=0.2)
    w = LatestWorker(rec.fn, rec.on_result)
    try:
        gens = [w.submit(i) for i in range(50)]  # a burst while the first one plans
        assert gens == list(range(1, 51))
        assert w.wait_idle(timeout=10)
        # the first payload (already taken), then only the newest: never the 48 in between
        assert len(rec.seen) <= 3
        assert rec.seen[-1] == 49
        assert rec.results[-1].value == 490 and rec.results[-1].generation == 50
        assert w.calls == len(rec.seen)
    finally:
        w.stop()


def test_pending_is_one_slot_replaced_by_each_submit():
    gate = threading.Event()
    seen = []

    def fn(x):
        seen.append(x)
        gate.wait(5)
        return x

    w = LatestWorker(fn, lambda r: None)
    try:
        w.submit("first")
        deadline = time.monotonic() + 5
        while not seen and time.monotonic() < deadline:
            time.sleep(0.01)
        for k in range(100):
            w.submit(k)
        assert w.pending  # one job waiting, whatever the number of submits
        gate.set()
        assert w.wait_idle(timeout=5)
        assert seen == ["first", 99]
    finally:
        w.stop()


def test_results_are_delivered_in_increasing_generations_during_a_long_burst():
    rec = Recorder(delay=0.02)
    w = LatestWorker(rec.fn, rec.on_result)
    try:
        for k in range(60):  # a "drag": an event every 5 ms for 0.3 s
            w.submit(k)
            time.sleep(0.005)
        assert w.wait_idle(timeout=10)
        gens = [r.generation for r in rec.results]
        assert gens == sorted(gens) and len(set(gens)) == len(gens)
        assert len(rec.results) >= 5, "intermediate results reach the page during the burst"
        assert rec.results[-1].job.payload == 59, "the final state is always planned"
        assert w.delivered == w.generation == 60
    finally:
        w.stop()


def test_an_exception_becomes_an_error_result_and_the_worker_keeps_going():
    rec = Recorder()
    w = LatestWorker(rec.fn, rec.on_result)
    try:
        w.submit("boom")
        assert w.wait_idle(timeout=5)
        assert rec.results[-1].value is None and "bad payload" in rec.results[-1].error
        w.submit(3)
        assert w.wait_idle(timeout=5)
        assert rec.results[-1].value == 30 and rec.results[-1].error is None
    finally:
        w.stop()


def test_submit_records_the_event_time_and_meta():
    rec = Recorder()
    w = LatestWorker(rec.fn, rec.on_result)
    try:
        t = time.perf_counter() - 1.0
        w.submit(1, submitted=t, phase="end")
        assert w.wait_idle(timeout=5)
        r = rec.results[-1]
        assert r.job.submitted == t and r.job.meta == {"phase": "end"}
        assert r.finished >= r.started and r.elapsed_ms >= 0
    finally:
        w.stop()


def test_stop_ends_the_thread_and_wait_idle_returns():
    w = LatestWorker(lambda x: x, lambda r: None)
    w.stop()
    assert not any(t.is_alive() for t in w._threads)
    w.submit(1)
    assert w.wait_idle(timeout=0.5) is False


def test_a_call_that_fails_because_the_studio_stops_prints_no_traceback(capfd):
    """A plan in flight at a stop fails as its planning process closes; only then it is quiet."""
    started, release = threading.Event(), threading.Event()

    def fn(x):
        started.set()
        release.wait(10)
        raise RuntimeError("the planning process died")

    w = LatestWorker(fn, lambda r: None)
    w.submit(1)
    assert w.wait_idle(timeout=0.01) is False and started.wait(10)
    release.set()
    assert w.wait_idle(timeout=10)
    assert "Traceback" in capfd.readouterr().err, "a failure while running is reported"
    started.clear()
    release.clear()
    w.submit(2)
    assert started.wait(10)
    stopper = threading.Thread(target=w.stop)
    stopper.start()
    while not w._stop:  # stop() sets it at once, then joins the thread
        time.sleep(0.001)
    release.set()
    stopper.join(10)
    assert not any(t.is_alive() for t in w._threads)
    assert "Traceback" not in capfd.readouterr().err


@pytest.mark.parametrize("n", [1, 2])
def test_planner_process_plans_like_the_function(simple_scene, n):
    from planner_core.pipeline import plan
    from studio.worker import PlannerProcess

    proc = PlannerProcess()
    try:
        for _ in range(n):
            p = proc(simple_scene)
            q = plan(simple_scene)
            assert p.status == q.status and p.ok
            assert abs(p.duration - q.duration) < 1e-9
        na = proc(simple_scene, avoidance=False)
        assert na.no_avoidance
    finally:
        proc.close()


def test_two_threads_plan_two_scenes_at_once_and_never_deliver_backwards():
    """With two threads the second job starts while the first runs (each blocks until both are in
    flight); the newer one finishes first and is delivered, the older one is then dropped; the
    deliveries never overlap."""
    both = threading.Barrier(2, timeout=5)
    order: list[str] = []
    drawing = threading.Lock()
    overlapped = []

    def fn(x):
        both.wait()  # both jobs in flight at once, or the barrier breaks
        if x == "old":
            time.sleep(0.2)  # the older scene takes longer
        return x

    def on_result(r):
        if not drawing.acquire(blocking=False):
            overlapped.append(r.value)
            return
        try:
            order.append(r.value)
        finally:
            drawing.release()

    w = LatestWorker(fn, on_result, threads=2)
    try:
        w.submit("old")
        deadline = time.monotonic() + 5
        while w.pending and time.monotonic() < deadline:  # taken by the first thread
            time.sleep(0.005)
        w.submit("new")
        assert w.wait_idle(timeout=10)
        assert order == ["new"] and not overlapped and w.calls == 2
        assert w.delivered == w.generation == 2
    finally:
        w.stop()
    with pytest.raises(ValueError, match="at least 1"):
        LatestWorker(fn, on_result, threads=0)


def test_a_burst_on_two_threads_ends_on_the_newest_in_increasing_generations():
    rec = Recorder(delay=0.03)
    w = LatestWorker(rec.fn, rec.on_result, threads=2)
    try:
        for k in range(60):
            w.submit(k)
            time.sleep(0.005)
        assert w.wait_idle(timeout=10)
        gens = [r.generation for r in rec.results]
        assert gens == sorted(gens) and len(set(gens)) == len(gens)
        assert rec.results[-1].value == 590
    finally:
        w.stop()


def test_a_pool_of_two_processes_plans_at_once_like_the_function(simple_scene):
    from planner_core.pipeline import plan
    from studio.worker import PlannerPool

    pool = PlannerPool(2)
    try:
        assert len(pool) == 2 and len(set(pool.pids)) == 2
        out: list = []
        calls = [threading.Thread(target=lambda: out.append(pool(simple_scene))) for _ in range(3)]
        for t in calls:
            t.start()
        for t in calls:
            t.join(120)
        q = plan(simple_scene)
        assert len(out) == 3
        assert all(p.ok and abs(p.duration - q.duration) < 1e-9 for p in out)
    finally:
        pool.close()
    with pytest.raises(ValueError, match="at least 1"):
        PlannerPool(0)
