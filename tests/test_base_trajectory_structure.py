"""Tests of the steps the base trajectory is made of: the QP's cost, inequality and equality
blocks, the cut of a moving cell into pieces, and the time-scaling search (probe, grow, then
bisect)."""

from __future__ import annotations

import ast
import inspect

import numpy as np
import pytest

from planner_core import base_trajectory
from planner_core.base_qp import ReducedLegQP
from planner_core.base_trajectory import (
    FIRST_SCALING,
    MAX_PIECE_S,
    STEP_AFTER_PROBE,
    TIME_TOLERANCE,
    Cell,
    Leg,
    _bisect,
    _equalities,
    _grow,
    _inequalities,
    _jerk_cost,
    _LegQP,
    _LegSearch,
    _moving_pieces,
    probe_scaling,
)
from planner_core.params import Params
from planner_core.polytope import Polytope

P = Params()
P_OSQP = P.model_copy(update={"base_qp_solver": "osqp"})
N = P.base_degree
A0, A1 = np.array([0.0, 0.0, 1.0]), np.array([2.0, 0.0, 1.0])


def _cell(lo: list[float], hi: list[float], kind: str = "moving") -> Cell:
    poly = Polytope.box(np.asarray(lo, float), np.asarray(hi, float))
    return Cell(poly.A, poly.b, kind)


CELLS = (_cell([-1, -1, 0], [1.5, 1, 2]), _cell([0.5, -1, 0], [3, 1, 2], "approach"))


def test_the_cost_is_one_jerk_hessian_block_per_segment_and_axis():
    P_ = _jerk_cost(N, np.array([1.0, 2.0]))
    n1 = N + 1
    assert P_.shape == (6 * n1, 6 * n1)
    np.testing.assert_array_equal(P_[:n1, :n1], P_[2 * n1 : 3 * n1, 2 * n1 : 3 * n1])
    # jerk over twice the time: 2^-5 of the cost
    np.testing.assert_allclose(P_[3 * n1 : 4 * n1, 3 * n1 : 4 * n1], P_[:n1, :n1] / 32)
    assert not P_[:n1, n1:].any()


def test_inequality_rows_come_per_segment_containment_then_limits():
    G, lo, hi, fam = _inequalities(N, CELLS, np.array([1.0, 1.0]), np.full(2, 2.0), np.full(2, 3.0))
    assert G.shape[0] == len(lo) == len(hi) == len(fam) and G.shape[1] == 6 * (N + 1)
    firsts = [f for k, f in enumerate(fam) if k == 0 or fam[k - 1] != f]
    assert firsts == [
        "corridor",
        "velocity",
        "acceleration",
        "approach",
        "velocity",
        "acceleration",
    ]
    vel = np.array(fam) == "velocity"
    assert np.all(hi[vel] == 2.0) and np.all(lo[vel] == -2.0)
    assert np.all(np.isinf(lo[np.array(fam) == "corridor"]))


def test_equality_rows_hold_the_rests_the_via_points_and_the_joints():
    via = {1: np.array([0.9, 0.1, 1.2])}
    E, rhs, fam = _equalities(N, A0, A1, np.array([1.0, 1.5]), via)
    assert E.shape == (18 + 3 + 9, 6 * (N + 1))
    assert fam == ["endpoints"] * 21 + ["continuity"] * 9
    assert rhs[[0, 3, 6]].tolist() == [A0[0], A1[0], A0[1]]
    np.testing.assert_array_equal(rhs[18:21], via[1])
    assert not rhs[21:].any()


def test_the_leg_qp_stacks_inequalities_over_equalities():
    durations = np.array([1.0, 1.0])
    qp = _LegQP(A0, A1, CELLS, durations, np.full(2, 2.0), np.full(2, 3.0), {}, P)
    G, *_ = _inequalities(N, CELLS, durations, np.full(2, 2.0), np.full(2, 3.0))
    E, *_ = _equalities(N, A0, A1, durations, {})
    np.testing.assert_array_equal(qp.A.toarray(), np.vstack([G, E]))
    assert qp.P.shape == (qp.A.shape[1],) * 2 and len(qp.family) == qp.A.shape[0]


def test_a_moving_cell_is_cut_at_the_profile_changes_and_into_short_pieces():
    assert _moving_pieces(10.0, 1.0, 9.0) == [1.0, 4.0, 4.0, 1.0]
    assert _moving_pieces(0.5, 0.1, 0.4) == [0.5]  # too short to cut
    pieces = _moving_pieces(3 * MAX_PIECE_S + 0.1, 0.0, 3 * MAX_PIECE_S + 0.1)
    assert len(pieces) == 4 and max(pieces) <= MAX_PIECE_S


def _tries(search: _LegSearch) -> list[float]:
    """Record the scalings ``search`` solves at."""
    tried: list[float] = []
    attempt = search.attempt
    search.attempt = lambda alpha: tried.append(alpha) or attempt(alpha)  # type: ignore[method-assign]
    return tried


