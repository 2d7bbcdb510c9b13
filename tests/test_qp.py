"""The QP wrappers: a Clarabel problem set up once and re-solved for new bounds, linear term or
Hessian values gives what a fresh set-up gives; answers are accepted only when every constraint
holds."""

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from planner_core.qp import ClarabelQP, solve_clarabel, solve_qp


def _box_qp(seed: int, n: int = 6):
    rng = np.random.default_rng(seed)
    R = rng.normal(size=(n, n))
    P = R @ R.T + 0.1 * np.eye(n)
    q = rng.normal(size=n)
    A = np.vstack([np.eye(n), rng.normal(size=(3, n)), np.ones((1, n))])
    lo = np.concatenate([-np.ones(n), -np.full(3, np.inf), [0.5]])
    u = np.concatenate([np.ones(n), np.ones(3), [0.5]])  # the last row an equality
    return sp.csc_matrix(P), q, sp.csc_matrix(A), lo, u


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), scale=st.floats(0.5, 3.0))
def test_resolving_with_new_bounds_is_a_fresh_solve(seed, scale):
    P, q, A, lo, u = _box_qp(seed)
    qp = ClarabelQP(P, q, A, lo, u)
    assert qp.solve().ok
    l2, u2 = lo.copy(), u.copy()
    l2[:6] *= scale
    u2[:6] *= scale
    again, fresh = qp.solve(l=l2, u=u2), solve_clarabel(P, q, A, l2, u2)
    assert again.ok == fresh.ok
    if fresh.ok:
        np.testing.assert_allclose(again.x, fresh.x, atol=1e-6)


def test_resolving_with_a_new_linear_term_and_hessian_is_a_fresh_solve():
    P, q, A, lo, u = _box_qp(3)
    qp = ClarabelQP(P, q, A, lo, u)
    qp.solve()
    P2 = sp.csc_matrix(P.toarray() + 2.0 * np.eye(6))
    again, fresh = qp.solve(q=-q, P=P2), solve_clarabel(P2, -q, A, lo, u)
    assert again.ok and fresh.ok
    np.testing.assert_allclose(again.x, fresh.x, atol=1e-6)
    with pytest.raises(ValueError, match="sparsity pattern"):
        qp.solve(P=sp.csc_matrix(np.diag(np.arange(1.0, 7.0))))


def test_a_new_pattern_of_bounds_is_set_up_again():
    P, q, A, lo, u = _box_qp(5)
    qp = ClarabelQP(P, q, A, lo, u)
    l2 = lo.copy()
    l2[6] = -5.0  # an infinite bound becomes finite: other rows for the solver
    again, fresh = qp.solve(l=l2, u=u), solve_clarabel(P, q, A, l2, u)
    assert again.ok and fresh.ok
    np.testing.assert_allclose(again.x, fresh.x, atol=1e-6)


@pytest.mark.parametrize("solver", ["clarabel", "osqp"])
def test_an_infeasible_problem_is_never_accepted(solver):
    P, q, A, lo, u = _box_qp(7)
    u = u.copy()
    lo = lo.copy()
    lo[-1] = u[-1] = 10.0  # sum of six entries in [-1, 1] cannot be 10
    r = solve_qp(P, q, A, lo, u, solver=solver)
    assert not r.ok and r.x is None
