"""The studio server: one viser server, the current scene, the latest plan, the layer toggles and
the timeline, shared by every connected browser.

Threads, and who may touch what:

- viser's callback threads turn GUI and gizmo events into edits (``apply_edit``, ``edit``); an
  edit validates a new scene, makes it current and submits it to the planning worker. They never
  draw.
- the planning worker (``worker.LatestWorker``) runs ``planner_core.pipeline.plan`` on the newest
  scene only and hands each result to ``_on_result``, which stores it and wakes the renderer.
- the render thread is the only one that draws: it wakes on "something changed" flags (scene,
  new plan, time, toggles), draws every changed layer inside one ``server.atomic()`` and flushes.
  Many changes between two wake-ups collapse into one redraw, so nothing queues up.
- the player thread advances the timeline while playing.
"""

from __future__ import annotations

import contextlib
import io
import math
import socket
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from planner_core.errors import SceneError
from planner_core.pipeline import plan as plan_scene
from planner_core.scene import Scene, save_scene

from . import editing
from .editing import EditError, Gizmos, History
from .layers import DEFAULT_TOGGLES, LAYERS, LayerDrawer
from .robot import robot_pose
from .status import details_markdown, one_line
from .timeline import SPEEDS, Timeline, duration_of, phase_at
from .worker import LatestWorker, PlannerProcess, Result

LOOPBACK = ("127.0.0.1", "localhost", "::1")


class PortBusyError(OSError):
    """The requested port is taken (viser would silently move to another one)."""


def check_port_free(host: str, port: int) -> None:
    """Raise ``PortBusyError`` naming ``port`` when it cannot be bound on ``host``."""
    if port == 0:
        return
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, port))
        except OSError as e:
            raise PortBusyError(f"port {port} on {host} is busy ({e.strerror or e}); stop the program using it "
                                f"or pass another --port") from None


@dataclass(frozen=True)
class PlanOutcome:
    plan: Any  # planner_core.plan.Plan
    no_avoidance: Any | None  # the same scene planned without the collision loop, when asked for


@dataclass(frozen=True)
class DrawnPlan:
    generation: int
    submitted: float  # perf_counter of the event that caused it
    planned: float  # perf_counter when the planner returned
    flushed: float  # perf_counter when its scene update was flushed to the clients
    planned_ms: float
    ok: bool


