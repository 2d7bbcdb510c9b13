"""What the page shows of a plan, shared by every browser: the layer toggles (the labels too),
speed as colour, the legend, the gizmos and plots switches, and the timeline with its player
thread (and whoever follows its time: ``add_time_listener``, e.g. the camera following the robot).

A toggle's visibility is set at once (a layer's root frame, no redraw); everything else is
recorded as a ``Change`` for the renderer. A layer nobody set by hand follows the scene's
defaults (``layers.default_toggles``).
"""

from __future__ import annotations

import threading
import time
from typing import Callable

from planner_core.scene import Scene

from .changes import Change
from .gui import Gui, set_value
from .layers import LABELS, LayerDrawer, default_toggles
from .legend import Legend
from .timeline import Timeline

PLAYER_HZ = 30.0
SLIDER_EVERY_S = 0.2
"""While playing, the time slider follows at most this often [s] (each write is a message)."""


class View:
    def __init__(
        self,
        scene: Scene,
        toggles: dict[str, bool] | None,
        gizmos: bool,
        changed: Callable[[Change], None],
    ):
        self.toggles: dict[str, bool] = {
            **default_toggles(scene),
            LABELS.key: LABELS.default,
            **(toggles or {}),
        }
        # Toggles set by hand (or passed in) stay; the others follow the scene's defaults.
        self._toggles_set: set[str] = set(toggles or {})
        self.speed_as_color = True
        self.show_gizmos = gizmos
        self.show_plots = True
        self.timeline = Timeline()
        self._changed = changed
        self._lock = threading.Lock()
        self._drawer: LayerDrawer | None = None
        self._gui: Gui | None = None
        self.legend: Legend | None = None
        self._time_listeners: list[Callable[[float, bool], None]] = []

    def attach(self, drawer: LayerDrawer, gui: Gui | None) -> None:
        """The layers and the panel to keep in step (once the server is up); the legend follows
        the toggles from here and the plans from the drawer."""
        self._drawer, self._gui = drawer, gui
        for key, on in self.toggles.items():
            drawer.set_visible(key, on)
        if gui is not None:
            self.legend = Legend(gui.legend, self.toggles, self.speed_as_color)
            drawer.plan_listeners.append(self.legend.set_plan)

    def add_time_listener(self, fn: Callable[[float, bool], None]) -> None:
        """``fn(t, playing)`` after each move of the time (a scrub, a typed time, a player
        tick), on the thread that moved it."""
        self._time_listeners.append(fn)

    def _time_moved(self) -> None:
        for fn in self._time_listeners:
            fn(self.timeline.t, self.timeline.playing)

    # ------------------------------------------------------------------ time
    def set_time(self, t: float, gui: bool = True) -> float:
        """Show the plan at time ``t`` [s] (clamped to the plan's duration)."""
        t = self.timeline.seek(t)
        if gui and self._gui is not None:
            set_value(self._gui.timeline.time, round(t, 2))
        self._changed(Change.TIME)
        self._time_moved()
        return t

    def play(self, on: bool = True) -> None:
        self.timeline.play() if on else self.timeline.pause()
        if not on:
            self._changed(Change.TIME)  # the plots' cursor catches up with the last frame
        if self._gui is not None:
            b = self._gui.timeline.play
            b.label = "Pause" if on else "Play"
            b.icon = None

    def player_loop(self, stop: threading.Event) -> None:
        """Advance the timeline while playing (its own thread, until ``stop``)."""
        last_gui = 0.0
        while not stop.is_set():
            time.sleep(1.0 / PLAYER_HZ)
            if not self.timeline.tick():
                continue
            self._changed(Change.TIME)
            self._time_moved()
            now = time.monotonic()
            if now - last_gui > SLIDER_EVERY_S and self._gui is not None:
                last_gui = now
                set_value(self._gui.timeline.time, round(self.timeline.t, 2))
            if not self.timeline.playing:
                self.play(False)

    # ------------------------------------------------------------------ layers
    def set_toggle(self, key: str, on: bool) -> bool:
        """Show or hide a layer (a checkbox of *Layers*); from then on it no longer follows the
        scene's defaults. True when it changed."""
        with self._lock:
            self._toggles_set.add(key)
        return self._apply_toggle(key, on)

    def _apply_toggle(self, key: str, on: bool) -> bool:
        """Set a toggle, the layer's visibility and its checkbox; True when it changed."""
        with self._lock:
            was = self.toggles.get(key)
            self.toggles[key] = bool(on)
        if self._drawer is not None:
            self._drawer.set_visible(key, bool(on))
        if self._gui is not None:
            set_value(self._gui.layers.checkboxes.get(key), bool(on))
        self._legend_layers()
        if was != bool(on):
            self._changed(
                Change.STATUS
            )  # the status names the no-avoidance plan only while it is shown
        return was != bool(on)

    def follow_scene_defaults(self, scene: Scene) -> None:
        """The toggles nobody set take the defaults of ``scene`` (before it is submitted, so that
        the no-avoidance comparison is planned with it)."""
        for key, on in default_toggles(scene).items():
            if key not in self._toggles_set and self.toggles.get(key) != on:
                self._apply_toggle(key, on)

    def set_speed_as_color(self, on: bool) -> None:
        self.speed_as_color = bool(on)
        self._legend_layers()
        self._changed(Change.COLORS)

    def _legend_layers(self) -> None:
        if self.legend is not None:
            with self._lock:
                toggles = dict(self.toggles)
            self.legend.set_layers(toggles, self.speed_as_color)

    def set_show_plots(self, on: bool) -> None:
        self.show_plots = bool(on)
        self._changed(Change.PLOTS)
