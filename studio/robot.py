"""The robot at one time of a plan, as world-frame geometry to draw (z-up, metres).

- Quadcopter body: at the base position with the differential-flatness attitude ``R_B`` of the
  base acceleration and yaw (``planner_core.frames.flatness_attitude``).
- Delta arm: joint angles from the plan's samples, or from the exact IK
  (``DEFAULT_ARM.ik_body_many``) of the end-effector expressed in the body frame,
  ``p_E^B = R_B^T (p_E - p_B)``. The links are drawn from the joint angles: shoulder
  ``r_F u_i``, elbow ``(r_F + l_U cos q_i) u_i + l_U sin q_i e_z``, platform joint
  ``p_M + r_M u_i`` with ``p_M = p_E - l_g e_z`` (all in the arm frame D, z down).
- Collision model (``collision_model``), the one ``planner_core.verify`` checks at that sample:
  outside every near-task window ``[t_approach, t_depart]`` the sphere of radius ``r_S`` about the
  base; inside, the rotor disk (a cylinder of radius ``r_S`` and thickness ``rotor_thickness``
  centred on the base, its axis the thrust direction ``r3 = R_B e_z``) and the shape polyhedron
  (paper Sec. V-C): the hull of a horizontal triangle of radius ``r_S`` around the base and a
  triangle of radius ``l_C``, ``l_C`` below the end-effector, both turned by the task's yaw.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from planner_core.collision import shape_vertices
from planner_core.delta import DEFAULT_ARM
from planner_core.frames import flatness_attitude
from planner_core.plan import Plan

from .timeline import model_at, near_task_at, phase_at, sample_index

_E_Z = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class RobotPose:
    t: float
    phase: str
    position: np.ndarray  # base [m]
    R: np.ndarray  # body to world (3, 3)
    yaw: float  # [rad]
    ee: np.ndarray  # end-effector (gripper tip) [m]
    ee_known: bool  # False when the plan has no end-effector trajectory (drawn at the rest point)
    ik_ok: bool
    upper_links: np.ndarray  # (3, 2, 3) shoulder -> elbow
    lower_links: np.ndarray  # (6, 2, 3) elbow -> platform joint, two bars per parallelogram
    platform: np.ndarray  # (3, 2, 3) triangle edges of the moving platform
    gripper: np.ndarray  # (k, 2, 3) gripper jaws
    base_plate: np.ndarray  # (3, 2, 3) triangle edges of the fixed base
    rotor_radius: float  # r_S [m]


@dataclass(frozen=True)
class CollisionModel:
    """The robot as the verifier checks it at the sample ``t`` [s]: ``kind`` "sphere" (flying) or
    "shape" (near task ``task``: rotor disk and shape polyhedron)."""

    t: float
    kind: str
    task: int | None  # the task index of the near-task window, None while flying
    center: np.ndarray  # base [m]: the sphere's and the rotor disk's centre
    R: np.ndarray  # body to world (3, 3); its third column is the rotor disk's axis
    radius: float  # r_S [m]
    thickness: float  # of the rotor disk [m]
    shape_vertices: np.ndarray | None  # (6, 3) near a task
    shape_faces: np.ndarray | None  # (8, 3) triangles, outward

    @property
    def axis(self) -> np.ndarray:
        """The rotor disk's axis, the thrust direction r3 (unit)."""
        return self.R[:, 2]


def _chain_dirs(arm) -> np.ndarray:
    """Outward unit vectors u_i (3, 3) of the chains in D, read off ``arm.elbows`` at q = 0."""
    h = arm.elbows(np.zeros((1, 3)))[0]
    return h / np.linalg.norm(h, axis=1, keepdims=True)


def rest_point_body(plan: Plan, arm=DEFAULT_ARM) -> np.ndarray:
    """Where the end-effector sits while flying when the plan says nothing: the top centre of
    the revised workspace box (body frame) or, without it, the arm's mid-range pose."""
    if getattr(plan, "w_min", None) is not None and plan.w_max is not None:
        c = 0.5 * (np.asarray(plan.w_min) + np.asarray(plan.w_max))
        return np.array([c[0], c[1], float(plan.w_max[2])])
    q = np.full((1, 3), 0.5 * (arm.q_min + arm.q_max))
    p, ok = arm.fk_body_many(q)
    return p[0] if ok[0] else np.array([0.0, 0.0, -0.4])


