"""The scene generator (planner_core/scenegen.py): valid by construction with the planner's own
distances, reproducible from the seed, shaped by the density."""

from __future__ import annotations

import json

import numpy as np
import pytest

from planner_core.grid import box_distances
from planner_core.params import Params
from planner_core.scene import load_scene, save_scene, scene_to_dict
from planner_core.scenegen import (
    BASE_HEIGHT_MIN,
    FURNITURE_CLEAR,
    GENERATOR,
    clearance_problems,
    fly_clearance,
    generate_scene,
    shape_cone,
)

SEEDS = [(seed, i) for seed in (0, 1, 7) for i in range(8)]


def _arrays(scene):
    C = np.array([o.center for o in scene.obstacles], float)
    H = 0.5 * np.array([o.size for o in scene.obstacles], float)
    return C, H, np.array([o.yaw for o in scene.obstacles])


@pytest.mark.parametrize("seed,index", SEEDS)
def test_every_scene_loads_and_keeps_its_distances(tmp_path, seed, index):
    g = generate_scene(seed, index)
    path = tmp_path / "s.json"
    save_scene(g.scene, path)
    scene = load_scene(path)  # the loader and its limits
    assert scene == g.scene and 1 <= len(scene.tasks) <= 4
    p = Params()
    C, H, Y = _arrays(scene)
    # start and end: the waypoint clearance of the path search (r_S + lattice margin + overlap + a
    # cell)
    need = p.r_S + 0.05 / np.sqrt(2) + p.corridor_overlap_radius + scene.resolution
    assert fly_clearance(p) == pytest.approx(need)
    for q in (scene.start, scene.end):
        assert box_distances(np.array([q]), C, H, Y).min() >= need - 1e-9
        assert (
            min(np.min(np.subtract(q, scene.bounds.min)), np.min(np.subtract(scene.bounds.max, q)))
            >= p.r_S
        )
    for t in scene.tasks:
        d = box_distances(np.array([t.position]), C, H, Y, signed=True)[0]
        assert d.min() >= p.l_C  # nothing inside the open gripper at the object
        assert t.kind in ("pick", "place")
    assert clearance_problems(scene) == []


def test_a_box_outside_the_shape_cone_never_meets_the_shape():
    """The cone bound holds the real shape polyhedron at the grasp pose (grasp.check_grasp_clearance
    with the revised workspace), at the task's yaw and others: the boxes of dense scenes that keep
    outside the whole cone (measured here with box_distances at each box's highest point in it)
    meet the shape nowhere."""
    from planner_core.grasp import check_grasp_clearance, grasp_base_position
    from planner_core.scene import parse_scene
    from planner_core.workspace import revised_workspace

    p = Params()
    ws = revised_workspace(p)
    w_min, w_max = np.asarray(ws.w_min), np.asarray(ws.w_max)
    outside, inside = 0, 0
    for i in range(6):
        scene = generate_scene(5, i, density=1.0).scene
        C, H, Y = _arrays(scene)
        for k, t in enumerate(scene.tasks):
            o = np.asarray(t.position)
            z = np.minimum(C[:, 2] + H[:, 2], o[2] + BASE_HEIGHT_MIN) - o[2]
            axis = np.stack([np.full(len(C), o[0]), np.full(len(C), o[1]), o[2] + z], axis=1)
            d = np.array(
                [
                    box_distances(axis[j : j + 1], C[j : j + 1], H[j : j + 1], Y[j : j + 1])[0, 0]
                    for j in range(len(C))
                ]
            )
            keep = [j for j in range(len(C)) if z[j] < -p.l_C or d[j] >= shape_cone(z[j], p)]
            outside += len(keep)
            inside += len(C) - len(keep)
            only = parse_scene(
                dict(
                    scene_to_dict(scene),
                    obstacles=[scene_to_dict(scene)["obstacles"][j] for j in keep],
                )
            )
            for yaw in (t.yaw, t.yaw + 1.0, t.yaw + 2.5):
                p_G = grasp_base_position(o, yaw, w_min, w_max)
                assert p_G[2] - o[2] >= BASE_HEIGHT_MIN
                assert check_grasp_clearance(only, k, p_G, p, yaw) == ()
    assert (
        outside > 20 and inside > 0
    )  # dense clutter comes into the cone: the test sees both kinds


