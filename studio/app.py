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

import collections
import contextlib
import io
import json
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
from planner_core.scene import Scene, scene_to_dict

from . import editing, exports, files, parameters, plots
from .editing import EditError, Gizmos, History
from .layers import LAYERS, LayerDrawer, default_toggles
from .robot import collision_model, robot_pose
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
class Snapshot:
    """What undo and redo restore: the scene and the file it belongs to."""

    scene: Scene
    path: Path | None


COALESCE_S = 1.5
"""Parameter edits of one field closer than this [s] are one undo step."""
PLAN_CACHE_SIZE = 64
"""Plans kept by scene (about 1 MB each; the final states of edits, not a drag's intermediate
states): undo and redo show the very plan of the restored scene."""


def scene_key(scene: Scene) -> str:
    return json.dumps(scene_to_dict(scene), sort_keys=True)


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
                 gizmos: bool = True, verbose: bool = False, planner_process: bool = True,
                 scenes_dir: str | Path | None = None, autosave: bool = True):
        """``planner`` defaults to ``planner_core.pipeline.plan`` (the command line's entry point),
        run in a child process unless ``planner_process`` is False. ``scenes_dir``: the user folder
        of saves and the autosave (default ``studio.files.user_scenes_dir()``); ``autosave`` False
        writes nothing there unless asked (screenshots, demos)."""
        self.scene: Scene = scene
        self.scene_path = Path(scene_path) if scene_path is not None else None
        self.scenes_dir = files.user_scenes_dir(scenes_dir)
        self.autosave = autosave
        # What each file known to this session holds on disk: unsaved changes differ from it.
        self._on_disk: dict[Path, Scene] = {self.scene_path: scene} if self.scene_path is not None else {}
        self.autosave_found: Scene | None = files.read_autosave(self.scenes_dir) if autosave else None
        self._plan_cache: collections.OrderedDict[tuple[str, bool], PlanOutcome] = collections.OrderedDict()
        self._cache_lock = threading.Lock()
        self._planner = planner
        self._planner_process = planner_process and planner is None
        self._process = None
        self.toggles: dict[str, bool] = dict(default_toggles(scene), **(toggles or {}))
        # Toggles set by hand (or passed in) stay; the others follow the scene's defaults.
        self._toggles_set: set[str] = set(toggles or {})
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
        self._drawing = False  # the render thread is drawing changes it took from _dirty
        self._last_edit: tuple[str | None, float] = (None, 0.0)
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
        self.charts: list[plots.Chart] = []  # the charts of the plotted plan
        self.plot_handles: dict[str, Any] = {}
        self.show_plots = True
        self._plots_drawn_at = 0.0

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
    def _plan_job(self, payload: tuple[Scene, bool, bool, bool]) -> PlanOutcome:
        scene, with_no_avoidance, force, keep = payload
        key = (scene_key(scene), with_no_avoidance)
        if not force:
            with self._cache_lock:
                hit = self._plan_cache.get(key)
                if hit is not None:
                    self._plan_cache.move_to_end(key)
                    return hit
        p = self._planner(scene)
        na = None
        if with_no_avoidance and p.base is not None:
            na = self._planner(scene, avoidance=False)
        out = PlanOutcome(p, na)
        if not keep:  # an intermediate state of a drag: undo never comes back to it
            return out
        with self._cache_lock:
            self._plan_cache[key] = out
            while len(self._plan_cache) > PLAN_CACHE_SIZE:
                self._plan_cache.popitem(last=False)
        return out

    def _submit(self, scene: Scene, submitted: float | None = None, force: bool = False, **meta) -> int:
        """Plan ``scene`` (latest wins). ``force``: never from the plan cache. Plans of a drag's
        intermediate states (``phase="update"``) are not kept in the cache."""
        keep = meta.get("phase") != "update"
        return self.worker.submit((scene, bool(self.toggles.get("no_avoidance")), force, keep),
                                  submitted=submitted, **meta)

    def _on_result(self, result: Result) -> None:  # worker thread
        with self._lock:
            self._new_result = result
            self._dirty.add("plan")
            self._wake.notify_all()

    def replan(self) -> int:
        """Plan the current scene again (the GUI's Replan button), never from the plan cache."""
        return self._submit(self.scene, force=True)

    def wait_drawn(self, generation: int | None = None, timeout: float = 60.0) -> bool:
        """Block until the plan of ``generation`` (default: the newest submitted) was drawn, and
        every other change (status, GUI) too."""
        deadline = time.monotonic() + timeout
        with self._lock:
            while True:
                want = self.worker.generation if generation is None else generation
                if self.drawn_generation >= want and not self._dirty and not self._drawing:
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
                        self.history.push(Snapshot(before, self.scene_path))
                    with self._lock:
                        self._dirty.add("gizmos_force")
                        self._wake.notify_all()
                    self._submit(cur, t0, phase=phase)
                return False
            if phase == "end":
                before = self._drag_before.pop(name, cur)
                if before != new:
                    self.history.push(Snapshot(before, self.scene_path))
                self._last_edit = (None, 0.0)  # a parameter typed after a drag is a step of its own
            else:
                self._drag_before.setdefault(name, cur)
                if new == cur:
                    return True
            self._accept(new, t0, phase=phase)
            return True

    def edit(self, fn: Callable[[Scene], Scene], what: str = "edit", coalesce: str | None = None) -> bool:
        """Apply a discrete edit ``fn(scene) -> scene`` (GUI buttons); refused edits keep the scene.

        ``coalesce``: edits with the same key less than ``COALESCE_S`` apart are one undo step
        (a number typed key by key into a parameter field)."""
        t0 = time.perf_counter()
        with self._edit_lock:
            cur = self.scene
            try:
                new = fn(cur)
            except (EditError, SceneError) as e:
                self._refuse(e)
                return False
            if new == cur:
                return True
            last_key, last_t = self._last_edit
            if coalesce is None or coalesce != last_key or t0 - last_t > COALESCE_S or not self.history.can_undo:
                self.history.push(self.snapshot())
            self._last_edit = (coalesce, t0)
            self._accept(new, t0, phase="end")
            return True

    def set_scene(self, scene: Scene, record: bool = True) -> None:
        """Replace the whole scene (tests; files are opened with ``open_scene``)."""
        with self._edit_lock:
            if record:
                self.history.push(self.snapshot())
            self._accept(scene, time.perf_counter(), phase="end")

    def snapshot(self) -> Snapshot:
        return Snapshot(self.scene, self.scene_path)

    def undo(self) -> bool:
        """Go back one edit (drag, button, parameter, opened file); False when there is none."""
        with self._edit_lock:
            s = self.history.undo(self.snapshot())
            if s is None:
                return False
            self._restore(s)
            return True

    def redo(self) -> bool:
        with self._edit_lock:
            s = self.history.redo(self.snapshot())
            if s is None:
                return False
            self._restore(s)
            return True

    def _restore(self, s: Snapshot) -> None:
        self._last_edit = (None, 0.0)
        path_changed = s.path != self.scene_path
        self.scene_path = s.path
        self._accept(s.scene, time.perf_counter(), phase="end")
        if path_changed:
            self._mark("title")

    def _accept(self, new: Scene, t0: float, phase: str) -> None:
        with self._lock:
            obstacles_changed = [o.name for o in new.obstacles] != [o.name for o in self.scene.obstacles]
            self.scene = new
            self.refusal = None
            self._dirty |= {"scene", "title"} | ({"gui_scene"} if obstacles_changed or phase == "end" else set())
            self._wake.notify_all()
        self._follow_scene_defaults(new)
        self._submit(new, t0, phase=phase)
        if phase == "end":
            self._write_autosave()

    def _mark(self, *what: str) -> None:
        with self._lock:
            self._dirty |= set(what)
            self._wake.notify_all()

    # ================================================================= files
    @property
    def unsaved(self) -> bool:
        """True when the working scene differs from its file, or has no file."""
        return self.scene_path is None or self._on_disk.get(self.scene_path) != self.scene

    def title(self) -> str:
        name = self.scene_path.name if self.scene_path is not None else "(no file)"
        return ("* " if self.unsaved else "") + name + (f": {self.scene.title}" if self.scene.title else "")

    def _write_autosave(self) -> None:
        if not self.autosave or not self.unsaved:
            return
        try:
            files.write_autosave(self.scene, self.scenes_dir)
        except OSError as e:  # a full disk must not stop editing; the status says so
            self._refuse(RuntimeError(f"autosave failed: {e}"))

    def open_scene(self, scene: Scene, path: str | Path | None) -> None:
        """Make ``scene`` (read from ``path``, or None for a new or uploaded scene) the working
        scene; undo goes back to the scene before."""
        with self._edit_lock:
            if Snapshot(scene, Path(path) if path else None) == self.snapshot():
                return
            self.history.push(self.snapshot())
            self._last_edit = (None, 0.0)
            self.scene_path = Path(path) if path is not None else None
            if path is not None:
                self._on_disk[Path(path)] = scene
            self._accept(scene, time.perf_counter(), phase="end")
            self._mark("title", "params")

    def open_file(self, path: str | Path) -> bool:
        """Open a scene file; a file that fails validation is refused with its message (False)."""
        try:
            scene = files.read_scene(Path(path))
        except SceneError as e:
            self._refuse_file(e)
            return False
        self.open_scene(scene, path)
        return True

    def open_upload(self, name: str, content: bytes) -> bool:
        try:
            scene = files.parse_upload(name, content)
        except SceneError as e:
            self._refuse_file(e)
            return False
        self.open_scene(scene, None)
        return True

    def new_scene(self) -> None:
        self.open_scene(files.empty_scene(), None)

    def _refuse_file(self, e: SceneError) -> None:
        with self._lock:
            self.refusal = str(e)
            self._dirty.add("status")
            self._wake.notify_all()

    def restore_autosave(self) -> bool:
        s = self.autosave_found or files.read_autosave(self.scenes_dir)
        if s is None:
            return False
        self.open_scene(s, None)
        self.autosave_found = None
        b = self.gui.get("restore")
        if b is not None:
            b.visible = False
        return True

    def _refuse(self, e: Exception) -> None:
        if isinstance(e, SceneError):  # without the "<edit>:" source prefix
            msg = f"{e.location}: {e.problem}" if e.location else e.problem
        else:
            msg = str(e)
        with self._lock:
            self.refusal = msg
            # The field keeps what was typed (forcing it back would fight a person typing "0." on the
            # way to "0.8"); the next accepted edit or an undo shows the values in force again.
            self._dirty.add("status")
            self._wake.notify_all()

    def save(self, save_as: str | None = None) -> str:
        """Save the working scene (atomically) and say where; a bundled scene or one without a
        file goes to the user folder. ``save_as``: a file name in the user folder. A failed write
        leaves every file as it was and the scene unsaved."""
        with self._edit_lock:
            try:
                target = files.save_target(self.scene_path, self.scenes_dir, save_as)
                files.write_scene(self.scene, target)
            except (OSError, ValueError) as e:
                msg = f"not saved: {e}"
                self._refuse(RuntimeError(msg))
                return msg
            self.scene_path = target
            self._on_disk[target] = self.scene
            if self.autosave:
                files.remove_autosave(self.scenes_dir)
            self._mark("title", "files")
            return f"saved {target}"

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
        if not on:
            self._mark("time")  # the plots' cursor catches up with the last frame
        b = self.gui.get("play")
        if b is not None:
            b.label = "Pause" if on else "Play"
            b.icon = None

    def set_toggle(self, key: str, on: bool) -> None:
        """Show or hide a layer (a checkbox of *Layers*); from then on it no longer follows the
        scene's defaults (``layers.default_toggles``)."""
        with self._lock:
            self._toggles_set.add(key)
        if self._apply_toggle(key, on) and key == "no_avoidance" and on:
            self._submit(self.scene)

    def _apply_toggle(self, key: str, on: bool) -> bool:
        """Set a toggle, the layer's visibility and its checkbox; True when it changed."""
        with self._lock:
            was = self.toggles.get(key)
            self.toggles[key] = bool(on)
        if self.drawer is not None:
            self.drawer.set_visible(key, bool(on))
        self._set_gui_value(f"layer:{key}", bool(on))
        if was != bool(on):
            self._mark("status")  # the status names the no-avoidance plan only while it is shown
        return was != bool(on)

    def _follow_scene_defaults(self, scene: Scene) -> None:
        """The toggles nobody set take the defaults of ``scene`` (before it is submitted, so that
        the no-avoidance comparison is planned with it)."""
        for key, on in default_toggles(scene).items():
            if key not in self._toggles_set and self.toggles.get(key) != on:
                self._apply_toggle(key, on)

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
                self._drawing = True
            try:
                self._draw(dirty, result, scene)
            except Exception:
                import traceback

                traceback.print_exc()
                if result is not None:  # never leave a waiter hanging on a drawing bug
                    with self._lock:
                        self.drawn_generation = max(self.drawn_generation, result.generation)
                        self._wake.notify_all()
            finally:
                with self._lock:
                    self._drawing = False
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
                plotted = latest if (latest is not None and latest.samples is not None) else shown
                drawer.draw_violations(plots.violation_points(plotted) if plotted is not None else [])
                self.charts = plots.plot_specs(plotted) if plotted is not None else []
            if new_plan or "time" in dirty:
                pose = robot_pose(shown, self.timeline.t) if shown is not None else None
                drawer.draw_robot(pose, dimmed=failed)
                drawer.draw_collision_model(collision_model(shown, self.timeline.t), dimmed=failed)
            if new_plan or dirty & {"status", "time", "gui_scene", "title", "params", "files"}:
                self._update_gui(dirty, new_plan, latest, shown, counter, error, refusal, na, scene)
            if new_plan or dirty & {"time", "plots"}:
                self._draw_plots(force=new_plan or "plots" in dirty)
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
        model = model_words(shown, self.timeline.t)
        if g["model"].value != model:
            g["model"].value = model
        if dirty & {"title", "status", "gui_scene", "files"}:
            t = f"**aerial-pnp studio**: {self.title()}"
            if g["title"].content != t:
                g["title"].content = t
        if dirty & {"gui_scene", "params"}:
            self._sync_params(scene)
        if "files" in dirty:
            self._sync_file_list()
        if "gui_scene" in dirty:
            names = [o.name for o in scene.obstacles] or ["(none)"]
            sel = g["obstacle"]
            cur = sel.value if sel.value in names else names[0]
            if tuple(sel.options) != tuple(names):
                sel.options = names
            self._set_gui_value("obstacle", cur)
            self._show_obstacle_fields(scene, cur)

    def _draw_plots(self, force: bool) -> None:
        """The charts with the cursor at the timeline's time (while playing, at most 4 times a second)."""
        now = time.monotonic()
        if not force and self.timeline.playing and now - self._plots_drawn_at < 0.25:
            return
        if not self.show_plots and not force:
            return
        self._plots_drawn_at = now
        folder = self.gui.get("plots_folder")
        if folder is None:
            return
        keys = [c.key for c in self.charts]
        if keys != list(self.plot_handles):
            for h in self.plot_handles.values():
                h.remove()
            self.plot_handles = {}
            with folder:
                for c in self.charts:
                    self.plot_handles[c.key] = self.server.gui.add_uplot(**plots.uplot_args(c, self.timeline.t),
                                                                         aspect=1.6, visible=self.show_plots)
            return
        for c in self.charts:
            h = self.plot_handles[c.key]
            a = plots.uplot_args(c, self.timeline.t)
            with self.server.atomic():
                if force:
                    h.series, h.title, h.scales = a["series"], a["title"], a["scales"]
                h.data = a["data"]
            if h.visible != self.show_plots:
                h.visible = self.show_plots

    def export(self, kind: str) -> tuple[str, bytes]:
        """``(file name, content)`` of the shown plan as ``kind``: "json", "csv" or "html".
        ``ValueError`` when there is no plan to export."""
        with self._lock:
            p = self.plan if self.plan is not None and self.plan.samples is not None else self.shown_plan()
        if p is None:
            raise ValueError("there is no plan to export yet")
        stem = exports.file_stem(p)
        if kind == "json":
            return f"{stem}.plan.json", exports.plan_json(p).encode()
        if kind == "csv":
            return f"{stem}.csv", exports.plan_csv(p).encode()
        if kind == "html":
            return f"{stem}.html", exports.record_html(p).encode()
        raise ValueError(f"unknown export {kind!r} (json, csv, html)")

    def _download(self, kind: str, client) -> None:
        try:
            name, data = self.export(kind)
        except Exception as e:  # noqa: BLE001 - said on the page, never a traceback
            self.server.add_notification("Export", f"export failed: {e}", auto_close_seconds=5.0)
            return
        target = client if client is not None else self.server
        target.send_file_download(name, data, save_immediately=True)

    def _sync_params(self, scene: Scene) -> None:
        vals = parameters.values(scene)
        for spec in parameters.param_specs():
            v = vals[spec.name]
            self._set_gui_value(f"param:{spec.name}", tuple(float(x) for x in v) if spec.kind == "vec3" else v)

    def file_choices(self) -> dict[str, Path]:
        """The files the Open list offers: bundled scenes, then the user folder's."""
        out = {f"bundled/{p.name}": p for p in files.bundled_scenes()}
        out.update({f"mine/{p.name}": p for p in files.user_scenes(self.scenes_dir)})
        return out

    def _sync_file_list(self) -> None:
        sel = self.gui.get("file")
        if sel is None:
            return
        names = tuple(self.file_choices()) or ("(none)",)
        if tuple(sel.options) != names:
            sel.options = names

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
        g["title"] = gui.add_markdown(f"**aerial-pnp studio**: {self.title()}")
        g["restore"] = gui.add_button("Restore autosave", color="yellow", visible=self.autosave_found is not None,
                                      hint=f"the working scene autosaved in {self.scenes_dir} before the last stop")
        with gui.add_folder("Status"):
            g["status"] = gui.add_text("Status", self.status_text, disabled=True)
            g["counter"] = gui.add_number("Plans drawn", 0, disabled=True)
            g["details"] = gui.add_markdown("Planning...")
        with gui.add_folder("Timeline"):
            g["play"] = gui.add_button("Play", icon=None)
            g["time"] = gui.add_slider("Time [s]", min=0.0, max=1.0, step=0.01, initial_value=0.0)
            g["speed"] = gui.add_dropdown("Speed", SPEEDS, initial_value="1")
            g["phase"] = gui.add_text("Phase", "-", disabled=True)
            g["model"] = gui.add_text("Collision model", "-", disabled=True,
                                      hint="what the verifier checks now: the flying sphere, or near a task "
                                           "(t_approach to t_depart) the rotor disk and the shape polyhedron")
        with gui.add_folder("Edit"):
            g["undo"] = gui.add_button("Undo")
            g["redo"] = gui.add_button("Redo")
            g["replan"] = gui.add_button("Replan")
            names = [o.name for o in self.scene.obstacles] or ["(none)"]
            g["obstacle"] = gui.add_dropdown("Obstacle", names, initial_value=names[0])
            o0 = self.scene.obstacles[0] if self.scene.obstacles else None
            g["size"] = gui.add_vector3("Size [m]", tuple(o0.size) if o0 else (0.4, 0.4, 0.4), step=0.05,
                                        min=(0.01, 0.01, 0.01))
            g["yaw"] = gui.add_number("Yaw [deg]", float(o0.yaw_deg) if o0 else 0.0, step=5.0)
            g["add"] = gui.add_button("Add obstacle")
            g["duplicate"] = gui.add_button("Duplicate obstacle")
            g["remove"] = gui.add_button("Remove obstacle", color="red")
        self._build_files_gui()
        self._build_params_gui()
        with gui.add_folder("Export", expand_by_default=False):
            for kind, label in (("json", "Download plan (JSON)"), ("csv", "Download table (CSV, 100 Hz)"),
                                ("html", "Download recording (HTML)")):
                g[f"export:{kind}"] = gui.add_button(label)
                g[f"export:{kind}"].on_click(lambda e, kind=kind: self._download(kind, e.client))
        with gui.add_folder("Plots", expand_by_default=False) as folder:
            g["plots_folder"] = folder
            g["show_plots"] = gui.add_checkbox("Show plots", True)
        with gui.add_folder("Layers", expand_by_default=False):
            for spec in LAYERS:
                cb = gui.add_checkbox(spec.label, self.toggles[spec.key])
                g[f"layer:{spec.key}"] = cb
                cb.on_update(lambda e, key=spec.key: None if self._from_python(e) else self.set_toggle(
                    key, e.target.value))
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
        g["restore"].on_click(lambda _e: self.restore_autosave())
        # Keyboard shortcuts (viser's command palette, Ctrl/Cmd+K, lists them too).
        g["cmd_undo"] = gui.add_command("Undo", description="undo the last edit", hotkey="Z", modifier="cmd/ctrl")
        g["cmd_redo"] = gui.add_command("Redo", description="redo", hotkey="Y", modifier="cmd/ctrl")
        g["cmd_redo2"] = gui.add_command("Redo ", description="redo", hotkey="Z", modifier="cmd/ctrl+shift")
        g["cmd_save"] = gui.add_command("Save scene", description="save the scene", hotkey="S", modifier="cmd/ctrl")
        g["cmd_play"] = gui.add_command("Play / pause", description="the timeline", hotkey="P", modifier="alt")
        g["cmd_undo"].on_trigger(lambda _e: self.undo())
        g["cmd_redo"].on_trigger(lambda _e: self.redo())
        g["cmd_redo2"].on_trigger(lambda _e: self.redo())
        g["cmd_play"].on_trigger(lambda _e: self.play(not self.timeline.playing))

        def _save(_e=None, save_as: str | None = None) -> None:
            msg = self.save(save_as)
            self.server.add_notification("Scene", msg, auto_close_seconds=3.0)

        g["save"].on_click(_save)
        g["cmd_save"].on_trigger(_save)
        g["save_as"].on_click(lambda _e: _save(save_as=g["save_name"].value))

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

        @g["show_plots"].on_update
        def _(e) -> None:
            self.show_plots = bool(e.target.value)
            self._mark("plots")

        @g["gizmos"].on_update
        def _(e) -> None:
            self.show_gizmos = bool(e.target.value)
            self.gizmos.set_visible(self.show_gizmos)

    def _build_files_gui(self) -> None:
        gui, g = self.server.gui, self.gui
        with gui.add_folder("Scene files", expand_by_default=False):
            names = tuple(self.file_choices()) or ("(none)",)
            g["file"] = gui.add_dropdown("File", names, initial_value=names[0])
            g["open"] = gui.add_button("Open", hint="open the chosen file (undo goes back)")
            g["new"] = gui.add_button("New empty scene")
            g["upload"] = gui.add_upload_button("Open from computer...", mime_type="application/json")
            g["save"] = gui.add_button("Save scene", hint=f"bundled scenes are saved into {self.scenes_dir}")
            stem = self.scene_path.stem if self.scene_path is not None else "untitled"
            g["save_name"] = gui.add_text("Save as name", stem)
            g["save_as"] = gui.add_button("Save as", hint=f"into {self.scenes_dir}")

        @g["open"].on_click
        def _(_e) -> None:
            path = self.file_choices().get(g["file"].value)
            if path is not None:
                self.open_file(path)

        g["new"].on_click(lambda _e: self.new_scene())

        @g["upload"].on_upload
        def _(e) -> None:
            f = e.target.value
            self.open_upload(f.name, f.content)

    def _build_params_gui(self) -> None:
        gui, g = self.server.gui, self.gui
        vals = parameters.values(self.scene)
        specs = {s.name: s for s in parameters.param_specs()}
        with gui.add_folder("Parameters", expand_by_default=False):
            g["reset_params"] = gui.add_button("Reset to paper values")
            for group, names in parameters.GROUPS:
                with gui.add_folder(group, expand_by_default=group == "Limits"):
                    for name in names:
                        s = specs[name]
                        v = vals[name]
                        if s.kind == "choice":
                            h = gui.add_dropdown(s.label, s.options, initial_value=v, hint=s.help)
                        elif s.kind == "vec3":
                            h = gui.add_vector3(s.label, tuple(float(x) for x in v), step=s.step, hint=s.help)
                        else:
                            h = gui.add_number(s.label, v, step=s.step, hint=s.help)
                        g[f"param:{name}"] = h
                        h.on_update(lambda e, name=name: self._on_param(e, name))
        g["reset_params"].on_click(lambda _e: self.edit(parameters.reset_params, "reset parameters"))

    def _on_param(self, e, name: str) -> None:
        if self._from_python(e):
            return
        value = e.target.value
        self.edit(lambda s: parameters.set_param(s, name, value), f"parameter {name}", coalesce=f"param:{name}")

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


def model_words(plan, t: float) -> str:
    """The *Collision model* field: which model the verifier checks at ``t`` [s]."""
    cm = collision_model(plan, t)
    if cm is None:
        return "-"
    if cm.kind == "sphere":
        return "flying sphere (radius r_S)"
    return "rotor disk + shape polyhedron" + (f" (task-{cm.task})" if cm.task is not None else "")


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
