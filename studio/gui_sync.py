"""The sidebar shows the state: the status, the timeline's fields, the title, the Edit and
Parameters fields, the file list (``PanelSync``) and the charts with their cursor (``PlotPanel``).
Called by the render thread inside its ``server.atomic()`` block, once per pass; ``Frame`` is
what that pass sees."""

from __future__ import annotations

import time
from dataclasses import dataclass

from planner_core.errors import Failure
from planner_core.plan import Plan
from planner_core.scene import Scene

from . import parameters, plots
from .changes import Change
from .gui import Gui, Handle, set_value, title_markdown
from .robot import collision_model
from .status import details_markdown, one_line
from .timeline import duration_of, phase_at

PANEL = Change.STATUS | Change.TIME | Change.FIELDS | Change.TITLE | Change.PARAMS | Change.FILES
"""Changes the panel fields follow (besides a new plan)."""
PLOTS_PLAYING_S = 0.25
"""While playing, the charts are redrawn at most this often [s]."""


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


def show_obstacle_fields(gui: Gui, scene: Scene, name: str) -> None:
    """The Edit folder's size and yaw fields show obstacle ``name`` of ``scene``."""
    try:
        o = scene.obstacle(name)
    except KeyError:
        return
    set_value(gui.edit.size, tuple(float(x) for x in o.size))
    set_value(gui.edit.yaw, float(o.yaw_deg))


def select_obstacle(gui: Gui, scene: Scene, name: str) -> None:
    """Offer ``scene``'s obstacles in the Edit folder and pick ``name``."""
    names = [o.name for o in scene.obstacles] or ["(none)"]
    sel = gui.edit.obstacle
    if tuple(sel.options) != tuple(names):
        sel.options = names
    set_value(sel, name)
    show_obstacle_fields(gui, scene, name)


def show_params(gui: Gui, scene: Scene) -> None:
    vals = parameters.values(scene)
    for spec in parameters.param_specs():
        v = vals[spec.name]
        set_value(
            gui.params.fields[spec.name], tuple(float(x) for x in v) if spec.kind == "vec3" else v
        )


class PanelSync:
    def __init__(self, gui: Gui, file_names):
        self.gui = gui
        self._file_names = file_names  # () -> the names the Open list offers
        self.status_text = "planning..."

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
        if Change.FILES in changes:
            names = tuple(self._file_names()) or ("(none)",)
            if tuple(g.files.file.options) != names:
                g.files.file.options = names
            for button in (g.status.restore, g.status.discard):
                if button.visible != f.autosave_found:
                    button.visible = f.autosave_found
        if Change.FIELDS in changes:
            obstacle_names = [o.name for o in f.scene.obstacles] or ["(none)"]
            cur = g.edit.obstacle.value
            select_obstacle(g, f.scene, cur if cur in obstacle_names else obstacle_names[0])

    def _status(self, f: Frame) -> None:
        s = self.gui.status
        self.status_text = (
            one_line(f.latest, f.counter, f.error)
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


class PlotPanel:
    """The charts of the plotted plan in the *Plots* folder (uPlot), made again when the set of
    charts changes, else updated in place."""

    def __init__(self, server, folder: Handle):
        self._server, self._folder = server, folder
        self.charts: list[plots.Chart] = []
        self.handles: dict[str, Handle] = {}
        self._drawn_at = 0.0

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
        keys = [c.key for c in self.charts]
        if keys != list(self.handles):
            for h in self.handles.values():
                h.remove()
            self.handles = {}
            with self._folder:
                for c in self.charts:
                    self.handles[c.key] = self._server.gui.add_uplot(
                        **plots.uplot_args(c, t), aspect=1.6, visible=show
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