class StudioServer:
    """The studio for one scene. ``start()`` serves it; edits replan in the background."""

    def __init__(self, scene: Scene, scene_path: str | Path | None = None, *,
                 planner: Callable[..., Any] | None = None, toggles: dict[str, bool] | None = None,
                 gizmos: bool = True, verbose: bool = False, planner_process: bool = True):
        """``planner`` defaults to ``planner_core.pipeline.plan`` (the command line's entry point),
        run in a child process unless ``planner_process`` is False."""
        self.scene: Scene = scene
        self.scene_path = Path(scene_path) if scene_path is not None else None
        self._planner = planner
        self._planner_process = planner_process and planner is None
        self._process = None
        self.toggles: dict[str, bool] = dict(DEFAULT_TOGGLES, **(toggles or {}))
        self.speed_as_color = True
        self.show_gizmos = gizmos
        self.verbose = verbose

        self.plan = None  # latest plan delivered (ok or failed)
        self.good_plan = None  # latest ok plan
        self.no_avoidance_plan = None
        self.planner_error: str | None = None
        self.refusal: str | None = None  # why the last edit was refused, until the next accepted edit
        self.plan_counter = 0  # number of plans drawn
        self.status_text = "planning..."
        self.drawn: list[DrawnPlan] = []  # every plan drawn (the benchmark reads it)
        self.drawn_generation = 0
        self.history = History()
        self.timeline = Timeline()

        self._lock = threading.RLock()  # guards the state above
        self._edit_lock = threading.RLock()  # one edit at a time
        self._wake = threading.Condition(self._lock)
        self._dirty: set[str] = set()
        self._new_result: Result | None = None
        self._drag_before: dict[str, Scene] = {}
        self._scene_drawn: tuple | None = None
        self._stop = threading.Event()
        self.server = None
        self.port: int | None = None
        self.host: str | None = None
        self._threads: list[threading.Thread] = []
        self.worker: LatestWorker | None = None
        self.drawer: LayerDrawer | None = None
        self.gizmos: Gizmos | None = None
        self.gui: dict[str, Any] = {}

    # ================================================================= lifecycle
    def start(self, host: str = "127.0.0.1", port: int = 8080) -> int:
        """Serve on ``host:port`` (0 picks a free port); return the port. ``PortBusyError`` if taken."""
        import viser

        check_port_free(host, port)
        if self._planner is None:
            if self._planner_process:
                self._process = PlannerProcess()
                self._planner = self._process
            else:
                self._planner = plan_scene
        with _quiet(not self.verbose):  # viser prints a banner; the command prints its own line
            self.server = viser.ViserServer(host=host, port=port, verbose=self.verbose)
        self.host, self.port = host, self.server.get_port()
        if port != 0 and self.port != port:  # lost a race for the port after our own check
            self.server.stop()
            raise PortBusyError(f"port {port} on {host} is busy; stop the program using it or pass another --port")
        sc = self.server.scene
        sc.set_up_direction("+z")
        sc.configure_environment_map(None)
        sc.add_light_hemisphere("/lights/sky", sky_color=(255, 255, 255), ground_color=(150, 150, 160), intensity=2.2)
        sc.add_light_directional("/lights/sun", color=(255, 255, 255), intensity=1.2,
                                 wxyz=_look_wxyz(np.array([0.6, -0.4, -1.0])), cast_shadow=False)
        self._set_initial_camera(self.scene)
        self.server.gui.configure_theme(control_width="large", show_share_button=False, show_logo=False)
        self.server.gui.main_panel.dock_right()  # a sidebar: the canvas keeps the rest of the page
        self.drawer = LayerDrawer(sc)
        for key, on in self.toggles.items():
            self.drawer.set_visible(key, on)
        self.gizmos = Gizmos(sc, self._on_gizmo)
        self.gizmos.set_visible(self.show_gizmos)
        self._build_gui()
        self.worker = LatestWorker(self._plan_job, self._on_result)
        with self._lock:
            self._dirty |= {"scene", "gui_scene"}
        for target, name in ((self._render_loop, "render"), (self._player_loop, "player")):
            th = threading.Thread(target=target, name=f"studio-{name}", daemon=True)
            th.start()
            self._threads.append(th)
        self._submit(self.scene)
        return self.port

    def stop(self) -> None:
        self._stop.set()
        with self._lock:
            self._wake.notify_all()
        if self.worker is not None:
            self.worker.stop()
        for th in self._threads:
            th.join(timeout=5.0)
        if self._process is not None:
            self._process.close()
        if self.server is not None:
            with _quiet(not self.verbose):
                self.server.stop()

    @property
    def url(self) -> str:
        host = self.host if self.host not in ("0.0.0.0", "::", "") else "127.0.0.1"
        return f"http://{host}:{self.port}/"

    def _set_initial_camera(self, scene: Scene) -> None:
        pos, look = default_camera(scene)
        self.server.initial_camera.position = tuple(pos)
        self.server.initial_camera.look_at = tuple(look)
        self.server.initial_camera.up = (0.0, 0.0, 1.0)

    # ================================================================= planning
    def _plan_job(self, payload: tuple[Scene, bool]) -> PlanOutcome:
        scene, with_no_avoidance = payload
        p = self._planner(scene)
        na = None
        if with_no_avoidance and p.base is not None:
            na = self._planner(scene, avoidance=False)
        return PlanOutcome(p, na)

    def _submit(self, scene: Scene, submitted: float | None = None, **meta) -> int:
        return self.worker.submit((scene, bool(self.toggles.get("no_avoidance"))), submitted=submitted, **meta)

    def _on_result(self, result: Result) -> None:  # worker thread
        with self._lock:
            self._new_result = result
            self._dirty.add("plan")
            self._wake.notify_all()

    def replan(self) -> int:
        """Plan the current scene again (the GUI's Replan button)."""
        return self._submit(self.scene)

    def wait_drawn(self, generation: int | None = None, timeout: float = 60.0) -> bool:
        """Block until the plan of ``generation`` (default: the newest submitted) was drawn."""
        deadline = time.monotonic() + timeout
        with self._lock:
            while True:
                want = self.worker.generation if generation is None else generation
                if self.drawn_generation >= want and not self._dirty & {"plan"}:
                    return True
                left = deadline - time.monotonic()
                if left <= 0 or self._stop.is_set():
                    return False
                self._wake.wait(min(left, 0.1))

    # ================================================================= edits
    def _on_gizmo(self, name: str, phase: str, position: np.ndarray, yaw_deg: float | None, client) -> None:
        self.apply_edit(name, position, yaw_deg, phase=phase)

    def apply_edit(self, name: str, xyz, yaw_deg: float | None = None, *, phase: str = "end",
                   submitted: float | None = None) -> bool:
        """Move ``name`` (start, end, task-N or an obstacle) to ``xyz`` [m], turned to ``yaw_deg``.

        This is the code path of a gizmo drag: ``phase`` "start" remembers the scene for undo,
        "update" edits and replans (coalesced), "end" edits and always replans the final state.
        An invalid edit is refused (False): the current scene stays and the status says why."""
        t0 = time.perf_counter() if submitted is None else submitted
        with self._edit_lock:
            cur = self.scene
            if phase == "start":
                self._drag_before[name] = cur
                return True
            try:
                new = editing.move(cur, name, xyz, yaw_deg)
            except (EditError, SceneError) as e:
                self._refuse(e)
                if phase == "end":  # keep the last valid state, put the gizmo back on it, replan it
                    before = self._drag_before.pop(name, cur)
                    if before != cur:
                        self.history.push(before)
                    with self._lock:
                        self._dirty.add("gizmos_force")
                        self._wake.notify_all()
                    self._submit(cur, t0, phase=phase)
                return False
            if phase == "end":
                before = self._drag_before.pop(name, cur)
                if before != new:
                    self.history.push(before)
            else:
                self._drag_before.setdefault(name, cur)
                if new == cur:
                    return True
            self._accept(new, t0, phase=phase)
            return True

    def edit(self, fn: Callable[[Scene], Scene], what: str = "edit") -> bool:
        """Apply a discrete edit ``fn(scene) -> scene`` (GUI buttons); refused edits keep the scene."""
        t0 = time.perf_counter()
        with self._edit_lock:
            cur = self.scene
            try:
                new = fn(cur)
            except (EditError, SceneError) as e:
                self._refuse(e)
                return False
            self.history.push(cur)
            self._accept(new, t0, phase="end")
            return True

    def set_scene(self, scene: Scene, record: bool = True) -> None:
        """Replace the whole scene (undo, redo, tests)."""
        with self._edit_lock:
            if record:
                self.history.push(self.scene)
            self._accept(scene, time.perf_counter(), phase="end")

    def undo(self) -> bool:
        with self._edit_lock:
            s = self.history.undo(self.scene)
            if s is None:
                return False
            self._accept(s, time.perf_counter(), phase="end")
            return True

    def redo(self) -> bool:
        with self._edit_lock:
            s = self.history.redo(self.scene)
            if s is None:
                return False
            self._accept(s, time.perf_counter(), phase="end")
            return True

    def _accept(self, new: Scene, t0: float, phase: str) -> None:
        with self._lock:
            obstacles_changed = [o.name for o in new.obstacles] != [o.name for o in self.scene.obstacles]
            self.scene = new
            self.refusal = None
            self._dirty |= {"scene"} | ({"gui_scene"} if obstacles_changed or phase == "end" else set())
            self._wake.notify_all()
        self._submit(new, t0, phase=phase)

    def _refuse(self, e: Exception) -> None:
        if isinstance(e, SceneError):  # without the "<edit>:" source prefix
            msg = f"{e.location}: {e.problem}" if e.location else e.problem
        else:
            msg = str(e)
        with self._lock:
            self.refusal = msg
            self._dirty.add("status")
            self._wake.notify_all()

    def save(self) -> str:
        if self.scene_path is None:
            return "no scene file to save to"
        save_scene(self.scene, self.scene_path)
        return f"saved {self.scene_path}"

    # ================================================================= time
    def set_time(self, t: float, gui: bool = True) -> float:
        """Show the plan at time ``t`` [s] (clamped to the plan's duration)."""
        t = self.timeline.seek(t)
        if gui:
            self._set_gui_value("time", round(t, 2))
        with self._lock:
            self._dirty.add("time")
            self._wake.notify_all()
        return t

    def play(self, on: bool = True) -> None:
        self.timeline.play() if on else self.timeline.pause()
        b = self.gui.get("play")
        if b is not None:
            b.label = "Pause" if on else "Play"
            b.icon = None

    def set_toggle(self, key: str, on: bool) -> None:
        with self._lock:
            was = self.toggles.get(key)
            self.toggles[key] = bool(on)
        if self.drawer is not None:
            self.drawer.set_visible(key, bool(on))
        if key == "no_avoidance" and on and not was:
            self._submit(self.scene)

    def _player_loop(self) -> None:
        last_gui = 0.0
        while not self._stop.is_set():
            time.sleep(1.0 / 30.0)
            if self.timeline.tick():
                with self._lock:
                    self._dirty.add("time")
                    self._wake.notify_all()
                now = time.monotonic()
                if now - last_gui > 0.2:
                    last_gui = now
                    self._set_gui_value("time", round(self.timeline.t, 2))
                if not self.timeline.playing:
                    self.play(False)

    # ================================================================= drawing
    def shown_plan(self):
        """The plan on screen: the latest one, or the last good one when the latest failed."""
        if self.plan is not None and not self.plan.ok and self.good_plan is not None:
            return self.good_plan
        return self.plan

    def _render_loop(self) -> None:
        while not self._stop.is_set():
            with self._lock:
                while not self._dirty and not self._stop.is_set():
                    self._wake.wait(0.5)
                if self._stop.is_set():
                    return
                dirty, self._dirty = self._dirty, set()
                result, self._new_result = self._new_result, None
                scene = self.scene
            try:
                self._draw(dirty, result, scene)
            except Exception:
                import traceback

                traceback.print_exc()
                if result is not None:  # never leave a waiter hanging on a drawing bug
                    with self._lock:
                        self.drawn_generation = max(self.drawn_generation, result.generation)
                        self._wake.notify_all()

    def _draw(self, dirty: set[str], result: Result | None, scene: Scene) -> None:
        server, drawer = self.server, self.drawer
        if result is not None:
            with self._lock:
                if result.error is not None:
                    self.planner_error = result.error
                else:
                    self.planner_error = None
                    p = result.value.plan
                    self.plan = p
                    if p.ok:
                        self.good_plan = p
                    self.no_avoidance_plan = result.value.no_avoidance
                self.plan_counter += 1
        with self._lock:
            latest, shown, error = self.plan, self.shown_plan(), self.planner_error
            counter, refusal, na = self.plan_counter, self.refusal, self.no_avoidance_plan
        failed = error is not None or (latest is not None and not latest.ok)
        failure = latest.failure if (latest is not None and not latest.ok and error is None) else None
        new_plan = result is not None or "replot" in dirty
        with server.atomic():
            scene_key = (scene, failure.obstacle if failure else None, failure.task if failure else None)
            if ("scene" in dirty or new_plan) and scene_key != self._scene_drawn:
                drawer.draw_scene(*scene_key)
                self._scene_drawn = scene_key
            if "scene" in dirty or "gizmos_force" in dirty:
                self.gizmos.sync(scene, force="gizmos_force" in dirty)
            if new_plan:
                if shown is not None:
                    drawer.draw_plan(shown, dimmed=failed, speed_as_color=self.speed_as_color)
                    if latest is not shown and latest is not None and any(
                            m.mirror_points or m.colliding_obstacles for m in latest.manipulations):
                        drawer.draw_collision(latest)  # why the new plan failed, over the dimmed old one
                else:
                    drawer.clear_plan()
                drawer.draw_failure(failure, scene)
                drawer.draw_no_avoidance(na if self.toggles.get("no_avoidance") else None)
                self.timeline.set_duration(duration_of(shown))
            if new_plan or "time" in dirty:
                pose = robot_pose(shown, self.timeline.t) if shown is not None else None
                drawer.draw_robot(pose, dimmed=failed)
            if new_plan or "status" in dirty or "time" in dirty or "gui_scene" in dirty:
                self._update_gui(dirty, new_plan, latest, shown, counter, error, refusal, na, scene)
        server.flush()
        if result is not None:
            now = time.perf_counter()
            with self._lock:
                self.drawn.append(DrawnPlan(result.generation, result.job.submitted, result.finished, now,
                                            result.elapsed_ms,
                                            bool(latest is not None and latest.ok and error is None)))
                del self.drawn[:-10000]
                self.drawn_generation = max(self.drawn_generation, result.generation)
                self._wake.notify_all()

    # ================================================================= GUI
    def _set_gui_value(self, key: str, value) -> None:
        h = self.gui.get(key)
        if h is None:
            return
        if h.value != value:
            h.value = value  # fires on_update with client=None, which the handlers ignore

    def _update_gui(self, dirty, new_plan, latest, shown, counter, error, refusal, na, scene) -> None:
        g = self.gui
        if new_plan or "status" in dirty:
            self.status_text = one_line(latest, counter, error) if not refusal else f"edit refused: {refusal}"
            g["status"].value = self.status_text
            g["counter"].value = counter
            g["details"].content = details_markdown(
                latest, counter, shown_is_last_good=shown is not latest, error=error, refused=refusal,
                no_avoidance=na if self.toggles.get("no_avoidance") else None)
        if new_plan:
            d = duration_of(shown)
            g["time"].max = max(d, 0.01)
            self._set_gui_value("time", round(min(self.timeline.t, d), 2))
        phase = phase_at(shown, self.timeline.t) if shown is not None else "-"
        if g["phase"].value != phase:
            g["phase"].value = phase
        if "gui_scene" in dirty:
            names = [o.name for o in scene.obstacles] or ["(none)"]
            sel = g["obstacle"]
            cur = sel.value if sel.value in names else names[0]
            if tuple(sel.options) != tuple(names):
                sel.options = names
            self._set_gui_value("obstacle", cur)
            self._show_obstacle_fields(scene, cur)

    def _show_obstacle_fields(self, scene: Scene, name: str) -> None:
        try:
            o = scene.obstacle(name)
        except KeyError:
            return
        self._set_gui_value("size", tuple(float(x) for x in o.size))
        self._set_gui_value("yaw", float(o.yaw_deg))

    @staticmethod
    def _from_python(event) -> bool:
        """GUI values set from Python fire on_update too, with no client: those are not edits."""
        return event.client is None

    def _build_gui(self) -> None:
        gui = self.server.gui
        g = self.gui
        title = self.scene.title or (self.scene_path.name if self.scene_path else "scene")
        g["title"] = gui.add_markdown(f"**aerial-pnp studio**: {title}")
        with gui.add_folder("Status"):
            g["status"] = gui.add_text("Status", self.status_text, disabled=True)
            g["counter"] = gui.add_number("Plans drawn", 0, disabled=True)
            g["details"] = gui.add_markdown("Planning...")
        with gui.add_folder("Timeline"):
            g["play"] = gui.add_button("Play", icon=None)
            g["time"] = gui.add_slider("Time [s]", min=0.0, max=1.0, step=0.01, initial_value=0.0)
            g["speed"] = gui.add_dropdown("Speed", SPEEDS, initial_value="1")
            g["phase"] = gui.add_text("Phase", "-", disabled=True)
        with gui.add_folder("Edit"):
            g["undo"] = gui.add_button("Undo")
            g["redo"] = gui.add_button("Redo")
            g["replan"] = gui.add_button("Replan")
            g["save"] = gui.add_button("Save scene", disabled=self.scene_path is None)
            names = [o.name for o in self.scene.obstacles] or ["(none)"]
            g["obstacle"] = gui.add_dropdown("Obstacle", names, initial_value=names[0])
            o0 = self.scene.obstacles[0] if self.scene.obstacles else None
            g["size"] = gui.add_vector3("Size [m]", tuple(o0.size) if o0 else (0.4, 0.4, 0.4), step=0.05,
                                        min=(0.01, 0.01, 0.01))
            g["yaw"] = gui.add_number("Yaw [deg]", float(o0.yaw_deg) if o0 else 0.0, step=5.0)
            g["add"] = gui.add_button("Add obstacle")
            g["duplicate"] = gui.add_button("Duplicate obstacle")
            g["remove"] = gui.add_button("Remove obstacle", color="red")
        with gui.add_folder("Layers", expand_by_default=False):
            for spec in LAYERS:
                cb = gui.add_checkbox(spec.label, self.toggles[spec.key])
                g[f"layer:{spec.key}"] = cb
                cb.on_update(lambda e, key=spec.key: self.set_toggle(key, e.target.value))
            g["speed_color"] = gui.add_checkbox("Speed as colour", True)
            g["gizmos"] = gui.add_checkbox("Edit gizmos", self.show_gizmos)

        @g["play"].on_click
        def _(_e) -> None:
            self.play(not self.timeline.playing)

        @g["time"].on_update
        def _(e) -> None:
            if not self._from_python(e):
                self.set_time(float(e.target.value), gui=False)

        @g["speed"].on_update
        def _(e) -> None:
            self.timeline.speed = float(e.target.value)

        g["undo"].on_click(lambda _e: self.undo())
        g["redo"].on_click(lambda _e: self.redo())
        g["replan"].on_click(lambda _e: self.replan())

        @g["save"].on_click
        def _(_e) -> None:
            msg = self.save()
            self.server.add_notification("Scene", msg, auto_close_seconds=3.0)

        @g["obstacle"].on_update
        def _(e) -> None:
            if not self._from_python(e):
                self._show_obstacle_fields(self.scene, e.target.value)

        @g["size"].on_update
        def _(e) -> None:
            if self._from_python(e):
                return
            name = g["obstacle"].value
            self.edit(lambda s: editing.resize(s, name, e.target.value), "resize")

        @g["yaw"].on_update
        def _(e) -> None:
            if self._from_python(e):
                return
            name = g["obstacle"].value
            self.edit(lambda s: editing.set_yaw(s, name, float(e.target.value)), "yaw")

        @g["add"].on_click
        def _(_e) -> None:
            made = {}

            def fn(s):
                s2, made["name"] = editing.add_obstacle(s)
                return s2
            if self.edit(fn, "add"):
                self._select_obstacle(made["name"])

        @g["duplicate"].on_click
        def _(_e) -> None:
            made = {}
            name = g["obstacle"].value

            def fn(s):
                s2, made["name"] = editing.duplicate_obstacle(s, name)
                return s2
            if self.edit(fn, "duplicate"):
                self._select_obstacle(made["name"])

        @g["remove"].on_click
        def _(_e) -> None:
            name = g["obstacle"].value
            self.edit(lambda s: editing.remove_obstacle(s, name), "remove")

        @g["speed_color"].on_update
        def _(e) -> None:
            self.speed_as_color = bool(e.target.value)
            with self._lock:
                self._dirty.add("replot")
                self._wake.notify_all()

        @g["gizmos"].on_update
        def _(e) -> None:
            self.show_gizmos = bool(e.target.value)
            self.gizmos.set_visible(self.show_gizmos)

    def _select_obstacle(self, name: str) -> None:
        with self._lock:
            names = [o.name for o in self.scene.obstacles]
        sel = self.gui["obstacle"]
        if tuple(sel.options) != tuple(names):
            sel.options = names
        self._set_gui_value("obstacle", name)
        self._show_obstacle_fields(self.scene, name)


