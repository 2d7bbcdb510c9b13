"""Near a task: hover points, approach tubes and the swept robot shape
(planner_core/approach.py)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull

from planner_core import approach
from planner_core.approach import (
    ARM_DODGE,
    HOVER_MIN,
    SWEEP_MARGIN,
    direction_candidates,
    find_approach,
    robot_parts,
    swept_clearance,
    tube,
    tube_corners,
)
from planner_core.errors import PlanningError
from planner_core.frames import flatness_attitude
from planner_core.params import Params
from planner_core.scene import parse_scene

P = Params()
P_TOP = np.array([0.0, 0.0, -0.43])


def _scene(
    obstacles,
    start=(-1.5, 0.0, 1.6),
    task=(0.0, 0.0, 1.0),
    bounds=((-2.5, -2.5, 0.0), (2.5, 2.5, 3.0)),
):
    return parse_scene(
        {
            "format": "aerial-pnp/scene@1",
            "bounds": {"min": list(bounds[0]), "max": list(bounds[1])},
            "resolution": 0.1,
            "start": list(start),
            "end": list(start),
            "tasks": [{"kind": "pick", "position": list(task)}],
            "obstacles": obstacles,
        }
    )


def _box(name, c, s):
    return {"name": name, "center": list(c), "size": list(s)}


def _find(scene, p_G, **kw):
    return find_approach(
        scene, 0, np.asarray(p_G, float), 0.0, np.asarray(scene.start), P_TOP, P, 0.685, **kw
    )


def test_a_point_swept_along_a_segment_is_the_segment():
    class Box:
        name, center, size, yaw = "b", (1.0, 0.5, 0.0), (0.2, 0.2, 0.2), 0.0

    corners = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    shape = np.array(
        [[0.0, 0.0, 0.0], [1e-4, 0.0, 0.0], [0.0, 1e-4, 0.0], [0.0, 0.0, 1e-4]]
    )  # a tiny tetrahedron
    d, name = swept_clearance(corners, [shape], [Box()])
    assert name == "b" and d == pytest.approx(0.4, abs=2e-4)  # the box's face at y = 0.4


@settings(max_examples=40, deadline=None)
@given(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-math.pi, math.pi))
def test_the_swept_disk_holds_every_tilted_disk(ax, ay, yaw):
    """The planner's level cylinder holds the rotor disk at every attitude the limits allow."""
    disk, _ = robot_parts(yaw, P_TOP, P)
    hull = ConvexHull(disk)
    R = flatness_attitude(np.array([[ax, ay, -1.0]]), np.array([yaw]), P.gravity)[0]
    ang = np.linspace(0.0, 2 * math.pi, 64)
    for z in (-0.5 * P.rotor_thickness, 0.5 * P.rotor_thickness):
        rim = (
            np.stack([P.r_S * np.cos(ang), P.r_S * np.sin(ang), np.full_like(ang, z)], axis=1) @ R.T
        )
        assert np.all(hull.equations[:, :3] @ rim.T + hull.equations[:, 3:4] <= 1e-9)


def test_the_tube_holds_its_corners_and_its_axis():
    p_G, d = np.array([0.1, 0.2, 1.5]), np.array([0.6, 0.0, 0.8])
    A, b = tube(p_G, d, 0.5, 0.02)
    pts = np.vstack([tube_corners(p_G, d, 0.5, 0.02), p_G + np.outer(np.linspace(0, 0.5, 11), d)])
    assert np.all(A @ pts.T <= b[:, None] + 1e-12)
    assert not np.all(A @ (p_G + [0.0, 0.05, 0.0]) <= b)  # 5 cm across is outside


def test_directions_start_along_the_flight_then_up_and_are_unit():
    dirs = direction_candidates(np.zeros(3), np.array([0.0, 3.0, 5.0]), math.radians(20.0))
    assert np.allclose(dirs[0], [0.0, math.cos(math.radians(20)), math.sin(math.radians(20))])
    assert np.allclose(dirs[1], [0.0, 0.0, 1.0])
    assert np.allclose(np.linalg.norm(dirs, axis=1), 1.0)
    assert len({tuple(np.round(d, 6)) for d in dirs}) == len(dirs)
    assert np.allclose(
        direction_candidates(np.zeros(3), np.zeros(3), 0.3)[0], [0, 0, 1]
    )  # straight below


