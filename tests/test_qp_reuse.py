"""A QP's solver set-up taken over by a problem of the same pattern (issue 12, planning speed):
the arm's windows of growing length change only values, so each takes the last one's Clarabel
set-up; the answers are those of a fresh set-up, to the bit. And the CSC arrays Clarabel reads,
built without scipy.sparse."""

import numpy as np
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from test_ee_trajectory import P_O, problem

from planner_core.ee_trajectory import EEQP, _column_products
from planner_core.params import Params
from planner_core.qp import ClarabelQP, CscArrays

P = Params()


@settings(max_examples=15, deadline=None)
@given(
    first=st.floats(0.6, 1.2),
    growth=st.floats(1.05, 1.6),
    lam=st.floats(0.0, 20.0),
    yaw=st.floats(-3.0, 3.0),
)
def test_a_grown_window_takes_the_set_up_and_solves_as_a_fresh_one(first, growth, lam, yaw):
    donor = EEQP(problem(duration=first, yaw=yaw), P)
    donor.solve()
    donor.set_collision_terms([lam], [P_O + np.array([0.0, 0.3, 0.1])])  # values of its own
    donor.solve()
    taken = donor._qp._inner._solver
    grown = EEQP(problem(duration=first * growth, yaw=yaw), P, reuse=donor)
    fresh = EEQP(problem(duration=first * growth, yaw=yaw), P)
    assert grown._qp._inner._solver is taken and donor._qp._inner._solver is None
    (rg, cg), (rf, cf) = grown.solve(), fresh.solve()
    assert rg.status == rf.status and rg.iterations == rf.iterations
    assert (cg is None and cf is None) or np.array_equal(cg, cf)
    for qp in (grown, fresh):  # later collision terms: value updates of the same solver
        qp.set_collision_terms([3.0], [P_O + np.array([0.1, 0.2, 0.0])])
    (rg, cg), (rf, cf) = grown.solve(), fresh.solve()
    assert rg.iterations == rf.iterations
    assert (cg is None and cf is None) or np.array_equal(cg, cf)


def test_the_donor_sets_up_again_when_solved_again():
    donor = EEQP(problem(duration=1.0), P)
    before = donor.solve()[1]
    donor.set_collision_terms([0.0], [P_O])  # forces a new solve of the same problem
    EEQP(problem(duration=1.3), P, reuse=donor)
    after = donor.solve()[1]
    assert before is not None and np.array_equal(before, after)


def _box_qp(n: int, extra_row: bool) -> ClarabelQP:
    A = np.vstack([np.eye(n), np.ones((1, n))]) if extra_row else np.eye(n)
    m = len(A)
    return ClarabelQP(np.eye(n), -np.ones(n), A, -np.ones(m), 0.5 * np.ones(m))


def test_a_problem_of_another_pattern_takes_nothing():
    donor = _box_qp(4, False)
    donor.solve()
    kept = donor._solver
    other = _box_qp(4, True)
    assert not other.adopt_solver(donor) and donor._solver is kept
    res = other.solve()
    assert res.ok and res.x is not None and np.sum(res.x) <= 0.5 + 1e-6
    same = _box_qp(4, False)
    assert same.adopt_solver(donor) and same._solver is kept
    assert np.array_equal(same.solve().x, _box_qp(4, False).solve().x)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), m=st.integers(0, 12), n=st.integers(1, 9))
def test_csc_arrays_hold_what_scipy_holds(seed, m, n):
    rng = np.random.default_rng(seed)
    D = rng.normal(size=(m, n)) * (rng.random((m, n)) < 0.4)
    D[rng.random((m, n)) < 0.1] = -0.0  # negative zeros are zeros
    got, ref = CscArrays.of_dense(D), sp.csc_matrix(D)
    ref.sort_indices()
    assert got.shape == ref.shape and got.nnz == ref.nnz
    assert np.array_equal(got.indptr, ref.indptr) and np.array_equal(got.indices, ref.indices)
    assert np.array_equal(got.data, ref.data)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), m=st.integers(0, 30), n=st.integers(1, 40))
def test_the_ee_rows_offsets_are_scipys_product_to_the_bit(seed, m, n):
    """The EE QP's rows are dense now; their offsets ``A p_O`` are summed in the order of the CSC
    product they came from, so the bounds are the same bits."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(m, n)) * (rng.random((m, n)) < 0.5)
    x = rng.normal(size=n)
    x[rng.random(n) < 0.2] = -0.0
    ref = sp.csc_matrix(A) @ x
    assert _column_products(A, x).tobytes() == np.asarray(ref, float).tobytes()


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), m=st.integers(0, 12), n=st.integers(1, 9))
def test_csc_arrays_of_selected_rows_are_those_of_the_selection(seed, m, n):
    """``of_rows``: rows picked (some twice, some not), each times its sign, as ``of_dense`` of
    that array would hold them, bit for bit."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(m, n)) * (rng.random((m, n)) < 0.4)
    rows = rng.integers(0, m, size=rng.integers(0, 2 * m + 1)) if m else np.zeros(0, int)
    sign = rng.choice([1.0, -1.0], size=len(rows))
    got, ref = CscArrays.of_rows(A, rows, sign), CscArrays.of_dense(A[rows] * sign[:, None])
    assert got.shape == ref.shape
    for a, b in ((got.data, ref.data), (got.indices, ref.indices), (got.indptr, ref.indptr)):
        assert a.tobytes() == b.tobytes()
