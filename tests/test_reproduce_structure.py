"""Tests of the steps ``reproduce.markdown`` is made of (the preamble, one section per example,
the table's rows), and the length of every function of reproduce.py."""

from __future__ import annotations

import ast
import inspect

from planner_core import reproduce
from planner_core.reproduce import PAPER_EXAMPLES

MACHINE = {"cpu": "a CPU", "cores": 2, "load": (1.0, 2.0, 3.0), "python": "3.12.0"}


def _result(**kw):
    r = {
        "failure": None,
        "base_ms": 12.34,
        "ee_ms": 5.6,
        "total_ms": 40.0,
        "w_min": [-0.06, -0.06, -0.6],
        "w_max": [0.06, 0.06, -0.4],
        "collision_without_m": 0.25,
        "stretches_without": [("shelf", 0.25)],
        "collision_with_m": 0.0,
        "collision_free": True,
        "span_s": 21.5,
        "mean_speed": 0.8,
        "path_m": 17.2,
        "bound_ratio": 1.2,
        "stages_ms": {"search": 1.0, "corridor": 2.5},
    }
    return {**r, **kw}


def test_no_function_of_reproduce_py_is_over_50_lines():
    tree = ast.parse(inspect.getsource(reproduce))
    long = [
        (f.name, f.end_lineno - f.lineno + 1)
        for f in ast.walk(tree)
        if isinstance(f, ast.FunctionDef) and f.end_lineno - f.lineno + 1 > 50
    ]
    assert long == []


def test_the_page_is_the_preamble_and_a_section_per_example_given():
    ex = PAPER_EXAMPLES[0]
    page = reproduce.markdown({ex.number: _result()}, 3, MACHINE, "2024-01-01 00:00")
    lines = reproduce._preamble(3, MACHINE, "2024-01-01 00:00") + reproduce._example_section(
        ex, _result()
    )
    assert page == "\n".join(lines).rstrip() + "\n"
    assert "medians over 3 warm runs" in page and page.count("## Example") == 1


def test_a_section_has_ten_rows_and_states_a_failure():
    ex = PAPER_EXAMPLES[0]
    rows = reproduce._timing_rows(ex, _result()) + reproduce._plan_rows(ex, _result())
    assert len(rows) == 10 and all(len(r) == 3 for r in rows)
    assert rows[5][2] == "0.250 (shelf 0.250 m)"
    section = reproduce._example_section(ex, _result(failure="search: no path", mean_speed=None))
    assert "**Our plan failed**: search: no path" in section
    assert any(
        "| base mean speed [m/s] | not stated | not stated (17.20 m flown) |" == s for s in section
    )
