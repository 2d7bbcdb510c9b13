"""The independent verifier (planner_core.verify).

A synthetic plan written out by hand: the base flies a straight line (quintic, rest to rest, one
Bezier segment of degree 5, then a hold) from the scene's start to the grasp position, hovers, the
end-effector reaches straight down to the object (quintic), holds it for ``t_grip``, retracts, and
the base hovers on where the scene ends. While flying the end-effector is at the top point in the
yaw frame (``p_B + R_psi p_top``). This valid plan passes every check; each test then breaks it in
one way and asserts that exactly the matching checks fail (a stated value changed alone also
disagrees with the sampled positions: ``base_derivatives`` or ``ee_derivatives`` fail with it).
Its manipulation is an old-style object (no ``t_approach``, ``t_depart``): the robot is its real
shape over ``[t_B, t_retracted]`` only; ``near_task`` widens that window as the pipeline's plans do.
"""

from __future__ import annotations

import ast
import copy
import itertools
import json
import math
from pathlib import Path
from types import SimpleNamespace as NS

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull
from test_verify_disk import disk_distance, reference_distance

import planner_core.verify as verify_mod
from planner_core.delta import DEFAULT_ARM
from planner_core.params import Params
from planner_core.scene import Scene
from planner_core.verify import CHECK_NAMES, flatness_attitude, point_box_signed_distance, verify
from planner_core.verify import HOLD_SPEED_TOL as HOLD_SPEED
from planner_core.workspace import compute_revised_workspace

PARAMS = Params()
WS = compute_revised_workspace()
W_MIN, W_MAX = np.array(WS.w_min, float), np.array(WS.w_max, float)
CENTRE = 0.5 * (W_MIN + W_MAX)
TOP = np.array([CENTRE[0], CENTRE[1], W_MAX[2] - 0.03])  # retracted end-effector, yaw frame [m]
OBJ_BODY = np.array([CENTRE[0], CENTRE[1], W_MIN[2] + 0.01])  # object in the yaw frame at the grasp
YAW = 0.4  # task yaw [rad]
P_O = np.array([1.0, 0.5, 1.0])
DT = 0.01
T_REACH = 1.0
CRATE_GAP = 0.05
T_GRIP = PARAMS.t_grip


def rot_z(psi: float) -> np.ndarray:
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


R_PSI = rot_z(YAW)
P_BF = P_O - R_PSI @ OBJ_BODY  # base position at the grasp
START = P_BF + np.array([-2.0, -1.0, 0.3])
CRATE_DIR = R_PSI @ np.array([math.cos(math.pi / 3), math.sin(math.pi / 3), 0.0])


def attitude(a: np.ndarray, yaw: float, g: float = PARAMS.gravity) -> np.ndarray:
    """R_B by differential flatness, written out again for the test data."""
    r3 = a + np.array([0.0, 0.0, g])
    r3 = r3 / np.linalg.norm(r3)
    r2 = np.cross(r3, [math.cos(yaw), math.sin(yaw), 0.0])
    r2 /= np.linalg.norm(r2)
    return np.column_stack([np.cross(r2, r3), r2, r3])


def quintic(tau: float) -> tuple[float, float, float]:
    """Rest-to-rest profile s, ds/dtau, d2s/dtau2 on [0, 1]."""
    tau = min(max(tau, 0.0), 1.0)
    return (
        10 * tau**3 - 15 * tau**4 + 6 * tau**5,
        30 * tau**2 - 60 * tau**3 + 30 * tau**4,
        60 * tau - 180 * tau**2 + 120 * tau**3,
    )


def scene_with(
    *extra: dict, start: np.ndarray = START, end: np.ndarray = P_BF, fixtures: bool = True
) -> Scene:
    """The fixture's scene: one pick at ``P_O`` (yaw ``YAW``), from ``start`` to ``end``, among a
    pillar and a crate (unless not ``fixtures``) and the ``extra`` boxes."""
    obstacles = [
        # far from everything, turned 30 deg
        {
            "name": "pillar",
            "center": list(P_BF + [0.3, 1.6, -0.5]),
            "size": [0.3, 0.3, 2.0],
            "yaw_deg": 30.0,
        },
        # level with the hovering base at the grasp, 60 deg off the task's x axis (between two rotor
        # vertices), a face turned towards the base: the sphere clears it by CRATE_GAP
        {
            "name": "crate",
            "center": list(P_BF + (PARAMS.r_S + CRATE_GAP + 0.1) * CRATE_DIR),
            "size": [0.2, 0.2, 0.2],
            "yaw_deg": math.degrees(YAW) + 60.0,
        },
        *extra,
    ][0 if fixtures else 2 :]
    return Scene.model_validate(
        {
            "bounds": {"min": [-5.0, -5.0, 0.0], "max": [5.0, 5.0, 4.0]},
            "start": list(start),
            "end": list(end),
            "obstacles": obstacles,
            "tasks": [{"kind": "pick", "position": list(P_O), "yaw_deg": math.degrees(YAW)}],
        }
    )


def bump(gap: float) -> dict:
    """A box right under the open gripper at the grasp, ``gap`` [m] below its lower vertices."""
    top = P_O[2] - PARAMS.l_C - gap
    return {"name": "bump", "center": [P_O[0], P_O[1], top - 0.1], "size": [0.2, 0.2, 0.2]}


def box_span(lo, hi, t0, t1, kind):
    A = np.vstack([np.eye(3), -np.eye(3)])
    return NS(
        A=A,
        b=np.concatenate([np.asarray(hi, float), -np.asarray(lo, float)]),
        t_start=t0,
        t_end=t1,
        kind=kind,
    )


def build(t_fly: float = 8.0, t_after: float = 0.4, start: np.ndarray = START) -> NS:
    """The valid plan: samples, manipulations, corridor (plain namespaces)."""
    t_B = t_fly
    t_G = t_B + T_REACH
    t_open = t_G + T_GRIP
    t_ret = t_open + T_REACH
    t_end = t_ret + t_after
    t = np.arange(int(round(t_end / DT)) + 1) * DT
    m = len(t)
    pB, vB, aB = np.zeros((m, 3)), np.zeros((m, 3)), np.zeros((m, 3))
    pE, vE, aE = np.zeros((m, 3)), np.zeros((m, 3)), np.zeros((m, 3))
    phase = []
    D = P_BF - start
    down = OBJ_BODY - TOP
    for k, tk in enumerate(t):
        if tk < t_B:
            s, ds, dds = quintic(tk / t_fly)
            pB[k], vB[k], aB[k] = start + s * D, ds / t_fly * D, dds / t_fly**2 * D
        else:
            pB[k] = P_BF
        if tk < t_B - 1e-9 or tk > t_ret + 1e-9:
            phase.append("flying")
            pE[k] = pB[k] + R_PSI @ TOP
            vE[k], aE[k] = vB[k], aB[k]
        elif tk < t_G - 1e-9:
            phase.append("reaching")
            s, ds, dds = quintic((tk - t_B) / T_REACH)
            pE[k] = P_BF + R_PSI @ (TOP + s * down)
            vE[k] = R_PSI @ down * ds / T_REACH
            aE[k] = R_PSI @ down * dds / T_REACH**2
        elif tk <= t_open + 1e-9:
            phase.append("gripping")
            pE[k] = P_O
        else:
            phase.append("retracting")
            s, ds, dds = quintic((tk - t_open) / T_REACH)
            pE[k] = P_BF + R_PSI @ (OBJ_BODY - s * down)
            vE[k] = -R_PSI @ down * ds / T_REACH
            aE[k] = -R_PSI @ down * dds / T_REACH**2
    samples = NS(
        dt=DT,
        t=t,
        base_position=pB,
        base_velocity=vB,
        base_acceleration=aB,
        base_yaw=np.full(m, YAW),
        ee_position=pE,
        ee_velocity=vE,
        ee_acceleration=aE,
        phase=tuple(phase),
    )
    manip = NS(
        index=0,
        kind="pick",
        position=P_O.copy(),
        yaw=YAW,
        t_B=t_B,
        t_G=t_G,
        t_grip=T_GRIP,
        t_retracted=t_ret,
    )
    lo, hi = np.minimum(start, P_BF) - 0.3, np.maximum(start, P_BF) + 0.3
    corridor = [
        box_span(lo, hi, 0.0, t_B, "moving"),
        box_span(P_BF - 0.05, P_BF + 0.05, t_B, t_ret, "manipulation"),
        box_span(P_BF - 0.3, P_BF + 0.3, t_ret, t_end, "moving"),
    ]
    # The base's own curve: the quintic is the degree-5 Bezier with control points 0, 0, 0, 1, 1, 1
    # along the way, then a hold.
    ctrl = np.stack([start + np.outer([0.0, 0.0, 0.0, 1.0, 1.0, 1.0], D), np.tile(P_BF, (6, 1))])
    curve = NS(knots=np.array([0.0, t_fly, t[-1]]), ctrl=ctrl)
    return NS(
        samples=samples,
        manipulations=[manip],
        corridor=corridor,
        scene=scene_with(start=start),
        base_trajectory=curve,
    )


