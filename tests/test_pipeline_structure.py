"""The pipeline reads as its stages (issue 10): ``_run`` times the stages in the order of
``errors.STAGES``, and every function of ``pipeline.py`` is a named step of at most 50 lines."""

from __future__ import annotations

import ast
import inspect

from planner_core import pipeline
from planner_core.errors import STAGES

MAX_LINES = 50


def _functions() -> list[ast.FunctionDef]:
    tree = ast.parse(inspect.getsource(pipeline))
    return [n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)]


def _timed_stages(fn: ast.FunctionDef) -> list[str]:
    """The names of the ``timer.stage(...)`` blocks of ``fn``, in order."""
    return [
        call.args[0].value
        for call in ast.walk(fn)
        if isinstance(call, ast.Call)
        and isinstance(call.func, ast.Attribute)
        and call.func.attr == "stage"
        and call.args
        and isinstance(call.args[0], ast.Constant)
    ]


def test_no_function_is_longer_than_50_lines():
    long = {f.name: f.end_lineno - f.lineno + 1 for f in _functions()}
    assert {k: v for k, v in long.items() if v > MAX_LINES} == {}


def test_run_times_the_stages_in_order():
    (run,) = [f for f in _functions() if f.name == "_run"]
    names = _timed_stages(run)
    assert names == [
        "workspace",
        "grasp",
        "path",
        "corridor",
        "base_trajectory",
        "ee_trajectory",
        "samples",
        "verify",
    ]
    assert names == sorted(names, key=STAGES.index)
    # the grid is timed inside the path stage, where the search builds it
    (space,) = [f for f in _functions() if f.name == "_search_space"]
    assert _timed_stages(space) == ["grid"]


def test_each_step_is_documented():
    for f in _functions():
        if f.name.startswith("_") and not f.name.startswith("__"):
            assert ast.get_docstring(f), f.name