def test_open_space_takes_the_flight_direction_at_the_shortest_hover():
    a = _find(_scene([]), (0.0, 0.0, 1.5))
    assert np.allclose(
        a.direction,
        direction_candidates(np.zeros(3), np.array([-1.5, 0, 0]), P.approach_elevation)[0],
    )
    assert a.length == pytest.approx(HOVER_MIN) and a.tried == ()


def test_a_bin_rim_sends_the_robot_straight_down():
    rims = [
        _box("rim-n", (0, 0.26, 1.05), (0.62, 0.02, 0.3)),
        _box("rim-s", (0, -0.26, 1.05), (0.62, 0.02, 0.3)),
        _box("rim-e", (0.31, 0, 1.05), (0.02, 0.5, 0.3)),
        _box("rim-w", (-0.31, 0, 1.05), (0.02, 0.5, 0.3)),
    ]
    a = _find(_scene(rims), (0.0, 0.0, 1.5))
    assert np.allclose(a.direction, [0, 0, 1]) and a.clearance >= SWEEP_MARGIN
    assert "rim" in a.tried[0]  # the flight direction was refused by the rims
    assert (
        np.min([np.linalg.norm(a.p_H - np.asarray(r["center"])) for r in rims]) > 0.685 - 0.3
    )  # clear sphere


def test_a_slab_just_above_the_rotors_leaves_no_way_in_and_is_named():
    s = _scene([_box("slab", (0.0, 0.0, 1.62), (3.0, 3.0, 0.05))])
    with pytest.raises(PlanningError) as e:
        _find(s, (0.0, 0.0, 1.5))
    f = e.value.failure
    assert f.stage == "grasp" and f.obstacle == "slab" and f.task == 0 and "rotor disk" in f.reason


def test_without_the_disk_a_rotor_strike_passes(monkeypatch):
    """The constraint family: a short bar 0.3 m above the rotors, 0.45 m out between two arms of the
    rotor triangle: inside the disk's sweep straight up, clear of the arm's polyhedron; refused with
    the disk, accepted when the disk is left out of the sweep."""
    c = 0.45 * np.array([math.cos(math.pi / 3), math.sin(math.pi / 3)])
    s = _scene([_box("bar", (c[0], c[1], 1.8), (0.05, 0.05, 0.03))], start=(0.0, 0.0, 2.4))
    a = _find(s, (0.0, 0.0, 1.5))
    assert "rotor disk meets 'bar'" in a.tried[0] and not np.allclose(a.direction, [0, 0, 1])
    real = approach.robot_parts
    monkeypatch.setattr(
        approach, "robot_parts", lambda *args: (real(*args)[1][:1],) + real(*args)[1:]
    )
    b = _find(s, (0.0, 0.0, 1.5))
    assert b.tried == () and np.allclose(b.direction, [0, 0, 1])


def test_the_retracted_arm_may_graze_but_not_plough():
    # A block 2 cm into the retracted arm's way leaves the direction to the collision loop; 6 cm
    # does not.
    for depth, refused in ((ARM_DODGE - 0.01, False), (ARM_DODGE + 0.03, True)):
        top = 1.5 - 0.49 + depth  # the retracted gripper's bottom is 0.49 m below the base
        s = _scene([_box("crate", (-0.25, 0.0, top - 0.1), (0.2, 0.5, 0.2))])
        a = _find(s, (0.0, 0.0, 1.5))
        first = direction_candidates(np.zeros(3), np.array([-1.5, 0, 0]), P.approach_elevation)[0]
        assert np.allclose(a.direction, first) != refused, depth


