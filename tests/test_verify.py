"""The independent verifier (planner_core.verify).

A synthetic plan written out by hand: the base flies a straight line (quintic, rest to rest) to
the grasp position, hovers, the end-effector reaches straight down to the object (quintic), holds
it for ``t_grip``, retracts, and the base hovers on. While flying the end-effector is rigid at the
top point of the workspace in the body frame. This valid plan passes every check; each test then
breaks it in one way and asserts that exactly the matching check fails.
"""

from __future__ import annotations

import ast
import copy
import itertools
import json
import math
import time
from pathlib import Path
from types import SimpleNamespace as NS

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull

import planner_core.verify as verify_mod
from planner_core.delta import DEFAULT_ARM
from planner_core.params import Params
from planner_core.scene import Scene
from planner_core.verify import CHECK_NAMES, flatness_attitude, point_box_signed_distance, verify
from planner_core.workspace import compute_revised_workspace

PARAMS = Params()
WS = compute_revised_workspace()
W_MIN, W_MAX = np.array(WS.w_min, float), np.array(WS.w_max, float)
CENTRE = 0.5 * (W_MIN + W_MAX)
TOP = np.array([CENTRE[0], CENTRE[1], W_MAX[2]])  # retracted end-effector, body frame [m]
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
    return (10 * tau**3 - 15 * tau**4 + 6 * tau**5, 30 * tau**2 - 60 * tau**3 + 30 * tau**4,
            60 * tau - 180 * tau**2 + 120 * tau**3)


def scene_with(*extra: dict) -> Scene:
    obstacles = [
        # far from everything, turned 30 deg
        {"name": "pillar", "center": list(P_BF + [0.3, 1.6, -0.5]), "size": [0.3, 0.3, 2.0], "yaw_deg": 30.0},
        # level with the hovering base at the grasp, 60 deg off the task's x axis (between two rotor
        # vertices), a face turned towards the base: the sphere clears it by CRATE_GAP
        {"name": "crate", "center": list(P_BF + (PARAMS.r_S + CRATE_GAP + 0.1) * CRATE_DIR),
         "size": [0.2, 0.2, 0.2], "yaw_deg": math.degrees(YAW) + 60.0},
        *extra,
    ]
    return Scene.model_validate({"bounds": {"min": [-5.0, -5.0, 0.0], "max": [5.0, 5.0, 4.0]},
                                 "start": list(START), "obstacles": obstacles})


def bump(gap: float) -> dict:
    """A box right under the open gripper at the grasp, ``gap`` [m] below its lower vertices."""
    top = P_O[2] - PARAMS.l_C - gap
    return {"name": "bump", "center": [P_O[0], P_O[1], top - 0.1], "size": [0.2, 0.2, 0.2]}


def box_span(lo, hi, t0, t1, kind):
    A = np.vstack([np.eye(3), -np.eye(3)])
    return NS(A=A, b=np.concatenate([np.asarray(hi, float), -np.asarray(lo, float)]), t_start=t0, t_end=t1,
              kind=kind)


def build(t_fly: float = 8.0, t_after: float = 0.4) -> NS:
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
    D = P_BF - START
    down = OBJ_BODY - TOP
    for k, tk in enumerate(t):
        if tk < t_B:
            s, ds, dds = quintic(tk / t_fly)
            pB[k], vB[k], aB[k] = START + s * D, ds / t_fly * D, dds / t_fly**2 * D
        else:
            pB[k] = P_BF
        if tk < t_B - 1e-9 or tk > t_ret + 1e-9:
            phase.append("flying")
            pE[k] = pB[k] + attitude(aB[k], YAW) @ TOP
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
    samples = NS(dt=DT, t=t, base_position=pB, base_velocity=vB, base_acceleration=aB, base_yaw=np.full(m, YAW),
                 ee_position=pE, ee_velocity=vE, ee_acceleration=aE, phase=tuple(phase))
    manip = NS(index=0, kind="pick", position=P_O.copy(), yaw=YAW, t_B=t_B, t_G=t_G, t_grip=T_GRIP,
               t_retracted=t_ret)
    lo, hi = np.minimum(START, P_BF) - 0.3, np.maximum(START, P_BF) + 0.3
    corridor = [box_span(lo, hi, 0.0, t_B, "moving"),
                box_span(P_BF - 0.05, P_BF + 0.05, t_B, t_ret, "manipulation"),
                box_span(P_BF - 0.3, P_BF + 0.3, t_ret, t_end, "moving")]
    return NS(samples=samples, manipulations=[manip], corridor=corridor, scene=scene_with())


