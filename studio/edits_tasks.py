"""Edits of the Edit panel beyond moving, resizing and turning (``editing``): renaming an
obstacle, adding, removing, reordering and re-kinding tasks, the room's bounds, and the snap
grid. Like every edit they build a *new* ``Scene`` from ``scene_to_dict(scene)`` and validate it
with ``parse_scene``: what makes a scene invalid (a duplicate name, a point out of the room, a
task list the planner refuses) is refused with the validator's own message (``SceneError``), or
with an ``EditError`` naming what is wrong before it gets there. The old scene is never changed.
"""

from __future__ import annotations

import math
import re
from typing import Sequence

import numpy as np

from planner_core.scene import Scene, parse_scene, scene_to_dict

from . import room
from .editing import EDIT_SOURCE, EditError, _vec3, resolve

TASK_KINDS = ("pick", "place")
RESERVED = re.compile(r"^(start|end|task-\d+)$")
"""Edit names an obstacle may not take (they would name something else, ``editing.resolve``)."""


def snap(xyz: Sequence[float] | np.ndarray, step: float) -> list[float]:
    """``xyz`` [m] rounded to the nearest multiple of ``step`` [m] on each axis (``step`` <= 0:
    unchanged). Rounded to the micrometre so that 0.1 steps give 0.3, not 0.30000000000000004."""
    p = _vec3(xyz, "the position")
    if not (isinstance(step, (int, float)) and math.isfinite(step)) or step <= 0:
        return p
    return [round(round(x / step) * step, 6) + 0.0 for x in p]  # + 0.0: never -0.0


def _task_index(scene: Scene, name: str) -> int:
    t = resolve(scene, name)
    if t.kind != "task" or t.index is None:
        raise EditError(f"{name!r} is not a task (tasks are task-0 .. task-N)")
    return t.index


def rename(scene: Scene, name: str, new_name: str) -> Scene:
    """``scene`` with obstacle ``name`` called ``new_name`` (stripped; non-empty, not a reserved
    edit name, unique among the obstacles: the scene file's rule)."""
    t = resolve(scene, name)
    if t.kind != "obstacle" or t.index is None:
        raise EditError(f"{name!r} is not an obstacle; only obstacles have a name to edit")
    new = str(new_name).strip()
    if not new:
        raise EditError(f"the new name of {name!r} is empty; an obstacle needs a name")
    if RESERVED.match(new):
        raise EditError(f"{new!r} names the robot's start, end or a task; pick another name")
    d = scene_to_dict(scene)
    d["obstacles"][t.index]["name"] = new
    return parse_scene(d, EDIT_SOURCE)


def add_task(scene: Scene, kind: str, position: Sequence[float] | None = None) -> tuple[Scene, str]:
    """``scene`` with a new ``kind`` ("pick" or "place") task at the end of the list, at
    ``position`` [m] (default: the room's centre), and its edit name ``task-N``."""
    if kind not in TASK_KINDS:
        raise EditError(f"a task is a pick or a place, not {kind!r}")
    lo, hi = np.array(scene.bounds.min), np.array(scene.bounds.max)
    p = (
        _vec3(position, "the task's position")
        if position is not None
        else [float(x) for x in np.round((lo + hi) / 2, 3)]
    )
    d = scene_to_dict(scene)
    d["tasks"].append({"kind": kind, "position": p, "yaw_deg": 0.0})
    return parse_scene(d, EDIT_SOURCE), f"task-{len(d['tasks']) - 1}"


def remove_task(scene: Scene, name: str) -> Scene:
    i = _task_index(scene, name)
    d = scene_to_dict(scene)
    del d["tasks"][i]
    return parse_scene(d, EDIT_SOURCE)


def move_task(scene: Scene, name: str, delta: int) -> tuple[Scene, str]:
    """``scene`` with task ``name`` moved ``delta`` places along the list (-1: one earlier), and
    its new edit name. Moving past either end is refused."""
    i = _task_index(scene, name)
    j = i + int(delta)
    if not 0 <= j < len(scene.tasks):
        where = "first" if j < 0 else "last"
        raise EditError(f"{name!r} is the {where} task already; it cannot move further")
    d = scene_to_dict(scene)
    d["tasks"].insert(j, d["tasks"].pop(i))
    return parse_scene(d, EDIT_SOURCE), f"task-{j}"


def set_task_kind(scene: Scene, name: str, kind: str) -> Scene:
    i = _task_index(scene, name)
    if kind not in TASK_KINDS:
        raise EditError(f"a task is a pick or a place, not {kind!r}")
    d = scene_to_dict(scene)
    d["tasks"][i]["kind"] = kind
    return parse_scene(d, EDIT_SOURCE)


def set_bounds(
    scene: Scene, lo: Sequence[float] | np.ndarray, hi: Sequence[float] | np.ndarray
) -> Scene:
    """``scene`` in the room ``lo .. hi`` [m]. Refused when min is not below max, when the start,
    the end, a task or an obstacle's centre falls outside (the scene file's rules), or when an
    obstacle's whole box would reach out of the new room further than it did out of the old one
    (``room.check_in_room``)."""
    d = scene_to_dict(scene)
    d["bounds"] = {"min": _vec3(lo, "the room's min"), "max": _vec3(hi, "the room's max")}
    new = parse_scene(d, EDIT_SOURCE)
    for o in new.obstacles:
        new = room.check_in_room(scene, new, o.name, "center", EDIT_SOURCE)
    return new
