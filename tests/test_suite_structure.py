"""Tests of the steps ``suite.run_suite`` and ``suite._dask`` are made of (the options refused
before any work, what the results say of the suite and the machine), and the length of every
function of suite.py."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import pytest

from planner_core import suite
from planner_core.suite_journal import SuiteError


def test_no_function_of_suite_py_is_over_50_lines():
    tree = ast.parse(inspect.getsource(suite))
    long = [
        (f.name, f.end_lineno - f.lineno + 1)
        for f in ast.walk(tree)
        if isinstance(f, ast.FunctionDef) and f.end_lineno - f.lineno + 1 > 50
    ]
    assert long == []


def _opts(**kw):
    return suite.SuiteOptions(**{"n": 1, "out": Path("unused"), **kw})


@pytest.mark.parametrize(
    "kw, words",
    [
        ({"n": 0}, "nothing to plan"),
        ({"room": 3.0}, "3 m is not within 4 to 20 m"),
    ],
)
def test_options_refused_before_any_work(kw, words):
    with pytest.raises(SuiteError, match=words):
        suite._check_options(_opts(**kw))
    suite._check_options(_opts())


def test_the_results_state_the_suite_and_the_machine():
    opts = _opts(seed=3, room=6.0)
    configs = suite.configurations((), ())
    s = suite._suite_options(opts, configs)
    assert list(s) == [
        "n",
        "seed",
        "scene_files",
        "ablate",
        "sweeps",
        "configurations",
        "density",
        "room_m",
        "max_tasks",
    ]
    assert s["seed"] == 3 and s["room_m"] == 6.0 and s["configurations"] == ["full"]
    m = suite._machine((1.234, 0.5, 0.25))
    assert m["load_average_start"] == [1.23, 0.5, 0.25] and len(m["load_average_end"]) == 3
