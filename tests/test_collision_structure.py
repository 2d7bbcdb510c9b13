"""Tests of the steps the collision loop is made of: the sampled window, the check of one iterate
(which keeps the best), the pinhole update of the collision terms, and the loop's outcomes."""

from __future__ import annotations

import ast
import inspect

import numpy as np
import pytest

from planner_core import collision
from planner_core.collision import (
    CollisionInterval,
    ObstacleSet,
    _LoopState,
    _no_solution,
    _result,
    _stretches,
    _Window,
)
from planner_core.ee_trajectory import EEQP, EEProblem
from planner_core.params import Params
from planner_core.scene import Obstacle
from planner_core.trajectory import PiecewiseBezier

P = Params().model_copy(update={"r_S": 0.1})
P_O, P_B = np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, 1.9])
FAMS = ("endpoints", "velocity", "acceleration")


def _qp() -> EEQP:
    n1 = P.ee_degree + 1
    prob = EEProblem(
        0.0,
        2.0,
        np.array([0.5, 0.0, 1.35]),
        np.zeros(3),
        np.zeros(3),
        P_O,
        np.zeros(3),
        np.zeros(3),
        np.tile(P_B, (n1, 1)),
        0.0,
        0.0,
        P_O,
        True,
        -np.ones(3),
        np.array([1.0, 1.0, -0.2]),
    )
    return EEQP(prob, P, FAMS)


BASE = PiecewiseBezier.hold(P_B, 0.0, 2.0, 7)
POST = ObstacleSet(
    [Obstacle(name="post", center=(0.25, -0.07, 1.05), size=(0.06, 0.06, 0.3), yaw_deg=0.0)], [0]
)


def _interval(name: str, a: float, b: float, length: float) -> CollisionInterval:
    return CollisionInterval(name, 0, 0, 1, np.full(3, a), np.full(3, b), length)


def test_the_window_samples_at_most_the_check_step_apart():
    w = _Window.of(_qp(), BASE, P)
    assert (
        w.ts[0] == 0.0 and w.ts[-1] == 2.0 and np.diff(w.ts).max() <= P.collision_sample_dt + 1e-12
    )
    assert w.B.shape == (len(w.ts), P.ee_degree + 1) and w.step < 1e-12  # the base hovers
    np.testing.assert_allclose(w.B.sum(axis=1), 1.0)


def test_the_check_keeps_the_best_iterate_only():
    qp, state = _qp(), _LoopState()
    w = _Window.of(qp, BASE, P)
    _, ctrl = qp.solve()
    ivs = state.check(w, ctrl, qp, POST, P)
    assert ivs and state.best is not None and state.best.names == ("post",)
    assert state.history == [state.best.length] and state.best.score[0] > 0
    first = state.best
    state.check(w, ctrl + 10.0, qp, POST, P)  # far away: clear, so better
    assert state.best is not first and state.best.score == (0, 0.0) and len(state.history) == 2
    state.check(w, ctrl, qp, POST, P)
    assert state.best.score == (0, 0.0)


def test_the_update_takes_each_obstacles_longest_interval_and_floors_the_step():
    state = _LoopState()
    ivs = [_interval("post", 0.0, 0.0, 0.0), _interval("post", 0.0, 0.1, 0.2)]
    state.update(ivs, POST, 0.0, P)
    assert state.weights == {"post": pytest.approx(P.alpha * 0.1 * np.sqrt(3))}
    np.testing.assert_allclose(state.mirrors["post"], 2 * np.full(3, 0.05) - POST.centers[0])
    state.update([_interval("post", 0.0, 0.0, 0.0)], POST, 0.0, P)  # one sample: 1 mm
    assert state.weights["post"] == pytest.approx(P.alpha * (0.1 * np.sqrt(3) + 1e-3))
    weights, mirrors = state.terms()
    assert weights == [state.weights["post"]] and len(mirrors) == 1


def test_the_stretches_are_records_in_time():
    ts = np.array([0.0, 0.5, 1.0])
    (s,) = _stretches([_interval("post", 0.0, 1.0, 0.3)], ts)
    assert s == {
        "obstacle": "post",
        "t_start": 0.0,
        "t_end": 0.5,
        "length_m": 0.3,
        "T_L": [0.0] * 3,
        "T_R": [1.0] * 3,
    }


def test_the_outcomes_carry_the_state():
    state = _LoopState(qp_ms=1.5, check_ms=2.5)
    failed = _no_solution(state, 1, "cone")
    assert failed.ctrl is None and failed.collision_length == np.inf
    assert (failed.infeasible_family, failed.qp_ms, failed.check_ms) == ("cone", 1.5, 2.5)
    qp = _qp()
    _, ctrl = qp.solve()
    state.check(_Window.of(qp, BASE, P), ctrl, qp, POST, P)
    state.update(state.check(_Window.of(qp, BASE, P), ctrl, qp, POST, P), POST, 0.0, P)
    done = _result(state, 2)
    assert done.iterations == 2 and not done.collision_free and done.colliding == ("post",)
    assert done.lambdas == tuple(state.weights.values()) and len(done.history) == 2


def test_no_function_of_collision_py_is_over_50_lines():
    tree = ast.parse(inspect.getsource(collision))
    long = [
        (f.name, f.end_lineno - f.lineno + 1)
        for f in ast.walk(tree)
        if isinstance(f, ast.FunctionDef) and f.end_lineno - f.lineno + 1 > 50
    ]
    assert long == []
