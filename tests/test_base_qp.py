"""The leg QP built in reduced form (``base_qp``): the chain spans exactly the control points the
equality rows allow, the rows and the cost are those of the whole problem, and its answers are
the whole problem's."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner_core import base_qp
from planner_core.base_qp import Chain, ReducedLegQP, leg_rows, reduced_cost
from planner_core.base_trajectory import (
    LIMIT_PIECES,
    Cell,
    Leg,
    _bisect,
    _equalities,
    _grow,
    _inequalities,
    _jerk_cost,
    _LegQP,
    _LegSearch,
    solve_leg,
)
from planner_core.params import Params
from planner_core.polytope import Polytope

P = Params()


def _box(lo: list[float], hi: list[float], kind: str = "moving") -> Cell:
    poly = Polytope.box(np.asarray(lo, float), np.asarray(hi, float))
    return Cell(poly.A, poly.b, kind)


legs = st.tuples(
    st.integers(5, 9),  # degree
    st.lists(st.floats(0.05, 5.0), min_size=1, max_size=6),  # durations [s]
    st.integers(0, 2**31 - 1),  # seed of the points
)


def _chain_case(n: int, durations: list[float], seed: int):
    rng = np.random.default_rng(seed)
    s = np.asarray(durations, float)
    p0, p1 = rng.normal(size=3), rng.normal(size=3)
    via = {k: rng.normal(size=3) for k in range(1, len(s)) if rng.random() < 0.4}
    return s, p0, p1, via, Chain.of(n, s, p0, p1, via)


@settings(max_examples=60, deadline=None)
@given(legs)
def test_the_chain_spans_exactly_the_points_the_equalities_allow(case):
    n, durations, seed = case
    s, p0, p1, via, chain = _chain_case(n, durations, seed)
    if chain is None:  # every point fixed: the whole problem is solved instead
        assert len(s) * (n - 2) - 3 - len(via) <= 0
        return
    E, rhs, _ = _equalities(n, p0, p1, s, via)
    K, n1, F = len(s), n + 1, chain.T.shape[1]
    y = np.random.default_rng(seed + 1).normal(size=3 * F)
    x = chain.points(y, K).ravel()
    assert np.abs(E @ x - rhs).max() <= 1e-8 * max(1.0, np.abs(E).max() * np.abs(x).max())
    # As many free values as the equalities leave: T has full rank and E maps it to zero.
    T3 = np.kron(np.eye(3), chain.T)  # axis-major free values -> (axis, point) rows
    order = np.array(
        [(k * 3 + ax) * n1 + i for ax in range(3) for k in range(K) for i in range(n1)]
    )
    Z = np.zeros((3 * K * n1, 3 * F))
    Z[order] = T3
    assert np.linalg.matrix_rank(Z) == 3 * F == 3 * K * n1 - np.linalg.matrix_rank(E)
    assert np.abs(E @ Z).max() <= 1e-8 * max(1.0, np.abs(E).max() * np.abs(Z).max())


def test_a_via_point_at_the_first_segment_has_no_chain():
    s = np.array([1.0, 1.0])
    assert Chain.of(7, s, np.zeros(3), np.ones(3), {0: np.ones(3)}) is None
    assert Chain.of(4, s, np.zeros(3), np.ones(3), {}) is None  # rests need degree >= 5


CELLS = (_box([-1, -1, 0], [1.5, 1, 2]), _box([0.5, -1, 0], [3, 1, 2], "approach"))


@settings(max_examples=30, deadline=None)
@given(legs)
def test_rows_and_cost_are_the_whole_problems_on_the_chain(case):
    n, durations, seed = case
    s, p0, p1, via, chain = _chain_case(n, durations, seed)
    if chain is None:
        return
    K = len(s)
    cells = [CELLS[k % 2] for k in range(K)]
    v, a = np.full(K, 2.0), np.linspace(1.0, 3.0, K)
    G, lo, hi, fam = _inequalities(n, cells, s, v, a)
    rows = leg_rows(chain, [(c.A, c.b) for c in cells], s, v, a, LIMIT_PIECES)
    rng = np.random.default_rng(seed + 2)
    y = rng.normal(size=rows.G.shape[1])
    x = chain.points(y, K).ravel()
    assert np.allclose(rows.G @ y + rows.offset, G @ x, atol=1e-8 * max(1.0, np.abs(G @ x).max()))
    for alpha in (1.0, 1.7):
        r_lo, r_hi = rows.bounds(alpha)
        f = np.select(
            [np.array(fam) == "velocity", np.array(fam) == "acceleration"], [alpha, alpha**2], 1.0
        )
        assert np.allclose(r_lo + rows.offset, lo * f) and np.allclose(r_hi + rows.offset, hi * f)
    # The cost: equal up to a constant, so differences of two points agree.
    Pf = _jerk_cost(n, s)
    Pr, q = reduced_cost(chain, s)
    y2 = rng.normal(size=len(y))
    x2 = chain.points(y2, K).ravel()
    full = 0.5 * x2 @ Pf @ x2 - 0.5 * x @ Pf @ x
    red = 0.5 * y2 @ Pr @ y2 + q @ y2 - 0.5 * y @ Pr @ y - q @ y
    assert red == pytest.approx(full, rel=1e-7, abs=1e-7)


def _leg_qps(leg: Leg, params: Params = P):
    search = _LegSearch.start(leg, params, 0.0, "leg")
    assert isinstance(search.shared, ReducedLegQP)
    return search, search.shared, search._full_qp(search.prof.base)


TURN = np.array([[0.0, 0.0, 1.0], [2.0, 0.0, 1.0], [2.0, 2.0, 1.0]])
L_TURN = Leg(
    TURN[0],
    TURN[-1],
    (_box([-0.3, -0.3, 0.7], [2.3, 0.3, 1.3]), _box([1.7, -0.3, 0.7], [2.3, 2.3, 1.3])),
    TURN,
)


@pytest.mark.parametrize("alpha", [1.0, 1.05, 1.2, 1.6, 2.5])
def test_answers_are_the_whole_problems(alpha):
    """Feasible at the same scalings, and the same optimum within the solver's tolerance."""
    _, red, full = _leg_qps(L_TURN)
    a, b = red.solve(alpha), full.solve(scale=alpha)
    assert a.ok == b.ok
    if a.ok:
        cost = lambda x: 0.5 * x @ (full.P @ x)  # noqa: E731
        assert cost(a.x) == pytest.approx(cost(b.x), rel=1e-6)
        assert red.violation(a.x, alpha) <= base_qp.FEAS_TOL
        assert red.usage(a.x, alpha) == pytest.approx(full.usage(a.x, alpha), rel=1e-12)


