"""The render thread: the only one that draws.

It sleeps until something records a ``Change`` (``changes.Pending``), takes every change and the
newest planning result at once, and redraws what they touch inside one ``server.atomic()``: the
scene layers and gizmos, the plan's layers, the robot at the timeline's time, the panel fields
and the charts; then it flushes. Many changes between two passes collapse into one redraw, so
nothing queues up.
"""

from __future__ import annotations

import dataclasses
import threading
import time
import traceback
from typing import Callable

from . import plots
from .changes import Change, Pending
from .editing import Gizmos
from .gui_sync import PANEL, Frame, PanelSync, PlotPanel
from .layers import LayerDrawer
from .planning import PlanResult, Plans
from .robot import collision_model, robot_pose
from .session import Session
from .timeline import duration_of
from .view import View

DRAWN_KEPT = 10000


@dataclasses.dataclass(frozen=True)
class DrawnPlan:
    generation: int
    submitted: float  # perf_counter of the event that caused it
    planned: float  # perf_counter when the planner returned
    flushed: float  # perf_counter when its scene update was flushed to the clients
    planned_ms: float
    ok: bool


class Renderer:
    def __init__(
        self,
        server,
        pending: Pending,
        drawer: LayerDrawer,
        gizmos: Gizmos,
        panel: PanelSync,
        charts: PlotPanel,
        session: Session,
        plans: Plans,
        view: View,
    ):
        self._server, self._pending = server, pending
        self.drawer, self.gizmos, self.panel, self.charts = drawer, gizmos, panel, charts
        self._session, self._plans, self._view = session, plans, view
        self.drawn: list[DrawnPlan] = []  # every plan drawn (the benchmark reads it)
        self.drawn_generation = 0
        self._drawing = False  # a pass is drawing changes it took from ``pending``
        self._scene_drawn: tuple | None = None
        panel.previous = lambda: plans.previous  # the status bar's change line
        popout = panel.gui.plots.popout
        if popout is not None:  # records it; the next pass moves the charts
            popout.on_update(lambda e: self._pop_out(bool(e.target.value)))

    def _pop_out(self, on: bool) -> None:
        """*Pop out plots* (a viser callback): where the charts go, drawn by the next pass."""
        self.charts.pop_out(on)
        self._pending.mark(Change.PLOTS)

    # ------------------------------------------------------------------ thread
    def loop(self, stop: threading.Event) -> None:
        cond = self._pending.cond
        while not stop.is_set():
            with cond:
                while self._pending.empty and not stop.is_set():
                    cond.wait(0.5)
                if stop.is_set():
                    return
                changes, result = self._pending.take()
                self._drawing = True
            try:
                self._pass(changes, result)
            except Exception:
                traceback.print_exc()
                if result is not None:  # never leave a waiter hanging on a drawing bug
                    with cond:
                        self.drawn_generation = max(self.drawn_generation, result.generation)
            finally:
                with cond:
                    self._drawing = False
                    cond.notify_all()

    def wait_drawn(
        self, generation: Callable[[], int], stop: threading.Event, timeout: float = 60.0
    ) -> bool:
        """Block until the plan of ``generation()`` was drawn, and every other change too."""
        deadline = time.monotonic() + timeout
        cond = self._pending.cond
        with cond:
            while True:
                if (
                    self.drawn_generation >= generation()
                    and self._pending.empty
                    and not self._drawing
                ):
                    return True
                left = deadline - time.monotonic()
                if left <= 0 or stop.is_set():
                    return False
                cond.wait(min(left, 0.1))

    # ------------------------------------------------------------------ one pass
    def _pass(self, changes: Change, result: PlanResult | None) -> None:
        if result is not None:
            self._plans.take(result)
        f = self._frame()
        new_plan = result is not None or Change.COLORS in changes
        with self._server.atomic():
            self._draw_scene(changes, new_plan, f)
            if new_plan:
                self._draw_plan(f)
                f = dataclasses.replace(f, t=self._view.timeline.t)  # clamped to the new duration
            if new_plan or Change.TIME in changes:
                self.drawer.draw_robot(
                    robot_pose(f.shown, f.t) if f.shown is not None else None, dimmed=f.failed
                )
                self.drawer.draw_collision_model(collision_model(f.shown, f.t), dimmed=f.failed)
            if new_plan or changes & PANEL:
                self.panel.update(changes, new_plan, f)
            if new_plan or changes & (Change.TIME | Change.PLOTS):
                v = self._view
                self.charts.draw(
                    v.timeline.t,
                    force=new_plan or Change.PLOTS in changes,
                    playing=v.timeline.playing,
                    show=v.show_plots,
                )
        self._server.flush()
        if result is not None:
            self._record(result, f)

    def _frame(self) -> Frame:
        s, p, v = self._session, self._plans, self._view
        latest, shown, error, counter, na = p.snapshot()
        return Frame(
            s.scene,
            s.title(),
            latest,
            shown,
            counter,
            error,
            s.refusal,
            na if v.toggles.get("no_avoidance") else None,
            v.timeline.t,
            s.autosave_found is not None,
        )

    def _draw_scene(self, changes: Change, new_plan: bool, f: Frame) -> None:
        failure = f.failure
        key = (f.scene, failure.obstacle if failure else None, failure.task if failure else None)
        if (Change.SCENE in changes or new_plan) and key != self._scene_drawn:
            self.drawer.draw_scene(*key)
            self._scene_drawn = key
        if changes & (Change.SCENE | Change.GIZMOS):
            self.gizmos.sync(f.scene, force=Change.GIZMOS in changes)

    def _draw_plan(self, f: Frame) -> None:
        d, shown, latest = self.drawer, f.shown, f.latest
        if shown is not None:
            d.draw_plan(shown, dimmed=f.failed, speed_as_color=self._view.speed_as_color)
            if (
                latest is not shown
                and latest is not None
                and any(m.mirror_points or m.colliding_obstacles for m in latest.manipulations)
            ):
                d.draw_collision(latest)  # why the new plan failed, over the dimmed old one
        else:
            d.clear_plan()
        d.draw_failure(f.failure, f.scene)
        d.draw_no_avoidance(f.no_avoidance)
        d.draw_ghost(self._plans.previous)
        self._view.timeline.set_duration(duration_of(shown))
        plotted = f.plotted
        d.draw_violations(plots.violation_points(plotted) if plotted is not None else [])
        self.charts.set_plan(plotted)

    def _record(self, result: PlanResult, f: Frame) -> None:
        now = time.perf_counter()
        ok = bool(f.latest is not None and f.latest.ok and f.error is None)
        with self._pending.cond:
            self.drawn.append(
                DrawnPlan(
                    result.generation,
                    result.job.submitted,
                    result.finished,
                    now,
                    result.elapsed_ms,
                    ok,
                )
            )
            del self.drawn[:-DRAWN_KEPT]
            self.drawn_generation = max(self.drawn_generation, result.generation)
            self._pending.cond.notify_all()
