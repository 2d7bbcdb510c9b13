"""Tests of the steps the end-effector QP is built from: one row builder per constraint family,
the accumulator that stacks them, and the order of ``FAMILIES`` they keep."""

from __future__ import annotations

import ast
import inspect
from dataclasses import replace

import numpy as np
import pytest

from planner_core import bezier, ee_trajectory
from planner_core.ee_trajectory import (
    EEQP,
    FAMILIES,
    JERK_STEP,
    EEProblem,
    _cone_rows,
    _constraint_rows,
    _endpoint_rows,
    _geometric_rows,
    _jerk_step_rows,
    _limit_rows,
    _Rows,
)
from planner_core.errors import PlanningError
from planner_core.frames import yaw_matrix
from planner_core.params import PAPER_W_MAX, PAPER_W_MIN, Params

P = Params()
N = P.ee_degree
N1 = N + 1
W_MIN, W_MAX = np.array(PAPER_W_MIN), np.array(PAPER_W_MAX)
P_O = np.array([0.3, -0.2, 1.0])


def _problem(**kw: object) -> EEProblem:
    p_Bf = P_O - 0.5 * (W_MIN + W_MAX)
    prob = EEProblem(
        0.0,
        2.0,
        P_O + [0.0, 0.0, 0.15],
        np.zeros(3),
        np.zeros(3),
        P_O.copy(),
        np.zeros(3),
        np.zeros(3),
        np.linspace(p_Bf, p_Bf, N1),
        0.0,
        0.4,
        P_O.copy(),
        True,
        W_MIN,
        W_MAX,
    )
    return replace(prob, **kw)  # type: ignore[arg-type]


def test_the_endpoint_rows_fix_position_velocity_and_acceleration_per_axis():
    rows = _Rows()
    _endpoint_rows(rows, _problem(), N)
    G, lo, hi, fam = rows.assemble(3 * N1)
    assert G.shape == (18, 3 * N1) and np.array_equal(lo, hi) and set(fam) == {"endpoints"}
    assert lo[0] == P_O[0] and lo[3] == P_O[0]  # x: p_0 first, p_1 fourth


def test_the_jerk_step_rows_exist_only_for_a_given_neighbouring_jerk():
    rows = _Rows()
    _jerk_step_rows(rows, _problem(), N)
    assert rows.blocks == []
    _jerk_step_rows(rows, _problem(j1=np.array([1.0, 2.0, 3.0])), N)
    G, lo, hi, _ = rows.assemble(3 * N1)
    assert G.shape == (3, 3 * N1)
    np.testing.assert_allclose(np.linalg.norm(G, axis=1), 1.0)  # unit rows
    # scaled with the rows: G c = D3[-1] . c / (s^3 k) within (j -+ JERK_STEP) / k
    k = float(np.linalg.norm(bezier.derivative_matrix(N, 3)[-1])) / 2.0**3
    np.testing.assert_allclose(lo * k, [1.0 - JERK_STEP, 2.0 - JERK_STEP, 3.0 - JERK_STEP])
    np.testing.assert_allclose(hi * k, [1.0 + JERK_STEP, 2.0 + JERK_STEP, 3.0 + JERK_STEP])


def test_the_limit_rows_bound_each_family_by_its_limit():
    rows = _Rows()
    _limit_rows(rows, _problem(), N, P, "velocity")
    _limit_rows(rows, _problem(), N, P, "acceleration")
    _, lo, hi, fam = rows.assemble(3 * N1)
    assert np.all(hi[fam == "velocity"] == P.ee_v_max) and np.all(lo[fam == "velocity"] < 0)
    assert np.all(hi[fam == "acceleration"] == P.ee_a_max)


def test_the_geometric_rows_refuse_a_fit_error_wider_than_the_box():
    Rt = yaw_matrix(0.4).T
    rows = _Rows()
    _geometric_rows(rows, _problem(), N, Rt)
    assert rows.blocks[0].shape == (3 * N1, 3 * N1)
    with pytest.raises(PlanningError, match="fit error exceeds the revised workspace box"):
        _geometric_rows(_Rows(), _problem(fit_error=1.0), N, Rt)


def test_the_cone_rows_leave_out_the_three_points_at_the_object():
    rows = _Rows()
    _cone_rows(rows, _problem(), N, yaw_matrix(0.4).T, P)
    G, lo, hi, _ = rows.assemble(3 * N1)
    assert G.shape == (4 * (N1 - 3), 3 * N1) and np.all(np.isinf(lo))


def test_the_families_come_in_their_order_and_a_dropped_one_is_absent():
    fam = _constraint_rows(_problem(j0=np.zeros(3)), P, FAMILIES).assemble(3 * N1)[3]
    firsts = [f for k, f in enumerate(fam) if k == 0 or fam[k - 1] != f]
    assert firsts == list(FAMILIES)
    assert "cone" not in EEQP(_problem(), P, FAMILIES[:-1]).family
    empty = EEQP(_problem(), P, ())
    assert empty.A.shape == (0, 3 * N1) and empty.l.shape == empty.u.shape == (0,)


def test_no_function_of_ee_trajectory_py_is_over_50_lines():
    tree = ast.parse(inspect.getsource(ee_trajectory))
    long = [
        (f.name, f.end_lineno - f.lineno + 1)
        for f in ast.walk(tree)
        if isinstance(f, ast.FunctionDef) and f.end_lineno - f.lineno + 1 > 50
    ]
    assert long == []