def test_an_answer_that_breaks_an_original_row_is_refused():
    _, red, _ = _leg_qps(L_TURN)
    res = red.solve(2.0)
    assert res.ok
    x = res.x.copy()
    n1, K = red.n + 1, red.K
    assert red.violation(x, 2.0) <= base_qp.FEAS_TOL
    jump = x.reshape(K, 3, n1).copy()
    jump[1, 0, 0] += 1e-3  # position continuity at the joint
    assert red.violation(jump.ravel(), 2.0) >= 1e-3 - 1e-12
    out = x.reshape(K, 3, n1).copy()
    out[0, 2, 4] = 5.0  # a control point far out of its cell
    assert red.violation(out.ravel(), 2.0) > 1.0
    assert red.violation(x, 0.1) > 0.0  # too fast at a tenth of the time


def test_a_rest_point_outside_its_cell_is_infeasible_without_a_solve():
    leg = Leg(TURN[0], TURN[-1], (_box([1.0, -0.3, 0.7], [2.3, 2.3, 1.3]),), TURN[[0, 2]])
    _, red, _ = _leg_qps(leg)
    res = red.solve(3.0)
    assert not res.ok and res.iterations == 0 and res.status == "PrimalInfeasible"


def test_the_search_flies_as_the_whole_problem_does():
    """The same leg searched with the reduced QP and with the whole one: the same scaling."""
    sol = solve_leg(L_TURN, P, 0.0, "turn")
    search = _LegSearch.start(L_TURN, P, 0.0, "turn")
    search.shared = search._full_qp(search.prof.base)  # the whole problem, for comparison
    lo, best = _grow(search)
    assert best is not None
    best, hi = _bisect(search, lo, best)
    assert sol.scaling == pytest.approx(hi, rel=1e-6)
    assert sol.curve.t_end == pytest.approx(best[0].t_end, rel=1e-6)


