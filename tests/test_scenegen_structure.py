"""Tests of the steps ``scenegen.generate_scene`` and ``scenegen._furniture`` are made of: the
arguments' checks, the drawing of each piece of furniture, and the length of every function."""

from __future__ import annotations

import ast
import inspect

import numpy as np
import pytest

from planner_core import scenegen
from planner_core.params import Params


def test_no_function_of_scenegen_py_is_over_50_lines():
    tree = ast.parse(inspect.getsource(scenegen))
    long = [
        (f.name, f.end_lineno - f.lineno + 1)
        for f in ast.walk(tree)
        if isinstance(f, ast.FunctionDef) and f.end_lineno - f.lineno + 1 > 50
    ]
    assert long == []


@pytest.mark.parametrize(
    "args, words",
    [
        ((-1, 0, None, None, 4), "seed and index must be integers >= 0"),
        ((0, 0, 1.5, None, 4), "density 1.5 is not within [0, 1]"),
        ((0, 0, None, 3.0, 4), "room width 3.0 m is not within 4 to 20 m"),
        ((0, 0, None, None, 5), "max_tasks 5 is not within 1 to 4"),
    ],
)
def test_the_arguments_are_checked_in_order(args, words):
    with pytest.raises(ValueError) as e:
        scenegen._check_arguments(*args)
    assert str(e.value) == words
    scenegen._check_arguments(0, 0, 0.5, 6.0, 4)


@pytest.mark.parametrize("kind", sorted(scenegen._PIECES))
def test_each_piece_of_furniture_is_named_after_its_kind(kind):
    b = scenegen._Builder(np.random.default_rng(3), (6.0, 7.0), Params())
    xy, half, yaw, parts = scenegen._PIECES[kind](b, 2)
    assert xy.shape == half.shape == (2,) and parts
    assert all(name.startswith(f"{kind}-2") for name, *_ in parts)
    assert yaw == 0.0 if kind == "shelf" else -180.0 <= yaw <= 180.0


def test_a_generated_scene_keeps_its_promises():
    g = scenegen.generate_scene(7, 1, density=1.0)
    assert scenegen.clearance_problems(g.scene) == []
    assert g.meta["counts"]["obstacles"] == len(g.scene.obstacles)
