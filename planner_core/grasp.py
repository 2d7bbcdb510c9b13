"""Feasible grasping position (paper Sec. IV-A, eq. pid1), z-up.

With the base at yaw ``psi_O`` and level, the end-effector sits at the centre of the revised
workspace when the base is at ``p_Bf = p_O - 0.5 R_psi (w_min + w_max)``. While flying the robot is a
sphere of radius ``r_S`` about the base; if that sphere already meets an obstacle at ``p_Bf`` the task
is infeasible for this method (READING-NOTES 12), and we say which obstacle and by how much.
"""

from __future__ import annotations

import numpy as np

from .errors import PlanningError
from .scene import Obstacle, Scene
from .frames import yaw_matrix


def grasp_base_position(p_O: np.ndarray, yaw: float, w_min: np.ndarray, w_max: np.ndarray) -> np.ndarray:
    """``p_Bf`` [m] for an object at ``p_O`` [m] grasped at yaw ``yaw`` [rad]."""
    return np.asarray(p_O, float) - 0.5 * yaw_matrix(yaw) @ (np.asarray(w_min) + np.asarray(w_max))


def box_distance(p: np.ndarray, ob: Obstacle) -> float:
    """Euclidean distance [m] from point ``p`` to the (yawed) box ``ob``; negative depth inside."""
    c, s = np.cos(ob.yaw), np.sin(ob.yaw)
    d = np.asarray(p, float) - np.asarray(ob.center)
    local = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]])
    half = 0.5 * np.asarray(ob.size)
    q = np.abs(local) - half
    outside = np.linalg.norm(np.maximum(q, 0.0))
    return float(outside if outside > 0 else np.max(q))


def entry_point(p_Bf: np.ndarray, yaw: float, w_min: np.ndarray, w_max: np.ndarray, offset) -> np.ndarray:
    """Where the moving stage ends for a task: ``p_Bf + R_psi (offset * h)``, ``h = (w_max - w_min) / 2``
    the half extents of the manipulation polyhedron (the base positions from which the object lies
    in W_R form a box of those half extents around ``p_Bf``, turned by the yaw). The base stays
    sphere-safe until here; below, the shape polyhedron is what must be free. An offset with
    positive z (from above) leaves the EE a shorter way to the object."""
    h = 0.5 * (np.asarray(w_max, float) - np.asarray(w_min, float))
    return np.asarray(p_Bf, float) + yaw_matrix(yaw) @ (np.asarray(offset, float) * h)


def check_grasp_clearance(scene: Scene, task_index: int, p_Bf: np.ndarray, p_in: np.ndarray, params,
                          margin: float = 0.0) -> tuple[str, ...]:
    """Fail clearly when the base cannot get to the task:

    - ``p_Bf`` or the entry point ``p_in`` outside the room;
    - the flying sphere (radius ``r_S`` plus the corridor's sampling ``margin`` [m]) at ``p_in``
      meets an obstacle (READING-NOTES 12).

    Returns the obstacles that the shape polyhedron meets at the grasp pose (base at ``p_Bf``, EE at
    the object): no arm motion can avoid those, but the plan goes on so that the collision loop
    reports its best attempt and the views can show it.
    """
    from .collision import ObstacleSet, colliding, shape_vertices

    task = scene.tasks[task_index]
    what = f"the {task.kind} at {_fmt(task.position)} (task {task_index})"
    lo, hi = np.asarray(scene.bounds.min), np.asarray(scene.bounds.max)
    for name, p in (("base position", p_Bf), ("entry point", p_in)):
        if np.any(p < lo) or np.any(p > hi):
            raise PlanningError("grasp", f"the {name} {_fmt(p)} for {what} is outside the room bounds",
                                task=task_index, point=tuple(float(x) for x in p))
    r_S = params.r_S
    for ob in scene.obstacles:
        d = box_distance(p_in, ob)
        if d < r_S + margin:
            inside = "is inside" if d <= 0 else f"is {d:.3f} m from"
            raise PlanningError(
                "grasp",
                f"the entry point {_fmt(p_in)} above {what} {inside} obstacle {ob.name!r}; the flying robot "
                f"(a sphere of radius {r_S:.2f} m, plus {margin:.3f} m corridor margin) overlaps it by "
                f"{r_S + margin - d:.3f} m",
                obstacle=ob.name, task=task_index, point=tuple(float(x) for x in p_in))
    if not scene.obstacles:
        return ()
    obs = ObstacleSet(scene.obstacles, list(range(len(scene.obstacles))))
    verts = shape_vertices(p_Bf[None], np.asarray(task.position, float)[None], task.yaw, r_S, params.l_C)
    hit = colliding(verts, obs)[0]
    return tuple(n for n, h in zip(obs.names, hit) if h)


def _fmt(p) -> str:
    return "[" + ", ".join(f"{float(x):.2f}" for x in p) + "]"