def run(plan: NS) -> dict:
    return verify(plan.scene, PARAMS, W_MIN, W_MAX, plan.samples, plan.manipulations, plan.corridor)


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
    assert failing(report) == set(), {k: v["detail"] for k, v in report["checks"].items() if not v["ok"]}
    assert report["ok"] is True
    for c in report["checks"].values():
        assert set(c) == {"ok", "worst", "at_t", "detail"} and isinstance(c["detail"], str)
    json.dumps(report, allow_nan=False)  # goes into the plan file as is


def test_workspace_of_the_fixture_is_reachable():
    """The fixture's EE targets (the top point and the object) lie in the verified revised workspace."""
    assert WS.verified
    assert np.all(DEFAULT_ARM.ik_body_many(np.array([TOP, OBJ_BODY]))[1])


def test_min_clearance_is_exact_for_the_sphere():
    """The hovering sphere faces the crate CRATE_GAP away; the polyhedron at the same base stays
    farther (its rotor vertices are 60 deg off that direction)."""
    report = run(VALID)
    assert report["min_clearance_m"] == pytest.approx(CRATE_GAP, abs=1e-9)
    assert "crate" in report["checks"]["collision"]["detail"]
    assert "sphere" in report["checks"]["collision"]["detail"]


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
    for name in ("t", "base_position", "base_velocity", "base_acceleration", "base_yaw", "ee_position",
                 "ee_velocity", "ee_acceleration"):
        setattr(s, name, getattr(s, name)[keep])
    s.phase = tuple(p for p, k in zip(s.phase, keep) if k)
    m.t_B, m.t_retracted = m.t_G, m.t_G + m.t_grip
    return plan


def grip_polyhedron() -> np.ndarray:
    """The shape polyhedron while gripping, by hand: upper vertices about the base, lower about the EE."""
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
    plan.scene = scene_with({"name": "corner", "center": list(centre), "size": [2 * h] * 3,
                             "yaw_deg": math.degrees(yaw_box)})
    report = run(plan)
    assert failing(report) == set()
    assert report["min_clearance_m"] == pytest.approx(0.03, abs=1e-6)
    assert "'corner'" in report["checks"]["collision"]["detail"]
    assert point_box_signed_distance(V, centre, [h] * 3, yaw_box).min() > 0.05


def test_clearance_from_an_edge_to_a_corner_is_exact(plan):
    """A box corner 3 cm off the middle of a rotor-disk edge, along a direction between the top
    and the side normal: no vertex and no separating axis gives the distance, only fcl does."""
    plan = grip_only(plan)
    V = grip_polyhedron()
    side = np.cross(V[3] - V[0], V[1] - V[0])
    u = side / np.linalg.norm(side) + [0.0, 0.0, 1.0]
    u /= np.linalg.norm(u)
    yaw_box, h = -0.7, 0.05
    centre = 0.5 * (V[0] + V[1]) + 0.03 * u + sum(h * np.sign(u @ e) * e for e in rot_z(yaw_box).T)
    plan.scene = scene_with({"name": "corner", "center": list(centre), "size": [2 * h] * 3,
                             "yaw_deg": math.degrees(yaw_box)})
    report = run(plan)
    assert failing(report) == set()
    assert report["min_clearance_m"] == pytest.approx(0.03, abs=1e-6)
    detail = report["checks"]["collision"]["detail"]
    assert "'corner'" in detail and int(detail.split("; ")[-1].split()[0]) > 0  # fcl was asked


