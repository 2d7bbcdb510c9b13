"""The verifier's broad phase (planner_core.verify_broad_phase): culling pairs by bounding boxes
changes nothing in the report, and cost follows the obstacles near the robot.

The reference is the same verifier over every (sample, obstacle) pair (``cull=False``, or
``verify.BROAD_PHASE = False``): on random samples and boxes (hovers, tilted disks, boxes that
touch, graze, swallow or miss the robot) the collision check's verdict, worst value, time, named
obstacle and model, the colliding samples and obstacles, and both phase minima agree to 1e-9 m,
with chunks and groups made tiny so that the branch and bound runs across many chunks.
"""

from __future__ import annotations

import copy
import math
import re
from types import SimpleNamespace as NS
from unittest import mock

import numpy as np
import test_verify as tv  # the synthetic valid plan and its scene
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import planner_core.verify as verify_mod
import planner_core.verify_broad_phase as broad_phase
from planner_core.params import Params

PARAMS = Params()


def _masked(detail: str) -> str:
    """A detail without the fcl query count (the broad phase saves queries) and with its numbers
    masked (they are compared as numbers)."""
    return re.sub(r"-?\d+\.\d+", "#", re.sub(r"; \d+ fcl distance queries", "", detail))


def _numbers(detail: str) -> list[float]:
    return [
        float(x)
        for x in re.findall(r"-?\d+\.\d+", re.sub(r"; \d+ fcl distance queries", "", detail))
    ]


def assert_same_collision(a, b) -> None:
    """Two ``_collision`` results agree: verdict, worst, time, detail (names, models, counts), the
    minimum and both phase minima (to 1e-9 m)."""
    (ca, clear_a, phase_a, _), (cb, clear_b, phase_b, _) = a, b
    assert ca["ok"] == cb["ok"], (ca, cb)
    assert (ca["worst"] is None) == (cb["worst"] is None)
    if ca["worst"] is not None:
        assert abs(ca["worst"] - cb["worst"]) <= 1e-9 and ca["at_t"] == cb["at_t"], (ca, cb)
        assert abs(clear_a - clear_b) <= 1e-9
    assert _masked(ca["detail"]) == _masked(cb["detail"]), (ca["detail"], cb["detail"])
    assert np.allclose(_numbers(ca["detail"]), _numbers(cb["detail"]), rtol=0.0, atol=1e-4 + 1e-12)
    for name in ("flying", "near_task"):
        assert (phase_a[name] is None) == (phase_b[name] is None)
        if phase_a[name] is not None:
            assert abs(phase_a[name] - phase_b[name]) <= 1e-9, (phase_a, phase_b)