def near_task(plan: NS, before: float, after: float) -> NS:
    """Give the manipulation a near-task window ``[t_B - before, t_retracted + after]`` and label
    its samples "approaching" and "departing", as the pipeline does."""
    m = plan.manipulations[0]
    m.t_approach, m.t_depart = m.t_B - before, m.t_retracted + after
    plan.samples.phase = tuple(
        "approaching"
        if m.t_approach - 1e-9 <= t < m.t_B - 1e-9
        else "departing"
        if m.t_retracted + 1e-9 < t <= m.t_depart + 1e-9
        else ph
        for t, ph in zip(plan.samples.t, plan.samples.phase)
    )
    return plan


def displace(plan: NS, t0: float, t1: float, offset, base: bool = True, ee: bool = True) -> NS:
    """Move the base and (or) the end-effector by ``offset * b(s)``, ``b = 256 f^4``,
    ``f = s (1 - s)`` over ``s = (t - t0) / (t1 - t0)`` in [0, 1] (a smooth bump, 1 at its
    middle, its jerk 0 at both ends; peak speed 3.8 |offset| / T, peak acceleration
    32 |offset| / T^2), their stated velocities and accelerations with it: an edit every
    difference agrees with. The base's curve is dropped (the samples alone are the plan)."""
    s = plan.samples
    T = t1 - t0
    u = np.clip((s.t - t0) / T, 0.0, 1.0)
    f, df = u * (1.0 - u), 1.0 - 2.0 * u
    b = 256.0 * f**4
    db = 1024.0 * f**3 * df / T
    ddb = 1024.0 * f**2 * (3.0 * df**2 - 2.0 * f) / T**2
    offset = np.asarray(offset, float)
    for name, on in (("base", base), ("ee", ee)):
        if on:
            for key, f in (("position", b), ("velocity", db), ("acceleration", ddb)):
                getattr(s, f"{name}_{key}")[:] += f[:, None] * offset
    plan.base_trajectory = None
    return plan


def run(plan: NS) -> dict:
    return verify(
        plan.scene,
        PARAMS,
        W_MIN,
        W_MAX,
        plan.samples,
        plan.manipulations,
        plan.corridor,
        base_trajectory=plan.base_trajectory,
    )


def failing(report: dict) -> set[str]:
    return {name for name, c in report["checks"].items() if not c["ok"]}


def k_at(plan: NS, t: float) -> int:
    return int(np.argmin(np.abs(plan.samples.t - t)))


@pytest.fixture
def plan() -> NS:
    return copy.deepcopy(VALID)


VALID = build()


# ---------------------------------------------------------------------------- valid case
def test_valid_plan_passes_every_check():
    report = run(VALID)
    assert tuple(report["checks"]) == CHECK_NAMES
    assert failing(report) == set(), {
        k: v["detail"] for k, v in report["checks"].items() if not v["ok"]
    }
    assert report["ok"] is True
    for c in report["checks"].values():
        assert set(c) == {"ok", "worst", "at_t", "detail"} and isinstance(c["detail"], str)
    json.dumps(report, allow_nan=False)  # goes into the plan file as is


def test_workspace_of_the_fixture_is_reachable():
    """The fixture's EE targets (the top point and the object) lie in the verified revised
    workspace."""
    assert WS.verified
    assert np.all(DEFAULT_ARM.ik_body_many(np.array([TOP, OBJ_BODY]))[1])


def test_min_clearance_is_exact_for_the_sphere():
    """The hovering sphere (flying, after the retract) faces the crate CRATE_GAP away, and so does
    the level rotor disk at the same base while manipulating; the polyhedron stays farther (its
    rotor vertices are 60 deg off that direction)."""
    report = run(VALID)
    assert report["min_clearance_m"] == pytest.approx(CRATE_GAP, abs=1e-9)
    by_phase = report["min_clearance_by_phase"]
    assert by_phase["flying"] == pytest.approx(CRATE_GAP, abs=1e-9)
    assert by_phase["near_task"] == pytest.approx(CRATE_GAP, abs=1e-9)
    detail = report["checks"]["collision"]["detail"]
    assert "crate" in detail and ("(sphere)" in detail or "(rotor disk)" in detail)


def test_min_clearance_is_exact_for_the_polyhedron(plan):
    """A box 1 cm under the open gripper: the smallest clearance is the polyhedron's 1 cm, while
    gripping (computed by fcl, not a prefilter bound)."""
    plan.scene = scene_with(bump(0.01))
    report = run(plan)
    assert failing(report) == set()
    assert report["min_clearance_m"] == pytest.approx(0.01, abs=1e-6)
    c = report["checks"]["collision"]
    assert "bump" in c["detail"] and "polyhedron" in c["detail"]
    m = plan.manipulations[0]
    assert m.t_G - 1e-9 <= c["at_t"] <= m.t_G + m.t_grip + 1e-9


def grip_only(plan: NS) -> NS:
    """The plan cut to the grip window, where the shape polyhedron stays put; the reach and the
    retract shrink to instants so that every window keeps its samples."""
    m = plan.manipulations[0]
    s = plan.samples
    keep = (s.t >= m.t_G - 1e-9) & (s.t <= m.t_G + m.t_grip + 1e-9)
    for name in (
        "t",
        "base_position",
        "base_velocity",
        "base_acceleration",
        "base_yaw",
        "ee_position",
        "ee_velocity",
        "ee_acceleration",
    ):
        setattr(s, name, getattr(s, name)[keep])
    s.phase = tuple(p for p, k in zip(s.phase, keep) if k)
    m.t_B, m.t_retracted = m.t_G, m.t_G + m.t_grip
    plan.base_trajectory = None  # (the curve spans the whole plan)
    return plan


def grip_polyhedron() -> np.ndarray:
    """The shape polyhedron while gripping, by hand: upper vertices about the base, lower about the
    EE."""
    ang = YAW + 2.0 * np.pi * np.arange(3) / 3.0
    ring = np.stack([np.cos(ang), np.sin(ang), np.zeros(3)], axis=1)
    return np.vstack([P_BF + PARAMS.r_S * ring, P_O + PARAMS.l_C * ring + [0.0, 0.0, -PARAMS.l_C]])


def test_clearance_to_a_side_face_is_exact(plan):
    """A box whose corner lies 3 cm off the middle of a side face, on its outward normal, the box
    behind the corner: the face's plane separates them, so the distance is 3 cm exactly although
    every vertex is farther (fcl's value between the numpy bounds)."""
    plan = grip_only(plan)
    V = grip_polyhedron()
    F = V[[0, 1, 4, 3]].mean(axis=0)  # the side face through upper 0, 1 and lower 1, 0
    n = np.cross(V[3] - V[0], V[1] - V[0])
    n /= np.linalg.norm(n)
    assert n @ (F - V.mean(axis=0)) > 0.0
    yaw_box, h = 0.3, 0.05
    axes = rot_z(yaw_box).T  # rows: the box's axes
    centre = F + 0.03 * n + sum(h * np.sign(n @ e) * e for e in axes)
    plan.scene = scene_with(
        {
            "name": "corner",
            "center": list(centre),
            "size": [2 * h] * 3,
            "yaw_deg": math.degrees(yaw_box),
        },
        start=P_BF,
    )
    report = run(plan)
    assert failing(report) == set()
    assert report["min_clearance_m"] == pytest.approx(0.03, abs=1e-6)
    assert "'corner'" in report["checks"]["collision"]["detail"]
    assert point_box_signed_distance(V, centre, [h] * 3, yaw_box).min() > 0.05


