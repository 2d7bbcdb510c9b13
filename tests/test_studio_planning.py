"""The planning service (studio.planning) with a stand-in planner: the plan cache by scene (Replan
skips it, a drag's intermediate states stay out of it), the no-avoidance comparison planned only
when asked, and ``Plans`` keeping the last good plan on screen; the render thread's mailbox
(studio.changes.Pending) collapses changes."""

from __future__ import annotations

import threading
from types import SimpleNamespace

from studio.changes import Change, Pending
from studio.planning import Planning, Plans


def _planner(calls: list):
    def plan(scene, avoidance=True):
        calls.append((scene.start, avoidance))
        return SimpleNamespace(base=object(), ok=True, avoidance=avoidance)

    return plan


def _run(planning: Planning, scene, **kw):
    got, done = [], threading.Event()
    planning.worker._on_result = lambda r: (got.append(r), done.set())
    planning.submit(scene, **kw)
    assert done.wait(30)
    return got[0].value


def test_the_cache_serves_a_known_scene_and_replan_skips_it(simple_scene):
    calls: list = []
    p = Planning(_planner(calls))
    p.start(lambda r: None)
    try:
        first = _run(p, simple_scene, no_avoidance=False)
        assert _run(p, simple_scene, no_avoidance=False) is first and len(calls) == 1
        assert (
            _run(p, simple_scene, no_avoidance=False, force=True) is not first and len(calls) == 2
        )
        both = _run(p, simple_scene, no_avoidance=True)
        assert both.no_avoidance.avoidance is False
        assert calls[-2:] == [(simple_scene.start, True), (simple_scene.start, False)]
        moved = simple_scene.model_copy(update={"start": (-2.0, 0.4, 1.5)})
        _run(p, moved, no_avoidance=False, phase="update")
        _run(p, moved, no_avoidance=False, phase="update")
        assert calls.count((moved.start, True)) == 2, "a drag's intermediate state is not kept"
    finally:
        p.stop()


def test_a_drag_plans_the_no_avoidance_comparison_only_at_its_end(simple_scene):
    calls: list = []
    p = Planning(_planner(calls))
    p.start(lambda r: None)
    try:
        moved = simple_scene.model_copy(update={"start": (-2.0, 0.4, 1.5)})
        during = _run(p, moved, no_avoidance=True, phase="update")
        assert during.no_avoidance is None and calls == [(moved.start, True)]
        end = _run(p, moved, no_avoidance=True, phase="end")
        assert end.no_avoidance.avoidance is False
        assert calls[-2:] == [(moved.start, True), (moved.start, False)]
    finally:
        p.stop()


def test_plans_keep_the_last_good_plan_on_screen():
    ok, bad = SimpleNamespace(ok=True), SimpleNamespace(ok=False)
    plans = Plans()
    for p in (ok, bad):
        plans.take(SimpleNamespace(error=None, value=SimpleNamespace(plan=p, no_avoidance=None)))
    assert plans.latest is bad and plans.good is ok and plans.shown() is ok and plans.counter == 2
    plans.take(SimpleNamespace(error="RuntimeError: boom", value=None))
    assert plans.error and plans.latest is bad and plans.counter == 3


def test_pending_collapses_changes_until_taken():
    pending = Pending()
    pending.mark(Change.SCENE)
    pending.mark(Change.TIME)
    pending.deliver("result")
    with pending.cond:
        assert pending.take() == (Change.SCENE | Change.TIME | Change.PLAN, "result")
        assert pending.empty and pending.take() == (Change.NONE, None)
