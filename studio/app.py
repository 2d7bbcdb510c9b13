"""The studio server: one viser server and the parts that share it, wired together. Every
connected browser sees the same scene, plan, layers and time.

The parts, and the threads that run them:

- ``session.Session``: the working scene, its edits, undo and files. viser's callback threads
  (``controls``, the gizmos of ``editing.Gizmos``) call it; an accepted edit records a ``Change``
  and comes back here (``_plan``) to be planned.
- ``planning.Planning``: the planning worker thread (``worker.LatestWorker``, latest wins) and
  its planning process; each result goes to ``changes.Pending``.
- ``render.Renderer``: the render thread, the only one that draws (``layers``, ``gui_sync``).
- ``view.View``: layer toggles and the timeline; its player thread advances the time.
- ``gui`` builds the sidebar's handles, ``controls`` binds them to the parts.

The methods below are the studio's API for the command line, the screenshot, the benchmark and
the tests; they hand over to the part that does the work.
"""

from __future__ import annotations

import socket
import sys
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Callable

from planner_core.plan import Plan
from planner_core.scene import Scene

from . import controls, exports, files, stage
from .changes import Change, Handled, Pending
from .editing import Gizmos
from .gui import Gui, build_gui
from .gui_sync import PanelSync, PlotPanel
from .layers import LayerDrawer
from .notify import Notifier, quiet_aborted_handshakes
from .planning import Planner, Planning, Plans
from .recorded import Opener, RecordedPlan
from .render import Renderer
from .scene_layers import Highlight
from .selection import gizmo_scale
from .session import Session, Snapshot
from .view import View

if TYPE_CHECKING:
    import viser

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
            raise PortBusyError(
                f"port {port} on {host} is busy ({e.strerror or e}); stop the program using it "
                f"or pass another --port"
            ) from None