def test_clearance_from_an_edge_to_a_corner_is_exact(plan):
    """A box corner 3 cm off the middle of a gripper-triangle edge, along a direction between the
    bottom and the side normal: no vertex and no separating axis gives the distance, only fcl does.
    (A rotor-triangle edge lies inside the rotor disk, which would be nearer.)"""
    plan = grip_only(plan)
    V = grip_polyhedron()
    side = np.cross(V[3] - V[0], V[1] - V[0])  # the side face through upper 0, 1 and lower 1, 0
    u = side / np.linalg.norm(side) + [0.0, 0.0, -1.0]
    u /= np.linalg.norm(u)
    yaw_box, h = -0.7, 0.05
    centre = 0.5 * (V[3] + V[4]) + 0.03 * u + sum(h * np.sign(u @ e) * e for e in rot_z(yaw_box).T)
    plan.scene = scene_with(
        {
            "name": "corner",
            "center": list(centre),
            "size": [2 * h] * 3,
            "yaw_deg": math.degrees(yaw_box),
        },
        start=P_BF,
    )
    report = run(plan)
    assert failing(report) == set()
    assert report["min_clearance_m"] == pytest.approx(0.03, abs=1e-6)
    detail = report["checks"]["collision"]["detail"]
    assert "'corner'" in detail and "(shape polyhedron)" in detail
    assert int(detail.split("; ")[-1].split()[0]) > 0  # fcl was asked


def test_obstacle_inside_the_polyhedron_without_a_vertex_in_it_fails_collision(plan):
    """A rod across the middle of the arm's polyhedron: no vertex is inside it, no vertex bound
    can see it; the separating-axis bounds and fcl must."""
    plan = grip_only(plan)
    centre = P_BF + R_PSI @ [0.0, 0.0, -0.25]
    plan.scene = scene_with(
        {"name": "rod", "center": list(centre), "size": [0.02, 0.2, 0.02]}, start=P_BF
    )
    assert point_box_signed_distance(grip_polyhedron(), centre, [0.01, 0.1, 0.01], 0.0).min() > 0.1
    report = run(plan)
    assert failing(report) == {"collision"}
    c = report["checks"]["collision"]
    assert "'rod'" in c["detail"] and "polyhedron" in c["detail"] and c["worst"] < -0.1
    # Penetration depth, independently: the origin's distance to the Minkowski difference's
    # boundary.
    corners = np.array(
        [centre + np.array(sg) * [0.01, 0.1, 0.01] for sg in itertools.product((-1, 1), repeat=3)]
    )
    hull = ConvexHull(np.array([v - q for v in grip_polyhedron() for q in corners]))
    assert c["worst"] == pytest.approx(-float((-hull.equations[:, 3]).min()), abs=1e-6)


def test_no_obstacles_gives_no_clearance(plan):
    plan.scene = scene_with(fixtures=False)
    assert not plan.scene.obstacles
    report = run(plan)
    assert report["ok"] and report["min_clearance_m"] is None
    json.dumps(report, allow_nan=False)


# ------------------------------------------------------------------ one break per check
def test_time_gap_fails_sample_step(plan):
    s = plan.samples
    keep = np.ones(len(s.t), bool)
    keep[k_at(plan, 4.0)] = False
    for name in (
        "t",
        "base_position",
        "base_velocity",
        "base_acceleration",
        "base_yaw",
        "ee_position",
        "ee_velocity",
        "ee_acceleration",
    ):
        setattr(s, name, getattr(s, name)[keep])
    s.phase = tuple(p for p, k in zip(s.phase, keep) if k)
    report = run(plan)
    assert failing(report) == {"sample_step"}
    assert report["checks"]["sample_step"]["worst"] == pytest.approx(0.01, abs=1e-9)
    assert report["checks"]["sample_step"]["at_t"] == pytest.approx(3.99)


def test_base_outside_corridor_fails_base_in_corridor(plan):
    displace(plan, 0.0, 6.0, [0.0, 0.0, 0.6])  # the EE moves with it: the same yaw-frame point
    report = run(plan)
    assert failing(report) == {"base_in_corridor"}
    c = report["checks"]["base_in_corridor"]
    assert abs(c["at_t"] - 3.0) < 0.5 and c["worst"] > 0.1


def test_sample_covered_by_no_span_fails_base_in_corridor(plan):
    plan.corridor = plan.corridor[:2]  # the last hover is covered by no span
    report = run(plan)
    assert failing(report) == {"base_in_corridor"}
    assert "covered by no span" in report["checks"]["base_in_corridor"]["detail"]


def test_velocity_spike_fails_base_velocity(plan):
    plan.samples.base_velocity[k_at(plan, 2.0), 0] = (
        0.8  # the stated velocity alone: not the positions'
    )
    report = run(plan)
    assert failing(report) == {"base_velocity", "base_derivatives"}
    c = report["checks"]["base_velocity"]
    assert c["worst"] == pytest.approx(0.8 - PARAMS.base_v_max) and c["at_t"] == pytest.approx(2.0)


def test_acceleration_spike_fails_base_acceleration(plan):
    plan.samples.base_acceleration[k_at(plan, plan.manipulations[0].t_retracted + 0.2), 2] = (
        1.5  # hovering
    )
    report = run(plan)
    assert failing(report) == {"base_acceleration", "base_derivatives"}
    assert report["checks"]["base_acceleration"]["worst"] == pytest.approx(1.5 - PARAMS.base_a_max)


def test_ee_velocity_spike_fails_ee_velocity(plan):
    plan.samples.ee_velocity[k_at(plan, plan.manipulations[0].t_B + 0.2), 1] += 0.7
    report = run(plan)
    assert failing(report) == {"ee_velocity", "ee_derivatives"}


def test_ee_acceleration_spike_fails_ee_acceleration(plan):
    plan.samples.ee_acceleration[k_at(plan, plan.manipulations[0].t_B + 0.2), 0] = 2.5
    report = run(plan)
    assert failing(report) == {"ee_acceleration", "ee_derivatives"}


def test_ee_limits_are_not_applied_while_flying(plan):
    plan.samples.ee_velocity[k_at(plan, 2.0), 0] = (
        0.9  # arm rigid at the top point: base limits rule
    )
    assert failing(run(plan)) == {"ee_derivatives"}  # (the positions disagree with it)


def test_ee_outside_workspace_fails_geometric_feasibility(plan):
    """The workspace box's floor raised by 3 cm: the object, 1 cm above the true floor, is 2 cm
    below it while gripping (and reachable by the arm)."""
    w_min = W_MIN + [0.0, 0.0, 0.03]
    report = verify(
        plan.scene,
        PARAMS,
        w_min,
        W_MAX,
        plan.samples,
        plan.manipulations,
        plan.corridor,
        base_trajectory=plan.base_trajectory,
    )
    assert failing(report) == {"geometric_feasibility"}
    c = report["checks"]["geometric_feasibility"]
    m = plan.manipulations[0]
    assert (
        c["worst"] == pytest.approx(0.02, abs=1e-9)
        and m.t_G - 0.05 <= c["at_t"] <= m.t_G + m.t_grip + 0.05
    )


def test_unreachable_ee_fails_reachability(plan):
    k = k_at(plan, 5.0)  # flying
    close = np.array([0.0, 0.0, -0.15])
    assert not DEFAULT_ARM.ik_body_many(close)[1][0]
    s = plan.samples
    s.ee_position[k] = s.base_position[k] + attitude(s.base_acceleration[k], YAW) @ close
    report = run(plan)
    assert failing(report) == {
        "reachability",
        "arm_retracted",
        "ee_derivatives",
    }  # (a jump, off the top point)
    c = report["checks"]["reachability"]
    assert c["worst"] == 1.0 and c["at_t"] == pytest.approx(5.0)