@st.composite
def samples_and_boxes(draw):
    """A random walk of the base (with hovers: runs of equal samples), the end-effector below it
    within the arm's reach, near-task runs, tilted thrust axes; boxes placed about random samples
    (some through the robot, some grazing, some far, a few large), some listed twice."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    m = draw(st.integers(1, 90))
    steps = rng.normal(scale=draw(st.sampled_from([0.005, 0.05, 0.3])), size=(m, 3))
    steps[rng.random(m) < 0.3] = 0.0  # hovers
    p_B = np.array([0.0, 0.0, 2.0]) + np.cumsum(steps, axis=0)
    p_E = p_B + rng.uniform([-0.1, -0.1, -0.6], [0.1, 0.1, -0.35], size=(m, 3))
    p_E[steps.sum(axis=1) == 0.0] = p_E[np.maximum(np.arange(m) - 1, 0)][steps.sum(axis=1) == 0.0]
    near = np.zeros(m, dtype=bool)
    for _ in range(draw(st.integers(0, 3))):
        a = int(rng.integers(0, m))
        near[a : a + int(rng.integers(1, 40))] = True
    yaw = np.repeat(rng.uniform(-math.pi, math.pi, size=max(1, m // 10 + 1)), 10)[:m]
    acc = rng.normal(scale=draw(st.sampled_from([0.0, 0.5, 3.0])), size=(m, 3))
    n = draw(st.integers(0, 40))
    boxes = []
    for i in range(n):
        k = int(rng.integers(0, m))
        where = draw(st.sampled_from(["through", "graze", "near", "far", "large"]))
        size = rng.uniform(0.02, 0.5, 3) if where != "large" else rng.uniform(1.0, 6.0, 3)
        offset = {"through": 0.2, "graze": 0.55, "near": 1.0, "far": 4.0, "large": 3.0}[where]
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction) + 1e-12
        centre = (p_E[k] if rng.random() < 0.5 else p_B[k]) + offset * rng.uniform(
            0.5, 1.5
        ) * direction
        boxes.append(
            NS(name=f"box-{i}", center=centre, size=size, yaw=float(rng.uniform(-math.pi, math.pi)))
        )
    for i in range(
        draw(st.integers(0, 4)) if boxes else 0
    ):  # a box listed again (the fuzzer's stacks)
        b = boxes[int(rng.integers(0, len(boxes)))]
        copy = NS(name=f"copy-{i}", center=b.center, size=b.size, yaw=b.yaw)
        boxes.insert(int(rng.integers(0, len(boxes) + 1)), copy)
    t = np.arange(m) * 0.01
    return t, p_B, p_E, acc, near, yaw, boxes


def _run_collision(data, cull: bool):
    t, p_B, p_E, acc, near, yaw, boxes = data
    axis = verify_mod.thrust_axis(acc[near], PARAMS.gravity)
    return verify_mod._collision(
        t,
        p_B,
        p_E,
        axis,
        near,
        yaw,
        boxes,
        PARAMS.r_S,
        PARAMS.l_C,
        PARAMS.rotor_thickness,
        1e-6,
        cull,
    )


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(samples_and_boxes(), st.sampled_from([(64, 200_000), (4, 7), (1, 1), (3, 50)]))
def test_culled_collision_check_equals_the_check_over_every_pair(data, sizes):
    group, chunk = sizes
    with (
        mock.patch.object(broad_phase, "CULL_GROUP", group),
        mock.patch.object(broad_phase, "PAIR_CHUNK", chunk),
    ):
        culled = _run_collision(data, True)
    full = _run_collision(data, False)
    assert_same_collision(culled, full)
    stats = culled[3]
    t, _, _, _, _, _, boxes = data
    assert stats["candidates"] <= len(t) * len(boxes)


# --------------------------------------------------------------- whole reports, real plans
def _verify_plan(plan, cull: bool) -> dict:
    with mock.patch.object(verify_mod, "BROAD_PHASE", cull):
        return tv.run(plan)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**32 - 1), st.integers(1, 30), st.sampled_from([0.0, 0.3, 1.0]))
@example(385, 6, 0.0)  # its boxes once reached above the room
def test_culled_verifier_report_equals_the_unculled_one(seed, count, near_window):
    """The synthetic plan of test_verify (a flight, a pick, a hover) among random boxes along its
    way: every check's verdict, worst and time, the minimum and the phase minima are the same with
    and without the broad phase (only the collision check reads the obstacles, and it agrees)."""
    rng = np.random.default_rng(seed)
    plan = copy.deepcopy(tv.VALID)
    if near_window:
        tv.near_task(plan, near_window, near_window)
    s = plan.samples
    extra = []
    for i in range(count):
        k = int(rng.integers(0, len(s.t)))
        centre = (s.base_position[k] if rng.random() < 0.6 else s.ee_position[k]) + rng.normal(
            scale=0.7, size=3
        )
        extra.append(
            {
                "name": f"x{i}",
                # inside the fixture's room, -5 .. 5 m by 0 .. 4 m (z above 4 made an invalid
                # scene: seed 385, count 6)
                "center": [float(c) for c in np.clip(centre, [-4.9, -4.9, 0.1], [4.9, 4.9, 3.9])],
                "size": [float(x) for x in rng.uniform(0.03, 0.6, 3)],
                "yaw_deg": float(rng.uniform(-180.0, 180.0)),
            }
        )
    plan.scene = tv.scene_with(*extra)
    a, b = _verify_plan(plan, True), _verify_plan(plan, False)
    assert a["ok"] == b["ok"]
    for name in verify_mod.CHECK_NAMES:
        ca, cb = a["checks"][name], b["checks"][name]
        assert ca["ok"] == cb["ok"] and ca["at_t"] == cb["at_t"], (name, ca, cb)
        assert (ca["worst"] is None) == (cb["worst"] is None)
        if ca["worst"] is not None:
            assert abs(ca["worst"] - cb["worst"]) <= 1e-9, (name, ca, cb)
        assert _masked(ca["detail"]) == _masked(cb["detail"]), name
    assert abs(a["min_clearance_m"] - b["min_clearance_m"]) <= 1e-9
    for phase, value in a["min_clearance_by_phase"].items():
        other = b["min_clearance_by_phase"][phase]
        assert (value is None) == (other is None) and (value is None or abs(value - other) <= 1e-9)


# ---------------------------------------------------------------------------- what it saves
def test_far_obstacles_are_culled_and_near_ones_kept():
    """10,000 boxes on a floor 1.5 m below the flight, one 5 cm from the sphere: the broad phase
    keeps a few pairs per sample near that one, not samples x 10,000; the minimum is the 5 cm."""
    m = 500
    t = np.arange(m) * 0.01
    p_B = np.column_stack([np.linspace(0.0, 5.0, m), np.zeros(m), np.full(m, 2.0)])
    rng = np.random.default_rng(1)
    boxes = [
        NS(
            name=f"floor-{i}",
            center=np.array([*rng.uniform(-20, 20, 2), 0.2]),
            size=np.full(3, 0.2),
            yaw=float(rng.uniform(-3, 3)),
        )
        for i in range(10_000)
    ]
    boxes.append(
        NS(
            name="lamp",
            center=np.array([2.5, 0.0, 2.0 + 0.5 + 0.05 + 0.1]),
            size=np.full(3, 0.2),
            yaw=0.0,
        )
    )
    near = np.zeros(m, dtype=bool)
    check, clearance, by_phase, stats = verify_mod._collision(
        t,
        p_B,
        p_B,
        np.zeros((0, 3)),
        near,
        np.zeros(m),
        boxes,
        PARAMS.r_S,
        PARAMS.l_C,
        PARAMS.rotor_thickness,
        1e-6,
        True,
    )
    assert check["ok"] and abs(clearance - 0.05) < 1e-12
    assert "'lamp' (sphere)" in check["detail"] and by_phase["flying"] == clearance
    assert stats["candidates"] < 0.001 * m * len(boxes), stats  # the cost, counted not timed
