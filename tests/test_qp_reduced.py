"""The reduced QP: equality rows substituted out (a basis of their solutions), inequality rows
without variables dropped and copies merged, a Hessian shift updated in place; it solves what the
full problem solves, and falls back to the full problem when the rows cannot be eliminated."""

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from planner_core.qp import solve_clarabel
from planner_core.qp_reduced import (
    Elimination,
    FixedValues,
    ReducedQP,
    _DistinctRows,
    _equal_key_runs,
)


def _chain_qp(seed: int, k: int = 4, n1: int = 8):
    """A chain like a leg's: ``k`` blocks of ``n1`` variables, the first three of each block
    tied to the last three of the one before (continuity-like rows), the first block's first
    points and the last block's last points fixed (rest-like rows), box and random rows."""
    rng = np.random.default_rng(seed)
    N = k * n1
    rows, rhs = [], []
    for j in range(3):
        e = np.zeros(N)
        e[: j + 1] = rng.normal(size=j + 1) + (j + 1)
        rows.append(e)
        rhs.append(rng.normal())
        e = np.zeros(N)
        e[N - j - 1 :] = rng.normal(size=j + 1) + (j + 1)
        rows.append(e)
        rhs.append(rng.normal())
    for b in range(k - 1):
        for j in range(3):
            e = np.zeros(N)
            e[(b + 1) * n1 - 1 - j : (b + 1) * n1] = rng.normal(size=j + 1) + 2
            e[(b + 1) * n1 : (b + 1) * n1 + j + 1] = -(rng.normal(size=j + 1) + 2)
            rows.append(e)
            rhs.append(0.0)
    E, rhs = np.array(rows), np.array(rhs)
    R = rng.normal(size=(N, N))
    P = sp.csc_matrix(R @ R.T / N + 0.1 * np.eye(N))
    G = np.vstack([np.eye(N), rng.normal(size=(5, N))])
    A = sp.csc_matrix(np.vstack([G, E]))
    lo = np.concatenate([-np.full(N, 20.0), -np.full(5, np.inf), rhs])
    u = np.concatenate([np.full(N, 20.0), np.full(5, 3.0), rhs])
    return P, rng.normal(size=N), A, lo, u, E, rhs


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), k=st.integers(1, 5))
def test_the_elimination_spans_exactly_the_solutions_of_the_equalities(seed, k):
    *_, E, rhs = _chain_qp(seed, k)
    el = Elimination.of(E)
    assert el is not None
    Z = el.Z.toarray()
    assert Z.shape == (E.shape[1], E.shape[1] - E.shape[0])
    np.testing.assert_allclose(E @ Z, 0.0, atol=1e-9)
    np.testing.assert_allclose(E @ (el.X @ rhs), rhs, atol=1e-9)
    assert np.linalg.matrix_rank(Z) == Z.shape[1]  # a basis: every solution is reached


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), k=st.integers(1, 5), scale=st.floats(0.3, 2.0))
def test_the_reduced_qp_solves_what_the_full_one_solves(seed, k, scale):
    P, q, A, lo, u, E, _ = _chain_qp(seed, k)
    reduced = ReducedQP(P, q, A, lo, u)
    assert reduced.variables == A.shape[1] - E.shape[0]  # the solver sees only the free ones
    for bounds in ((lo, u), (lo * scale, u * scale)):
        l2, u2 = bounds[0].copy(), bounds[1].copy()
        l2[-len(E) :], u2[-len(E) :] = lo[-len(E) :], u[-len(E) :]  # equalities kept
        got, full = reduced.solve(l=l2, u=u2), solve_clarabel(P, q, A, l2, u2)
        assert got.ok == full.ok
        if full.ok:
            # feasible for the original rows and as good as the full problem's optimum (the
            # solvers' tolerances leave ~1e-4 of freedom along near-flat directions of x)
            assert got.max_violation <= 1e-6
            cost = lambda x: 0.5 * x @ (P @ x) + q @ x  # noqa: E731
            assert cost(got.x) <= cost(full.x) + 1e-6 * max(1.0, abs(cost(full.x)))
            np.testing.assert_allclose(got.x, full.x, atol=1e-3)


def test_a_reduced_qp_with_new_equality_values_and_costs_is_a_fresh_solve():
    P, q, A, lo, u, E, rhs = _chain_qp(7, 3)
    reduced = ReducedQP(P, q, A, lo, u)
    reduced.solve()
    l2, u2 = lo.copy(), u.copy()
    l2[-len(E) :] = u2[-len(E) :] = 0.5 * rhs
    P2 = sp.csc_matrix(P.toarray() + np.eye(P.shape[0]))
    got = reduced.solve(l=l2, u=u2, q=-q, P=P2)
    full = solve_clarabel(P2, -q, A, l2, u2)
    assert got.ok and full.ok
    np.testing.assert_allclose(got.x, full.x, atol=1e-5)