def test_obstacle_inside_the_polyhedron_without_a_vertex_in_it_fails_collision(plan):
    """A rod across the middle of the arm's polyhedron: no vertex is inside it, no vertex bound
    can see it; the separating-axis bounds and fcl must."""
    plan = grip_only(plan)
    centre = P_BF + R_PSI @ [0.0, 0.0, -0.25]
    plan.scene = scene_with({"name": "rod", "center": list(centre), "size": [0.02, 0.2, 0.02]})
    assert point_box_signed_distance(grip_polyhedron(), centre, [0.01, 0.1, 0.01], 0.0).min() > 0.1
    report = run(plan)
    assert failing(report) == {"collision"}
    c = report["checks"]["collision"]
    assert "'rod'" in c["detail"] and "polyhedron" in c["detail"] and c["worst"] < -0.1
    # Penetration depth, independently: the origin's distance to the Minkowski difference's boundary.
    corners = np.array([centre + np.array(sg) * [0.01, 0.1, 0.01] for sg in itertools.product((-1, 1), repeat=3)])
    hull = ConvexHull(np.array([v - q for v in grip_polyhedron() for q in corners]))
    assert c["worst"] == pytest.approx(-float((-hull.equations[:, 3]).min()), abs=1e-6)


def test_no_obstacles_gives_no_clearance(plan):
    plan.scene = Scene.model_validate({"bounds": {"min": [-5.0, -5.0, 0.0], "max": [5.0, 5.0, 4.0]},
                                       "start": list(START)})
    report = run(plan)
    assert report["ok"] and report["min_clearance_m"] is None
    json.dumps(report, allow_nan=False)


# ------------------------------------------------------------------ one break per check
def test_time_gap_fails_sample_step(plan):
    s = plan.samples
    keep = np.ones(len(s.t), bool)
    keep[k_at(plan, 4.0)] = False
    for name in ("t", "base_position", "base_velocity", "base_acceleration", "base_yaw", "ee_position",
                 "ee_velocity", "ee_acceleration"):
        setattr(s, name, getattr(s, name)[keep])
    s.phase = tuple(p for p, k in zip(s.phase, keep) if k)
    report = run(plan)
    assert failing(report) == {"sample_step"}
    assert report["checks"]["sample_step"]["worst"] == pytest.approx(0.01, abs=1e-9)
    assert report["checks"]["sample_step"]["at_t"] == pytest.approx(3.99)


def test_base_outside_corridor_fails_base_in_corridor(plan):
    k = k_at(plan, 3.0)
    plan.samples.base_position[k] += [0.0, 0.0, 0.6]  # the EE moves with it: same body-frame point
    plan.samples.ee_position[k] += [0.0, 0.0, 0.6]
    report = run(plan)
    assert failing(report) == {"base_in_corridor"}
    c = report["checks"]["base_in_corridor"]
    assert c["at_t"] == pytest.approx(3.0) and c["worst"] > 0.1


def test_sample_covered_by_no_span_fails_base_in_corridor(plan):
    plan.corridor = plan.corridor[:2]  # the last hover is covered by no span
    report = run(plan)
    assert failing(report) == {"base_in_corridor"}
    assert "covered by no span" in report["checks"]["base_in_corridor"]["detail"]


def test_velocity_spike_fails_base_velocity(plan):
    plan.samples.base_velocity[k_at(plan, 2.0), 0] = 0.8
    report = run(plan)
    assert failing(report) == {"base_velocity"}
    c = report["checks"]["base_velocity"]
    assert c["worst"] == pytest.approx(0.8 - PARAMS.base_v_max) and c["at_t"] == pytest.approx(2.0)


def test_acceleration_spike_fails_base_acceleration(plan):
    plan.samples.base_acceleration[k_at(plan, plan.manipulations[0].t_retracted + 0.2), 2] = 1.5  # hovering
    report = run(plan)
    assert failing(report) == {"base_acceleration"}
    assert report["checks"]["base_acceleration"]["worst"] == pytest.approx(1.5 - PARAMS.base_a_max)


def test_ee_velocity_spike_fails_ee_velocity(plan):
    plan.samples.ee_velocity[k_at(plan, plan.manipulations[0].t_B + 0.2), 1] += 0.7
    report = run(plan)
    assert failing(report) == {"ee_velocity"}


def test_ee_acceleration_spike_fails_ee_acceleration(plan):
    plan.samples.ee_acceleration[k_at(plan, plan.manipulations[0].t_B + 0.2), 0] = 2.5
    report = run(plan)
    assert failing(report) == {"ee_acceleration"}


