"""The sidebar shows the state: the status, the timeline's fields, the title, the Edit and
Parameters fields, the file list (``PanelSync``) and the charts with their cursor (``PlotPanel``).
Called by the render thread inside its ``server.atomic()`` block, once per pass; ``Frame`` is
what that pass sees."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

from planner_core.errors import Failure
from planner_core.plan import Plan
from planner_core.scene import Scene

from . import parameters, plots
from .changes import Change
from .editing import edit_names, position_of, resolve, yaw_deg_of
from .gui import Gui, Handle, set_value, title_markdown
from .recorded import status_line
from .robot import collision_model
from .selection import NONE_LABEL, Selection
from .status import details_markdown, one_line
from .status_bar import bar_html
from .timeline import duration_of, phase_at

PANEL = Change.STATUS | Change.TIME | Change.FIELDS | Change.TITLE | Change.PARAMS | Change.FILES
"""Changes the panel fields follow (besides a new plan)."""
PLOTS_PLAYING_S = 0.25
"""While playing, the charts are redrawn at most this often [s]."""
POPOUT_SIZE = (640, 560)
"""The popped-out plots' window, width and height [px]: charts about 620 px wide (the sidebar's
are about 370 px), two of them in view at 1280 x 800."""
ASPECTS = (1.6, 2.4)
"""Width over height of a chart in the sidebar, and in the popped-out window."""


@dataclass(frozen=True)
class Frame:
    """One render pass's view of the state."""

    scene: Scene
    title: str
    latest: Plan | None  # the latest plan (ok or failed)
    shown: Plan | None  # the plan on screen (the last good one when the latest failed)
    counter: int
    error: str | None  # the planner raised
    refusal: str | None
    no_avoidance: Plan | None  # only while its layer is shown
    t: float
    autosave_found: bool = False  # an earlier session's autosave waits to be restored or discarded

    @property
    def failed(self) -> bool:
        return self.error is not None or (self.latest is not None and not self.latest.ok)

    @property
    def failure(self) -> Failure | None:
        p = self.latest
        return p.failure if (p is not None and not p.ok and self.error is None) else None

    @property
    def plotted(self) -> Plan | None:
        """The plan the charts and violation markers show: the latest one when it has samples."""
        p = self.latest
        return p if (p is not None and p.samples is not None) else self.shown


def model_words(plan: Plan | None, t: float) -> str:
    """The *Collision model* field: which model the verifier checks at ``t`` [s]."""
    cm = collision_model(plan, t)
    if cm is None:
        return "-"
    if cm.kind == "sphere":
        return "flying sphere (radius r_S)"
    return "rotor disk + shape polyhedron" + (f" (task-{cm.task})" if cm.task is not None else "")


def _enable(handle: Handle, on: bool) -> None:
    if handle.disabled == on:
        handle.disabled = not on


def show_selection(gui: Gui, scene: Scene, name: str | None) -> None:
    """The Edit folder shows ``scene``'s edit names and the selection ``name`` (None: nothing):
    its position, size, yaw, name and task kind, each field enabled only where it applies; and
    the room's bounds."""
    ed = gui.edit
    options = (NONE_LABEL, *edit_names(scene))
    if tuple(ed.selected.options) != options:
        ed.selected.options = options
    set_value(ed.selected, name if name in options else NONE_LABEL)
    t = resolve(scene, name) if name in options[1:] else None
    kind, i = (t.kind, t.index) if t is not None else (None, None)
    item = scene.obstacles[i] if kind == "obstacle" and i is not None else None
    task = scene.tasks[i] if kind == "task" and i is not None else None
    for h, on in (
        (ed.position, t is not None),
        (ed.size, item is not None),  # a mesh's is refused with the reason (its file's scale)
        (ed.yaw, kind in ("task", "obstacle")),
        (ed.name, item is not None),
        (ed.kind, task is not None),
        (ed.duplicate, item is not None),
        (ed.remove, item is not None),
        (ed.remove_task, task is not None),
        (ed.task_up, task is not None),
        (ed.task_down, task is not None),
    ):
        _enable(h, on)
    if t is not None and name is not None:
        set_value(ed.position, tuple(round(float(x), 3) for x in position_of(scene, name)))
        set_value(ed.yaw, yaw_deg_of(scene, name))
    if item is not None:
        set_value(ed.size, tuple(float(x) for x in item.size))
        set_value(ed.name, item.name)
    if task is not None:
        set_value(ed.kind, task.kind)
    set_value(ed.bounds_min, tuple(float(x) for x in scene.bounds.min))
    set_value(ed.bounds_max, tuple(float(x) for x in scene.bounds.max))


def show_params(gui: Gui, scene: Scene) -> None:
    vals = parameters.values(scene)
    for spec in parameters.param_specs():
        v = vals[spec.name]
        set_value(
            gui.params.fields[spec.name], tuple(float(x) for x in v) if spec.kind == "vec3" else v
        )


