"""What names things in the 3D view: the labels of the obstacles, tasks, start and end (the
``labels`` layer, toggled like the others), and the axes triad at the room's corner (drawn with
the room). Pure drawing into a ``retained.Batch``; ``layers.LayerDrawer`` calls it."""

from __future__ import annotations

import numpy as np

from planner_core.scene import Scene

from . import palette as P
from .geometry import arrow_segments
from .palette import solid_colors
from .retained import Batch

TRIAD_M = 0.6
"""Length of the axes triad's arrows [m]."""
LABEL_LIFT_M = 0.06
"""A label sits this far [m] above the top of what it names."""


def scene_labels(scene: Scene) -> list[tuple[str, str, np.ndarray]]:
    """``(node name, text, position [m])`` of the labels: each obstacle's name above its box,
    each task as its edit name and kind (``task-0: pick object``) above it, and the start and
    the end (one label ``start = end`` when they coincide to 1 mm)."""
    out = []
    for i, o in enumerate(scene.obstacles):
        c, size = np.asarray(o.center, float), np.asarray(o.size, float)
        out.append((f"o{i}", o.name, c + [0.0, 0.0, 0.5 * size[2] + LABEL_LIFT_M]))
    for i, t in enumerate(scene.tasks):
        text = f"task-{i}: {t.kind}" + (f" {t.name}" if t.name else "")
        out.append((f"task{i}", text, np.asarray(t.position, float) + [0.0, 0.0, 0.1]))
    start, end = np.asarray(scene.start, float), np.asarray(scene.end, float)
    lift = np.array([0.0, 0.0, 0.09 + LABEL_LIFT_M])
    if np.linalg.norm(start - end) < 1e-3:
        out.append(("start", "start = end", start + lift))
    else:
        out += [("start", "start", start + lift), ("end", "end", end + lift)]
    return out


def draw_labels(L: Batch, scene: Scene) -> None:
    """The names in the 3D view (``scene_labels``) into the labels layer's batch ``L``, just above
    what they name."""
    for key, text, p in scene_labels(scene):
        L.label(key, text, position=tuple(float(x) for x in p), anchor="bottom-center")


def draw_triad(L: Batch, corner: np.ndarray) -> None:
    """The axes triad at the room's corner ``corner`` [m]: arrows of ``TRIAD_M`` along x, y
    and z (``palette.AXIS_X``, ``AXIS_Y``, ``AXIS_Z``) and their letters at the tips."""
    colors = (P.AXIS_X, P.AXIS_Y, P.AXIS_Z)
    segs, cols = [], []
    for k, (axis, color) in enumerate(zip(np.eye(3), colors)):
        a = arrow_segments(corner, corner + TRIAD_M * axis, head=0.12)
        segs.append(a)
        cols.append(solid_colors(len(a), color))
        L.label(
            f"axis_{'xyz'[k]}",
            "xyz"[k],
            position=tuple(float(x) for x in corner + (TRIAD_M + 0.08) * axis),
            anchor="center-center",
        )
    L.lines("axes", np.concatenate(segs), np.concatenate(cols), thickness=0.03)