def test_tilt_is_taken_from_the_sampled_acceleration(plan):
    """Put a flying EE at the top point of the *level* yaw frame while the base accelerates hard:
    in the tilted body frame the point moves; the verifier must use the tilt, so the body-frame
    point it reports differs from TOP."""
    s = plan.samples
    k = k_at(plan, 0.5)
    assert np.linalg.norm(s.base_acceleration[k]) > 0.05
    s.ee_position[k] = s.base_position[k] + R_PSI @ (
        TOP + [0.0, 0.0, 0.2]
    )  # unreachable when level
    c = run(plan)["checks"]["reachability"]
    assert not c["ok"]
    reported = np.array(json.loads(c["detail"].split("point ")[1].split(" m")[0]))
    R_B = attitude(s.base_acceleration[k], YAW)
    assert np.allclose(reported, R_B.T @ R_PSI @ (TOP + [0.0, 0.0, 0.2]), atol=1e-4)
    assert not np.allclose(reported, TOP + [0.0, 0.0, 0.2], atol=1e-4)


def test_ee_drifting_while_gripping_fails_grasp_hold(plan):
    m = plan.manipulations[0]
    plan.samples.ee_position[k_at(plan, m.t_G + 0.5)] += R_PSI @ [0.002, 0.0, 0.0]
    report = run(plan)
    assert failing(report) == {
        "grasp_hold",
        "ee_derivatives",
        "ee_acceleration",
    }  # a jump: 40 m/s^2
    c = report["checks"]["grasp_hold"]
    assert c["worst"] == pytest.approx(0.1 - HOLD_SPEED, abs=1e-9)  # its speed over the differences
    assert "max |p_E - p_O| = 0.002 m" in c["detail"]


def test_ee_moving_while_gripping_fails_grasp_hold(plan):
    m = plan.manipulations[0]
    plan.samples.ee_velocity[k_at(plan, m.t_G + 0.5)] = [0.0, 0.002, 0.0]
    assert failing(run(plan)) == {
        "grasp_hold"
    }  # (2 mm/s off the positions' is within their agreement)


def test_ee_outside_cone_fails_grasp_cone(plan):
    """A sideways bump of 8 mm over the cone window, where the EE is 1 cm above the object at its
    middle: outside the cone (by far the most near its end, a few mm above the object)."""
    m = plan.manipulations[0]
    displace(plan, m.t_B + 0.6 * T_REACH, m.t_G, R_PSI @ [0.0, 0.008, 0.0], base=False)
    report = run(plan)
    assert failing(report) == {"grasp_cone"}
    c = report["checks"]["grasp_cone"]
    assert "approach" in c["detail"] and c["worst"] > 3.0  # [deg] past the cone


def test_ee_outside_cone_on_the_retract_fails_grasp_cone(plan):
    m = plan.manipulations[0]
    t_open = m.t_G + m.t_grip  # the mirrored window of the retract
    displace(plan, t_open, t_open + 0.4 * T_REACH, R_PSI @ [0.008, 0.0, 0.0], base=False)
    report = run(plan)
    assert failing(report) == {"grasp_cone"}
    assert "departure" in report["checks"]["grasp_cone"]["detail"]


def test_cone_is_not_applied_before_tau_C(plan):
    m = plan.manipulations[0]
    displace(
        plan, m.t_B, m.t_B + 0.6 * T_REACH, R_PSI @ [0.0, 0.015, 0.0], base=False
    )  # still inside W_R
    assert failing(run(plan)) == set()


def test_obstacle_through_the_arm_fails_collision(plan):
    plan.scene = scene_with(bump(-0.015))  # 1.5 cm into the open gripper at the grasp
    report = run(plan)
    assert failing(report) == {"collision"}
    c = report["checks"]["collision"]
    m = plan.manipulations[0]
    assert "'bump'" in c["detail"] and "polyhedron" in c["detail"]
    assert m.t_B <= c["at_t"] <= m.t_retracted
    assert c["worst"] == pytest.approx(-0.015, abs=1e-4) == report["min_clearance_m"]
    first = float(c["detail"].split("from t = ")[1].split(" s")[0])
    assert m.t_B < first < m.t_G  # it starts during the reach


def test_obstacle_through_the_sphere_fails_collision(plan):
    mid = START + 0.5 * (P_BF - START)  # the base's position at t = 4 s
    net = {
        "name": "net",
        "center": list(mid + [0.0, 0.0, 0.35]),
        "size": [0.2, 0.2, 0.2],
        "yaw_deg": 10.0,
    }
    plan.scene = scene_with(net)
    report = run(plan)
    assert failing(report) == {"collision"}
    c = report["checks"]["collision"]
    assert "'net'" in c["detail"] and "sphere" in c["detail"]
    assert 3.0 < c["at_t"] < 5.0 and c["worst"] < -0.2


def test_missing_ee_samples_fail_when_there_are_manipulations(plan):
    plan.samples.ee_position = plan.samples.ee_velocity = plan.samples.ee_acceleration = None
    report = run(plan)
    assert not report["ok"]
    assert {"reachability", "grasp_hold", "collision"} <= failing(report)


def test_non_finite_velocity_fails_base_velocity(plan):
    plan.samples.base_velocity[k_at(plan, 2.0), 1] = np.nan  # NaN would pass a plain comparison
    report = run(plan)
    assert failing(report) == {"base_velocity", "base_derivatives"}
    assert "non-finite" in report["checks"]["base_velocity"]["detail"]
    json.dumps(report, allow_nan=False)


def test_non_finite_ee_in_flight_fails_the_checks_that_read_it(plan):
    plan.samples.ee_position[k_at(plan, 2.0)] = np.nan
    assert failing(run(plan)) == {
        "reachability",
        "ee_derivatives",
        "arm_retracted",
        "gripper_in_sphere",
    }


def test_accepts_the_plan_dataclasses():
    """The same plan as ``planner_core.plan`` objects (the pipeline's types)."""
    from planner_core.plan import CorridorSpan, Manipulation, Samples

    s, m = VALID.samples, VALID.manipulations[0]
    samples = Samples(
        dt=s.dt,
        t=s.t,
        base_position=s.base_position,
        base_velocity=s.base_velocity,
        base_acceleration=s.base_acceleration,
        base_yaw=s.base_yaw,
        ee_position=s.ee_position,
        ee_velocity=s.ee_velocity,
        ee_acceleration=s.ee_acceleration,
        phase=s.phase,
    )
    manip = Manipulation(
        index=0,
        kind="pick",
        position=P_O,
        yaw=YAW,
        base_position=P_BF,
        t_B=m.t_B,
        t_G=m.t_G,
        t_grip=m.t_grip,
        t_retracted=m.t_retracted,
    )
    corridor = tuple(
        CorridorSpan(c.A, c.b, c.t_start, c.t_end, c.kind, leg=0) for c in VALID.corridor
    )
    report = verify(VALID.scene, PARAMS, W_MIN, W_MAX, samples, (manip,), corridor)
    assert report["ok"], failing(report)


# ------------------------------------------------------------- near the task: the real shape
SIDE_START = P_BF + R_PSI @ [0.0, -2.2, 0.0] + [0.0, 0.0, 0.3]  # flies in along the task's y axis
BETWEEN = R_PSI @ [
    -1.0,
    0.0,
    0.0,
]  # halfway between two rotor vertices (yaw + 180 deg), across that way in
T_PASS = 5.5  # [s] when the base passes the boxes below on its way in (t_B = 8 s)


def side_plan(window: bool = True) -> NS:
    """The valid plan flown in from the side; with ``window`` the near-task window runs from 3.5 s
    before ``t_B`` to the end (else the old-style ``[t_B, t_retracted]``)."""
    plan = build(start=SIDE_START)
    return near_task(plan, 3.5, 0.4) if window else plan


SIDE = side_plan(window=False)


def base_at(plan: NS, t: float) -> np.ndarray:
    return plan.samples.base_position[k_at(plan, t)]


