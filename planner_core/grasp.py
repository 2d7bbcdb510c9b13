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


def check_grasp_clearance(scene: Scene, task_index: int, p_Bf: np.ndarray, r_S: float, margin: float = 0.0) -> None:
    """Fail clearly when the flying sphere (radius ``r_S`` plus the corridor's sampling ``margin``
    [m]) at ``p_Bf`` meets an obstacle, or when ``p_Bf`` leaves the room."""
    task = scene.tasks[task_index]
    what = f"the {task.kind} at {_fmt(task.position)} (task {task_index})"
    lo, hi = np.asarray(scene.bounds.min), np.asarray(scene.bounds.max)
    if np.any(p_Bf < lo) or np.any(p_Bf > hi):
        raise PlanningError("grasp", f"the base position {_fmt(p_Bf)} for {what} is outside the room bounds",
                            task=task_index, point=tuple(p_Bf))
    for ob in scene.obstacles:
        d = box_distance(p_Bf, ob)
        if d < r_S + margin:
            inside = "is inside" if d <= 0 else f"is {d:.3f} m from"
            raise PlanningError(
                "grasp",
                f"the base position {_fmt(p_Bf)} for {what} {inside} obstacle {ob.name!r}; the flying robot "
                f"(a sphere of radius {r_S:.2f} m, plus {margin:.3f} m corridor margin) overlaps it by "
                f"{r_S + margin - d:.3f} m",
                obstacle=ob.name, task=task_index, point=tuple(p_Bf))


def _fmt(p) -> str:
    return "[" + ", ".join(f"{float(x):.2f}" for x in p) + "]"