class StudioServer:
    """The studio for one scene. ``start()`` serves it; edits replan in the background."""

    def __init__(
        self,
        scene: Scene,
        scene_path: str | Path | None = None,
        *,
        planner: Planner | None = None,
        toggles: dict[str, bool] | None = None,
        gizmos: bool = True,
        verbose: bool = False,
        planner_process: bool = True,
        planners: int = 1,
        scenes_dir: str | Path | None = None,
        autosave: bool = True,
        recorded: RecordedPlan | None = None,
    ):
        """``planner`` defaults to ``planner_core.pipeline.plan`` (the command line's entry point),
        run in a child process unless ``planner_process`` is False; ``planners`` such processes
        plan at once (``studio.planning.Planning``). ``scenes_dir``: the user folder
        of saves and the autosave (default ``studio.files.user_scenes_dir()``); ``autosave`` False
        writes nothing there unless asked (screenshots, demos). ``recorded``: a plan read from a
        file (``studio.recorded``, on ``scene``), shown as it is instead of planning ``scene``."""
        self.verbose = verbose
        self.pending = Pending()
        self.session = Session(
            scene, scene_path, scenes_dir, autosave, self.pending.mark, self._plan
        )
        self.view = View(scene, toggles, gizmos, self.pending.mark)
        self.planning = Planning(planner, in_process=not planner_process, planners=planners)
        self.plans = Plans()
        self.handled = Handled()  # browser events handled, by kind (the soak and tests wait on it)
        self.notifier = Notifier()
        self.recorded = Opener(self.session, self._show_recorded, recorded)
        self.server: viser.ViserServer | None = None
        self.port: int | None = None
        self.host: str | None = None
        self.renderer: Renderer | None = None
        self.gui: Gui | None = None
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []

    # ================================================================= lifecycle
    def start(self, host: str = "127.0.0.1", port: int = 8080) -> int:
        """Serve on ``host:port`` (0 picks a free port); return the port. ``PortBusyError`` if
        taken."""
        import viser

        check_port_free(host, port)
        quiet_aborted_handshakes()  # a bare TCP connect/close would print a websockets traceback
        self.planning.start(self.pending.deliver)  # the planning process starts while viser does
        with stage.quiet(
            not self.verbose
        ):  # viser prints a banner; the command prints its own line
            self.server = server = viser.ViserServer(host=host, port=port, verbose=self.verbose)
        self.notifier.server = server
        self.host, self.port = host, server.get_port()
        if port != 0 and self.port != port:  # lost a race for the port after our own check
            server.stop()
            self.server = None
            self.planning.stop()
            raise PortBusyError(
                f"port {port} on {host} is busy; stop the program using it or pass another --port"
            )
        stage.set_up(server, self.scene)
        server.gui.configure_theme(control_width="large", show_share_button=False, show_logo=False)
        server.gui.main_panel.dock_right()  # a sidebar: the canvas keeps the rest of the page
        drawer = LayerDrawer(server.scene)
        # the selection's gizmo and its outline (hidden together by *Edit gizmos*)
        gizmos = Gizmos(server.scene, self._drag, gizmo_scale, self.session.selection.current)
        gizmos.on_sync = Highlight(server.scene, Gizmos.ROOT + "/selection", drawer).draw
        gizmos.set_visible(self.view.show_gizmos)
        s = self.session
        self.gui = gui = build_gui(
            server.gui,
            title=s.title(),
            status_text="planning...",
            autosave_found=s.autosave_found is not None,
            scenes_dir=s.scenes_dir,
            scene=s.scene,
            file_names=tuple(s.file_choices()),
            stem=s.scene_path.stem if s.scene_path is not None else "untitled",
            toggles=self.view.toggles,
            show_gizmos=self.view.show_gizmos,
        )
        self.view.attach(drawer, gui)
        self.renderer = Renderer(
            server,
            self.pending,
            drawer,
            gizmos,
            PanelSync(
                gui, files.OpenFiles(s.file_choices, lambda: s.scene_path, self.recorded.file_label)
            ),
            PlotPanel(server, gui.plots.folder),
            s,
            self.plans,
            self.view,
        )
        self.renderer.panel.selection = s.selection
        controls.bind(gui, self)
        self.pending.mark(Change.SCENE | Change.FIELDS | Change.FILES)
        for target, name in ((self.renderer.loop, "render"), (self.view.player_loop, "player")):
            th = threading.Thread(
                target=target, args=(self._stop,), name=f"studio-{name}", daemon=True
            )
            th.start()
            self._threads.append(th)
        if self.recorded.opened is not None:  # --plan: the recorded plan, not planned again
            self._show_recorded(self.recorded.opened)
        else:
            self._submit(self.scene)
        return self.port

    def stop(self) -> None:
        self._stop.set()
        self.pending.mark(Change.NONE)  # wakes the render thread
        self.planning.stop()
        for th in self._threads:
            th.join(timeout=5.0)
        if self.server is not None:
            with stage.quiet(not self.verbose):
                self.server.stop()

    @property
    def url(self) -> str:
        host = self.host if self.host not in ("0.0.0.0", "::", "") else "127.0.0.1"
        return f"http://{host}:{self.port}/"

    # ================================================================= planning
    def _plan(self, scene: Scene, submitted: float, phase: str) -> None:
        """An accepted edit (``Session``): the layers follow the scene's defaults first, so that
        the no-avoidance comparison is planned with it."""
        self.view.follow_scene_defaults(scene)
        self._submit(scene, submitted, phase=phase)

    def _submit(
        self, scene: Scene, submitted: float | None = None, force: bool = False, **meta
    ) -> int:
        return self.planning.submit(
            scene, bool(self.view.toggles.get("no_avoidance")), submitted, force, **meta
        )

    def _show_recorded(self, plan: Plan) -> int:
        """Show a recorded plan: the layers follow its scene, and it is delivered as a plan (the
        no-avoidance comparison planned while that layer is on)."""
        self.view.follow_scene_defaults(plan.scene)
        return self.planning.show(plan, bool(self.view.toggles.get("no_avoidance")))

    def replan(self) -> int:
        """Plan the current scene again (the GUI's Replan button), never from the plan cache."""
        return self._submit(self.scene, force=True)

    def wait_drawn(self, generation: int | None = None, timeout: float = 60.0) -> bool:
        """Block until the plan of ``generation`` (default: the newest submitted) was drawn, and
        every other change (status, GUI) too."""

        def want() -> int:
            return self.planning.generation if generation is None else generation

        return self.renderer is not None and self.renderer.wait_drawn(want, self._stop, timeout)

    def wait_synced(self, timeout: float = 60.0) -> bool:
        """Block until every change recorded so far (an edit's scene, fields, status) was drawn
        and sent to the browsers; plans still on the way are not waited for."""
        return self.renderer is not None and self.renderer.wait_drawn(
            lambda: 0, self._stop, timeout
        )

    # ================================================================= actions of the sidebar
    def set_toggle(self, key: str, on: bool) -> None:
        """Show or hide a layer; turning the no-avoidance comparison on plans it."""
        if self.view.set_toggle(key, on) and key == "no_avoidance" and on:
            shown = self.plans.latest
            if isinstance(shown, RecordedPlan) and shown.scene is self.scene:
                self._show_recorded(shown)  # the comparison alone: the recorded plan stays
            else:
                self._submit(self.scene)

    def restore_autosave(self) -> bool:
        """Open the newest autosave an earlier session left (the buttons follow on the page)."""
        return self.session.restore_autosave()

    def discard_autosave(self) -> bool:
        return self.session.discard_autosave()

    def _drag(self, name: str, phase: str, position, yaw_deg: float | None, client) -> None:
        """A gizmo's callback: the session's edit; a refused release is said in a toast too."""
        try:
            ok = self.session.drag(name, phase, position, yaw_deg, client)
            if phase == "end" and not ok:
                self.notify_refusal()
        finally:
            self.handled.add(f"drag_{phase}")

    def export(self, kind: str) -> tuple[str, bytes]:
        """``(file name, content)`` of the shown plan as ``kind``: "json", "csv" or "html".
        ``ValueError`` when there is no plan to export."""
        return exports.export(self.plans.exported(), kind)

    def download(self, kind: str, client: viser.ClientHandle | None) -> None:
        try:
            name, data = self.export(kind)
        except Exception as e:  # noqa: BLE001 - said on the page, never a traceback
            self.notify("Export", f"export failed: {e}", 6.0, color="red")
            return
        target = client if client is not None else self.server
        assert target is not None  # the studio serves (``start``)
        target.send_file_download(name, data, save_immediately=True)

    def notify(
        self,
        title: str,
        message: str,
        seconds: float | None = 5.0,
        color: str | None = None,
        key: str | None = None,
    ) -> int:
        """A toast in every connected browser (``notify.Notifier``); never raises. Returns how
        many browsers it went to."""
        return self.notifier.send(title, message, seconds, color, key)

    def notify_refusal(self) -> None:
        """The reason of the last refused edit, replacing the previous refusal toast."""
        if self.session.refusal:
            self.notify("Edit refused", self.session.refusal, 8.0, color="red", key="refusal")

    # ================================================================= the parts' state, read here
    # (read-only views of the part that owns each value)
    scene = property(lambda self: self.session.scene)
    scene_path = property(lambda self: self.session.scene_path)
    scenes_dir = property(lambda self: self.session.scenes_dir)
    refusal = property(lambda self: self.session.refusal)
    history = property(lambda self: self.session.history)
    unsaved = property(lambda self: self.session.unsaved)
    autosave_found = property(lambda self: self.session.autosave_found)
    plan = property(lambda self: self.plans.latest)
    good_plan = property(lambda self: self.plans.good)
    no_avoidance_plan = property(lambda self: self.plans.no_avoidance)
    planner_error = property(lambda self: self.plans.error)
    plan_counter = property(lambda self: self.plans.counter)
    toggles = property(lambda self: self.view.toggles)
    timeline = property(lambda self: self.view.timeline)
    worker = property(lambda self: self.planning.worker)
    drawer = property(lambda self: self.renderer.drawer)
    gizmos = property(lambda self: self.renderer.gizmos)
    drawn = property(lambda self: self.renderer.drawn)
    plot_handles = property(lambda self: self.renderer.charts.handles)
    status_text = property(
        lambda self: self.renderer.panel.status_text if self.renderer else "planning..."
    )

    def shown_plan(self) -> Plan | None:
        return self.plans.shown()

    # ================================================================= the session's edits
    def apply_edit(
        self,
        name: str,
        xyz,
        yaw_deg: float | None = None,
        *,
        phase: str = "end",
        submitted: float | None = None,
    ) -> bool:
        """The code path of a gizmo drag (``Session.apply_edit``)."""
        return self.session.apply_edit(name, xyz, yaw_deg, phase=phase, submitted=submitted)

    def edit(
        self, fn: Callable[[Scene], Scene], what: str = "edit", coalesce: str | None = None
    ) -> bool:
        return self.session.edit(fn, what, coalesce)

    def set_scene(self, scene: Scene, record: bool = True) -> None:
        self.session.set_scene(scene, record)

    def snapshot(self) -> Snapshot:
        return self.session.snapshot()

    def undo(self) -> bool:
        return self.session.undo()

    def redo(self) -> bool:
        return self.session.redo()

    def title(self) -> str:
        return self.session.title()

    def file_choices(self) -> dict[str, Path]:
        return self.session.file_choices()

    def open_scene(self, scene: Scene, path: str | Path | None) -> None:
        self.session.open_scene(scene, path)

    def open_file(self, path: str | Path) -> bool:
        return self.session.open_file(path)

    def open_upload(self, name: str, content: bytes) -> bool:
        return self.session.open_upload(name, content)

    def new_scene(self) -> None:
        self.session.new_scene()

    def open_plan(self, path: str | Path) -> bool:
        """Show a plan file as recorded (``recorded.Opener``); False, said why, when refused."""
        return self.recorded.open_file(path)

    def open_plan_upload(self, name: str, content: bytes) -> bool:
        return self.recorded.open_upload(name, content)

    def save(self, save_as: str | None = None) -> str:
        return self.session.save(save_as)

    # ================================================================= the view
    def set_time(self, t: float, gui: bool = True) -> float:
        return self.view.set_time(t, gui)

    def play(self, on: bool = True) -> None:
        self.view.play(on)


def warn_if_public(host: str) -> None:
    if host not in LOOPBACK:
        print(
            f"aerial-pnp studio: WARNING: serving on {host}: anyone who can reach this machine can "
            f"view and edit the scene (there is no login). Use --host 127.0.0.1 to keep it local.",
            file=sys.stderr,
        )