def test_ee_limits_are_not_applied_while_flying(plan):
    plan.samples.ee_velocity[k_at(plan, 2.0), 0] = 0.9  # arm rigid at the top point: base limits rule
    assert failing(run(plan)) == set()


def test_ee_outside_workspace_fails_geometric_feasibility(plan):
    k = k_at(plan, plan.manipulations[0].t_B + 0.1)  # before the cone window
    below = np.array([CENTRE[0], CENTRE[1], W_MIN[2] - 0.02])
    assert DEFAULT_ARM.ik_body_many(below)[1][0]  # reachable by the arm, outside W_R
    plan.samples.ee_position[k] = P_BF + R_PSI @ below
    report = run(plan)
    assert failing(report) == {"geometric_feasibility"}
    assert report["checks"]["geometric_feasibility"]["worst"] == pytest.approx(0.02, abs=1e-9)


def test_unreachable_ee_fails_reachability(plan):
    k = k_at(plan, 5.0)  # flying
    close = np.array([0.0, 0.0, -0.15])
    assert not DEFAULT_ARM.ik_body_many(close)[1][0]
    s = plan.samples
    s.ee_position[k] = s.base_position[k] + attitude(s.base_acceleration[k], YAW) @ close
    report = run(plan)
    assert failing(report) == {"reachability"}
    c = report["checks"]["reachability"]
    assert c["worst"] == 1.0 and c["at_t"] == pytest.approx(5.0)


def test_tilt_is_taken_from_the_sampled_acceleration(plan):
    """Put a flying EE at the top point of the *level* yaw frame while the base accelerates hard:
    in the tilted body frame the point moves; the verifier must use the tilt, so the body-frame
    point it reports differs from TOP."""
    s = plan.samples
    k = k_at(plan, 0.5)
    assert np.linalg.norm(s.base_acceleration[k]) > 0.05
    s.ee_position[k] = s.base_position[k] + R_PSI @ (TOP + [0.0, 0.0, 0.2])  # unreachable when level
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
    assert failing(report) == {"grasp_hold"}
    assert report["checks"]["grasp_hold"]["worst"] == pytest.approx(0.001, abs=1e-9)


def test_ee_moving_while_gripping_fails_grasp_hold(plan):
    m = plan.manipulations[0]
    plan.samples.ee_velocity[k_at(plan, m.t_G + 0.5)] = [0.0, 0.002, 0.0]
    assert failing(run(plan)) == {"grasp_hold"}


def test_ee_outside_cone_fails_grasp_cone(plan):
    m = plan.manipulations[0]
    k = k_at(plan, m.t_B + 0.875 * T_REACH)  # in the cone window, about 2 mm above the object
    plan.samples.ee_position[k] += R_PSI @ [0.0, 0.01, 0.0]
    report = run(plan)
    assert failing(report) == {"grasp_cone"}
    assert "approach" in report["checks"]["grasp_cone"]["detail"]


def test_ee_outside_cone_on_the_retract_fails_grasp_cone(plan):
    m = plan.manipulations[0]
    k = k_at(plan, m.t_G + m.t_grip + 0.125 * T_REACH)  # mirrored window of the retract
    plan.samples.ee_position[k] += R_PSI @ [0.01, 0.0, 0.0]
    report = run(plan)
    assert failing(report) == {"grasp_cone"}
    assert "departure" in report["checks"]["grasp_cone"]["detail"]


def test_cone_is_not_applied_before_tau_C(plan):
    m = plan.manipulations[0]
    k = k_at(plan, m.t_B + 0.3 * T_REACH)
    plan.samples.ee_position[k] += R_PSI @ [0.0, 0.04, 0.0]  # still inside W_R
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
    net = {"name": "net", "center": list(mid + [0.0, 0.0, 0.35]), "size": [0.2, 0.2, 0.2], "yaw_deg": 10.0}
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
    assert failing(report) == {"base_velocity"}
    assert "non-finite" in report["checks"]["base_velocity"]["detail"]
    json.dumps(report, allow_nan=False)


def test_non_finite_ee_in_flight_fails_only_reachability(plan):
    plan.samples.ee_position[k_at(plan, 2.0)] = np.nan
    assert failing(run(plan)) == {"reachability"}


