"""Tests of the steps ``approach.find_approach`` is made of: what the task's surroundings hold, the
hover-point search along one direction, the swept-shape check, and the failure's wording."""

from __future__ import annotations

import ast
import inspect

import numpy as np
import pytest

from planner_core import approach
from planner_core.approach import (
    ARM_DODGE,
    HOVER_MIN,
    HOVER_STEP,
    SWEEP_MARGIN,
    _hover_point,
    _Refusals,
    _surroundings,
    _swept_bound,
    _swept_clear,
    _why_none,
    robot_parts,
)
from planner_core.params import Params
from planner_core.scene import parse_scene

P = Params()
P_TOP = np.array([0.0, 0.0, -0.43])
P_G = np.array([0.0, 0.0, 1.5])
UP = np.array([0.0, 0.0, 1.0])
STEPS = np.arange(HOVER_MIN, P.hover_distance_max + 1e-9, HOVER_STEP)


def _scene(*boxes: tuple[str, tuple[float, float, float], tuple[float, float, float]]):
    return parse_scene(
        {
            "format": "aerial-pnp/scene@1",
            "bounds": {"min": [-2.5, -2.5, 0.0], "max": [2.5, 2.5, 3.0]},
            "resolution": 0.1,
            "start": [-1.5, 0.0, 1.6],
            "end": [-1.5, 0.0, 1.6],
            "tasks": [{"kind": "pick", "position": [0.0, 0.0, 1.0]}],
            "obstacles": [{"name": n, "center": list(c), "size": list(s)} for n, c, s in boxes],
        }
    )


def test_surroundings_keep_the_near_boxes_and_leave_the_grasp_ones_to_the_arm():
    s = _scene(("cup", (0.3, 0.0, 1.0), (0.1, 0.1, 0.1)), ("far", (2.2, 2.2, 0.3), (0.2, 0.2, 0.2)))
    env = _surroundings(s, P, P_G, 0.5, ("cup",))
    assert [ob.name for ob in env.obstacles] == ["cup", "far"]
    assert [ob.name for ob in env.arm_obstacles] == ["far"]
    assert len(env.arm_bounds[0]) == 1 and len(env.bounds[0]) == 2
    assert env.near.tolist() == [0] and env.centres.shape == env.halves.shape == (1, 3)
    np.testing.assert_allclose(env.lo, [-2.5 + P.r_S, -2.5 + P.r_S, P.r_S])
    assert _surroundings(s, P, P_G, 0.5, ()).arm_obstacles == env.obstacles


def test_the_hover_point_is_the_first_clear_step_and_a_blocked_direction_is_recorded():
    s = _scene(("lid", (0.0, 0.0, 2.2), (1.0, 1.0, 0.2)))
    env = _surroundings(s, P, P_G, STEPS[-1] + 0.7, ())
    refusals = _Refusals()
    # Sideways the first point 0.7 m from the lid (0.6 m above the base position) is 0.9 m out;
    # straight up none is.
    found = _hover_point(env, P_G, np.array([1.0, 0.0, 0.0]), STEPS, 0.7, P, refusals)
    assert found is not None and found[0] == pytest.approx(0.9) and refusals.tried == []
    np.testing.assert_allclose(found[1], [0.9, 0.0, 1.5])
    assert _hover_point(env, P_G, UP, STEPS, 0.7, P, refusals) is None
    assert refusals.tried == [
        f"[0.00, 0.00, 1.00]: no hover point within {P.hover_distance_max:.2f} m"
    ]
    clearest, point, name = refusals.best_hover
    assert name == "lid" and point is not None and clearest == pytest.approx(0.5)


def test_the_swept_check_records_the_part_that_met_an_obstacle():
    s = _scene(("slab", (0.0, 0.0, 1.62), (3.0, 3.0, 0.05)))
    env = _surroundings(s, P, P_G, 2.0, ())
    refusals = _Refusals()
    shape = robot_parts(0.0, P_TOP, P)
    assert _swept_clear(env, P_G, UP, 0.5, shape, P.approach_tube_halfwidth, refusals) is None
    dist, name, part = refusals.nearest
    assert (name, part) == ("slab", "rotor disk") and dist < SWEEP_MARGIN
    assert refusals.tried[0].startswith("[0.00, 0.00, 1.00]: the rotor disk meets 'slab'")
    higher = _surroundings(_scene(("slab", (0.0, 0.0, 2.6), (3.0, 3.0, 0.05))), P, P_G, 2.0, ())
    clear = _swept_clear(higher, P_G, UP, 0.1, shape, P.approach_tube_halfwidth, _Refusals())
    assert clear is not None and clear[0] >= SWEEP_MARGIN and clear[1] > 0.0


def test_the_swept_bound_words_each_case():
    assert _swept_bound(-0.05, "retracted arm") == (
        f"reaches 0.050 m into it, more than the {ARM_DODGE:.3f} m the arm can dodge"
    )
    assert _swept_bound(-0.02, "rotor disk") == (
        f"overlaps it by 0.020 m, where it must keep {SWEEP_MARGIN:.3f} m clear"
    )
    assert (
        _swept_bound(0.004, "rotor disk")
        == f"keeps only 0.004 m of the {SWEEP_MARGIN:.3f} m it must"
    )


def test_without_a_refusal_of_the_shape_or_the_sphere_the_room_is_to_blame():
    env = _surroundings(_scene(), P, P_G, 1.0, ())
    obstacle, why = _why_none(P_G, P, 0.6, env, _Refusals())
    assert obstacle is None
    assert why.endswith(
        "lies in the room [-2.50, -2.50, 0.00] .. [2.50, 2.50, 3.00] at least r_S "
        f"{P.r_S:.3f} m from its walls"
    )


def test_no_step_of_approach_py_is_over_50_lines():
    tree = ast.parse(inspect.getsource(approach))
    long = [
        (f.name, f.end_lineno - f.lineno + 1)
        for f in ast.walk(tree)
        if isinstance(f, ast.FunctionDef) and f.end_lineno - f.lineno + 1 > 50
    ]
    assert long == []
