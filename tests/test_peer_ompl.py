"""The OMPL peer (planner_core/peer_ompl.py, peer_ompl_shape.py, peer_ompl_timing.py,
peer_ompl_verify.py): it solves an open room and a bundled scene and its plans pass the verifier's
checks that apply; a peer plan that collides is caught; its validity checker is conservative
against the verifier's exact distances; its time scaling keeps its limits; a missing OMPL is one
clear line."""

from __future__ import annotations

import dataclasses
import json
import math
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner_core.bundled import resolve_scene
from planner_core.frames import yaw_matrices
from planner_core.params import Params
from planner_core.peer_ompl import PEERS, PeerUnavailable, ompl_modules, plan_peer
from planner_core.peer_ompl_shape import ShapeChecker
from planner_core.peer_ompl_timing import Profile
from planner_core.peer_ompl_verify import NOT_APPLICABLE, verify_peer
from planner_core.plan import Phase
from planner_core.scene import load_scene, parse_scene, scene_to_dict
from planner_core.scenegen import generate_scene
from planner_core.workspace import revised_workspace

pytest.importorskip("ompl")  # the test extra has it; a plain install says what to install
BUDGET_S = 60.0
"""A scene's time budget in these tests: a deadline, not a pace (RRT-Connect stops at its first
solution, BIT* refines as long again), wide enough for a loaded machine; 10 s once failed a
BIT* plan of bin_pick while two busy loops and browser tests shared the 2 cores."""


def open_room():
    return generate_scene(0, 0, density=0.0, room=4.5, max_tasks=2).scene


@pytest.fixture(scope="module")
def open_plan():
    p = plan_peer(open_room(), "rrtconnect", BUDGET_S)
    assert p.status == "ok", p.failure
    return p


def assert_verified(p, scene):
    v = p.verification
    assert v["ok"] and p.status == "ok", {k: c for k, c in v["checks"].items() if not c["ok"]}
    assert set(v["checks"]).isdisjoint(NOT_APPLICABLE)  # not run, said why
    assert set(v["not_applicable"]) == set(NOT_APPLICABLE)
    for name in ("collision", "reachability", "grasp_hold", "grasp_cone", "tilt", "tasks"):
        assert v["checks"][name]["ok"], name  # the problem's own checks all ran and passed
    assert len(p.manipulations) == len(scene.tasks)
    assert p.quality["flight_s"] > 0 and p.quality["bound_ratio"] >= 1.0


# --------------------------------------------------------------------------- solving
def test_the_peer_solves_an_open_room_and_its_plan_verifies(open_plan):
    assert_verified(open_plan, open_room())
    assert {str(ph) for ph in open_plan.samples.phase} == {
        "flying",
        "reaching",
        "gripping",
        "retracting",
    }


@pytest.mark.parametrize("planner", PEERS)
def test_the_peer_solves_a_bundled_scene_and_its_plan_verifies(planner):
    scene = load_scene(resolve_scene("bin_pick"))
    p = plan_peer(scene, planner, BUDGET_S)
    assert_verified(p, scene)
    assert [leg["to"] for leg in p.stats["legs"]] == ["task 0", "task 1", "the end"]


def test_the_peer_holds_the_tasks_yaw_and_grasps_from_above(open_plan):
    s, scene = open_plan.samples, open_room()
    for m, task in zip(open_plan.manipulations, scene.tasks):
        grip = (s.t >= m.t_G) & (s.t <= m.t_G + m.t_grip)
        assert np.allclose(s.ee_position[grip], task.position, atol=1e-6)
        reach = (s.t >= m.t_B) & (s.t <= m.t_G)
        offset = s.ee_position[reach] - np.asarray(task.position)
        assert np.allclose(offset[:, :2], 0.0, atol=1e-9) and (offset[:, 2] >= -1e-9).all()
        assert abs(math.remainder(m.yaw - task.yaw, 2 * math.pi)) < 1e-9


