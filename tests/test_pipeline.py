"""The whole planner on the paper's scenes (issues 3 and 4, "done means"), checked from the plan's
samples with code of the test's own, plus the failures a user meets first."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from planner_core.frames import yaw_matrix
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
        assert np.abs(s.base_velocity[i]).max() < 1e-9 and np.abs(s.base_acceleration[i]).max() < 1e-9
    assert np.allclose(s.base_position[0], paper_plan.scene.start) and np.allclose(s.base_position[-1], paper_plan.scene.end)
    base = paper_plan.base
    for m in paper_plan.manipulations:
        assert np.linalg.norm(base.evaluate([m.t_G])[0] - m.base_position) < 1e-3
        assert np.abs(base.evaluate([m.t_G], 1)).max() < 1e-6
        # Inside the designed polyhedron over [t_B, t_G + t_grip] (and the retract):
        ts = np.linspace(m.t_B, m.t_retracted, 400)
        local = (m.position - base.evaluate(ts)) @ yaw_matrix(m.yaw)
        assert np.all(local >= paper_plan.w_min - 1e-6) and np.all(local <= paper_plan.w_max + 1e-6)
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
    d["obstacles"].append({"name": "lip", "center": [o[0] + 0.09, o[1], o[2] + 0.02], "size": [0.04, 0.3, 0.04]})
    p = plan(parse_scene(d))
    assert not p.ok and p.failure.stage == "collision" and p.failure.obstacle == "lip"
    assert "lip" in p.failure.reason and p.failure.task == 0
    assert p.samples is not None and p.manipulations[0].collision_free is False  # the best attempt is kept


def test_no_avoidance_runs_one_qp_per_phase():
    p = plan(load_scene(SCENES / "collision_avoidance.json"), avoidance=False)
    assert p.no_avoidance and all(m.collision_iterations == 2 for m in p.manipulations)


def test_grasp_inside_an_obstacle_fails_at_the_grasp_stage():
    d = scene_to_dict(load_scene(SCENES / "aerial_retrieval.json"))
    o = d["tasks"][0]["position"]
    d["obstacles"].append({"name": "cover", "center": [o[0], o[1], o[2] + 0.5], "size": [0.6, 0.6, 0.3]})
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
    d["obstacles"].append({"name": "lip", "center": [o[0] + 0.09, o[1], o[2] + 0.02], "size": [0.04, 0.3, 0.04]})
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