def strut() -> dict:
    """A 4 cm box level with the passing base, 0.45 m from it across the way in, a face towards it:
    inside the rotor disk, 0.18 m beyond the polyhedron's rotor edge (0.25 m from the base
    there)."""
    return {
        "name": "strut",
        "center": list(base_at(SIDE, T_PASS) + 0.45 * BETWEEN),
        "size": [0.04] * 3,
        "yaw_deg": math.degrees(YAW),
    }


def lantern() -> dict:
    """A 4 cm box 0.3 m above the passing base's plane and 0.3 m across: inside the sphere, clear of
    the rotor disk (by 0.23 m) and of the shape polyhedron."""
    return {
        "name": "lantern",
        "center": list(base_at(SIDE, T_PASS) + 0.3 * BETWEEN + [0.0, 0.0, 0.3]),
        "size": [0.04] * 3,
        "yaw_deg": math.degrees(YAW),
    }


def sphere_distances(plan: NS, box: dict) -> np.ndarray:
    """The sphere's signed distance [m] to ``box`` at every sample, written out again."""
    return (
        point_box_signed_distance(
            plan.samples.base_position,
            box["center"],
            0.5 * np.array(box["size"]),
            math.radians(box["yaw_deg"]),
        )
        - PARAMS.r_S
    )


def test_side_plan_passes_and_only_its_window_comes_near_the_boxes():
    assert failing(run(side_plan())) == set() and failing(run(side_plan(window=False))) == set()
    plan = side_plan()
    m, s = plan.manipulations[0], plan.samples
    inside = (s.t >= m.t_approach - 1e-9) & (s.t <= m.t_depart + 1e-9)
    assert inside.sum() > 300 and inside[k_at(plan, T_PASS)] and not inside.all()
    for box in (strut(), lantern()):
        sphere = sphere_distances(plan, box)
        assert sphere[~inside].min() > 0.05 and sphere[inside].min() < -0.05


def test_rotor_strike_near_the_task_fails_collision_as_the_rotor_disk():
    plan = side_plan()
    plan.scene = scene_with(strut(), start=SIDE_START)
    report = run(plan)
    assert failing(report) == {"collision"}
    c = report["checks"]["collision"]
    m = plan.manipulations[0]
    assert "'strut'" in c["detail"] and "(rotor disk)" in c["detail"]
    assert m.t_approach <= c["at_t"] < m.t_B
    assert c["worst"] == pytest.approx(-0.07, abs=0.005)  # the rim 7 cm past the box's face
    assert report["min_clearance_by_phase"]["near_task"] == c["worst"] == report["min_clearance_m"]
    assert report["min_clearance_by_phase"]["flying"] > 0.0


def test_rotor_strike_outside_the_window_fails_collision_as_the_sphere():
    plan = side_plan(window=False)  # old-style: the approach is flown as the sphere
    plan.scene = scene_with(strut(), start=SIDE_START)
    report = run(plan)
    assert failing(report) == {"collision"}
    c = report["checks"]["collision"]
    assert "'strut'" in c["detail"] and "(sphere)" in c["detail"]
    assert (
        c["worst"]
        == pytest.approx(0.43 - PARAMS.r_S, abs=1e-9)
        == sphere_distances(plan, strut()).min()
    )
    assert abs(c["at_t"] - T_PASS) < 0.2


def test_box_inside_the_sphere_but_clear_of_the_real_shape_passes_only_near_the_task():
    plan = side_plan()
    plan.scene = scene_with(lantern(), start=SIDE_START)
    assert failing(run(plan)) == set()
    plan = side_plan(window=False)
    plan.scene = scene_with(lantern(), start=SIDE_START)
    report = run(plan)
    c = report["checks"]["collision"]
    assert (
        failing(report) == {"collision"}
        and "'lantern'" in c["detail"]
        and "(sphere)" in c["detail"]
    )
    assert (
        c["worst"] == pytest.approx(sphere_distances(plan, lantern()).min(), abs=1e-12)
        and c["worst"] < -0.09
    )


@pytest.mark.parametrize("source", ["times", "phases"])
def test_near_task_window_comes_from_the_times_or_the_phases(source):
    """The times alone (phases that say "flying" on the way in) or the phase labels alone (an
    old-style manipulation) make the approach near the task."""
    plan = side_plan()
    if source == "times":
        plan.samples.phase = SIDE.samples.phase
        assert "approaching" not in plan.samples.phase
    else:
        del plan.manipulations[0].t_approach, plan.manipulations[0].t_depart
    plan.scene = scene_with(strut(), start=SIDE_START)
    c = run(plan)["checks"]["collision"]
    assert not c["ok"] and "(rotor disk)" in c["detail"]


@pytest.mark.parametrize("side", ["above", "below"])
def test_the_disk_tilts_with_the_sampled_acceleration(plan, side):
    """Boxes near the rotor disk's rim, halfway between two rotor vertices, while gripping: one
    1 cm above the level disk (clear), one 1 cm into its underside (a strike). With the base
    accelerating at 0.9 m/s^2 away from them the disk tilts by 5.2 deg and its rim under the boxes
    rises by about 4 cm, into the first and clear of the second."""
    plan = grip_only(plan)
    ht = PARAMS.rotor_thickness / 2
    z = ht + 0.01 + 0.05 if side == "above" else -(ht - 0.01) - 0.05
    plan.scene = scene_with(
        {
            "name": "lid",
            "center": list(P_BF + 0.4 * BETWEEN + [0.0, 0.0, z]),
            "size": [0.1, 0.1, 0.1],
            "yaw_deg": math.degrees(YAW),
        },
        start=P_BF,
    )
    level = run(plan)["checks"]["collision"]
    assert "'lid'" in level["detail"] and "(rotor disk)" in level["detail"]
    assert level["worst"] == pytest.approx(0.01 if side == "above" else -0.01, abs=1e-9)
    plan.samples.base_acceleration[:] = -0.9 * BETWEEN
    tilted = run(plan)
    c = tilted["checks"]["collision"]
    assert "'lid'" in c["detail"] and "(rotor disk)" in c["detail"]
    stated_only = {"base_derivatives", "start_end"}  # the positions say the base is at rest
    if side == "above":
        assert failing(tilted) == {"collision"} | stated_only and c["worst"] < -0.02
    else:
        assert failing(tilted) == stated_only and c["worst"] > 0.015


def test_approaching_and_departing_are_not_manipulation_phases(plan):
    """The arm is retracted on the way in and out: the EE limits do not apply there (the base's
    do)."""
    plan = near_task(plan, 3.5, 0.4)
    m, s = plan.manipulations[0], plan.samples
    for t in (m.t_B - 0.5, m.t_retracted + 0.2):
        k = k_at(plan, t)
        assert s.phase[k] in ("approaching", "departing")
        s.ee_velocity[k, 0] = 0.9
        s.ee_acceleration[k, 1] = 2.5
    assert failing(run(plan)) == {"ee_derivatives"}  # (the positions disagree with them)


def hover(
    obstacles: list[dict],
    t_approach: float | None,
    acceleration=(0.0, 0.0, 0.0),
    base_yaw: float = YAW,
    t_B: float = 0.03,
) -> dict:
    """Five samples (0 to 0.04 s) of a base hovering at (0, 0, 1) (level, or tilted by
    ``acceleration``; turned by ``base_yaw``) with the arm at its top point; the manipulation
    (yaw YAW) is over ``[t_B, t_B + 0.01]`` s, its near-task window from ``t_approach``."""
    t = np.arange(5) * DT
    p = np.array([0.0, 0.0, 1.0])
    n = len(t)
    zeros = np.zeros((n, 3))
    samples = NS(
        dt=DT,
        t=t,
        base_position=np.tile(p, (n, 1)),
        base_velocity=zeros,
        base_acceleration=np.tile(acceleration, (n, 1)),
        base_yaw=np.full(n, base_yaw),
        ee_position=np.tile(p + R_PSI @ TOP, (n, 1)),
        ee_velocity=zeros,
        ee_acceleration=zeros,
        phase=(),
    )
    manip = NS(
        index=0,
        kind="pick",
        position=p + R_PSI @ TOP,
        yaw=YAW,
        t_B=t_B,
        t_G=t_B,
        t_grip=0.0,
        t_retracted=t_B + 0.01,
        t_approach=t_approach,
        t_depart=None,
    )
    scene = Scene.model_validate(
        {
            "bounds": {"min": [-5.0, -5.0, 0.0], "max": [5.0, 5.0, 4.0]},
            "start": list(p),
            "obstacles": obstacles,
        }
    )
    return verify(
        scene,
        PARAMS,
        W_MIN,
        W_MAX,
        samples,
        [manip],
        [box_span(p - 0.1, p + 0.1, 0.0, 0.04, "moving")],
    )


