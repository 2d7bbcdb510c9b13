"""Tests of the steps ``Scene._cover`` and ``Scene._affordable`` are made of: the budget of the
mesh limits, and the length of every function of scene.py."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import pytest

from planner_core import limits
from planner_core import scene as scene_mod
from planner_core.errors import FieldProblem

RACK = Path(__file__).resolve().parent.parent / "scenes" / "rack_pick.json"


def test_no_function_of_scene_py_is_over_50_lines():
    tree = ast.parse(inspect.getsource(scene_mod))
    long = [
        (f.name, f.end_lineno - f.lineno + 1)
        for f in ast.walk(tree)
        if isinstance(f, ast.FunctionDef) and f.end_lineno - f.lineno + 1 > 50
    ]
    assert long == []


def test_the_cover_budget_counts_a_mesh_and_scale_once(monkeypatch):
    rack = scene_mod.load_scene(RACK).obstacles[0]
    assert isinstance(rack, scene_mod.MeshObstacle) and rack.geometry is not None
    budget = scene_mod._CoverBudget(0.1)
    budget.charge(0, rack.geometry, rack.scale3)
    budget.charge(1, rack.geometry, rack.scale3)
    assert budget.faces == 2 * len(rack.geometry.faces)
    assert budget.tests == scene_mod.meshes.cover_tests(rack.geometry, rack.scale3, 0.1)
    monkeypatch.setattr(limits, "MAX_COVER_TESTS", budget.tests)
    with pytest.raises(FieldProblem, match="triangle-cell tests"):
        budget.charge(2, rack.geometry, 2.0 * rack.scale3)


def test_the_placed_cover_is_named_after_the_mesh():
    s = scene_mod.load_scene(RACK)
    rack = s.obstacles[0]
    assert isinstance(rack, scene_mod.MeshObstacle) and rack.geometry is not None
    boxes = scene_mod._placed_cover(0, rack, rack.geometry, s.resolution, 0)
    assert boxes and {b.name for b in boxes} == {"rack"}
    assert tuple(boxes) == s.planning_boxes()
    with pytest.raises(FieldProblem, match="are more than"):
        scene_mod._placed_cover(0, rack, rack.geometry, s.resolution, limits.MAX_COVER_BOXES)