@contextlib.contextmanager
def _quiet(on: bool):
    if not on:
        yield
        return
    with contextlib.redirect_stdout(io.StringIO()):
        yield


def default_camera(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """A three-quarter view of the room: from the +x, -y side, above, looking at its centre."""
    lo, hi = np.array(scene.bounds.min), np.array(scene.bounds.max)
    c = 0.5 * (lo + hi)
    ext = hi - lo
    look = np.array([c[0], c[1], lo[2] + 0.35 * ext[2]])
    pos = look + 0.78 * np.array([1.0 * ext[0], -0.5 * ext[1], 0.8 * ext[2] + 0.3 * max(ext[0], ext[1])])
    return pos, look


def _look_wxyz(direction: np.ndarray) -> tuple[float, float, float, float]:
    """A quaternion turning +z... into ``direction`` (for the directional light)."""
    d = np.asarray(direction, float)
    d /= np.linalg.norm(d)
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, d)
    s = np.linalg.norm(axis)
    if s < 1e-9:
        return (1.0, 0.0, 0.0, 0.0)
    ang = math.atan2(s, float(z @ d))
    axis /= s
    return (math.cos(ang / 2), *(math.sin(ang / 2) * axis))


def warn_if_public(host: str) -> None:
    if host not in LOOPBACK:
        print(f"aerial-pnp studio: WARNING: serving on {host}: anyone who can reach this machine can view and "
              f"edit the scene (there is no login). Use --host 127.0.0.1 to keep it local.", file=sys.stderr)
