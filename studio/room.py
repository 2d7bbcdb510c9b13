"""The room an edited obstacle must stay in. A scene file is checked by its centre only (a box may
stand against or through a wall); the studio checks the whole box of the obstacle an edit
touches, turned by its yaw, so that a typed size of 1000 m in a 6 m room is refused at once with
the numbers, not later by every plan."""

from __future__ import annotations

import math

import numpy as np

from planner_core.errors import SceneError
from planner_core.scene import MeshObstacle, Obstacle, Scene

TOLERANCE_M = 1e-9
"""Reaching out of the room by less than this [m] is inside (rounding of typed values)."""


def box_extent(o: Obstacle | MeshObstacle) -> tuple[np.ndarray, np.ndarray]:
    """The lowest and highest corner [m] of obstacle ``o``'s box turned by its yaw (its
    axis-aligned bounding box)."""
    c, h = np.array(o.center, float), np.array(o.size, float) / 2.0
    cy, sy = abs(math.cos(o.yaw)), abs(math.sin(o.yaw))
    e = np.array([cy * h[0] + sy * h[1], sy * h[0] + cy * h[1], h[2]])
    return c - e, c + e


def _protrusion(scene: Scene, o: Obstacle | MeshObstacle) -> np.ndarray:
    """How far [m] the box of ``o`` reaches out of ``scene``'s room, per axis (0 inside)."""
    lo, hi = box_extent(o)
    return np.maximum(
        0.0, np.maximum(np.array(scene.bounds.min) - lo, hi - np.array(scene.bounds.max))
    )


def check_in_room(
    before: Scene | None, after: Scene, name: str, what: str = "size", source: str = "<edit>"
) -> Scene:
    """``after`` when obstacle ``name``'s whole box lies in the room, or reaches out of it no
    further than in ``before`` (a file may hold such a box; an edit never makes it worse).
    Otherwise ``SceneError`` at ``obstacles[i].<what>`` naming its extent and the room's."""
    i = next(k for k, o in enumerate(after.obstacles) if o.name == name)
    o = after.obstacles[i]
    out = _protrusion(after, o)
    if before is not None:
        try:
            out = out - _protrusion(before, before.obstacle(name))
        except KeyError:  # a new obstacle: all of it must be inside
            pass
    if (out > TOLERANCE_M).any():
        k = int(np.argmax(out))
        lo, hi = box_extent(o)
        b = after.bounds
        raise SceneError(
            source,
            f"obstacles[{i}].{what}",
            f"{name!r} would reach {'xyz'[k]} {lo[k]:.4g} .. {hi[k]:.4g} m, out of the room's "
            f"{b.min[k]:g} .. {b.max[k]:g} m by {out[k]:.4g} m; the whole box must stay inside "
            "the room",
        )
    return after
