"""Drawing without a browser: the robot's geometry at a time (exact IK links, flatness attitude,
shape polyhedron), the verifier's collision model and its switch across the near-task window,
the timeline's phases, the status words, the pure layer helpers, and the layer drawer against a
real (browser-less) viser server, on the simple scene and on the paper's example 1 (approach
points and tubes, the no-avoidance comparison and its collision stretches)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner_core.delta import DEFAULT_ARM as ARM
from studio import editing, files, geometry, layers, palette, plan_layers, status
from studio.robot import collision_model, robot_pose, rotation_to_wxyz, shape_polyhedron
from studio.timeline import (
    Timeline,
    duration_of,
    model_at,
    near_task_at,
    near_task_window,
    phase_at,
    sample_index,
)


@pytest.fixture(scope="module")
def example1():
    """The paper's example 1 (``scenes/collision_avoidance.json``), planned with and without the
    collision loop."""
    from planner_core.pipeline import plan

    scene = files.read_scene(files.BUNDLED_DIR / "collision_avoidance.json")
    p, na = plan(scene), plan(scene, avoidance=False)
    assert p.ok, p.failure
    return p, na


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

    p = replace(
        ok_plan,
        samples=replace(ok_plan.samples, ee_position=None, ee_velocity=None, joint_angles=None),
    )
    pose = robot_pose(p, 1.0)
    assert not pose.ee_known and np.all(np.isfinite(pose.upper_links))


# ----------------------------------------------------------------------------- collision model
def _across(plan, t_edge: float) -> tuple[float, float]:
    """The sample times just before and at or after ``t_edge`` [s]."""
    t = plan.samples.t
    i = int(np.searchsorted(t, t_edge + 1e-9))
    j = int(np.searchsorted(t, t_edge - 1e-9)) - 1
    return float(t[j]), float(t[min(i, len(t) - 1)])


def test_the_collision_model_switches_at_t_approach_and_t_depart(ok_plan):
    from planner_core.collision import shape_vertices

    m = ok_plan.manipulations[0]
    t0, t1 = near_task_window(m)
    assert (t0, t1) == (m.t_approach, m.t_depart)
    before, inside = _across(ok_plan, t0)
    last, after = _across(ok_plan, t1)
    assert before < t0 <= inside and last <= t1 < after
    for t, kind in (
        (0.0, "sphere"),
        (before, "sphere"),
        (inside, "shape"),
        (0.5 * (m.t_G + m.t_retracted), "shape"),
        (last, "shape"),
        (after, "sphere"),
    ):
        cm = collision_model(ok_plan, t)
        assert cm.kind == kind == model_at(ok_plan, t), t
        assert (near_task_at(ok_plan, t) is m) == (kind == "shape")
        i = sample_index(ok_plan, t)
        assert np.allclose(cm.center, ok_plan.samples.base_position[i])
        assert cm.radius == ok_plan.params.r_S and cm.thickness == ok_plan.params.rotor_thickness
        if kind == "sphere":
            assert cm.shape_vertices is None and cm.task is None
            continue
        assert cm.task == m.index
        thrust = ok_plan.samples.base_acceleration[i] + [0.0, 0.0, ok_plan.params.gravity]
        assert np.allclose(cm.axis, thrust / np.linalg.norm(thrust), atol=1e-9), (
            "the disk tilts with the thrust"
        )
        want = shape_vertices(
            ok_plan.samples.base_position[i],
            ok_plan.samples.ee_position[i],
            m.yaw,
            ok_plan.params.r_S,
            ok_plan.params.l_C,
        )[0]
        assert np.allclose(cm.shape_vertices, want), (
            "the verifier's polyhedron, turned by the task's yaw"
        )


def test_the_near_task_window_falls_back_to_the_arms_window(ok_plan):
    from dataclasses import replace

    m = replace(ok_plan.manipulations[0], t_approach=None, t_depart=None)
    assert near_task_window(m) == (m.t_B, m.t_retracted)
    m = replace(m, t_approach=m.t_B - 1.0, t_depart=m.t_retracted + 2.0)
    assert near_task_window(m) == (m.t_B - 1.0, m.t_retracted + 2.0)
    assert near_task_at(None, 1.0) is None and collision_model(None, 1.0) is None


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
    for word in (
        "Timings [ms]",
        "path",
        "corridor",
        "Collision loop",
        "iteration",
        "Verifier: passed",
    ):
        assert word in md


def test_status_of_a_failed_plan_says_stage_cause_and_culprit(failed_plan):
    f = failed_plan.failure
    line = status.one_line(failed_plan, 4)
    assert line.startswith(f"FAILED at {f.stage}") and f.reason in line
    md = status.details_markdown(failed_plan, 4, shown_is_last_good=True)
    assert f"stage **{f.stage}**" in md and f.reason in md and "last good plan" in md
    if f.obstacle:
        assert f.obstacle in md


def test_status_shows_the_base_choice_and_the_clearance_by_phase(ok_plan, example1):
    from dataclasses import replace

    md = status.details_markdown(ok_plan, 1)
    assert "**Base choice:** task-0 (pick): default" in md
    by = ok_plan.verification["min_clearance_by_phase"]
    assert "**Min clearance:**" in md
    for v in by.values():
        assert v is None or f"{v:.3f} m" in md
    helped = replace(
        ok_plan.manipulations[0],
        base_choice={
            "reason": "base helps: moved 0.2 m back so that the arm clears the rim",
            "offset": [-0.5, 0.0, 0.0],
            "yaw_deg": 30.0,
            "direction_rank": 1,
            "approach_clearance_m": 0.04,
            "depart_clearance_m": 0.05,
        },
    )
    words = status.base_choice_words(helped)
    assert words.startswith("task-0 (pick): base helps: moved 0.2 m back")
    assert (
        "offset [-0.50, 0.00, 0.00]" in words
        and "yaw 30.0 deg" in words
        and "direction no. 2" in words
    )
    assert "rotor disk swept clear by 0.040 m in, 0.050 m out" in words
    assert status.base_choice_words(replace(helped, base_choice={})) == "task-0 (pick): default"
    p, na = example1
    md = status.details_markdown(p, 2, no_avoidance=na)
    assert "**Without avoidance:** collides" in md
    assert na.manipulations[0].collision_stretches[0]["obstacle"] in md


def test_status_of_a_refused_edit_and_a_planner_error(ok_plan):
    assert "Edit refused" in status.details_markdown(
        ok_plan, 1, refused="tasks[0].position: outside"
    )
    assert "internal error" in status.one_line(None, 1, error="ValueError: x")


# ----------------------------------------------------------------------------- helpers
def test_decimate_keeps_the_last_sample_and_the_windows():
    keep = np.zeros(10_000, bool)
    keep[5000:5100] = True
    idx = plan_layers.decimate(10_000, keep=keep, limit=400)
    assert idx[-1] == 9999 and len(idx) < 700
    assert np.sum((idx >= 5000) & (idx < 5100)) >= 90


def test_speed_colours_are_per_vertex_uint8():
    v = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0]], float)
    c = plan_layers.speed_colors(v, palette.BASE_SLOW, palette.BASE_FAST)
    assert c.shape == (2, 2, 3) and c.dtype == np.uint8
    assert np.array_equal(c[0, 0], palette.BASE_SLOW) and np.array_equal(
        c[-1, -1], palette.BASE_FAST
    )


def test_box_edges_and_points_in_a_yawed_box(simple_scene):
    e = geometry.box_edges([0, 0, 0], [1, 2, 3])
    assert e.shape == (12, 2, 3)
    assert (
        sorted(np.round(np.linalg.norm(e[:, 1] - e[:, 0], axis=1), 9))
        == [1.0] * 4 + [2.0] * 4 + [3.0] * 4
    )
    o = editing.set_yaw(simple_scene, "block", 90.0).obstacle(
        "block"
    )  # 0.6 x 1.2 turned: 1.2 along x
    pts = np.array([[0.5, 0.0, 1.4], [0.0, 0.5, 1.4], [0.0, 0.0, 2.5]])
    assert list(geometry.points_in_obstacles(pts, [o])) == [0, -1, -1]


def test_cylinder_mesh_is_closed_and_outward():
    v, f = geometry.cylinder_mesh(0.5, 0.1, n=24)
    assert v.shape == (50, 3) and f.shape == (96, 3)
    vol = sum(np.dot(v[a], np.cross(v[b], v[c])) for a, b, c in f) / 6.0
    assert vol == pytest.approx(
        math.pi * 0.25 * 0.1 * (24 / (2 * math.pi)) * math.sin(2 * math.pi / 24)
    )
    assert np.allclose(np.abs(v[:, 2]), 0.05) and np.isclose(
        np.linalg.norm(v[:24, :2], axis=1).max(), 0.5
    )


def test_arrows_of_the_ways_in_and_out(ok_plan):
    a = geometry.arrow_segments([0, 0, 0], [0, 0, 1.0])  # vertical: the head still has a width
    assert a.shape == (3, 2, 3) and np.allclose(a[0], [[0, 0, 0], [0, 0, 1]])
    assert (
        np.allclose(a[1:, 0], [0, 0, 1])
        and np.all(a[1:, 1, 2] < 1)
        and not np.allclose(a[1, 1], a[2, 1])
    )
    m = ok_plan.manipulations[0]
    way_in, way_out = plan_layers.approach_arrows(m)
    assert np.allclose(way_in[0], [m.hover_point, m.base_position]), (
        "in: from the hover point to the base"
    )
    assert np.allclose(way_out[0], [m.base_position, m.depart_point]), (
        "out: from the base to the depart point"
    )
    d = way_in[0, 0] - way_in[0, 1]
    assert np.allclose(d / np.linalg.norm(d), m.approach_direction, atol=1e-6)


def test_merge_meshes_offsets_faces():
    v1, f1 = np.zeros((3, 3)), np.array([[0, 1, 2]])
    v, f = geometry.merge_meshes([(v1, f1), (v1 + 1, f1)])
    assert v.shape == (6, 3) and f.tolist() == [[0, 1, 2], [3, 4, 5]]
    assert geometry.merge_meshes([]) is None


# ----------------------------------------------------------------------------- drawer
def test_drawer_fills_every_layer_and_updates_in_place(drawer, simple_scene, ok_plan):
    drawer.draw_scene(simple_scene)
    drawer.draw_plan(ok_plan)
    drawer.draw_robot(robot_pose(ok_plan, 3.0))
    drawer.draw_collision_model(collision_model(ok_plan, 3.0))
    for key in (
        "room",
        "obstacles",
        "tasks",
        "start_end",
        "path",
        "corridor",
        "corridor_faces",
        "manipulation",
        "approach",
        "approach_tubes",
        "base",
        "ee",
        "robot",
        "collision_model",
    ):
        assert drawer.node_names(key), f"layer {key} is empty"
    line = drawer.handle("base", "line")
    box = drawer.handle("obstacles", "o0")
    moved = editing.move(simple_scene, "block", (0.0, 0.5, 1.4))
    drawer.draw_scene(moved)
    drawer.draw_plan(ok_plan, dimmed=True)
    assert drawer.handle("obstacles", "o0") is box, "a moved obstacle is updated, not re-created"
    assert np.allclose(box.position, (0.0, 0.5, 1.4))
    assert drawer.handle("base", "line") is line
    assert not np.array_equal(line.colors[0, 0], palette.BASE_SLOW), (
        "a dimmed plan is drawn in pale colours"
    )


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


def test_a_mesh_obstacle_is_drawn_as_its_mesh_and_a_drag_moves_it_in_place(drawer):
    from planner_core.meshes import world_vertices

    scene = files.read_scene(files.BUNDLED_DIR / "rack_pick.json")
    rack = scene.obstacle("rack")
    drawer.draw_scene(scene)
    node = drawer.handle("obstacles", "o0")
    assert type(node).__name__ == "MeshHandle", "a mesh obstacle is drawn as a mesh, not a box"
    assert np.array_equal(node.faces, rack.geometry.faces)
    # the node's vertices in its pose are the mesh's in the world
    c, s = math.cos(rack.yaw), math.sin(rack.yaw)
    drawn = np.asarray(node.vertices, float) @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T
    world = world_vertices(rack.geometry, rack.position, rack.yaw, rack.scale3)
    assert np.allclose(drawn + np.asarray(node.position), world, atol=1e-5)
    edges = drawer.handle("obstacles", "o0_edges")
    moved = editing.move(scene, "rack", editing.position_of(scene, "rack") + (0.5, 0.0, 0.0))
    drawer.draw_scene(moved)
    assert drawer.handle("obstacles", "o0") is node, "a moved mesh is updated, not re-created"
    assert np.allclose(node.position, moved.obstacle("rack").position)
    assert drawer.handle("obstacles", "o0_edges") is edges
    assert np.allclose(edges.position, node.position), "its outline moves with it"
    # the same node turned back into a box: its edges are in the world again
    # the same node name now a box's: box edges are in the world, so the outline's pose is reset
    boxed, _ = editing.add_obstacle(editing.remove_obstacle(scene, "rack"), (0.0, 1.0, 1.0))
    drawer.draw_scene(boxed)
    assert type(drawer.handle("obstacles", "o0")).__name__ == "BoxHandle"
    assert np.allclose(drawer.handle("obstacles", "o0_edges").position, 0.0)


def test_mesh_feature_edges_outline_a_box_mesh_without_its_diagonals():
    import trimesh

    m = trimesh.creation.box(extents=(1.0, 2.0, 3.0))
    e = geometry.mesh_feature_edges(m.vertices, m.faces)
    assert e.shape == (12, 2, 3), "a box's 12 edges, none of the 6 face diagonals"
    lengths = sorted(np.round(np.linalg.norm(e[:, 1] - e[:, 0], axis=1), 9))
    assert lengths == [1.0] * 4 + [2.0] * 4 + [3.0] * 4
    # an open mesh: its border is drawn; a smooth one: only its sharp edges
    square = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    half = geometry.mesh_feature_edges(square, np.array([[0, 1, 2], [0, 2, 3]]))
    assert len(half) == 4, "a square of two triangles: its border, not the shared diagonal"
    ball = trimesh.creation.icosphere(subdivisions=3)
    assert len(geometry.mesh_feature_edges(ball.vertices, ball.faces)) == 0
    assert geometry.mesh_feature_edges(np.zeros((0, 3)), np.zeros((0, 3), int)).shape == (0, 2, 3)


def test_the_drawn_collision_model_switches_across_the_window(drawer, ok_plan):
    m = ok_plan.manipulations[0]
    before, inside = _across(ok_plan, m.t_approach)
    last, after = _across(ok_plan, m.t_depart)
    for t, names in (
        (before, ["sphere"]),
        (inside, ["disk", "polyhedron"]),
        (last, ["disk", "polyhedron"]),
        (after, ["sphere"]),
    ):
        cm = collision_model(ok_plan, t)
        drawer.draw_collision_model(cm)
        assert drawer.node_names("collision_model") == names, t
        if names == ["sphere"]:
            h = drawer.handle("collision_model", "sphere")
            assert h.radius == pytest.approx(ok_plan.params.r_S) and np.allclose(
                h.position, cm.center
            )
            assert h.opacity < 0.5, "translucent"
        else:
            disk = drawer.handle("collision_model", "disk")
            w, x, y, z = (float(q) for q in disk.wxyz)
            axis = [2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)]  # R e_z
            assert np.allclose(axis, cm.axis, atol=1e-6) and np.allclose(disk.position, cm.center)
            v = np.asarray(disk.vertices, float)
            assert np.isclose(np.ptp(v[:, 2]), ok_plan.params.rotor_thickness, atol=1e-6)
            assert np.isclose(np.linalg.norm(v[:, :2], axis=1).max(), ok_plan.params.r_S, atol=1e-6)
            poly = drawer.handle("collision_model", "polyhedron")
            assert np.allclose(poly.vertices, cm.shape_vertices, atol=1e-6)
    drawer.draw_collision_model(None)
    assert drawer.node_names("collision_model") == []


def test_the_approach_layer_marks_hover_and_depart_points(drawer, example1):
    p, _ = example1
    drawer.draw_plan(p)
    names = drawer.node_names("approach")
    for k, m in enumerate(p.manipulations):
        assert {f"hover{k}", f"depart{k}"} <= set(names)
        assert np.allclose(
            drawer.handle("approach", f"hover{k}").position, m.hover_point, atol=1e-6
        )
        assert np.allclose(
            drawer.handle("approach", f"depart{k}").position, m.depart_point, atol=1e-6
        )
    way_in = np.asarray(drawer.handle("approach", "way_in").points, float)
    assert np.allclose(
        way_in[0], [p.manipulations[0].hover_point, p.manipulations[0].base_position], atol=1e-6
    )
    assert np.array_equal(drawer.handle("approach", "way_in").colors[0, 0], palette.APPROACH)
    tubes = [c for c in p.corridor if c.kind == "approach"]
    assert tubes and all(c.task is not None for c in tubes)
    mesh = drawer.handle("approach_tubes", "mesh")
    v = np.asarray(mesh.vertices, float)
    A, b = tubes[0].A, tubes[0].b
    assert np.any(np.all(v @ A.T <= b + 1e-4, axis=1)), "the tube mesh is the approach polyhedra"
    manip = np.asarray(drawer.handle("manipulation", "mesh").vertices, float)
    only = [c for c in p.corridor if c.kind == "manipulation"]
    assert all(np.all(manip @ c.A.T <= c.b + 1e-4, axis=1).any() for c in only)
    assert not np.any(np.all(manip @ A.T <= b - 1e-3, axis=1)), (
        "the tubes are not in the manipulation mesh"
    )


def test_the_no_avoidance_layer_draws_the_planners_collision_stretches(drawer, example1):
    _, na = example1
    stretches = [st for m in na.manipulations for st in m.collision_stretches]
    assert stretches, "example 1 without avoidance hits the ledge"
    drawer.draw_no_avoidance(na)
    names = drawer.node_names("no_avoidance")
    assert {"line", "stretches", "stretch_ends", "hit0"} <= set(names)
    h = drawer.handle("no_avoidance", "stretches")
    segs = np.asarray(h.points, float)
    assert np.allclose(segs[0, 0], stretches[0]["T_L"], atol=1e-6), "a stretch starts at T_L"
    assert np.array_equal(h.colors[0, 0], palette.COLLISION) and h.thickness >= 0.04, "thick red"
    ends = np.asarray(drawer.handle("no_avoidance", "stretch_ends").points, float)
    for st in stretches:
        assert (
            np.min(np.linalg.norm(ends - np.asarray(st["T_R"]), axis=1)) < 2e-3
        )  # float16 in viser
    assert stretches[0]["obstacle"] in drawer.handle("no_avoidance", "hit0").text
    drawer.draw_no_avoidance(None)
    assert drawer.node_names("no_avoidance") == []


def test_the_no_avoidance_default_follows_the_scene_description(simple_scene):
    assert layers.DEFAULT_TOGGLES["no_avoidance"] is False
    assert layers.default_toggles(simple_scene)["no_avoidance"] is False
    hinted = simple_scene.model_copy(
        update={"description": "Run with --no-avoidance to see the arm hit it."}
    )
    assert layers.default_toggles(hinted) == dict(layers.DEFAULT_TOGGLES, no_avoidance=True)
    for path in files.bundled_scenes():
        scene = files.read_scene(path)
        want = "--no-avoidance" in scene.description
        assert layers.default_toggles(scene)["no_avoidance"] is want, path.name
    example = files.read_scene(files.BUNDLED_DIR / "collision_avoidance.json")
    assert layers.default_toggles(example)["no_avoidance"] is True, "example 1 shows the comparison"


def test_layer_toggles_cover_the_issue(drawer):
    keys = set(layers.LAYER_KEYS)
    assert {
        "room",
        "obstacles",
        "tasks",
        "start_end",
        "path",
        "corridor",
        "corridor_faces",
        "manipulation",
        "approach",
        "approach_tubes",
        "base",
        "ee",
        "collision_model",
        "collision",
        "no_avoidance",
        "robot",
        "violations",
        "ghost",
    } == keys
    assert layers.DEFAULT_TOGGLES["no_avoidance"] is False
    assert layers.DEFAULT_TOGGLES["corridor_faces"] is False, "slow in software WebGL"
    assert layers.DEFAULT_TOGGLES["ghost"] is True, "the previous plan shows after an edit"
    assert layers.DEFAULT_TOGGLES["approach"] and layers.DEFAULT_TOGGLES["collision_model"]
    labels = {s.key: s.label for s in layers.LAYERS}
    assert labels["approach"] == "Approach: hover points and directions"
    assert labels["collision_model"] == "Collision model (now)"
    drawer.set_visible("corridor", False)
    assert drawer.roots["corridor"].visible is False
    drawer.set_visible("corridor", True)
    assert math.isfinite(1.0)


# ----------------------------------------------------------------------------- the ghost
def test_the_ghost_draws_the_previous_plan_faint_and_nothing_without_one(drawer, ok_plan):
    drawer.draw_ghost(ok_plan)
    assert drawer.node_names("ghost") == ["base", "ee"]
    base = drawer.handle("ghost", "base")
    assert np.all(base.colors == palette.GHOST_BASE) and base.thickness < 0.04, "thinner"
    s = ok_plan.samples
    assert np.allclose(base.points[0, 0], s.base_position[0])
    assert np.allclose(base.points[-1, 1], s.base_position[-1])
    ee = drawer.handle("ghost", "ee")
    assert np.all(ee.colors == palette.GHOST_EE)
    inside = plan_layers.manipulation_mask(ok_plan)
    assert len(ee.points) <= int(inside.sum()), "the end-effector only where the arm moves"
    assert drawer.roots["ghost"].visible is layers.DEFAULT_TOGGLES["ghost"]
    drawer.draw_ghost(None)
    assert drawer.node_names("ghost") == []


def _result(plan, keep=True, opened=False):
    from types import SimpleNamespace

    job = SimpleNamespace(payload=SimpleNamespace(keep=keep, opened=opened))
    return SimpleNamespace(error=None, value=SimpleNamespace(plan=plan, no_avoidance=None), job=job)


def test_the_previous_plan_is_the_one_before_the_last_edit(ok_plan, failed_plan):
    from dataclasses import replace

    from studio.planning import Plans

    a, b, c = ok_plan, replace(ok_plan), replace(ok_plan)
    plans = Plans()
    plans.take(_result(a))
    assert plans.previous is None, "no previous plan before the first edit"
    plans.take(_result(b, keep=False))  # a drag's intermediate states
    plans.take(_result(replace(ok_plan), keep=False))
    assert plans.previous is a, "during a drag the ghost is the plan from before it"
    plans.take(_result(b))  # the drag's final state
    assert plans.previous is a
    plans.take(_result(b))  # the same plan again (the plan cache)
    assert plans.previous is a
    plans.take(_result(failed_plan))  # a failed plan changes neither
    assert plans.previous is a and plans.shown() is b
    plans.take(_result(c))
    assert plans.previous is b
    plans.take(_result(a))  # undo: the cached plan comes back
    assert plans.previous is c
    d = replace(ok_plan)
    plans.take(_result(d, opened=True))  # another file opened: nothing to compare it with
    assert plans.previous is None
    plans.take(_result(b))  # its first edit compares with its first plan
    assert plans.previous is d


def test_the_corridor_is_its_cells_edges_and_its_faces_a_layer_of_their_own(drawer, ok_plan):
    """The moving-stage cells: thin screen-space edges (no face diagonals) in ``corridor``, the
    translucent mesh in ``corridor_faces``, both from the same polyhedra."""
    drawer.draw_plan(ok_plan)
    edges = drawer.handle("corridor", "edges")
    assert edges is not None and drawer.node_names("corridor") == ["edges"]
    assert edges.thickness_units == "screen"
    pts = np.asarray(edges.points)
    assert pts.ndim == 3 and pts.shape[1:] == (2, 3) and len(pts) >= 12
    faces = drawer.handle("corridor_faces", "mesh")
    V = np.asarray(faces.vertices)
    # every edge joins two vertices of the faces' mesh, and there are fewer edges than triangle
    # sides (the diagonals of flat faces are left out)
    for p in pts.reshape(-1, 3)[:60]:
        assert np.min(np.linalg.norm(V - p, axis=1)) < 1e-5
    assert len(pts) < 3 * len(np.asarray(faces.faces))


def test_the_floor_grid_is_lines_across_the_room_every_cell_and_stronger_every_section():
    lo, hi = np.array([-3.0, -2.0, 0.5]), np.array([3.0, 2.0, 3.0])
    cells, sections = geometry.floor_grid(lo, hi, cell=0.5, section=1.0)
    # x = -3 .. 3 every 0.5 m: 13 lines, 7 on whole metres; y = -2 .. 2: 9 lines, 5 on whole metres
    assert len(sections) == 7 + 5 and len(cells) == 6 + 4
    both = np.concatenate([cells, sections])
    assert np.allclose(both[..., 2], lo[2]), "on the floor"
    for a, b in both:
        axis = 0 if np.isclose(a[0], b[0]) else 1  # the coordinate the line keeps
        assert np.isclose(abs(b[1 - axis] - a[1 - axis]), hi[1 - axis] - lo[1 - axis])
    assert {round(float(a[0]), 6) for a, b in sections if np.isclose(a[0], b[0])} == {
        -3.0,
        -2.0,
        -1.0,
        0.0,
        1.0,
        2.0,
        3.0,
    }


def test_the_room_draws_its_grid_as_lines(drawer, ok_plan):
    drawer.draw_scene(ok_plan.scene)
    names = drawer.node_names("room")
    assert "grid" in names and "grid_sections" in names
    assert drawer.handle("room", "grid").thickness_units == "screen"
