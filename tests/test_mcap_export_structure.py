"""Tests of the steps ``mcap_export.mcap_messages`` and the obstacle and corridor entities are
made of (the labels and triangle lists, a span's window, the per-sample messages), and the
length of every function of mcap_export.py."""

from __future__ import annotations

import ast
import inspect

import numpy as np
import pytest

from planner_core import mcap_export
from planner_core.errors import SceneError


def test_no_function_of_mcap_export_py_is_over_50_lines():
    tree = ast.parse(inspect.getsource(mcap_export))
    long = [
        (f.name, f.end_lineno - f.lineno + 1)
        for f in ast.walk(tree)
        if isinstance(f, ast.FunctionDef) and f.end_lineno - f.lineno + 1 > 50
    ]
    assert long == []


def test_a_window_is_finite_from_zero_and_in_order():
    assert mcap_export._window("p.json", "corridor[0]", {"t_start": 0, "t_end": 1.5}) == (0.0, 1.5)
    for c, words in (
        ({"t_start": 0}, "t_start and t_end must be numbers"),
        ({"t_start": 2, "t_end": 1}, r"window \[2.0, 1.0\] s: finite, from 0 or later, in order"),
    ):
        with pytest.raises(SceneError, match=words):
            mcap_export._window("p.json", "corridor[0]", c)


def test_a_box_that_is_not_one_is_left_out():
    assert mcap_export._box_entity(0, {"name": "x", "center": [0, 0]}, "p.json") is None
    e = mcap_export._box_entity(0, {"name": "x", "center": [0, 0, 1], "size": [1, 1, 1]}, "p")
    assert e is not None and e["id"] == "obstacle/x" and e["texts"][0]["text"] == "x"


def test_three_messages_per_sample_in_order():
    t = np.array([0.0, 0.5])
    smp = {
        "t": t,
        "base_position": np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 1.0]]),
        "ee_position": np.array([[0.0, 0.0, 0.6], [1.0, 0.0, 0.6]]),
        "R_B": np.stack([np.eye(3)] * 2),
    }
    q = np.array([[0.0, 0.0, 0.0, 1.0]] * 2)
    msgs = mcap_export._sample_messages(smp, q)
    assert [(m[0], m[1]) for m in msgs] == [
        (topic, ns) for ns in (0, 500_000_000) for topic in ("/base/pose", "/ee/pose", "/tf")
    ]
    assert msgs[2][2]["transforms"][1]["translation"] == {"x": 0.0, "y": 0.0, "z": -0.4}
