"""What changed since the last redraw: the one vocabulary between the parts of the studio and its
renderer. Callbacks and edits only record a ``Change``; the render thread takes every change
recorded since its last pass at once and redraws what they touch (``render.Renderer``)."""

from __future__ import annotations

import enum
import threading
from typing import Any


class Change(enum.Flag):
    """Flags of what to redraw; several changes between two passes collapse into one."""

    NONE = 0
    SCENE = enum.auto()
    """The working scene: its layers and the gizmos (gizmos being dragged stay under the mouse)."""
    FIELDS = enum.auto()
    """The Edit and Parameters fields show the scene (an edit ended, obstacles came or went)."""
    GIZMOS = enum.auto()
    """Every gizmo back on the scene, a dragged one too (after a refused drag)."""
    PLAN = enum.auto()
    """A new plan arrived (``Renderer.deliver``)."""
    COLORS = enum.auto()
    """*Speed as colour* switched: the plan's layers again."""
    TIME = enum.auto()
    """The timeline's time: the robot, its collision model, the phase, the plots' cursor."""
    PLOTS = enum.auto()
    """*Show plots* switched: the charts again."""
    STATUS = enum.auto()
    """The status line and details (a refusal, a layer that the status names)."""
    TITLE = enum.auto()
    """The title (file name, unsaved mark)."""
    PARAMS = enum.auto()
    """The parameter fields (a file was opened)."""
    FILES = enum.auto()
    """The file list (a save)."""


PLAN_LAYERS = Change.PLAN | Change.COLORS
"""Changes that redraw the plan's layers, the plots and every panel field."""


class Pending:
    """The changes recorded since the render thread last took them, the newest planning result,
    and the condition the render thread sleeps on (``Renderer`` keeps its own flags under it)."""

    def __init__(self) -> None:
        self.cond = threading.Condition()
        self._changes = Change.NONE
        self._result: Any = None

    def mark(self, change: Change) -> None:
        with self.cond:
            self._changes |= change
            self.cond.notify_all()

    def deliver(self, result: Any) -> None:
        """A planning result (the worker thread): newer ones replace it until it is drawn."""
        with self.cond:
            self._result = result
            self._changes |= Change.PLAN
            self.cond.notify_all()

    @property
    def empty(self) -> bool:
        return not self._changes

    def take(self) -> tuple[Change, Any]:
        """Every change recorded and the result, emptying both (hold ``cond``)."""
        changes, self._changes = self._changes, Change.NONE
        result, self._result = self._result, None
        return changes, result


class Handled:
    """How many browser events (a click, a typed value, a gizmo drag's phases) the studio has
    handled, by kind: the soak and the tests wait on it instead of sleeping."""

    def __init__(self) -> None:
        self.cond = threading.Condition()
        self.counts: dict[str, int] = {}

    def add(self, kind: str) -> None:
        with self.cond:
            self.counts[kind] = self.counts.get(kind, 0) + 1
            self.cond.notify_all()

    def total(self, *kinds: str) -> int:
        """Events of ``kinds`` (all kinds when none is given)."""
        with self.cond:
            return sum(v for k, v in self.counts.items() if not kinds or k in kinds)

    def wait_total(self, above: int, *kinds: str, timeout: float = 30.0) -> bool:
        """Block until ``total(*kinds)`` exceeds ``above``; False after ``timeout`` [s]."""
        with self.cond:
            return self.cond.wait_for(
                lambda: sum(v for k, v in self.counts.items() if not kinds or k in kinds) > above,
                timeout,
            )