def shape_polyhedron(
    p_B: np.ndarray, p_E: np.ndarray, yaw: float, r_S: float, l_C: float
) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (6, 3) and outward faces (8, 3) of the shape polyhedron: the planner's vertices
    (``collision.shape_vertices``), with faces for drawing."""
    v = shape_vertices(np.asarray(p_B, float), np.asarray(p_E, float), yaw, r_S, l_C)[0]
    faces = np.array(
        [[0, 1, 2], [3, 5, 4], [0, 3, 4], [0, 4, 1], [1, 4, 5], [1, 5, 2], [2, 5, 3], [2, 3, 0]]
    )
    centre = v.mean(axis=0)
    p0, p1, p2 = v[faces[:, 0]], v[faces[:, 1]], v[faces[:, 2]]
    inward = np.einsum("ij,ij->i", np.cross(p1 - p0, p2 - p0), (p0 + p1 + p2) / 3.0 - centre) < 0
    faces[inward] = faces[inward][:, [0, 2, 1]]
    return v, faces


def _state(plan: Plan, t: float, arm=DEFAULT_ARM):
    """``(t, i, p_B, R, yaw, ee, ee_known)`` at time ``t`` [s] of ``plan`` (``i`` the sample drawn,
    or None), or None when the plan has no base trajectory."""
    i = sample_index(plan, t)
    g = float(getattr(plan.params, "gravity", 9.81))
    base = getattr(plan, "base", None)
    if i is not None:
        s = plan.samples
        assert s is not None  # a sample index comes from the samples
        p_B = np.asarray(s.base_position[i], float)
        a_B = np.asarray(s.base_acceleration[i], float)
        yaw = float(s.base_yaw[i])
        t = float(min(max(t, 0.0), s.t[-1]))
    elif base is not None:
        t = float(min(max(t, 0.0), base.t_end))
        p_B = np.asarray(base.evaluate(np.array([t]))[0], float)
        a_B = np.asarray(base.evaluate(np.array([t]), 2)[0], float)
        yaw = 0.0
    else:
        return None
    R = flatness_attitude(a_B[None], np.array([yaw]), g)[0]
    if not np.all(np.isfinite(R)):
        R = np.eye(3)
    ee = None
    if i is not None and plan.samples is not None and plan.samples.ee_position is not None:
        ee = np.asarray(plan.samples.ee_position[i], float)
        if not np.all(np.isfinite(ee)):
            ee = None
    ee_known = ee is not None
    if ee is None:
        ee = p_B + R @ rest_point_body(plan, arm)
    return t, i, p_B, R, yaw, ee, ee_known


def collision_model(plan: Plan | None, t: float) -> CollisionModel | None:
    """The verifier's model of the robot at the sample drawn at ``t`` [s] (see the module
    docstring); None when the plan has no base trajectory. Without end-effector samples the
    polyhedron's lower triangle hangs at the arm's rest point (a drawing aid)."""
    if plan is None:
        return None
    st = _state(plan, t)
    if st is None:
        return None
    t, i, p_B, R, yaw, ee, _ = st
    params = plan.params
    r_S = float(getattr(params, "r_S", 0.5))
    thickness = float(getattr(params, "rotor_thickness", 0.10))
    t_model = float(plan.samples.t[i]) if i is not None and plan.samples is not None else t
    if model_at(plan, t) == "sphere":
        return CollisionModel(t_model, "sphere", None, p_B, R, r_S, thickness, None, None)
    m = near_task_at(
        plan, t
    )  # None: near a task by the sample's phase label only (the base's yaw then)
    yaw_shape = float(m.yaw) if m is not None else yaw
    sv, sf = shape_polyhedron(p_B, ee, yaw_shape, r_S, float(getattr(params, "l_C", 0.06)))
    return CollisionModel(
        t_model, "shape", m.index if m is not None else None, p_B, R, r_S, thickness, sv, sf
    )


class _ArmPoints(NamedTuple):
    """The arm's points in the arm frame D [m] (z down): the chains' outward directions ``u``
    (3, 3), shoulders, elbows and platform joints (3, 3) each, the platform centre ``p_M`` and
    the end-effector ``p_E`` (3,)."""

    u: np.ndarray
    shoulders: np.ndarray
    elbows: np.ndarray
    joints: np.ndarray
    platform: np.ndarray
    tip: np.ndarray


def _joint_angles(
    plan: Plan, i: int | None, ee_known: bool, p_E_B: np.ndarray, arm=DEFAULT_ARM
) -> np.ndarray | None:
    """The joint angles [rad] drawn: the plan's sample ``i`` when it has them (and a known
    end-effector), else the exact IK of ``p_E_B`` (the end-effector in the body frame [m]);
    None when it has no solution."""
    s = plan.samples
    if ee_known and i is not None and s is not None and s.joint_angles is not None:
        q = np.asarray(s.joint_angles[i], float)
        if np.all(np.isfinite(q)):
            return q
    Q, ok = arm.ik_body_many(p_E_B[None])
    return Q[0] if ok[0] else None


def _arm_points(arm, q: np.ndarray | None, p_E_B: np.ndarray) -> _ArmPoints:
    """The arm's points in D from the joint angles ``q`` (the module docstring's formulas); with
    no angles (``q`` None) the elbows sit halfway to the joints: the arm drawn straight down to
    the point it cannot reach."""
    u = _chain_dirs(arm)
    shoulders = arm.r_F * u
    p_E_D = arm.to_arm(p_E_B[None])[0]
    if q is not None:
        elbows = (arm.r_F + arm.l_U * np.cos(q))[:, None] * u + (arm.l_U * np.sin(q))[
            :, None
        ] * _E_Z
    else:
        elbows = shoulders + 0.5 * (p_E_D - arm.l_g * _E_Z + arm.r_M * u - shoulders)
    platform = p_E_D - arm.l_g * _E_Z
    return _ArmPoints(u, shoulders, elbows, platform + arm.r_M * u, platform, p_E_D)


def _edges(P: np.ndarray) -> np.ndarray:
    """The closed polygon through the points ``P`` (k, 3) as k segments (k, 2, 3)."""
    return np.stack([P, np.roll(P, -1, axis=0)], axis=1)


def _gripper(
    plan: Plan, t: float, phase: str, M: np.ndarray, tip: np.ndarray, side: np.ndarray
) -> np.ndarray:
    """The gripper's segments (4, 2, 3) [m, world] from the platform centre ``M`` to the ``tip``:
    its axis, two jaws ``jaw`` either side along ``side`` (the body's x axis) and the bar across;
    closed while gripping or holding the object."""
    closed = phase == "gripping" or _holding(plan, t)
    jaw = 0.012 if closed else 0.035
    return np.array(
        [
            [M, tip],
            [M + jaw * side, tip + jaw * side],
            [M - jaw * side, tip - jaw * side],
            [M + jaw * side, M - jaw * side],
        ]
    )


def robot_pose(plan: Plan | None, t: float, arm=DEFAULT_ARM) -> RobotPose | None:
    """The robot at time ``t`` [s] of ``plan``; None when the plan has no base trajectory."""
    if plan is None:
        return None
    st = _state(plan, t, arm)
    if st is None:
        return None
    t, i, p_B, R, yaw, ee, ee_known = st
    p_E_B = R.T @ (ee - p_B)
    q = _joint_angles(plan, i, ee_known, p_E_B, arm)
    a = _arm_points(arm, q, p_E_B)

    def world(p_D: np.ndarray) -> np.ndarray:
        return p_B + arm.to_body(np.atleast_2d(p_D)) @ R.T

    S, J = world(a.shoulders), world(a.joints)
    # parallelogram: two bars, offset across the chain's plane
    perp = np.cross(_E_Z, a.u) * 0.018
    lower = np.concatenate(
        [
            np.stack([world(a.elbows + perp), world(a.joints + perp)], axis=1),
            np.stack([world(a.elbows - perp), world(a.joints - perp)], axis=1),
        ]
    )
    phase = phase_at(plan, t)
    M, tip = world(a.platform[None])[0], world(a.tip[None])[0]
    return RobotPose(
        t=t,
        phase=phase,
        position=p_B,
        R=R,
        yaw=yaw,
        ee=ee,
        ee_known=ee_known,
        ik_ok=q is not None,
        upper_links=np.stack([S, world(a.elbows)], axis=1),
        lower_links=lower,
        platform=_edges(J),
        gripper=_gripper(plan, t, phase, M, tip, R[:, 0]),
        base_plate=_edges(S),
        rotor_radius=float(getattr(plan.params, "r_S", 0.5)),
    )


def _holding(plan: Plan, t: float) -> bool:
    """Whether the gripper holds the object at ``t``: after a pick's grip and before the next
    place."""
    holding = False
    for m in sorted(getattr(plan, "manipulations", ()), key=lambda m: m.t_G):
        if t >= m.t_G + m.t_grip:
            holding = m.kind == "pick"
    return holding


def rotation_to_wxyz(R: np.ndarray) -> np.ndarray:
    """Quaternion ``wxyz`` of a rotation matrix (Shepperd's method)."""
    R = np.asarray(R, float)
    tr = np.trace(R)
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
    wxyz = np.array(q)
    return wxyz / np.linalg.norm(wxyz)