def test_dependent_equalities_fall_back_to_the_full_problem():
    P, q, A, lo, u, E, rhs = _chain_qp(11, 2)
    A2 = sp.vstack([A, sp.csr_matrix(2.0 * E[:1])]).tocsc()  # a row twice: rank deficient
    lo2, u2 = np.append(lo, 2.0 * rhs[0]), np.append(u, 2.0 * rhs[0])
    assert Elimination.of(np.vstack([E, 2.0 * E[:1]])) is None
    reduced = ReducedQP(P, q, A2, lo2, u2)
    assert reduced.variables == A.shape[1]
    got, full = reduced.solve(), solve_clarabel(P, q, A2, lo2, u2)
    assert got.ok == full.ok
    if full.ok:
        np.testing.assert_allclose(got.x, full.x, atol=1e-5)


def test_an_infeasible_reduced_problem_is_never_accepted():
    P, q, A, lo, u, E, _ = _chain_qp(3, 3)
    lo2, u2 = lo.copy(), u.copy()
    lo2[: A.shape[1]], u2[: A.shape[1]] = 30.0, 40.0  # boxes away from the fixed end values
    u2[0] = lo2[0] = 35.0
    got = ReducedQP(P, q, A, lo2, u2).solve()
    assert not got.ok and got.x is None


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 10_000), mu=st.floats(0.0, 50.0))
def test_a_shifted_hessian_is_a_fresh_solve_without_a_new_set_up(seed, mu):
    P, q, A, lo, u, *_ = _chain_qp(seed, 3)
    reduced = ReducedQP(P, q, A, lo, u, shifts=True)
    assume(reduced.solve().ok)
    solver = reduced._inner._solver
    q2 = q + 1.0
    got = reduced.solve(q=q2, shift=mu)
    Pm = sp.csc_matrix(P + mu * sp.eye(P.shape[0]))
    fresh, full = ReducedQP(Pm, q2, A, lo, u).solve(), solve_clarabel(Pm, q2, A, lo, u)
    assert got.ok == fresh.ok == full.ok
    if full.ok:
        np.testing.assert_allclose(got.x, fresh.x, atol=1e-6)
        # and as good as the full problem's optimum (near-flat directions: compare the cost)
        cost = lambda x: 0.5 * x @ (Pm @ x) + q2 @ x  # noqa: E731
        assert cost(got.x) <= cost(full.x) + 1e-6 * max(1.0, abs(cost(full.x)))
    assert reduced._inner._solver is solver  # the values updated, the set-up kept


def test_a_shift_without_shift_support_is_solved_all_the_same():
    P, q, A, lo, u, *_ = _chain_qp(5, 2)
    got = ReducedQP(P, q, A, lo, u).solve(shift=3.0)
    full = solve_clarabel(sp.csc_matrix(P + 3.0 * sp.eye(P.shape[0])), q, A, lo, u)
    assert got.ok and full.ok
    np.testing.assert_allclose(got.x, full.x, atol=1e-5)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_distinct_rows_keep_the_same_feasible_set(seed):
    rng = np.random.default_rng(seed)
    base = rng.normal(size=(6, 5))
    # copies scaled by positive and negative factors, and zero rows, among the rows
    factors = rng.choice([-3.0, -1.0, 0.5, 2.0], size=8)
    picks = rng.integers(0, 6, size=8)
    G = np.vstack([base, factors[:, None] * base[picks], np.zeros((2, 5))])
    lo = np.concatenate([rng.uniform(-3, -1, 14), [-1.0, -np.inf]])
    hi = np.concatenate([rng.uniform(1, 3, 14), [np.inf, 0.5]])
    lo[rng.random(16) < 0.2] = -np.inf
    rows = _DistinctRows(sp.csr_matrix(G))
    assert rows.matrix.shape[0] == 6  # each distinct row once, no zero row
    lk, hk, violated = rows.bounds(lo, hi)
    assert not violated
    M = rows.matrix.toarray()
    for y in rng.normal(scale=2.0, size=(200, 5)):
        full = bool(np.all((G @ y >= lo - 1e-9) & (G @ y <= hi + 1e-9)))
        kept = bool(np.all((M @ y >= lk - 1e-9) & (M @ y <= hk + 1e-9)))
        assert full == kept


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), dense=st.booleans())
def test_distinct_rows_kept_as_their_largest_member(seed, dense):
    """With ``largest`` the same feasible set, and each group kept as its row of the largest
    coefficients: no row of the group is a larger multiple of the kept one, so an answer that
    violates the kept row by ``e`` violates none of the group by more."""
    rng = np.random.default_rng(seed)
    base = rng.normal(size=(6, 5))
    factors = rng.choice([-3.0, -1.0, 0.5, 2.0], size=8)
    picks = rng.integers(0, 6, size=8)
    G = np.vstack([base, factors[:, None] * base[picks], np.zeros((2, 5))])
    lo, hi = -rng.uniform(1, 3, len(G)), rng.uniform(1, 3, len(G))
    first = _DistinctRows(G if dense else sp.csr_matrix(G))
    rows = _DistinctRows(G if dense else sp.csr_matrix(G), largest=True)
    assert rows.matrix.shape[0] == first.matrix.shape[0] == 6
    assert np.all(np.abs(rows.ratio) <= 1.0 + 1e-12)
    assert np.array_equal(rows.group, first.group)  # the groups, in the same order
    M = rows.matrix if dense else rows.matrix.toarray()
    for g in range(6):  # the kept row is the group's largest
        members = G[rows.rows[rows.group == g]]
        assert np.abs(M[g]).max() == pytest.approx(np.abs(members).max())
    lk, hk, _ = rows.bounds(lo, hi)
    for y in rng.normal(scale=2.0, size=(200, 5)):
        full = bool(np.all((G @ y >= lo - 1e-9) & (G @ y <= hi + 1e-9)))
        kept = bool(np.all((M @ y >= lk - 1e-9) & (M @ y <= hk + 1e-9)))
        assert full == kept


