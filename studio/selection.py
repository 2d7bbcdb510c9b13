"""The selection: the one edit name (``editing.edit_names``: start, end, task-N or an obstacle's
name) the Edit panel edits and the gizmo sits on, or None. Every browser shares it, as they
share the scene.

It stays valid across edits (``follow``, called by the session with each scene it accepts): a
removed item deselects, a renamed obstacle keeps its selection under its new name, an undo that
removes the item deselects, and an edit that adds one obstacle selects it. A click on an item
selects it; a click on empty space (``pick`` finds nothing under the ray) or Escape deselects.
"""

from __future__ import annotations

import math
import threading
from typing import Callable, Sequence

import numpy as np

from planner_core.frames import yaw_matrix
from planner_core.scene import Scene

from .editing import edit_names, position_of

NONE_LABEL = "(none)"
"""The Selected dropdown's entry for no selection."""
TASK_PICK_RADIUS = 0.12
"""Half the extent [m] of the cube around a task, the start or the end a click hits."""
PICK_MARGIN = 0.03
"""Obstacles are hit this much [m] beyond their faces: a click on an edge never deselects."""


GIZMO_SCALE_OF_ROOM = 0.06
"""The gizmo's arm length is this fraction of the room's largest extent, within ``GIZMO_SCALE_M``
[m]: grabbable whenever the room fills the view. (viser's ``fixed`` screen-space size would make
``handle.scale`` pixels, which the browser helpers project as metres.)"""
GIZMO_SCALE_M = (0.3, 1.5)


def gizmo_scale(scene: Scene) -> float:
    """The arm length [m] of the selection's gizmo in ``scene``'s room."""
    extent = max(hi - lo for lo, hi in zip(scene.bounds.min, scene.bounds.max))
    lo, hi = GIZMO_SCALE_M
    return round(min(max(GIZMO_SCALE_OF_ROOM * extent, lo), hi), 3)


def default_selection(scene: Scene) -> str | None:
    """What is selected when a studio starts: the first obstacle (the Edit panel's first choice),
    else nothing."""
    return scene.obstacles[0].name if scene.obstacles else None


def follow(old: Scene, new: Scene, name: str | None) -> str | None:
    """The selection ``name`` of ``old`` once ``new`` replaced it: an edit that adds one obstacle
    selects it; else the selection is kept when ``new`` still has it, an obstacle renamed in place
    (same index, same count, its old name gone) keeps it under the new name, and anything else
    deselects (None)."""
    old_obstacles = [o.name for o in old.obstacles]
    added = [o.name for o in new.obstacles if o.name not in old_obstacles]
    if len(new.obstacles) == len(old.obstacles) + 1 and len(added) == 1:
        return added[0]
    if name is None:
        return None
    names = edit_names(new)
    if name in names:
        return name
    if name in old_obstacles and len(old.obstacles) == len(new.obstacles):
        i = old_obstacles.index(name)
        renamed = new.obstacles[i].name
        if renamed not in old_obstacles:
            return renamed
    return None


def _ray_box(
    origin: np.ndarray, d: np.ndarray, center: np.ndarray, half: np.ndarray, yaw: float
) -> float | None:
    """Distance along the ray (unit ``d``) to the box ``center`` +- ``half`` turned by ``yaw``
    about z, or None when it misses (slab test in the box's frame)."""
    R = yaw_matrix(yaw)
    o, v = R.T @ (origin - center), R.T @ d
    t0, t1 = -math.inf, math.inf
    for k in range(3):
        if abs(v[k]) < 1e-12:
            if abs(o[k]) > half[k]:
                return None
            continue
        a, b = (-half[k] - o[k]) / v[k], (half[k] - o[k]) / v[k]
        t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
    if t0 > t1 or t1 < 0:
        return None
    return max(t0, 0.0)


def pick(scene: Scene, origin: Sequence[float], direction: Sequence[float]) -> str | None:
    """The edit name of the nearest item a click's ray (``origin`` [m], ``direction``) hits: an
    obstacle's box (its bounding box for a mesh), or the small cube about a task, the start or
    the end; None for empty space."""
    o = np.asarray(origin, float)
    d = np.asarray(direction, float)
    n = float(np.linalg.norm(d))
    if n == 0 or not np.isfinite(n):
        return None
    d = d / n
    hits: list[tuple[float, str]] = []
    r = np.full(3, TASK_PICK_RADIUS)
    for name in edit_names(scene)[: 2 + len(scene.tasks)]:
        t = _ray_box(o, d, position_of(scene, name), r, 0.0)
        if t is not None:
            hits.append((t, name))
    for ob in scene.obstacles:
        half = np.asarray(ob.size, float) / 2 + PICK_MARGIN
        t = _ray_box(o, d, np.asarray(ob.center, float), half, ob.yaw)
        if t is not None:
            hits.append((t, ob.name))
    return min(hits)[1] if hits else None


class Selection:
    """The selected edit name, shared by every browser; ``on_change()`` is called after each
    change (the studio marks the gizmo, highlight and Edit fields to redraw)."""

    def __init__(self, name: str | None = None, on_change: Callable[[], None] | None = None):
        self._name = name
        self._lock = threading.Lock()
        self.on_change = on_change

    @property
    def name(self) -> str | None:
        return self._name

    def _set(self, name: str | None) -> bool:
        with self._lock:
            if name == self._name:
                return False
            self._name = name
        if self.on_change is not None:
            self.on_change()
        return True

    def select(self, scene: Scene, name: str | None) -> bool:
        """Select ``name`` (None or ``NONE_LABEL``: nothing); a name ``scene`` does not have
        selects nothing. True when the selection changed."""
        if name == NONE_LABEL or name not in edit_names(scene):
            name = None
        return self._set(name)

    def clear(self) -> bool:
        return self._set(None)

    def follow(self, old: Scene, new: Scene) -> None:
        """The session accepted ``new`` in place of ``old`` (``Session.listeners``)."""
        self._set(follow(old, new, self._name))

    def current(self, scene: Scene) -> str | None:
        """The selection if ``scene`` has it (a render pass may run before ``follow``), else
        None."""
        name = self._name
        return name if name is not None and name in edit_names(scene) else None
