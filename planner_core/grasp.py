"""Feasible grasping position (paper Sec. IV-A, eq. pid1), z-up.

With the base at yaw ``psi_O`` and level, the end-effector sits at the centre of the revised
workspace when the base is at ``p_Bf = p_O - 0.5 R_psi (w_min + w_max)``. Near a task the robot is
its real shape (``approach.py``); if the shape polyhedron meets an obstacle at the grasp pose itself
no arm motion can avoid it, and the plan says which obstacle (READING-NOTES 12).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import PlanningError, point_words
from .frames import yaw_matrix
from .grid import box_arrays, box_distances
from .scene import Obstacle, Scene

if TYPE_CHECKING:
    from .params import Params

NEAR_MARGIN = 1e-3
"""Growth [m] of the shape polyhedron's bounding box when picking the boxes GJK looks at."""


def grasp_base_position(
    p_O: ArrayLike, yaw: float, w_min: ArrayLike, w_max: ArrayLike
) -> NDArray[np.float64]:
    """``p_Bf`` [m] for an object at ``p_O`` [m] grasped at yaw ``yaw`` [rad]."""
    p_Bf: NDArray[np.float64] = np.asarray(p_O, float) - 0.5 * yaw_matrix(yaw) @ (
        np.asarray(w_min) + np.asarray(w_max)
    )
    return p_Bf


def box_distance(p: ArrayLike, ob: Obstacle) -> float:
    """Euclidean distance [m] from point ``p`` to the (yawed) box ``ob``; negative depth inside."""
    c, s = np.cos(ob.yaw), np.sin(ob.yaw)
    d = np.asarray(p, float) - np.asarray(ob.center)
    local = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]])
    half = 0.5 * np.asarray(ob.size)
    q = np.abs(local) - half
    outside = np.linalg.norm(np.maximum(q, 0.0))
    return float(outside if outside > 0 else np.max(q))


def check_grasp_clearance(
    scene: Scene,
    task_index: int,
    p_G: NDArray[np.float64],
    params: Params,
    yaw: float | None = None,
) -> tuple[str, ...]:
    """Fail clearly when the base grasp position ``p_G`` [m] lies outside the room; return the
    obstacles that the shape polyhedron meets at the grasp pose (base at ``p_G``, EE at the object,
    yaw ``yaw`` [rad], default the task's): no arm motion can avoid those, but the plan goes on so
    that the collision loop reports its best attempt and the views can show it. Whether the robot
    can get there at all (the rotor disk and the retracted arm on the way in) is
    ``approach.find_approach``'s question."""
    from .collision import ObstacleSet, colliding, shape_vertices

    task = scene.tasks[task_index]
    yaw = task.yaw if yaw is None else yaw
    what = f"the {task.kind} at {point_words(task.position)} (task {task_index})"
    lo, hi = np.asarray(scene.bounds.min), np.asarray(scene.bounds.max)
    if np.any(p_G < lo) or np.any(p_G > hi):
        out = float(np.max(np.maximum(lo - p_G, p_G - hi)))
        raise PlanningError(
            "grasp",
            f"the base position {point_words(p_G)} for {what} is outside the room "
            f"{point_words(lo)} .. {point_words(hi)} (by {out:.3f} m)",
            task=task_index,
            point=tuple(float(x) for x in p_G),
        )
    obstacles = scene.planning_boxes()  # a mesh as its cover of boxes, each named after it
    if not obstacles:
        return ()
    boxes = box_arrays(obstacles)
    depth = -box_distances(p_G[None], boxes.C, boxes.H, boxes.yaw, signed=True)[0]
    inside = np.flatnonzero(depth >= 0.0)
    if len(inside):
        i = int(inside[0])
        ob = obstacles[i]
        raise PlanningError(
            "grasp",
            f"the base position {point_words(p_G)} for {what} is inside obstacle {ob.name!r} "
            f"({depth[i]:.3f} m deep)",
            obstacle=ob.name,
            task=task_index,
            point=tuple(float(x) for x in p_G),
            details={"depth": float(depth[i])},
        )
    verts = shape_vertices(
        p_G[None], np.asarray(task.position, float)[None], yaw, params.r_S, params.l_C
    )
    # Only the boxes whose bounding box meets the polyhedron's (grown by a millimetre, far beyond
    # GJK's tolerance) can touch it: the others never reach the GJK test.
    lo, hi = verts[0].min(axis=0) - NEAR_MARGIN, verts[0].max(axis=0) + NEAR_MARGIN
    near = np.flatnonzero(np.all((boxes.lo <= hi) & (boxes.hi >= lo), axis=1))
    obs = ObstacleSet(obstacles, [int(i) for i in near])
    hit = colliding(verts, obs)[0]
    return tuple(
        dict.fromkeys(n for n, h in zip(obs.names, hit) if h)
    )  # a mesh's boxes: its name once