ROOF = {"name": "roof", "center": [0.0, 0.0, 1.3], "size": [0.2, 0.2, 0.2]}  # 0.2 m above the base


@pytest.mark.parametrize(
    "t_approach, flying, near, model",
    [
        (0.01, 0.2 - 0.5, 0.2 - 0.05, "sphere"),  # one flying sample, four near the task
        (None, 0.2 - 0.5, 0.2 - 0.05, "sphere"),  # three flying (until t_B), two near
        (0.0, None, 0.2 - 0.05, "rotor disk"),  # all near the task
    ],
)
def test_min_clearance_by_phase(t_approach, flying, near, model):
    """The roof is 0.2 m above the base: the sphere is 0.3 m into it, the rotor disk's top 0.15 m
    below it (the polyhedron's top 0.2 m)."""
    report = hover([ROOF], t_approach)
    by_phase = report["min_clearance_by_phase"]
    assert set(by_phase) == {"flying", "near_task"}
    assert by_phase["near_task"] == pytest.approx(near, abs=1e-12)
    assert by_phase["flying"] == (None if flying is None else pytest.approx(flying, abs=1e-12))
    c = report["checks"]["collision"]
    assert c["ok"] == (flying is None) and f"({model})" in c["detail"]
    assert report["min_clearance_m"] == pytest.approx(
        min(v for v in (flying, near) if v is not None), abs=1e-12
    )
    json.dumps(report, allow_nan=False)


def test_min_clearance_by_phase_is_exact_for_each_phase():
    """The flying sample is 0.3 m into the roof; near the task the tilted disk's rim passes 2.5 cm
    from an edge of a yawed shelf: the near-task minimum is that distance exactly, found although
    a much smaller one is known (the first bounds are 1.5 cm off here)."""
    a = np.array([-0.86, 0.91, 0.0])
    shelf = {
        "name": "shelf",
        "center": list([0.0, 0.0, 1.0] + 0.47 * BETWEEN + [0.0, 0.0, -0.15]),
        "size": [0.26, 0.33, 0.07],
        "yaw_deg": -51.57,
    }
    report = hover([ROOF, shelf], 0.01, a)
    n = a + [0.0, 0.0, PARAMS.gravity]
    n /= np.linalg.norm(n)
    expected = reference_distance(
        np.array([0.0, 0.0, 1.0]),
        n,
        np.array(shelf["center"]),
        0.5 * np.array(shelf["size"]),
        math.radians(shelf["yaw_deg"]),
    )
    assert 0.015 < expected < 0.035
    assert report["min_clearance_by_phase"]["near_task"] == pytest.approx(expected, abs=1e-7)
    assert report["min_clearance_by_phase"]["flying"] == pytest.approx(-0.3, abs=1e-12)
    assert "'roof' (sphere)" in report["checks"]["collision"]["detail"]


def test_near_the_task_the_polyhedron_takes_the_tasks_yaw():
    """While approaching (before t_B) the polyhedron is turned by the task's yaw, not the sampled
    base yaw: a box corner 1 cm under and outside a gripper vertex at the task's yaw is 1 cm away
    (turned by the base yaw, 0.7 rad off, the polyhedron would be 1.9 cm away)."""
    vertex = np.array([0.0, 0.0, 1.0]) + R_PSI @ (TOP + [PARAMS.l_C, 0.0, -PARAMS.l_C])
    u = R_PSI @ [0.3, 0.0, -1.0]
    u /= np.linalg.norm(u)  # between the bottom face's normal and the side faces'
    h = 0.02
    centre = vertex + 0.01 * u + sum(h * np.sign(u @ e) * e for e in R_PSI.T)
    box = {"name": "peg", "center": list(centre), "size": [2 * h] * 3, "yaw_deg": math.degrees(YAW)}
    report = hover([box], 0.0, base_yaw=YAW + 0.7, t_B=0.1)  # every sample approaching
    assert report["min_clearance_by_phase"] == {
        "flying": None,
        "near_task": pytest.approx(0.01, abs=1e-9),
    }
    assert "'peg' (shape polyhedron)" in report["checks"]["collision"]["detail"]


def test_shallow_contact_of_an_edge_with_the_rim_is_found():
    """A box corner 0.5 mm inside the rim, obliquely (between the top face and the side): no disk
    point the bounds try lies inside the box, so fcl decides the contact and measures it. The
    depth is the corner's, 0.5 / sqrt 2 mm to the side or the top; 0.5 mm outside, the distance
    is 0.5 mm."""
    r, ht = PARAMS.r_S, PARAMS.rotor_thickness / 2
    p, n = np.array([0.3, -0.2, 1.1]), np.array([0.0, 0.0, 1.0])
    radial = np.array([math.cos(1.0), math.sin(1.0), 0.0])
    u = (radial + n) / math.sqrt(2.0)  # in the normal cone of the top rim at ``radial``
    yaw, h = 0.35, 0.05
    for gap in (-5e-4, 5e-4):
        corner = p + r * radial + ht * n + gap * u
        centre = corner + sum(h * np.sign(u @ e) * e for e in rot_z(yaw).T)
        d, stats = disk_distance(p, n, centre, [h] * 3, yaw)
        assert d == pytest.approx(
            gap if gap > 0.0 else gap / math.sqrt(2.0), abs=1e-7 if gap > 0.0 else 1e-6
        )
        if gap < 0.0:
            assert stats["fcl_collide"] > 0


def test_min_clearance_by_phase_without_obstacles_or_samples(plan):
    assert hover([], 0.01)["min_clearance_by_phase"] == {"flying": None, "near_task": None}
    s = plan.samples
    for name in (
        "t",
        "base_position",
        "base_velocity",
        "base_acceleration",
        "base_yaw",
        "ee_position",
        "ee_velocity",
        "ee_acceleration",
    ):
        setattr(s, name, getattr(s, name)[:0])
    s.phase = ()
    report = run(plan)
    assert not report["ok"] and report["min_clearance_by_phase"] == {
        "flying": None,
        "near_task": None,
    }


def test_old_style_manipulations_verify_as_before():
    """No ``t_approach`` / ``t_depart`` (older plan files, hand-built objects), both ``None``, or
    the dataclass with its defaults: the same report; the real shape over
    ``[t_B, t_retracted]`` only."""
    from planner_core.plan import Manipulation

    m = VALID.manipulations[0]
    scene = scene_with(bump(0.01))
    dataclass = Manipulation(
        index=0,
        kind="pick",
        position=P_O,
        yaw=YAW,
        base_position=P_BF,
        t_B=m.t_B,
        t_G=m.t_G,
        t_grip=m.t_grip,
        t_retracted=m.t_retracted,
    )
    reports = [
        verify(scene, PARAMS, W_MIN, W_MAX, VALID.samples, [manip], VALID.corridor)
        for manip in (m, NS(**vars(m), t_approach=None, t_depart=None), dataclass)
    ]
    assert reports[0] == reports[1] == reports[2]
    report = reports[0]
    assert report["ok"] and report["min_clearance_m"] == pytest.approx(
        0.01, abs=1e-6
    )  # the bump, polyhedron
    assert report["min_clearance_by_phase"]["flying"] == pytest.approx(
        CRATE_GAP, abs=1e-9
    )  # the last hover