def test_the_probe_is_where_an_all_feasible_bisection_of_the_first_bracket_ends():
    hi, lo = FIRST_SCALING, 1.0
    while hi / lo > TIME_TOLERANCE:
        hi = np.sqrt(lo * hi)
    assert probe_scaling() == pytest.approx(hi) and 1.0 < probe_scaling() <= TIME_TOLERANCE


def test_a_leg_feasible_at_the_probe_is_solved_once():
    # A turn: the speed profile brakes for the corner, so the QP is feasible at the probe.
    room = _cell([-10, -10, 0], [10, 10, 10])
    path = np.array([A0, [2.0, 0.0, 1.0], [2.0, 2.0, 1.0]])
    leg = Leg(A0, path[-1], (room, room), path)
    search = _LegSearch.start(leg, P, 0.0, "turn")
    tried = _tries(search)
    lo, best = _grow(search)
    assert tried == [probe_scaling()] and lo == 1.0 and best is not None and search.solves == 1
    found, hi = _bisect(search, lo, best)
    assert tried == [probe_scaling()] and found is best and hi == best[1], "nothing left to try"
    # Every limit exact: the true curve, not only its control points.
    t = np.linspace(found[0].t_start, found[0].t_end, 4001)
    assert np.abs(found[0].evaluate(t, 1)).max() <= P.base_v_max + 1e-6
    assert np.abs(found[0].evaluate(t, 2)).max() <= P.base_a_max + 1e-6


def test_the_search_probes_grows_then_bisects_to_the_tolerance():
    room = _cell([-10, -10, 0], [10, 10, 10])
    leg = Leg(A0, A1, (room,), np.array([A0, A1]))
    search = _LegSearch.start(leg, P, 0.0, "hop")
    assert search.shared is not None  # one moving cell: every segment scales
    tried = _tries(search)
    lo, best = _grow(search)
    # A straight rest-to-rest hop cannot fly its own profile: the probe fails, the next is larger.
    assert tried == [probe_scaling(), pytest.approx(probe_scaling() * STEP_AFTER_PROBE)]
    assert best is not None and lo == probe_scaling() and search.solves == 2
    assert best[1] <= tried[-1]  # flown at its limits: shrunk for free
    del tried[:]
    found, hi = _bisect(search, lo, best)
    # Each try is the geometric mean of the bracket; it stops within the tolerance.
    assert tried[0] == pytest.approx(np.sqrt(lo * best[1])) and len(tried) >= 1
    assert 1.0 < hi <= best[1] and found[1] == hi
    assert hi / max(x for x in [lo, *tried] if x < hi) <= TIME_TOLERANCE
    assert found[0].t_end == pytest.approx(float((hi * search.prof.base).sum()))


def test_a_corridor_too_thin_fails_after_every_growth():
    cells = (_cell([-0.1, -0.1, 0.9], [0.5, 0.1, 1.1]), _cell([1.5, -0.1, 0.9], [2.1, 0.1, 1.1]))
    leg = Leg(A0, A1, cells, np.array([A0, [1.0, 0.0, 1.0], A1]))
    search = _LegSearch.start(leg, P.model_copy(update={"time_retries": 2}), 0.0, "thin")
    lo, best = _grow(search)
    # the probe, two steps after it, then the retries
    assert best is None and search.solves == 5 and search.qp is not None
    assert lo == pytest.approx(probe_scaling() * STEP_AFTER_PROBE**2 * P.time_growth**2)


def test_no_function_of_base_trajectory_py_is_over_50_lines():
    tree = ast.parse(inspect.getsource(base_trajectory))
    long = [
        (f.name, f.end_lineno - f.lineno + 1)
        for f in ast.walk(tree)
        if isinstance(f, ast.FunctionDef) and f.end_lineno - f.lineno + 1 > 50
    ]
    assert long == []


def test_a_leg_is_solved_reduced_and_set_up_once_for_all_its_scalings():
    room = _cell([-10, -10, 0], [10, 10, 10])
    hop = _LegSearch.start(Leg(A0, A1, (room,), np.array([A0, A1])), P, 0.0, "hop")
    assert isinstance(hop.shared, ReducedLegQP)
    n1 = P.base_degree + 1
    assert hop.shared.variables < 3 * n1 * hop.shared.K  # rests and continuity substituted out
    lo, best = _grow(hop)  # the probe fails, the next try solves
    inner = hop.shared._inner
    assert hop.solves == 2 and best is not None and inner is not None
    _bisect(hop, lo, best)
    assert hop.solves > 2 and hop.shared._inner is inner  # one Clarabel set-up for every scaling
    osqp = _LegSearch.start(Leg(A0, A1, (room,), np.array([A0, A1])), P_OSQP, 0.0, "hop")
    assert isinstance(osqp.shared, _LegQP)  # OSQP solves the whole problem