def test_a_violated_row_without_variables_is_infeasible_without_a_solve():
    rows = _DistinctRows(sp.csr_matrix(np.vstack([np.eye(2), np.zeros((1, 2))])))
    assert rows.bounds(np.array([-1.0, -1.0, 0.5]), np.array([1.0, 1.0, 1.0]))[2]
    P, q, A, lo, u, E, _ = _chain_qp(2, 2)
    A2 = sp.vstack([A, sp.csr_matrix((1, A.shape[1]))]).tocsc()  # a row 0 x in [1, 2]
    got = ReducedQP(P, q, A2, np.append(lo, 1.0), np.append(u, 2.0)).solve()
    assert not got.ok and got.iterations == 0


def test_rows_that_fix_their_variables_leave_the_others_free_as_they_are():
    rng = np.random.default_rng(4)
    E = np.zeros((6, 11))
    E[:3, :3] = np.tril(rng.normal(size=(3, 3))) + 3 * np.eye(3)  # a reach's start: p, v, a
    E[3:, 8:] = np.triu(rng.normal(size=(3, 3))) + 3 * np.eye(3)  # and its end
    rhs = rng.normal(size=6)
    el = Elimination.of(E)
    assert el is not None
    Z = el.Z.toarray()
    np.testing.assert_array_equal(Z, np.eye(11)[:, 3:8])  # a selection of the free ones
    np.testing.assert_allclose(E @ (el.X @ rhs), rhs, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), m=st.integers(0, 40))
def test_equal_key_runs_are_the_classes_of_equal_keys(seed, m):
    """The runs of ``_equal_key_runs`` are exactly the classes of equal key rows, each run in
    row order: also when distinct rows share their first key (the sort by all three keys)."""
    rng = np.random.default_rng(seed)
    keys = rng.integers(0, 3, size=(m, 3)).astype(float)  # many ties, some in the first key only
    order, new = _equal_key_runs(keys)
    assert sorted(order.tolist()) == list(range(m)) and len(new) == m
    runs = np.split(order, np.flatnonzero(new)[1:]) if m else []
    classes: dict[tuple[float, ...], list[int]] = {}
    for i, k in enumerate(map(tuple, keys)):
        classes.setdefault(k, []).append(i)
    assert sorted(r.tolist() for r in runs) == sorted(classes.values())


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), k=st.integers(1, 4))
def test_fixed_values_apply_as_scipys_products_to_the_bit(seed, k):
    """``FixedValues`` (numpy alone) gives what its scipy matrices give, bit for bit: ``X rhs``,
    ``Z y``, ``Z^T g`` and the dense ``Z``; zeros of either sign among the values."""
    rng = np.random.default_rng(seed)
    N = 3 * k + 5
    used = np.sort(rng.choice(N, size=3 * k, replace=False))
    E = np.zeros((3 * k, N))
    E[:, used] = rng.normal(size=(3 * k, 3 * k)) + 4.0 * np.eye(3 * k)
    el = Elimination.of(E)
    assert isinstance(el, FixedValues)
    rhs, y, g = rng.normal(size=3 * k), rng.normal(size=N - 3 * k), rng.normal(size=N)
    rhs[rng.random(3 * k) < 0.3], g[rng.random(N) < 0.3] = 0.0, -0.0
    Z, X = el.Z, el.X
    for got, ref in (
        (el.particular(rhs), X @ rhs),
        (el.expand(y), Z @ y),
        (el.project(g), Z.T @ g),
        (el.dense_Z(), Z.toarray()),
    ):
        assert got.tobytes() == np.asarray(ref).tobytes()