# ------------------------------------------------------------------------ pieces
@settings(max_examples=60, deadline=None)
@given(st.tuples(*[st.floats(-5.0, 5.0)] * 3), st.floats(-math.pi, math.pi))
def test_flatness_attitude_is_a_rotation_with_thrust_along_r3_and_the_heading_of_yaw(a, yaw):
    R = flatness_attitude(np.array([a]), np.array([yaw]), PARAMS.gravity)[0]
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-12) and np.linalg.det(R) == pytest.approx(1.0)
    f = np.array(a) + [0.0, 0.0, PARAMS.gravity]
    assert np.allclose(R[:, 2], f / np.linalg.norm(f), atol=1e-12)
    assert abs(R[:, 1] @ [math.cos(yaw), math.sin(yaw), 0.0]) < 1e-12  # r2 is normal to r_g
    assert R[:, 0] @ [math.cos(yaw), math.sin(yaw), 0.0] > 0.0  # r1 heads along the yaw


def _imports(path: str) -> set[str]:
    seen = set()
    for node in ast.walk(ast.parse(Path(path).read_text())):
        if isinstance(node, ast.Import):
            seen |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            seen.add(("." * node.level) + (node.module or ""))
    return seen


def test_verifier_imports_only_what_it_may():
    import planner_core.verify_broad_phase as verify_broad_phase
    import planner_core.verify_disk as verify_disk
    import planner_core.verify_distance as verify_distance
    import planner_core.verify_mesh as verify_mesh

    allowed = {
        "__future__",
        "json",
        "math",
        "os",
        "stat",
        "types",
        "typing",
        "numpy",
        "scipy",
        "fcl",
        "planner_core.scene",
        "planner_core.params",
        "planner_core.delta",
        "planner_core.verify_mesh",
        "planner_core.verify_distance",
        "planner_core.verify_disk",
        "planner_core.verify_broad_phase",
    }
    seen = _imports(verify_mod.__file__)
    assert seen <= allowed, seen - allowed
    # its mesh distances: the scene's geometry measured with fcl, nothing of the planner's cover
    assert _imports(verify_mesh.__file__) <= {"__future__", "math", "typing", "numpy", "fcl"}
    # its box distances and broad phase: numpy and fcl, and one another, nothing of the planner's
    geometry = {"__future__", "math", "typing", "numpy", "fcl"}
    assert _imports(verify_distance.__file__) <= geometry
    assert _imports(verify_disk.__file__) <= geometry | {"planner_core.verify_distance"}
    assert _imports(verify_broad_phase.__file__) <= geometry | {"planner_core.verify_distance"}


def test_a_sixty_second_plan_with_ten_obstacles_verifies():
    """6001 samples among 10 obstacles. Its speed (about 10 ms here on a quiet machine) is a
    benchmark's figure (`aerial-pnp bench`, the verify stage), not a timed test: a 100 ms bound
    failed at load 9 on two cores, before and after the verifier's split alike."""
    plan = build(t_fly=55.0, t_after=2.4)  # 6001 samples
    assert len(plan.samples.t) > 6000
    extra = [bump(0.01)] + [
        {
            "name": f"box{i}",
            "center": list(START + (P_BF - START) * f + [0.0, 0.0, 0.8]),
            "size": [0.4, 0.4, 0.4],
        }
        for i, f in enumerate(np.linspace(0.05, 0.9, 7))
    ]
    plan.scene = scene_with(*extra)
    assert len(plan.scene.obstacles) == 10
    report = run(plan)
    assert report["ok"], failing(report)


def test_the_cone_window_is_the_plans_but_never_shorter_than_the_papers_share():
    from types import SimpleNamespace

    from planner_core.verify import _cone_windows

    m = SimpleNamespace(
        t_B=10.0, t_G=12.0, t_grip=1.0, t_retracted=15.0, t_cone_reach=11.6, t_cone_retract=13.4
    )
    assert _cone_windows(m, 0.6, 0.2) == (("approach", 11.6, 12.0), ("departure", 13.0, 13.4))
    doctored = SimpleNamespace(**{**vars(m), "t_cone_reach": 12.0, "t_cone_retract": 13.0})
    assert _cone_windows(doctored, 0.6, 0.2) == (
        ("approach", 11.8, 12.0),
        ("departure", 13.0, 13.2),
    )
    old = SimpleNamespace(
        t_B=10.0, t_G=12.0, t_grip=1.0, t_retracted=15.0
    )  # no stated windows: tau_C
    lo = _cone_windows(old, 0.6, 0.2)
    assert lo[0][1] == pytest.approx(11.2) and lo[1][2] == pytest.approx(13.8)


# ---------------------------------------------------- what the plan states, against what it does
def test_the_fixtures_curve_agrees_with_its_samples():
    c = run(VALID)["checks"]["base_trajectory"]
    assert (
        c["ok"]
        and "2 segments of degree 5" in c["detail"]
        and c["worst"] < -0.99 * verify_mod.TRAJECTORY_TOL
    )


def test_a_moved_control_point_fails_base_trajectory(plan):
    ctrl = plan.base_trajectory.ctrl.copy()
    ctrl[0, 3] += [0.0, 0.0, 0.05]  # the samples are left as they were
    plan.base_trajectory = NS(knots=plan.base_trajectory.knots, ctrl=ctrl)
    report = run(plan)
    assert failing(report) == {"base_trajectory"}
    c = report["checks"]["base_trajectory"]
    assert 0.01 < c["worst"] < 0.05 and 0.0 < c["at_t"] < 8.0


def test_a_curve_shorter_than_the_samples_fails_base_trajectory(plan):
    knots = plan.base_trajectory.knots.copy()
    knots[-1] -= 0.2  # the last hold ends early: the samples after it are the curve clamped
    plan.base_trajectory = NS(knots=knots, ctrl=plan.base_trajectory.ctrl)
    c = run(plan)["checks"]["base_trajectory"]
    assert not c["ok"] and "the samples span" in c["detail"]


@pytest.mark.parametrize(
    "curve, problem",
    [
        ({}, "states no base trajectory"),
        ({"knots": [0.0, 1.0], "control_points": [[[0.0, 0.0]]]}, "control points"),
        ({"knots": [1.0, 0.0], "control_points": [[[0.0, 0.0, 0.0]] * 2]}, "do not increase"),
    ],
)
def test_a_malformed_curve_fails_base_trajectory(plan, curve, problem):
    plan.base_trajectory = curve
    c = run(plan)["checks"]["base_trajectory"]
    assert not c["ok"] and problem in c["detail"]


def test_without_a_curve_base_trajectory_passes_saying_so(plan):
    plan.base_trajectory = None
    report = run(plan)
    assert (
        report["ok"] and "no base trajectory given" in report["checks"]["base_trajectory"]["detail"]
    )


def test_bezier_evaluate_matches_the_planners_curve():
    from planner_core.trajectory import PiecewiseBezier

    rng = np.random.default_rng(3)
    curve = PiecewiseBezier(np.cumsum(rng.uniform(0.3, 2.0, 6)), rng.normal(size=(5, 8, 3)))
    t = np.sort(np.concatenate([rng.uniform(curve.t_start, curve.t_end, 500), curve.knots]))
    for mine, theirs in zip(
        verify_mod.bezier_evaluate(curve.knots, curve.ctrl, t, (0, 1, 2, 3)),
        curve.evaluate_many(t, (0, 1, 2, 3)),
    ):
        assert np.allclose(mine, theirs, rtol=1e-9, atol=1e-9)


def test_differences_are_exact_for_a_parabola_and_skip_a_short_last_step():
    t = np.concatenate([np.arange(11) * DT, [0.1 + 1e-4]])  # a last step of 0.1 ms
    k, L, R = verify_mod._stencils(t)
    assert 10 not in k and k.tolist() == list(
        range(1, 10)
    )  # the sample before the short step has no right
    p = np.stack([1.0 + 2.0 * t - 3.0 * t**2, t**2, np.zeros_like(t)], axis=1)
    v, mean, a = verify_mod._differences(t, p, k, L, R)
    assert np.allclose(v, np.stack([2.0 - 6.0 * t[k], 2.0 * t[k], 0.0 * t[k]], axis=1), atol=1e-12)
    assert np.allclose(a, [[-6.0, 2.0, 0.0]] * len(k), atol=1e-9)
    assert np.allclose(
        mean, v, atol=1e-12
    )  # over equal steps a parabola's mean velocity is its middle's


