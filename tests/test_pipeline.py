"""The whole planner on the paper's scenes (issues 3 and 4, "done means"), checked from the plan's
samples with code of the test's own, plus the failures a user meets first."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from planner_core.frames import yaw_matrix
from planner_core.params import Params
from planner_core.pipeline import plan
from planner_core.scene import load_scene, parse_scene, scene_to_dict

SCENES = Path(__file__).resolve().parent.parent / "scenes"
PAPER = ["collision_avoidance", "aerial_retrieval", "aerial_transport"]


@pytest.fixture(scope="module", params=PAPER)
def paper_plan(request):
    return plan(load_scene(SCENES / f"{request.param}.json"))


def test_paper_scene_plans_and_verifies(paper_plan):
    p = paper_plan
    assert p.ok, p.failure
    assert p.verification["ok"] and all(c["ok"] for c in p.verification["checks"].values())
    assert all(m.collision_free for m in p.manipulations)
    assert len(p.manipulations) == len(p.scene.tasks)


def test_base_stays_in_its_corridor_and_limits(paper_plan):
    s, par = paper_plan.samples, paper_plan.params
    assert np.abs(s.base_velocity).max() <= par.base_v_max + 1e-6
    assert np.abs(s.base_acceleration).max() <= par.base_a_max + 1e-6
    for t, p in zip(s.t, s.base_position):
        spans = [c for c in paper_plan.corridor if c.t_start - 1e-9 <= t <= c.t_end + 1e-9]
        assert spans, t
        assert min(float(np.max(c.A @ p - c.b)) for c in spans) <= 1e-6, t


def test_rest_at_start_and_end_and_at_the_grasp(paper_plan):
    s = paper_plan.samples
    for i in (0, -1):
        assert (
            np.abs(s.base_velocity[i]).max() < 1e-9 and np.abs(s.base_acceleration[i]).max() < 1e-9
        )
    assert np.allclose(s.base_position[0], paper_plan.scene.start) and np.allclose(
        s.base_position[-1], paper_plan.scene.end
    )
    base = paper_plan.base
    for m in paper_plan.manipulations:
        assert np.linalg.norm(base.evaluate([m.t_G])[0] - m.base_position) < 1e-3
        assert np.abs(base.evaluate([m.t_G], 1)).max() < 1e-6
        # Inside the designed polyhedron over the grip:
        ts = np.linspace(m.t_G, m.t_G + m.t_grip, 100)
        local = (m.position - base.evaluate(ts)) @ yaw_matrix(m.yaw)
        assert np.all(local >= paper_plan.w_min - 1e-6) and np.all(local <= paper_plan.w_max + 1e-6)
        # ... and on the straight line from the hover point before it, from the departure point
        # after.
        for t0, t1, p_far in (
            (m.t_approach, m.t_G, m.hover_point),
            (m.t_G + m.t_grip, m.t_depart, m.depart_point),
        ):
            ts = np.linspace(t0, t1, 200)
            d = base.evaluate(ts) - m.base_position
            u = (p_far - m.base_position) / np.linalg.norm(p_far - m.base_position)
            across = d - np.outer(d @ u, u)
            assert (
                np.linalg.norm(across, axis=1).max()
                <= paper_plan.params.approach_tube_halfwidth * np.sqrt(2) + 1e-6
            )
        assert np.allclose(base.evaluate([m.t_approach])[0], m.hover_point, atol=1e-6)
        assert np.allclose(base.evaluate([m.t_depart])[0], m.depart_point, atol=1e-6)
        # The arm works within the tube's flight: it reaches no earlier than the base enters it.
        assert (
            m.t_approach - 1e-9 <= m.t_B < m.t_G
            and m.t_G + m.t_grip < m.t_retracted <= m.t_depart + 1e-9
        )
        # The EE holds the object during the grip.
        grip = (s.t >= m.t_G) & (s.t <= m.t_G + m.t_grip)
        assert np.abs(s.ee_position[grip] - m.position).max() < 1e-6


def test_joint_angles_exist_everywhere(paper_plan):
    q = paper_plan.samples.joint_angles
    assert q.shape == (len(paper_plan.samples.t), 3) and np.all(np.isfinite(q))


def test_plan_file_round_trips_as_json(paper_plan, tmp_path):
    out = tmp_path / "plan.json"
    paper_plan.save(out)
    d = json.loads(out.read_text())
    assert d["status"] == "ok" and d["format"] == "aerial-pnp/plan@1"
    assert set(d["timings_ms"]) >= {"path", "corridor", "base_trajectory", "ee_trajectory", "total"}


def _scene(**changes):
    d = scene_to_dict(load_scene(SCENES / "aerial_retrieval.json"))
    d.update(changes)
    return parse_scene(d)


@pytest.mark.parametrize("yaw_deg", [37.0, -115.0])
def test_yaw_off_the_axes_is_exactly_feasible(yaw_deg):
    d = scene_to_dict(load_scene(SCENES / "aerial_retrieval.json"))
    d["tasks"][0]["yaw_deg"] = yaw_deg
    p = plan(parse_scene(d))
    assert p.ok, p.failure
    m = p.manipulations[0]
    s = p.samples
    sel = (s.t >= m.t_B) & (s.t <= m.t_retracted)
    local = (s.ee_position[sel] - s.base_position[sel]) @ yaw_matrix(math.radians(yaw_deg))
    assert np.all(local >= p.w_min - 1e-6) and np.all(local <= p.w_max + 1e-6)
    assert np.allclose(s.base_yaw[sel], math.radians(yaw_deg))


def test_obstacle_at_the_grasp_pose_fails_naming_it_and_keeps_the_attempt():
    d = scene_to_dict(load_scene(SCENES / "aerial_retrieval.json"))
    o = d["tasks"][0]["position"]
    d["obstacles"].append(
        {"name": "lip", "center": [o[0] + 0.09, o[1], o[2] + 0.02], "size": [0.04, 0.3, 0.04]}
    )
    p = plan(parse_scene(d))
    assert not p.ok and p.failure.stage == "collision" and p.failure.obstacle == "lip"
    assert "lip" in p.failure.reason and p.failure.task == 0
    assert (
        p.samples is not None and p.manipulations[0].collision_free is False
    )  # the best attempt is kept


def test_no_avoidance_runs_one_qp_per_phase():
    p = plan(load_scene(SCENES / "collision_avoidance.json"), avoidance=False)
    assert p.no_avoidance and all(m.collision_iterations == 2 for m in p.manipulations)


def test_grasp_inside_an_obstacle_fails_at_the_grasp_stage():
    d = scene_to_dict(load_scene(SCENES / "aerial_retrieval.json"))
    o = d["tasks"][0]["position"]
    d["obstacles"].append(
        {"name": "cover", "center": [o[0], o[1], o[2] + 0.5], "size": [0.6, 0.6, 0.3]}
    )
    p = plan(parse_scene(d))
    assert p.failure.stage == "grasp" and p.failure.obstacle == "cover" and p.failure.task == 0
    assert p.base is None


def test_no_tasks_flies_start_to_end():
    p = plan(_scene(tasks=[], end=[1.5, 1.5, 2.0]))
    assert p.ok, p.failure
    assert np.allclose(p.samples.base_position[-1], [1.5, 1.5, 2.0])


def test_an_internal_error_becomes_a_failure_of_its_stage(monkeypatch):
    import planner_core.pipeline as pipeline

    def broken(*a, **k):
        raise ZeroDivisionError("boom")

    monkeypatch.setattr(pipeline.corridor_mod, "decompose", broken)
    p = plan(load_scene(SCENES / "aerial_retrieval.json"))
    assert p.status == "failed" and p.failure.stage == "corridor"
    assert "ZeroDivisionError" in p.failure.reason and p.paths  # what came before is kept


def test_collision_stretches_are_in_the_plan():
    d = scene_to_dict(load_scene(SCENES / "aerial_retrieval.json"))
    o = d["tasks"][0]["position"]
    d["obstacles"].append(
        {"name": "lip", "center": [o[0] + 0.09, o[1], o[2] + 0.02], "size": [0.04, 0.3, 0.04]}
    )
    p = plan(parse_scene(d), avoidance=False)
    (m,) = p.manipulations
    assert m.collision_stretches and all(s["obstacle"] == "lip" for s in m.collision_stretches)
    st = m.collision_stretches[0]
    assert m.t_B <= st["t_start"] <= st["t_end"] <= m.t_retracted
    assert sum(s["length_m"] for s in m.collision_stretches) == pytest.approx(m.collision_length_m)
    assert json.loads(json.dumps(p.to_dict()))["manipulations"][0]["collision_stretches"]


def test_the_yawed_scene_file_plans():
    p = plan(load_scene(SCENES / "yawed_pick.json"))
    assert p.ok, p.failure
    assert p.manipulations[0].yaw == pytest.approx(math.radians(37.0))
    assert p.verification["checks"]["geometric_feasibility"]["ok"]


# ----------------------------------------------------------------- near a task: the real shape
def _sphere_overlap(p, scene, r_S):
    """How deep the flying sphere at ``p`` would reach into the nearest obstacle [m] (positive:
    overlap)."""
    from planner_core.grasp import box_distance

    return max(r_S - box_distance(p, ob) for ob in scene.obstacles)


def test_example_1_collides_without_avoidance_and_not_with_it():
    scene = load_scene(SCENES / "collision_avoidance.json")
    bare = plan(scene, avoidance=False)
    (m,) = bare.manipulations
    stretches = [s for s in m.collision_stretches if s["obstacle"] != "screen-1"]
    # The paper's is 0.26 m; here the reach is as short as its QP allows, and still meets the ledge.
    assert stretches and max(s["length_m"] for s in stretches) >= 0.01
    assert {s["obstacle"] for s in stretches} <= {"ledge-1", "block-2", "block-3", "block-4"}
    avoided = plan(scene)
    (a,) = avoided.manipulations
    assert avoided.ok, avoided.failure
    assert a.collision_free and a.collision_iterations > 2  # the loop had work to do
    # The obstacle is inside the flying sphere at the base position: only the real shape allows it.
    assert _sphere_overlap(a.base_position, scene, avoided.params.r_S) > 0.0
    assert avoided.verification["min_clearance_by_phase"]["near_task"] > 0.0


@pytest.mark.parametrize("name", ["bin_pick", "cups_pick"])
def test_picks_in_clutter_plan_and_verify(name):
    scene = load_scene(SCENES / f"{name}.json")
    p = plan(scene)
    assert p.ok, p.failure
    m = p.manipulations[0]
    # The clutter is within the sphere at the base position and at the hover point it is clear.
    assert _sphere_overlap(m.base_position, scene, p.params.r_S) > 0.05
    assert _sphere_overlap(m.hover_point, scene, p.params.r_S) < 0.0
    assert m.t_approach <= m.t_B < m.t_G < m.t_retracted <= m.t_depart
    assert np.linalg.norm(m.approach_direction) == pytest.approx(1.0)
    assert m.base_choice["reason"] == "default"


def test_a_ledge_under_the_gripper_still_fails_naming_it():
    d = scene_to_dict(load_scene(SCENES / "cups_pick.json"))
    o = d["tasks"][0]["position"]
    d["obstacles"].append(
        {"name": "ledge", "center": [o[0], o[1], o[2] - 0.05], "size": [0.3, 0.3, 0.04]}
    )
    p = plan(parse_scene(d))
    assert p.failure.stage == "collision" and p.failure.obstacle == "ledge" and p.failure.task == 0
    assert "grasp pose" in p.failure.reason


def _shelf_edge_scene():
    """A shelf edge 0.14 m below the rotor plane beside the grasp: with the base at p_Bf the rotor
    disk and the arm cannot pass it; 6 cm higher in the manipulation polyhedron they can."""
    return parse_scene(
        {
            "format": "aerial-pnp/scene@1",
            "title": "shelf edge",
            "bounds": {"min": [-2, -2, 0], "max": [2, 2, 3]},
            "resolution": 0.1,
            "start": [-1.2, 0.0, 1.6],
            "end": [-1.2, 0.0, 1.6],
            "tasks": [{"kind": "pick", "position": [0.0, 0.0, 1.0]}],
            "obstacles": [
                {
                    "name": "post",
                    "center": [0, 0, 0.46],
                    "size": [0.1, 0.1, 0.92],
                    "kind": "support",
                },
                {"name": "shelf-edge", "center": [0.49, 0.0, 1.26], "size": [0.2, 0.6, 0.2]},
            ],
        }
    )


def test_the_base_helps_where_the_arm_alone_cannot():
    scene = _shelf_edge_scene()
    alone = plan(scene, base_helps=False)
    assert not alone.ok and alone.failure.obstacle == "shelf-edge" and alone.failure.task == 0
    helped = plan(scene)
    assert helped.ok, helped.failure
    m = helped.manipulations[0]
    assert (
        m.base_choice["reason"].startswith("base helps:")
        and "shelf-edge" in m.base_choice["reason"]
    )
    assert m.base_choice["candidates_tried"] >= 1
    p_Bf = np.array([0.0, 0.0, 1.0]) - 0.5 * (helped.w_min + helped.w_max)
    assert np.linalg.norm(m.base_position - p_Bf) > 0.01  # the base grasps from elsewhere
    local = (m.position - m.base_position) @ yaw_matrix(m.yaw)
    assert np.all(local >= helped.w_min) and np.all(
        local <= helped.w_max
    )  # the object still in W_R
    assert "base_helps" in helped.timings_ms
    saved = json.loads(json.dumps(helped.to_dict()))["manipulations"][0]
    assert saved["base_choice"]["offset"] == list(m.base_choice["offset"])
    assert {"t_approach", "t_depart", "approach_direction", "hover_point"} <= set(saved)


def test_a_yaw_tolerance_lets_the_base_turn():
    from planner_core.approach import BaseChoice, helper_choices
    from planner_core.scene import Task

    t = Task(kind="pick", position=(0.0, 0.0, 1.0), yaw_deg=10.0, yaw_tolerance_deg=30.0)
    yaws = sorted(
        round(math.degrees(c.yaw), 6)
        for c in helper_choices(t, Params(), BaseChoice())
        if c.reason == "another yaw"
    )
    assert yaws == [-20.0, -5.0, 25.0, 40.0]
    assert not [
        c
        for c in helper_choices(Task(kind="pick", position=(0, 0, 1.0)), Params(), BaseChoice())
        if c.reason == "another yaw"
    ]
    assert len(helper_choices(t, Params(base_helps_candidates=5), BaseChoice())) == 5


def test_a_rotor_strike_near_the_task_is_caught():
    """A hand-broken plan: a verified pick, then a small box put where only the rotor disk is, at
    the grip (0.45 m from the base between two arms of the rotor triangle, at rotor height): the
    shape polyhedron misses it, the verifier does not."""
    from planner_core.verify import verify

    p = plan(load_scene(SCENES / "cups_pick.json"))
    assert p.ok, p.failure
    m = p.manipulations[0]
    ang = m.yaw + math.pi / 3
    c = m.base_position + 0.45 * np.array([math.cos(ang), math.sin(ang), 0.0])
    d = scene_to_dict(p.scene)
    d["obstacles"].append({"name": "strut", "center": c.tolist(), "size": [0.04, 0.04, 0.04]})
    broken = parse_scene(d)
    v = verify(broken, p.params, p.w_min, p.w_max, p.samples, p.manipulations, p.corridor)
    col = v["checks"]["collision"]
    assert not col["ok"] and "strut" in col["detail"] and "rotor disk" in col["detail"]
    assert m.t_approach <= col["at_t"] <= m.t_depart


def test_the_base_turns_where_the_arm_alone_meets_a_lip():
    """A lip 8 cm from the object reaches into the arm's shape at the grasp pose (a corner of the
    gripper triangle points at it): the collision loop cannot help, turning the base by 60 degrees
    (the task allows it) puts a side of the triangle there instead."""
    d = scene_to_dict(load_scene(SCENES / "aerial_retrieval.json"))
    o = d["tasks"][0]["position"]
    d["tasks"][0]["yaw_tolerance_deg"] = 60.0
    d["obstacles"].append(
        {"name": "lip", "center": [o[0] + 0.10, o[1], o[2] + 0.015], "size": [0.04, 0.3, 0.03]}
    )
    scene = parse_scene(d)
    alone = plan(scene, base_helps=False)
    assert alone.failure.stage == "collision" and alone.failure.obstacle == "lip"
    helped = plan(scene)
    assert helped.ok, helped.failure
    m = helped.manipulations[0]
    assert abs(abs(math.degrees(m.yaw)) - 60.0) < 1e-6 and "another yaw" in m.base_choice["reason"]
    assert m.collision_free and helped.verification["checks"]["collision"]["ok"]


def test_a_start_too_near_a_box_is_refused_with_the_margin_in_parts():
    d = scene_to_dict(load_scene(SCENES / "aerial_retrieval.json"))
    x, y, z = d["start"]
    d["obstacles"].append({"name": "crate", "center": [x + 0.69, y, z], "size": [0.4, 0.4, 0.4]})
    p = plan(parse_scene(d))
    assert not p.ok and p.failure.stage == "path" and p.failure.obstacle == "crate"
    why = p.failure.reason
    # 0.49 m from the crate's face: the message says what the clearance the path keeps is made of.
    assert "0.490 m" in why and "r_S 0.500 m" in why and "face-point lattice" in why, why
    assert "corridor overlap radius 0.050 m" in why and "0.585 m" in why, why


def test_a_signal_inside_compiled_code_stops_the_plan(monkeypatch):
    """numba turns a KeyboardInterrupt raised during a kernel into a SystemError: it must still stop
    the plan, not end as an 'internal error' failure."""
    import planner_core.pipeline as pl

    def interrupted(*a, **k):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as e:
            raise SystemError(
                "<built-in function astar> returned a result with an exception set"
            ) from e

    monkeypatch.setattr(pl, "plan_legs", interrupted)
    with pytest.raises(KeyboardInterrupt):
        plan(load_scene(SCENES / "aerial_retrieval.json"))
    monkeypatch.setattr(pl, "plan_legs", lambda *a, **k: 1 / 0)  # a bug still becomes a failed plan
    p = plan(load_scene(SCENES / "aerial_retrieval.json"))
    assert not p.ok and "internal error" in p.failure.reason


def test_base_helps_moving_on_from_an_attempt_that_failed_at_an_earlier_task():
    """Found by scripts/fuzz: a base-helps attempt for task k that failed at an earlier task has
    no manipulation k; annotating it raised IndexError instead of returning the plan."""
    from pathlib import Path

    from planner_core.scene import load_scene

    scene = load_scene(Path(__file__).parent / "regressions" / "base_helps_moved_on.json")
    p = plan(scene)
    assert p.status in ("ok", "failed") and (p.ok or p.failure is not None)


def test_example_1_from_above_keeps_the_arm_clear_and_reaches_near_its_bound():
    """Example 1 asks for the paper's way in (``approach_order`` "flight": the arm dodges the
    ledge). The planner's default comes straight down from above instead, where the retracted arm
    keeps clear: the reach and retract within 1.3 times the EE's own bound (issue 11), the flight
    no longer, a wider margin near the task."""
    scene = load_scene(SCENES / "collision_avoidance.json")
    paper = plan(scene)
    d = scene_to_dict(scene)
    d["params"] = {**d["params"], "approach_order": "arm_clear"}
    clear = plan(parse_scene(d))
    assert paper.ok and clear.ok, (paper.failure, clear.failure)
    (a,), (b,) = paper.manipulations, clear.manipulations
    assert a.base_choice["approach_arm_sweep_m"] < 0.0 <= b.base_choice["approach_arm_sweep_m"]
    assert np.allclose(b.approach_direction, [0.0, 0.0, 1.0])
    (arm,) = clear.quality["arm"]
    assert max(arm["reach_ratio"], arm["retract_ratio"]) <= 1.3
    assert clear.quality["flight_s"] <= paper.quality["flight_s"]
    near = "near_task"
    assert (
        clear.verification["min_clearance_by_phase"][near]
        > paper.verification["min_clearance_by_phase"][near]
    )
