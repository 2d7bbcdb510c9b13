"""Tests of the steps ``quality.flight_quality`` is made of: one leg's entry and one
manipulation's entry, and how the whole sums them."""

from __future__ import annotations

import ast
import inspect
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from planner_core import quality
from planner_core.params import Params
from planner_core.quality import _arm_quality, _leg_quality, flight_quality, rest_to_rest_bound

P = Params()
T = np.linspace(0.0, 10.0, 1001)


def _samples(ee: bool = True) -> Any:
    ramp = np.outer(np.sin(np.pi * T / 10.0), [1.0, 0.0, 0.0])
    return SimpleNamespace(
        t=T,
        base_velocity=0.5 * P.base_v_max * ramp,
        base_acceleration=0.25 * P.base_a_max * ramp,
        ee_position=np.zeros((len(T), 3)) if ee else None,
        ee_velocity=0.5 * P.ee_v_max * ramp if ee else None,
        ee_acceleration=0.5 * P.ee_a_max * ramp if ee else None,
    )


MANIP: Any = SimpleNamespace(
    index=0,
    base_position=np.array([1.0, 0.0, 1.0]),
    position=np.array([1.0, 0.0, 0.5]),
    t_B=3.0,
    t_G=4.0,
    t_grip=1.0,
    t_retracted=6.0,
)


def test_a_leg_entry_is_its_span_against_its_bound_and_the_base_limits():
    p0, p1 = np.zeros(3), np.array([1.0, 0.0, 0.0])
    leg = _leg_quality(_samples(), T, 0.0, 5.0, p0, p1, P)
    bound = rest_to_rest_bound(p0, p1, P.base_v_max, P.base_a_max)
    assert leg["duration_s"] == 5.0 and leg["bound_s"] == bound and leg["ratio"] == 5.0 / bound
    assert leg["peak_velocity_fraction"] == pytest.approx(0.5)
    assert _leg_quality(_samples(), T, 0.0, 5.0, p0, p0, P)["ratio"] is None  # no move


def test_an_arm_entry_times_the_reach_and_retract():
    arm = _arm_quality(_samples(), T, MANIP, P)
    assert (arm["task"], arm["reach_s"], arm["retract_s"]) == (0, 1.0, 1.0)
    assert arm["reach_bound_s"] > 0 and arm["reach_ratio"] == 1.0 / arm["reach_bound_s"]
    assert arm["peak_velocity_fraction"] == pytest.approx(0.5, abs=0.01)
    bare = _arm_quality(_samples(ee=False), T, MANIP, P)
    assert bare["reach_bound_s"] is None and bare["reach_ratio"] is None
    assert bare["peak_velocity_fraction"] is None


def test_the_whole_sums_the_legs_between_the_rests():
    q = flight_quality(_samples(), [MANIP], P, np.zeros(3), np.zeros(3))
    assert [(leg["t_start"], leg["t_end"]) for leg in q["legs"]] == [(0.0, 4.0), (5.0, 10.0)]
    assert q["flight_s"] == 9.0 and q["duration_s"] == 10.0 and len(q["arm"]) == 1
    assert q["bound_s"] == sum(leg["bound_s"] for leg in q["legs"])


def test_no_function_of_quality_py_is_over_50_lines():
    tree = ast.parse(inspect.getsource(quality))
    long = [
        (f.name, f.end_lineno - f.lineno + 1)
        for f in ast.walk(tree)
        if isinstance(f, ast.FunctionDef) and f.end_lineno - f.lineno + 1 > 50
    ]
    assert long == []