def test_a_plan_played_faster_fails_the_derivative_checks(plan):
    s = plan.samples
    s.t = s.t / 1.5
    for m in plan.manipulations:
        m.t_B, m.t_G, m.t_grip, m.t_retracted = (
            m.t_B / 1.5,
            m.t_G / 1.5,
            m.t_grip / 1.5,
            m.t_retracted / 1.5,
        )
    for c in plan.corridor:
        c.t_start, c.t_end = c.t_start / 1.5, c.t_end / 1.5
    plan.base_trajectory = None
    bad = failing(run(plan))
    assert {"base_derivatives", "ee_derivatives"} <= bad
    assert "tasks" in bad  # (the grip is shorter than the gripper needs)


def test_positions_faster_than_the_limit_fail_base_velocity_by_the_differences():
    """The base flies 0.1 % over the speed limit while the stated velocities, 0.2 % lower, stay
    under it and within the agreement of the positions' derivative: the speed derived from the
    positions (and the curve's) is over the limit."""
    t_fly = 1.875 * 2.0 / 0.5005  # the quintic's peak speed along x: 0.5005 m/s
    plan = build(t_fly=t_fly)
    plan.samples.base_velocity *= 0.998
    plan.samples.ee_velocity *= 0.998
    assert np.abs(plan.samples.base_velocity).max() < PARAMS.base_v_max
    report = run(plan)
    assert failing(report) == {"base_velocity"}
    c = report["checks"]["base_velocity"]
    assert c["worst"] == pytest.approx(0.0005, abs=2e-5) and "(curve)" in c["detail"]
    plan.base_trajectory = None
    c = run(plan)["checks"]["base_velocity"]
    assert (
        not c["ok"]
        and "(from the positions)" in c["detail"]
        and c["worst"] == pytest.approx(0.0005, abs=2e-5)
    )


def test_ending_elsewhere_fails_start_end(plan):
    plan.scene = scene_with(end=P_BF + [0.0, 0.0, 0.3])
    report = run(plan)
    assert failing(report) == {"start_end"}
    c = report["checks"]["start_end"]
    assert "0.3 m from the scene's end" in c["detail"] and c["worst"] == pytest.approx(
        0.3 / 1e-4 - 1.0
    )


def test_starting_in_motion_fails_start_end(plan):
    plan.samples.base_velocity[0] = [0.01, 0.0, 0.0]
    assert "start_end" in failing(run(plan))


def test_the_scenes_tasks(plan):
    assert run(plan)["checks"]["tasks"]["ok"]
    m = plan.manipulations[0]
    cases = {
        "no manipulation": lambda p: setattr(p, "manipulations", []),
        "another task's": lambda p: setattr(p.manipulations[0], "index", 1),
        "another position": lambda p: setattr(
            p.manipulations[0], "position", P_O + [0.0, 0.0, 0.01]
        ),
        "a place": lambda p: setattr(p.manipulations[0], "kind", "place"),
        "a short grip": lambda p: setattr(p.manipulations[0], "t_grip", 0.5),
        "out of order": lambda p: setattr(p.manipulations[0], "t_retracted", m.t_G + 0.5),
        "a window far from the task": lambda p: setattr(p.manipulations[0], "t_approach", 0.0),
        "labels outside every window": lambda p: setattr(
            p.samples, "phase", ("approaching",) + p.samples.phase[1:]
        ),
    }
    for name, edit in cases.items():
        broken = copy.deepcopy(plan)
        edit(broken)
        c = run(broken)["checks"]["tasks"]
        assert not c["ok"] and c["worst"] >= 1.0, name
    plan.manipulations = []
    assert "0 manipulations for 1 tasks" in run(plan)["checks"]["tasks"]["detail"]


def test_the_base_drifting_while_gripping_fails_grip_base_at_rest(plan):
    m = plan.manipulations[0]
    displace(plan, m.t_G, m.t_G + m.t_grip, -0.01 * CRATE_DIR, ee=False)  # the EE holds the object
    report = run(plan)
    assert failing(report) == {"grip_base_at_rest"}
    c = report["checks"]["grip_base_at_rest"]
    assert c["worst"] == pytest.approx(0.01 * 3.808 - HOLD_SPEED, rel=0.01)


def test_the_yaw_while_the_arm_works(plan):
    m = plan.manipulations[0]
    s = plan.samples
    arm = (s.t >= m.t_B - 1e-9) & (s.t <= m.t_retracted + 1e-9)
    s.base_yaw[arm] += 0.01  # [rad]
    report = run(plan)
    assert failing(report) == {"yaw"}
    assert report["checks"]["yaw"]["worst"] == pytest.approx(
        math.degrees(0.01 - verify_mod.YAW_TOL), rel=1e-6
    )


@pytest.mark.parametrize("tolerance_deg, ok", [(5.0, True), (3.0, False)])
def test_the_manipulations_yaw_within_the_tasks_tolerance(plan, tolerance_deg, ok):
    """The manipulation (and the samples near it) turned by 4 degrees: within a tolerance of 5
    degrees, not of 3."""
    m = plan.manipulations[0]
    s = plan.samples
    arm = (s.t >= m.t_B - 1e-9) & (s.t <= m.t_retracted + 1e-9)
    m.yaw += math.radians(4.0)
    s.base_yaw[arm] = m.yaw
    d = plan.scene.model_dump()
    d["tasks"][0]["yaw_tolerance_deg"] = tolerance_deg
    plan.scene = Scene.model_validate(d)
    c = run(plan)["checks"]["yaw"]
    assert c["ok"] == ok
    assert c["worst"] == pytest.approx(
        max(4.0 - tolerance_deg, -math.degrees(verify_mod.YAW_TOL)), abs=1e-6
    )


def test_a_tilt_past_the_workspaces_bound_while_gripping_fails_tilt(plan):
    m = plan.manipulations[0]
    s = plan.samples
    grip = (s.t >= m.t_G - 1e-9) & (s.t <= m.t_G + m.t_grip + 1e-9)
    s.base_acceleration[grip] = [1.0, 1.0, 0.0]  # within the per-axis limits, 8.2 degrees of tilt
    report = run(plan)
    assert failing(report) == {
        "tilt",
        "base_derivatives",
    }  # (the positions say the base is at rest)
    c = report["checks"]["tilt"]
    assert c["worst"] == pytest.approx(
        math.degrees(math.atan2(math.sqrt(2.0), PARAMS.gravity)) - 8.0, abs=1e-6
    )


def test_the_ee_hanging_low_while_flying_fails_arm_retracted_and_gripper_in_sphere(plan):
    displace(plan, 1.0, 6.0, [0.0, 0.0, -0.15], base=False)
    report = run(plan)
    assert failing(report) == {"arm_retracted", "gripper_in_sphere"}
    assert report["checks"]["arm_retracted"]["worst"] == pytest.approx(
        0.15 - verify_mod.RETRACTED_TOL, abs=1e-6
    )
    reach = math.hypot(
        PARAMS.l_C + abs(TOP[0]), 0.15 - TOP[2] + PARAMS.l_C
    )  # the lowest gripper vertex
    assert report["checks"]["gripper_in_sphere"]["worst"] == pytest.approx(
        reach - PARAMS.r_S, abs=2e-3
    )


def test_a_gripper_too_large_for_the_sphere_fails_gripper_in_sphere():
    params = PARAMS.model_copy(update={"l_C": 0.1})
    report = verify(
        VALID.scene,
        params,
        W_MIN,
        W_MAX,
        VALID.samples,
        VALID.manipulations,
        VALID.corridor,
        base_trajectory=VALID.base_trajectory,
    )
    assert "gripper_in_sphere" in failing(report) and "arm_retracted" not in failing(report)


def test_the_cone_margin_is_an_angle_away_from_the_apex():
    """The fixture's reach comes straight down: the margin is the whole 30 degrees, although the
    metric excess at the apex is zero."""
    c = run(VALID)["checks"]["grasp_cone"]
    assert c["ok"] and c["worst"] == pytest.approx(-30.0, abs=0.1) and "margin 30" in c["detail"]


def test_the_report_lists_every_check_with_its_unit():
    assert set(verify_mod.CHECK_UNITS) == set(CHECK_NAMES)
    assert tuple(run(VALID)["checks"]) == CHECK_NAMES