def test_accepts_the_plan_dataclasses():
    """The same plan as ``planner_core.plan`` objects (the pipeline's types)."""
    from planner_core.plan import CorridorSpan, Manipulation, Samples

    s, m = VALID.samples, VALID.manipulations[0]
    samples = Samples(dt=s.dt, t=s.t, base_position=s.base_position, base_velocity=s.base_velocity,
                      base_acceleration=s.base_acceleration, base_yaw=s.base_yaw, ee_position=s.ee_position,
                      ee_velocity=s.ee_velocity, ee_acceleration=s.ee_acceleration, phase=s.phase)
    manip = Manipulation(index=0, kind="pick", position=P_O, yaw=YAW, base_position=P_BF, t_B=m.t_B, t_G=m.t_G,
                         t_grip=m.t_grip, t_retracted=m.t_retracted)
    corridor = tuple(CorridorSpan(c.A, c.b, c.t_start, c.t_end, c.kind, leg=0) for c in VALID.corridor)
    report = verify(VALID.scene, PARAMS, W_MIN, W_MAX, samples, (manip,), corridor)
    assert report["ok"], failing(report)


# ------------------------------------------------------------------------ pieces
def test_point_box_signed_distance_of_a_yawed_box():
    c, half, yaw = np.array([1.0, 2.0, 0.5]), np.array([0.5, 0.1, 0.5]), math.pi / 2  # long side along y
    pts = np.array([[1.0, 2.0 + 0.5 + 0.3, 0.5],  # 0.3 beyond the long side's end
                    [1.0 + 0.1 + 0.2, 2.0, 0.5],  # 0.2 beyond the thin side
                    [1.0, 2.0, 0.5],  # centre: depth 0.1
                    [1.3, 2.8, 1.4]])  # corner region: (0.2, 0.3, 0.4)
    d = point_box_signed_distance(pts, c, half, yaw)
    assert np.allclose(d, [0.3, 0.2, -0.1, math.sqrt(0.04 + 0.09 + 0.16)])


@settings(max_examples=60, deadline=None)
@given(st.tuples(*[st.floats(-5.0, 5.0)] * 3), st.floats(-math.pi, math.pi))
def test_flatness_attitude_is_a_rotation_with_thrust_along_r3_and_the_heading_of_yaw(a, yaw):
    R = flatness_attitude(np.array([a]), np.array([yaw]), PARAMS.gravity)[0]
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-12) and np.linalg.det(R) == pytest.approx(1.0)
    f = np.array(a) + [0.0, 0.0, PARAMS.gravity]
    assert np.allclose(R[:, 2], f / np.linalg.norm(f), atol=1e-12)
    assert abs(R[:, 1] @ [math.cos(yaw), math.sin(yaw), 0.0]) < 1e-12  # r2 is normal to r_g
    assert R[:, 0] @ [math.cos(yaw), math.sin(yaw), 0.0] > 0.0  # r1 heads along the yaw


def test_verifier_imports_only_what_it_may():
    tree = ast.parse(Path(verify_mod.__file__).read_text())
    allowed = {"__future__", "math", "typing", "numpy", "scipy", "fcl", "planner_core.scene",
               "planner_core.params", "planner_core.delta"}
    seen = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            seen |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            seen.add(("." * node.level) + (node.module or ""))
    assert seen <= allowed, seen - allowed


def test_sixty_second_plan_with_ten_obstacles_is_fast():
    plan = build(t_fly=55.0, t_after=2.4)  # 6001 samples
    assert len(plan.samples.t) > 6000
    extra = [bump(0.01)] + [
        {"name": f"box{i}", "center": list(START + (P_BF - START) * f + [0.0, 0.0, 0.8]), "size": [0.4, 0.4, 0.4]}
        for i, f in enumerate(np.linspace(0.05, 0.9, 7))]
    plan.scene = scene_with(*extra)
    assert len(plan.scene.obstacles) == 10
    run(plan)  # warm up
    best = math.inf
    for _ in range(3):
        t0 = time.perf_counter()
        report = run(plan)
        best = min(best, time.perf_counter() - t0)
    assert report["ok"], failing(report)
    assert best < 0.1, f"{best * 1e3:.1f} ms"  # about 10 ms on the reference machine; loose for CI