# --------------------------------------------------------------------------- caught
def test_a_peer_plan_that_collides_is_caught_by_the_verifier(open_plan):
    """The open room's plan, checked in the same room with a box put where it flies."""
    s = open_plan.samples
    flying = np.flatnonzero([str(ph) == "flying" for ph in s.phase])
    k = flying[len(flying) // 2]
    d = scene_to_dict(open_room())
    box = {"name": "in the way", "center": s.base_position[k].tolist(), "size": [0.3, 0.3, 0.3]}
    d["obstacles"] = list(d["obstacles"]) + [{**box, "yaw_deg": 0.0, "kind": "obstacle"}]
    scene = parse_scene(d, "<in the way>")
    params = scene.planner_params()
    ws = revised_workspace(params)
    v = verify_peer(scene, params, ws.w_min, ws.w_max, s, open_plan.manipulations)
    assert not v["ok"] and not v["checks"]["collision"]["ok"]
    assert "in the way" in v["checks"]["collision"]["detail"]
    assert v["min_clearance_m"] < 0
    others = {k: c["ok"] for k, c in v["checks"].items() if k != "collision"}
    assert all(others.values()), others  # the box changes nothing else


def test_a_peer_plan_flown_too_fast_is_caught(open_plan):
    """The same positions 1.5 times as fast (accelerations 2.25 times), the stated derivatives
    left as they were: caught by the derivatives, and by the tilt in flight (where the peer's arm
    works too, so the bound holds there; our planner's scope is the arm's windows)."""
    s = open_plan.samples
    fast = dataclasses.replace(s, t=s.t / 1.5, dt=s.dt / 1.5)
    scene = open_room()
    params = scene.planner_params()
    ws = revised_workspace(params)
    v = verify_peer(scene, params, ws.w_min, ws.w_max, fast, open_plan.manipulations)
    assert not v["ok"] and not v["checks"]["base_derivatives"]["ok"]
    tilt = v["checks"]["tilt"]
    assert not tilt["ok"] and "from the positions" in tilt["detail"]
    k = int(np.argmin(np.abs(fast.t - tilt["at_t"])))
    assert str(fast.phase[k]) == "flying"


# --------------------------------------------------------------------------- the checker's law
_SCENE = generate_scene(3, 1, density=1.0, room=4.5, max_tasks=1).scene
_PARAMS = _SCENE.planner_params()
_WS = revised_workspace(_PARAMS)
_CHECKER = ShapeChecker(_SCENE, _PARAMS, _WS.w_min, _WS.w_max, margin=0.01, tilted=False)


@settings(max_examples=8, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_a_configuration_the_checker_passes_is_clear_by_its_margin(seed):
    """Law: valid => the verifier's exact distance of the real shape (upright disk, polyhedron)
    to every obstacle is at least the margin. 400 configurations about the boxes at a time, the
    valid ones measured in one call of the verifier's collision check."""
    from planner_core import verify as V

    rng = np.random.default_rng(seed)
    boxes = _SCENE.planning_boxes()
    j = rng.integers(len(boxes), size=400)
    centre = np.array([boxes[i].center for i in j])
    half = 0.5 * np.array([boxes[i].size for i in j])
    p_B = centre + rng.uniform(-1.0, 1.0, (400, 3)) * (half + [0.6, 0.6, 0.7])
    e_B = _WS.w_min + rng.uniform(0.0, 1.0, (400, 3)) * (_WS.w_max - _WS.w_min)
    q_arm, ok = _CHECKER.arm.ik_body_many(e_B)
    yaw = rng.uniform(-math.pi, math.pi, 400)
    Q = np.column_stack([p_B, yaw, q_arm])
    valid = _CHECKER.valid(Q) & ok
    assert 0 < valid.sum() < 400  # both kinds met: the law is not vacuous
    p_E = p_B + np.einsum("nij,nj->ni", yaw_matrices(yaw), e_B)
    n = int(valid.sum())
    check, clearance, _, _ = V._collision(
        np.arange(n, dtype=float),
        p_B[valid],
        p_E[valid],
        np.tile([0.0, 0.0, 1.0], (n, 1)),
        np.ones(n, dtype=bool),
        yaw[valid],
        list(_SCENE.obstacles),
        _PARAMS.r_S,
        _PARAMS.l_C,
        _PARAMS.rotor_thickness,
        1e-9,
    )
    assert clearance >= 0.01 - 1e-9, (clearance, check["detail"])


def test_the_checker_refuses_the_shape_in_a_box_and_passes_it_in_the_open():
    e_B = 0.5 * (_WS.w_min + _WS.w_max)
    q_arm = _CHECKER.arm.ik_body(e_B)
    box = _SCENE.planning_boxes()[0]
    inside = np.concatenate([box.center, [0.0], q_arm])
    room = ShapeChecker(open_room(), _PARAMS, _WS.w_min, _WS.w_max, 0.01, tilted=True)
    middle = np.concatenate([[0.0, 0.0, 1.5], [0.0], q_arm])
    assert not _CHECKER.valid(inside[None])[0] and room.valid(middle[None])[0]


# --------------------------------------------------------------------------- time scaling
@settings(max_examples=50, deadline=None)
@given(st.floats(0.01, 50.0), st.floats(0.01, 50.0))
def test_the_profile_goes_from_rest_to_rest_within_its_limits(v, a):
    p = Profile.limited(v, a)
    t = np.linspace(0.0, p.T, 2001)
    s, sd, sdd = p(t)
    assert s[0] == 0.0 and abs(s[-1] - 1.0) < 1e-12 and abs(sd[0]) + abs(sd[-1]) < 1e-12
    assert (np.diff(s) >= -1e-15).all()
    assert sd.max() <= v * (1 + 1e-12) and np.abs(sdd).max() <= a * (1 + 1e-9)
    d = 1e-4 * p.T_a  # the derivatives are the position's (central differences inside)
    lo, hi = p(t[1:-1] - d), p(t[1:-1] + d)
    assert np.allclose((hi[0] - lo[0]) / (2 * d), sd[1:-1], rtol=0, atol=1e-5 * p.v_c + 1e-7)
    a_fd = (hi[1] - lo[1]) / (2 * d)  # and the acceleration's: the jerk is continuous too
    assert np.allclose(a_fd, sdd[1:-1], rtol=0, atol=1e-5 * a + 1e-7)


def test_chains_of_segments_agree_with_the_verifiers_derivatives():
    """Three straight segments of 1 cm to 1 m each way, then a grip: the stated derivatives
    agree with the positions' within the verifier's tolerances. Where one segment meets the next
    the jerk must not jump (a smoothstep ramp's did, and the second differences of 7 of 40 such
    chains were beyond the tolerance)."""
    from planner_core import verify as V
    from planner_core.peer_ompl_timing import Hold, JointLine, sample

    rng = np.random.default_rng(0)
    q0 = np.concatenate([[0.0, 0.0, 1.5, 0.3], _CHECKER.arm.ik_body(0.5 * (_WS.w_min + _WS.w_max))])
    for _ in range(12):
        qs = [q0]
        for _ in range(3):
            d = np.zeros(7)
            d[:3] = rng.normal(size=3) * rng.choice([0.01, 0.05, 0.3, 1.0])
            qs.append(qs[-1] + d)
        pieces = [JointLine(qs[k], qs[k + 1], Params(), _CHECKER.arm) for k in range(3)]
        p_E = pieces[-1].at(np.array([pieces[-1].T])).p_E[0]
        pieces.append(Hold(qs[-1][:3], 0.3, p_E, 0.5, Phase.GRIPPING))
        s = sample(pieces, 0.01)
        arrays = V._SampleArrays(s.t, s)
        c = V._Context(
            open_room(), Params(), _WS.w_min, _WS.w_max, arrays, s, [], [], _CHECKER.arm, 1e-6, None
        )
        assert V._check_base_derivatives(c)["ok"] and V._check_ee_derivatives(c)["ok"]


def test_the_time_scaling_keeps_the_base_and_arm_limits(open_plan):
    s, params = open_plan.samples, Params()
    assert np.abs(s.base_velocity).max() <= params.base_v_max
    assert np.abs(s.base_acceleration).max() <= params.base_a_max
    arm = np.array([str(ph) != "flying" for ph in s.phase])
    assert np.abs(s.ee_velocity[arm]).max() <= params.ee_v_max
    assert np.abs(s.ee_acceleration[arm]).max() <= params.ee_a_max


# --------------------------------------------------------------------------- the suite's side
def test_a_peer_item_is_plain_data_for_any_worker(tmp_path):
    """What Dask ships: the item through JSON, planned by ``plan_record`` like ours."""
    from planner_core.suite import Configuration, SuiteOptions, _scenes, plan_record, work_items

    opts = SuiteOptions(out=tmp_path, n=1, seed=0, density=0.0, room=4.5, max_tasks=1)
    items = work_items(_scenes(opts), [Configuration(), Configuration(planner="ompl:rrtconnect")])
    ours, peer = items
    assert ours["key"] != peer["key"] and peer["planner"] == "ompl:rrtconnect"
    rec = plan_record(json.loads(json.dumps(peer)))
    assert rec["planner"] == "ompl" and rec["peer"] == "ompl:rrtconnect"
    assert rec["status"] == "ok" and rec["verified"] and rec["key"] == peer["key"]
    assert rec["configuration"] == "ompl:rrtconnect" and rec["min_clearance_m"] > 0


def test_a_missing_ompl_is_one_clear_line(monkeypatch):
    monkeypatch.setitem(sys.modules, "ompl", None)  # what ``import ompl`` meets without it
    with pytest.raises(PeerUnavailable) as e:
        ompl_modules()
    assert "pip install 'aerial-pnp-studio[peers]'" in e.value.problem


def test_an_unknown_peer_is_refused():
    with pytest.raises(Exception, match="is not a peer; choose from rrtconnect, bitstar"):
        plan_peer(open_room(), "prm")


def test_no_function_of_the_peer_is_over_50_lines():
    import ast
    import inspect

    from planner_core import peer_ompl, peer_ompl_shape, peer_ompl_timing, peer_ompl_verify

    long = [
        (m.__name__, f.name, f.end_lineno - f.lineno + 1)
        for m in (peer_ompl, peer_ompl_shape, peer_ompl_timing, peer_ompl_verify)
        for f in ast.walk(ast.parse(inspect.getsource(m)))
        if isinstance(f, ast.FunctionDef) and f.end_lineno - f.lineno + 1 > 50
    ]
    assert long == []
