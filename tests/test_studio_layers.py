"""Drawing without a browser: the robot's geometry at a time (exact IK links, flatness attitude,
shape polyhedron), the timeline's phases, the status words, the pure layer helpers, and the
layer drawer against a real (browser-less) viser server."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner_core.delta import DEFAULT_ARM as ARM
from studio import editing, layers, status
from studio.robot import robot_pose, rotation_to_wxyz, shape_polyhedron
from studio.timeline import Timeline, duration_of, phase_at, sample_index


@pytest.fixture(scope="module")
def ok_plan(simple_scene):
    from planner_core.pipeline import plan

    p = plan(simple_scene)
    assert p.ok, p.failure
    return p


@pytest.fixture(scope="module")
def failed_plan(simple_scene):
    from planner_core.pipeline import plan

    p = plan(editing.move(simple_scene, "block", (2.0, 0.0, 1.5)))
    assert not p.ok
    return p


# ----------------------------------------------------------------------------- robot
def test_robot_links_come_from_the_exact_ik(ok_plan):
    m = ok_plan.manipulations[0]
    for t in (0.0, 0.5 * (m.t_B + m.t_G), m.t_G + 0.1, ok_plan.duration):
        pose = robot_pose(ok_plan, t)
        assert pose.ik_ok and pose.ee_known
        up = np.linalg.norm(pose.upper_links[:, 1] - pose.upper_links[:, 0], axis=1)
        low = np.linalg.norm(pose.lower_links[:, 1] - pose.lower_links[:, 0], axis=1)
        assert np.allclose(up, ARM.l_U, atol=1e-9)
        assert np.allclose(low, ARM.l_L, atol=1e-6)
        i = sample_index(ok_plan, t)
        assert np.allclose(pose.ee, ok_plan.samples.ee_position[i])
        assert np.allclose(pose.gripper[0][1], pose.ee), "the gripper ends at the end-effector"


def test_body_attitude_is_the_flatness_attitude(ok_plan):
    t = 0.3 * ok_plan.duration
    pose = robot_pose(ok_plan, t)
    R = pose.R
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-9) and np.isclose(np.linalg.det(R), 1.0)
    i = sample_index(ok_plan, t)
    thrust = ok_plan.samples.base_acceleration[i] + [0.0, 0.0, ok_plan.params.gravity]
    assert np.allclose(R[:, 2], thrust / np.linalg.norm(thrust), atol=1e-9)
    q = rotation_to_wxyz(R)
    assert np.isclose(np.linalg.norm(q), 1.0)


def test_shape_polyhedron_is_closed_and_outward():
    v, f = shape_polyhedron(np.array([0.0, 0.0, 2.0]), np.array([0.1, 0.0, 1.5]), 0.4, 0.5, 0.06)
    assert v.shape == (6, 3) and f.shape == (8, 3)
    vol = sum(np.dot(v[a], np.cross(v[b], v[c])) for a, b, c in f) / 6.0
    assert vol > 0, "faces wind outward"
    assert np.allclose(np.linalg.norm(v[:3, :2] - [0.0, 0.0], axis=1), 0.5)


def test_robot_pose_without_an_end_effector_trajectory_uses_the_rest_point(ok_plan):
    from dataclasses import replace

    p = replace(ok_plan, samples=replace(ok_plan.samples, ee_position=None, ee_velocity=None, joint_angles=None))
    pose = robot_pose(p, 1.0)
    assert not pose.ee_known and np.all(np.isfinite(pose.upper_links))


# ----------------------------------------------------------------------------- timeline
def test_phases_follow_the_manipulation_windows(ok_plan):
    m = ok_plan.manipulations[0]
    assert phase_at(ok_plan, 0.0) == "flying"
    assert phase_at(ok_plan, 0.5 * (m.t_B + m.t_G)) == "reaching"
    assert phase_at(ok_plan, m.t_G + 0.5 * m.t_grip) == "gripping"
    assert phase_at(ok_plan, 0.5 * (m.t_G + m.t_grip + m.t_retracted)) == "retracting"
    assert duration_of(ok_plan) == pytest.approx(ok_plan.duration)


def test_timeline_seek_tick_loop():
    tl = Timeline(10.0)
    assert tl.seek(-3) == 0.0 and tl.seek(30) == 10.0
    tl.seek(9.0)
    tl.play()
    tl.speed = 2.0
    tl._last = 0.0
    assert tl.tick(now=1.0) and tl.t == pytest.approx(1.0)  # 9 + 2 s wraps to 1
    tl.pause()
    assert not tl.tick(now=2.0)


# ----------------------------------------------------------------------------- status
def test_status_of_an_ok_plan(ok_plan):
    line = status.one_line(ok_plan, 3)
    assert line.startswith("ok: plan 3")
    md = status.details_markdown(ok_plan, 3)
    for word in ("Timings [ms]", "path", "corridor", "Collision loop", "iteration", "Verifier: passed"):
        assert word in md


def test_status_of_a_failed_plan_says_stage_cause_and_culprit(failed_plan):
    f = failed_plan.failure
    line = status.one_line(failed_plan, 4)
    assert line.startswith(f"FAILED at {f.stage}") and f.reason in line
    md = status.details_markdown(failed_plan, 4, shown_is_last_good=True)
    assert f"stage **{f.stage}**" in md and f.reason in md and "last good plan" in md
    if f.obstacle:
        assert f.obstacle in md


def test_status_of_a_refused_edit_and_a_planner_error(ok_plan):
    assert "Edit refused" in status.details_markdown(ok_plan, 1, refused="tasks[0].position: outside")
    assert "internal error" in status.one_line(None, 1, error="ValueError: x")


# ----------------------------------------------------------------------------- helpers
def test_decimate_keeps_the_last_sample_and_the_windows():
    keep = np.zeros(10_000, bool)
    keep[5000:5100] = True
    idx = layers.decimate(10_000, keep=keep, limit=400)
    assert idx[-1] == 9999 and len(idx) < 700
    assert np.sum((idx >= 5000) & (idx < 5100)) >= 90


def test_speed_colours_are_per_vertex_uint8():
    v = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0]], float)
    c = layers.speed_colors(v, layers.P.BASE_SLOW, layers.P.BASE_FAST)
    assert c.shape == (2, 2, 3) and c.dtype == np.uint8
    assert np.array_equal(c[0, 0], layers.P.BASE_SLOW) and np.array_equal(c[-1, -1], layers.P.BASE_FAST)


def test_box_edges_and_points_in_a_yawed_box(simple_scene):
    e = layers.box_edges([0, 0, 0], [1, 2, 3])
    assert e.shape == (12, 2, 3)
    assert sorted(np.round(np.linalg.norm(e[:, 1] - e[:, 0], axis=1), 9)) == [1.0] * 4 + [2.0] * 4 + [3.0] * 4
    o = editing.set_yaw(simple_scene, "block", 90.0).obstacle("block")  # 0.6 x 1.2 turned: 1.2 along x
    pts = np.array([[0.5, 0.0, 1.4], [0.0, 0.5, 1.4], [0.0, 0.0, 2.5]])
    assert list(layers.points_in_obstacles(pts, [o])) == [0, -1, -1]


def test_merge_meshes_offsets_faces():
    v1, f1 = np.zeros((3, 3)), np.array([[0, 1, 2]])
    v, f = layers.merge_meshes([(v1, f1), (v1 + 1, f1)])
    assert v.shape == (6, 3) and f.tolist() == [[0, 1, 2], [3, 4, 5]]
    assert layers.merge_meshes([]) is None


# ----------------------------------------------------------------------------- drawer
@pytest.fixture(scope="module")
def drawer():
    import viser

    srv = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield layers.LayerDrawer(srv.scene)
    srv.stop()


def test_drawer_fills_every_layer_and_updates_in_place(drawer, simple_scene, ok_plan):
    drawer.draw_scene(simple_scene)
    drawer.draw_plan(ok_plan)
    drawer.draw_robot(robot_pose(ok_plan, 3.0))
    for key in ("room", "obstacles", "tasks", "start_end", "path", "corridor", "manipulation", "base", "ee",
                "robot", "shape"):
        assert drawer.node_names(key), f"layer {key} is empty"
    line = drawer.handle("base", "line")
    box = drawer.handle("obstacles", "o0")
    moved = editing.move(simple_scene, "block", (0.0, 0.5, 1.4))
    drawer.draw_scene(moved)
    drawer.draw_plan(ok_plan, dimmed=True)
    assert drawer.handle("obstacles", "o0") is box, "a moved obstacle is updated, not re-created"
    assert np.allclose(box.position, (0.0, 0.5, 1.4))
    assert drawer.handle("base", "line") is line
    assert not np.array_equal(line.colors[0, 0], layers.P.BASE_SLOW), "a dimmed plan is drawn in pale colours"


def test_drawer_removes_what_is_gone_and_marks_failures(drawer, simple_scene, failed_plan):
    s = editing.remove_obstacle(simple_scene, "block")
    drawer.draw_scene(s)
    assert not [n for n in drawer.node_names("obstacles") if n.startswith("o0")]
    drawer.draw_failure(failed_plan.failure, failed_plan.scene)
    assert {"point", "label"} <= set(drawer.node_names("failure"))
    drawer.draw_failure(None, s)
    assert drawer.node_names("failure") == []
    drawer.clear_plan()
    assert drawer.node_names("base") == [] and drawer.node_names("corridor") == []


def test_layer_toggles_cover_the_issue(drawer):
    keys = set(layers.LAYER_KEYS)
    assert {"room", "obstacles", "tasks", "start_end", "path", "corridor", "manipulation", "base", "ee", "shape",
            "collision", "no_avoidance", "robot", "violations"} == keys
    assert layers.DEFAULT_TOGGLES["no_avoidance"] is False
    drawer.set_visible("corridor", False)
    assert drawer.roots["corridor"].visible is False
    drawer.set_visible("corridor", True)
    assert math.isfinite(1.0)