def test_a_failure_is_diagnosed_at_the_longest_durations_tried():
    cells = (_box([-0.1, -0.1, 0.9], [0.5, 0.1, 1.1]), _box([1.5, -0.1, 0.9], [2.1, 0.1, 1.1]))
    a, b = np.array([0.0, 0.0, 1.0]), np.array([2.0, 0.0, 1.0])
    leg = Leg(a, b, cells, np.array([a, [1.0, 0.0, 1.0], b]))
    search = _LegSearch.start(leg, P.model_copy(update={"time_retries": 1}), 0.0, "thin")
    _, best = _grow(search)
    assert best is None
    qp = search.diagnosis_qp()
    assert isinstance(qp, _LegQP)
    assert np.allclose(qp.P.toarray(), _jerk_cost(P.base_degree, search.last))
    assert float(search.last.sum()) == pytest.approx(search.longest)
    assert float(search.last.sum()) > float(search.prof.base.sum())


HOP = Leg(
    np.array([0.0, 0.0, 1.0]),
    np.array([2.0, 0.0, 1.0]),
    (_box([-10, -10, 0], [10, 10, 10]),),
    np.array([[0.0, 0.0, 1.0], [2.0, 0.0, 1.0]]),
)


def test_the_infeasibility_test_proves_with_the_certificates_rows_alone():
    """A straight hop cannot fly its own profile: infeasible at 1, so at 1.01 too, which the
    rows of the first certificate prove alone (a small QP) before any whole solve."""
    _, red, _ = _leg_qps(HOP)
    first = red.solve(1.0)
    assert first.status == "PrimalInfeasible"
    assert red._test.rows is not None and 0 < len(red._test.rows) < red._distinct.matrix.shape[0]
    assert red._inner is not None
    bounds_at_1 = red._inner.u.copy()
    proved = red.solve(1.01)
    assert not proved.ok and proved.status == "PrimalInfeasible"
    assert red._test.qp is not None and red._test.qp.A.shape[0] == len(red._test.rows)
    assert red._test.qp._P.nnz == 0  # a feasibility problem
    assert np.array_equal(red._inner.u, bounds_at_1)  # the whole problem was not solved again


@pytest.mark.parametrize("leg", [HOP, L_TURN])
def test_the_infeasibility_test_never_refuses_a_feasible_scaling(leg):
    """Solves with the test (a QP solved at many scalings in turn) and fresh ones agree at every
    scaling, from the infeasible to the feasible side and back."""
    _, red, _ = _leg_qps(leg)
    for alpha in (1.0, 1.02, 1.05, 1.08, 1.1, 1.15, 1.3, 1.04, 1.01, 1.12, 1.06):
        plain = _leg_qps(leg)[1].solve(alpha)
        assert red.solve(alpha).ok == plain.ok, alpha


def test_no_function_of_base_qp_py_is_over_50_lines():
    import ast
    import inspect

    tree = ast.parse(inspect.getsource(base_qp))
    long = [
        (f.name, f.end_lineno - f.lineno + 1)
        for f in ast.walk(tree)
        if isinstance(f, ast.FunctionDef) and f.end_lineno - f.lineno + 1 > 50
    ]
    assert long == []