def test_clearance_problems_sees_a_broken_promise():
    scene = generate_scene(1, 0).scene
    d = scene_to_dict(scene)
    t = d["tasks"][0]["position"]
    too_near = dict(
        d, start=[t[0], t[1], t[2] + 0.5]
    )  # on top of the task: too near its table or clutter
    from planner_core.scene import parse_scene

    assert any(m.startswith("start") for m in clearance_problems(parse_scene(too_near)))
    cup = {
        "name": "cup",
        "center": [t[0] + 0.1, t[1], t[2] + 0.05],
        "size": [0.05, 0.05, 0.2],
        "yaw_deg": 0.0,
        "kind": "obstacle",
    }
    assert any(
        "cup enters the shape cone" in m
        for m in clearance_problems(parse_scene(dict(d, obstacles=d["obstacles"] + [cup])))
    )
    assert shape_cone(-Params().l_C, Params()) == pytest.approx(Params().l_C)
    assert shape_cone(BASE_HEIGHT_MIN, Params()) == pytest.approx(Params().r_S)
    wall = {
        "name": "screen-9",
        "center": [t[0] + FURNITURE_CLEAR - 0.2, t[1], 1.0],
        "size": [0.05, 0.05, 2.0],
        "yaw_deg": 0.0,
        "kind": "screen",
    }
    assert any(
        "screen-9" in m
        for m in clearance_problems(parse_scene(dict(d, obstacles=d["obstacles"] + [wall])))
    )


def test_same_seed_same_file_other_seed_other_file(tmp_path):
    def text(seed, index, name):
        save_scene(generate_scene(seed, index).scene, tmp_path / name)
        return (tmp_path / name).read_bytes()

    assert text(3, 2, "a.json") == text(3, 2, "b.json")
    assert text(3, 2, "a.json") != text(4, 2, "c.json")
    assert text(3, 2, "a.json") != text(3, 3, "d.json")
    # a scene does not depend on how many others a suite asks for: only on (seed, index)
    assert generate_scene(3, 2).meta == generate_scene(3, 2).meta


def test_density_makes_clutter_and_furniture():
    sparse = [generate_scene(2, i, density=0.0).meta["counts"] for i in range(10)]
    dense = [generate_scene(2, i, density=1.0).meta["counts"] for i in range(10)]
    assert all(c["clutter"] == c["screens"] == c["shelves"] == c["pillars"] == 0 for c in sparse)
    assert sum(c["clutter"] for c in dense) > 3 * sum(c["tasks"] for c in dense)
    assert all(c["screens"] + c["shelves"] + c["pillars"] > 0 for c in dense)
    scene = generate_scene(2, 0, density=1.0).scene
    kinds = {o.kind for o in scene.obstacles}
    assert {"support", "obstacle"} <= kinds
    assert GENERATOR in scene.description


def test_tasks_vary_and_yaw_anywhere():
    scenes = [generate_scene(9, i).scene for i in range(40)]
    counts = {len(s.tasks) for s in scenes}
    assert counts == {1, 2, 3, 4}
    yaws = [t.yaw_deg for s in scenes for t in s.tasks]
    assert min(yaws) < -120 and max(yaws) > 120
    assert all(s.tasks[0].kind == "pick" for s in scenes)
    assert any(t.kind == "place" for s in scenes for t in s.tasks)


def test_options_are_checked_and_tiny_rooms_work():
    for bad in ({"density": 1.5}, {"room": 3.0}, {"max_tasks": 5}):
        with pytest.raises(ValueError):
            generate_scene(0, 0, **bad)
    with pytest.raises(ValueError):
        generate_scene(-1, 0)
    for i in range(10):
        g = generate_scene(4, i, room=4.0, max_tasks=2)
        assert g.meta["room_m"] == [4.0, 4.0] and len(g.scene.tasks) <= 2
        json.dumps(scene_to_dict(g.scene))