def test_a_slab_names_the_number_that_failed():
    """Issue 17: the failure says how close the swept disk comes, against what it must keep."""
    s = _scene([_box("slab", (0.0, 0.0, 1.62), (3.0, 3.0, 0.05))])
    with pytest.raises(PlanningError) as e:
        _find(s, (0.0, 0.0, 1.5))
    reason = e.value.failure.reason
    assert reason.startswith(
        "no way to approach the pick at [0.00, 0.00, 1.00] (task 0): the robot's real shape"
    )
    assert re.search(
        r"\(at best the swept rotor disk overlaps it by 0\.\d{3} m, where it must keep "
        + f"{SWEEP_MARGIN:.3f} m clear\\)",
        reason,
    ), reason


def test_a_shaft_without_a_hover_point_names_the_clearest_and_the_margin():
    """Walls 0.6 m from the base position on every side and above: no hover point within 1.5 m keeps
    the 0.685 m; the failure names the clearest candidate, its obstacle, and what the clearance is
    made of when given as a ``Margin``."""
    from planner_core.errors import Margin

    t = 1.0
    walls = [
        _box("wall-e", (0.6 + t, 0, 1.5), (2 * t, 4.8, 3.0)),
        _box("wall-w", (-0.6 - t, 0, 1.5), (2 * t, 4.8, 3)),
        _box("wall-n", (0, 0.6 + t, 1.5), (1.2, 2 * t, 3.0)),
        _box("wall-s", (0, -0.6 - t, 1.5), (1.2, 2 * t, 3)),
        _box("lid", (0, 0, 2.55), (1.2, 1.2, 0.9)),
    ]
    s = _scene(walls, start=(0.0, 0.0, 1.5))
    margin = Margin((("r_S", 0.5), ("the corridor's margins", 0.185)))
    with pytest.raises(PlanningError) as e:
        find_approach(s, 0, np.array([0.0, 0.0, 1.5]), 0.0, None, P_TOP, P, margin)
    f = e.value.failure
    assert f.obstacle in {w["name"] for w in walls}
    assert re.search(
        r"the clearest, \[[-0-9., ]+\], is 0\.\d{3} m from obstacle '(wall-[ewns]|lid)', "
        r"short of the clearance of 0\.685 m the path keeps \(r_S 0\.500 m \+ the corridor's "
        r"margins 0\.185 m\) by 0\.\d{3} m",
        f.reason,
    ), f.reason
    assert "of the base position [0.00, 0.00, 1.50]" in f.reason


def test_ways_on_which_the_retracted_arm_keeps_clear_come_before_a_dodge():
    """Example 1's object behind a low ledge: along the flight direction the retracted arm reaches
    2.5 cm into the ledge (a dodge for the collision loop), straight down from above it keeps clear.
    ``arm_clear`` (the default) ranks every clear way first, ``flight`` keeps the candidates'
    order; both offer the same ways."""
    from planner_core.bundled import bundled_scenes_dir
    from planner_core.ee_trajectory import top_point
    from planner_core.pipeline import plan
    from planner_core.scene import load_scene

    scene = load_scene(bundled_scenes_dir() / "collision_avoidance.json")
    p = plan(scene)
    p_G, p_top = p.manipulations[0].base_position, top_point(p.w_min, p.w_max)

    def ways(order):  # every valid way, by rank, until there is none
        out = []
        while True:
            try:
                a = find_approach(
                    scene, 0, p_G, 0.0, np.asarray(scene.start), p_top,
                    Params(approach_order=order), 0.685, len(out),
                )  # fmt: skip
            except PlanningError as e:
                assert "way(s) to approach" in e.failure.reason
                return out
            out.append((tuple(np.round(a.direction, 6)), a.arm_clearance))

    paper, clear = ways("flight"), ways("arm_clear")
    assert paper[0][1] < 0.0 and paper[1][1] >= 0.0  # the flight direction dips, up is clear
    assert np.allclose(clear[0][0], [0, 0, 1])
    flags = [c >= 0.0 for _, c in clear]
    assert flags == sorted(flags, reverse=True) and flags[0] and not flags[-1]  # clear, dodges
    assert sorted(paper) == sorted(clear)  # the same ways, in another order
    assert [w for w in paper if w[1] < 0.0] == [w for w in clear if w[1] < 0.0]