class PanelSync:
    selection: Selection | None = None
    """What the Edit folder shows (the studio sets it: ``Session.selection``)."""

    def __init__(self, gui: Gui, file_names):
        self.gui = gui
        self._file_names = file_names  # () -> the names the Open list offers
        self.status_text = "planning..."
        # () -> the plan drawn before the one shown (``Plans.previous``; the renderer sets it)
        self.previous: Callable[[], Plan | None] = lambda: None

    def update(self, changes: Change, new_plan: bool, f: Frame) -> None:
        g = self.gui
        if new_plan or Change.STATUS in changes:
            self._status(f)
        if new_plan:
            d = duration_of(f.shown)
            g.timeline.time.max = max(d, 0.01)
            set_value(g.timeline.time, round(min(f.t, d), 2))
        set_value(g.timeline.phase, phase_at(f.shown, f.t) if f.shown is not None else "-")
        set_value(g.timeline.model, model_words(f.shown, f.t))
        if changes & (Change.TITLE | Change.STATUS | Change.FIELDS | Change.FILES):
            t = title_markdown(f.title)
            if g.status.title.content != t:
                g.status.title.content = t
        if changes & (Change.FIELDS | Change.PARAMS):
            show_params(g, f.scene)
        if changes & (Change.FILES | Change.TITLE):  # a save, an open, an undo: the open file
            listed = self._file_names()  # a ``files.FileList``
            names = tuple(listed) or ("(none)",)
            if tuple(g.files.file.options) != names:
                g.files.file.options = names
            if getattr(listed, "moved", False) and listed.current in names:
                set_value(g.files.file, listed.current)
        if Change.FILES in changes:
            for button in (g.status.restore, g.status.discard):
                if button.visible != f.autosave_found:
                    button.visible = f.autosave_found
        if Change.FIELDS in changes:
            sel = self.selection
            show_selection(g, f.scene, sel.current(f.scene) if sel is not None else None)

    def _status(self, f: Frame) -> None:
        s = self.gui.status
        self.status_text = (
            status_line(one_line(f.latest, f.counter, f.error), f.latest)
            if not f.refusal
            else f"edit refused: {f.refusal}"
        )
        s.status.value = self.status_text
        s.counter.value = f.counter
        s.details.content = details_markdown(
            f.latest,
            f.counter,
            shown_is_last_good=f.shown is not f.latest,
            error=f.error,
            refused=f.refusal,
            no_avoidance=f.no_avoidance,
        )
        if s.bar is not None:
            bar = bar_html(f.latest, f.counter, self.previous(), f.error, f.refusal)
            if s.bar.content != bar:
                s.bar.content = bar


class PlotPanel:
    """The charts of the plotted plan in the *Plots* folder (uPlot), made again when the set of
    charts changes, else updated in place; or, popped out (``pop_out``), in a floating window of
    their own, ``POPOUT_SIZE`` [px] at the canvas' lower left, where they are wider."""

    def __init__(self, server, folder: Handle):
        self._server, self._folder = server, folder
        self.charts: list[plots.Chart] = []
        self.handles: dict[str, Handle] = {}
        self._drawn_at = 0.0
        self.popped = False  # where the charts should be (``pop_out``)
        self.window: Handle | None = None  # the floating window while popped out
        self._home: Handle = folder  # where they are: the folder, or the window's tab

    def pop_out(self, on: bool) -> None:
        """Move the charts to their own window (or back): done by the next ``draw``."""
        self.popped = bool(on)

    def _rehome(self) -> None:
        """Remove the charts and make their container the one ``popped`` asks for."""
        for h in self.handles.values():
            h.remove()
        self.handles = {}
        if self.popped:
            self.window = self._server.gui.add_panel()
            self._home = self.window.add_tab("Plots")
            w, h = POPOUT_SIZE
            self.window.float(x=12, y=-12, width=w, height=h)
        else:
            if self.window is not None:
                self.window.remove()
            self.window, self._home = None, self._folder

    def set_plan(self, plan: Plan | None) -> None:
        self.charts = plots.plot_specs(plan) if plan is not None else []

    def draw(self, t: float, force: bool, playing: bool, show: bool) -> None:
        """The charts with the cursor at ``t`` [s] (while playing, at most 4 times a second)."""
        now = time.monotonic()
        if not force and playing and now - self._drawn_at < PLOTS_PLAYING_S:
            return
        if not show and not force:
            return
        self._drawn_at = now
        if self.popped != (self.window is not None):
            self._rehome()
        keys = [c.key for c in self.charts]
        if keys != list(self.handles):
            for h in self.handles.values():
                h.remove()
            self.handles = {}
            with self._home:
                for c in self.charts:
                    self.handles[c.key] = self._server.gui.add_uplot(
                        **plots.uplot_args(c, t), aspect=ASPECTS[self.popped], visible=show
                    )
            return
        for c in self.charts:
            h = self.handles[c.key]
            a = plots.uplot_args(c, t)
            with self._server.atomic():
                if force:
                    h.series, h.title, h.scales = a["series"], a["title"], a["scales"]
                h.data = a["data"]
            if h.visible != show:
                h.visible = show
