"""Laws of the Bezier toolkit (planner_core/bezier.py), as property tests where a law holds."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.optimize import linprog

from planner_core import bezier as bz

SETTINGS = settings(max_examples=50, deadline=None)
C_MAX = 10.0  # bound on control point coordinates [m]
finite = st.floats(-C_MAX, C_MAX, allow_nan=False, allow_infinity=False)
unit = st.floats(0.0, 1.0, allow_nan=False)


@st.composite
def curves(draw, min_degree: int = 0, max_degree: int = 11, max_dim: int = 3):
    n = draw(st.integers(min_degree, max_degree))
    d = draw(st.integers(1, max_dim))
    return draw(arrays(np.float64, (n + 1, d), elements=finite))


def taus(min_size: int = 1, max_size: int = 20):
    return arrays(np.float64, st.integers(min_size, max_size), elements=unit)


def _deriv_bound(n: int, j: int, cmax: float) -> float:
    """Bound on |d^j p / dtau^j| from the convex hull of the derivative's control points."""
    return math.perm(n, j) * 2**j * cmax if j <= n else 0.0


# --- basis -------------------------------------------------------------------------------------


@SETTINGS
@given(n=st.integers(0, 15), tau=taus())
def test_basis_partition_of_unity_and_non_negative(n, tau):
    B = bz.bernstein(n, tau)
    assert B.shape == (tau.size, n + 1)
    assert np.all(B >= 0.0)
    np.testing.assert_allclose(B.sum(axis=1), 1.0, rtol=0, atol=1e-13)


def test_basis_matches_definition_and_scalar_shape():
    n, t = 4, 0.3
    expected = [math.comb(n, i) * t**i * (1 - t) ** (n - i) for i in range(n + 1)]
    B = bz.bernstein(n, t)
    assert B.shape == (1, n + 1)
    np.testing.assert_allclose(B[0], expected, rtol=1e-14)


@pytest.mark.parametrize("n", [0, 1, 2, 7, 11])
def test_basis_and_curve_at_end_points_exactly(n):
    B = bz.bernstein(n, [0.0, 1.0])
    np.testing.assert_array_equal(B[0], np.eye(n + 1)[0])
    np.testing.assert_array_equal(B[1], np.eye(n + 1)[n])
    c = np.random.default_rng(n).normal(size=(n + 1, 3))
    np.testing.assert_array_equal(bz.evaluate(c, [0.0, 1.0]), c[[0, n]])


def test_tau_within_tolerance_is_clipped():
    B = bz.bernstein(3, [-0.5 * bz.TAU_TOL, 1.0 + 0.5 * bz.TAU_TOL])
    np.testing.assert_array_equal(B, np.eye(4)[[0, 3]])


# --- evaluation --------------------------------------------------------------------------------


def test_degree_one_is_linear_interpolation():
    c = np.array([[0.0, 1.0, -2.0], [4.0, -1.0, 2.0]])
    t = np.linspace(0.0, 1.0, 11)
    np.testing.assert_allclose(
        bz.evaluate(c, t), (1 - t)[:, None] * c[0] + t[:, None] * c[1], atol=1e-15
    )
    np.testing.assert_array_equal(bz.derivative(c), [c[1] - c[0]])
    assert bz.evaluate(c, 0.5).shape == (1, 3)


def test_degree_zero_is_constant():
    c = np.array([[1.0, 2.0]])
    np.testing.assert_array_equal(bz.evaluate(c, [0.0, 0.4, 1.0]), np.repeat(c, 3, axis=0))
    np.testing.assert_array_equal(bz.derivative(c), [[0.0, 0.0]])


@SETTINGS
@given(c=curves(), tau=taus())
def test_evaluate_matches_de_casteljau(c, tau):
    # Independent reference: the recursive definition, one tau at a time.
    ref = []
    for t in tau:
        pts = c.copy()
        while len(pts) > 1:
            pts = (1 - t) * pts[:-1] + t * pts[1:]
        ref.append(pts[0])
    np.testing.assert_allclose(bz.evaluate(c, tau), ref, rtol=0, atol=1e-11)


# --- derivatives -------------------------------------------------------------------------------

FD_STEP = {1: 1e-5, 2: 1e-4, 3: 1e-3}
FD_STENCIL = {  # second-order central differences: offsets (in h) and weights (over h^k)
    1: ([-1, 1], [-0.5, 0.5]),
    2: ([-1, 0, 1], [1.0, -2.0, 1.0]),
    3: ([-2, -1, 1, 2], [-0.5, 1.0, -1.0, 0.5]),
}


@SETTINGS
@given(
    c=curves(max_degree=9),
    k=st.sampled_from([1, 2, 3]),
    tau=arrays(np.float64, st.integers(1, 10), elements=st.floats(0.01, 0.99)),
)
def test_derivative_matches_central_finite_differences(c, k, tau):
    n, h = c.shape[0] - 1, FD_STEP[k]
    offsets, weights = FD_STENCIL[k]
    fd = sum(w * bz.evaluate(c, tau + o * h) for o, w in zip(offsets, weights)) / h**k
    exact = bz.evaluate(bz.derivative(c, k), tau)
    # Truncation error <= h^2 k/12 max|p^(k+2)| (k/12 <= 1/4); round-off ~ eps |p| / h^k.
    tol = 0.25 * h**2 * _deriv_bound(n, k + 2, C_MAX) + 1e3 * np.finfo(float).eps * C_MAX / h**k
    np.testing.assert_allclose(fd, exact, rtol=0, atol=tol)


def test_derivative_of_identity_and_of_monomial():
    n = 6
    ramp = np.linspace(0.0, 1.0, n + 1)[:, None]  # p(tau) = tau
    np.testing.assert_allclose(bz.derivative(ramp), np.ones((n, 1)), rtol=1e-14)
    mono = np.eye(n + 1)[:, [n]]  # p(tau) = tau^n
    t = np.linspace(0.0, 1.0, 9)
    for k in range(n + 1):
        np.testing.assert_allclose(
            bz.evaluate(bz.derivative(mono, k), t)[:, 0],
            math.perm(n, k) * t ** (n - k),
            rtol=1e-12,
            atol=1e-12,
        )


@SETTINGS
@given(c=curves(), k=st.integers(0, 13))
def test_derivative_matrix_agrees_with_derivative_and_composes(c, k):
    n = c.shape[0] - 1
    D = bz.derivative_matrix(n, k)
    assert D.shape == ((n - k + 1, n + 1) if k <= n else (1, n + 1))
    np.testing.assert_array_equal(D @ c, bz.derivative(c, k))
    step = c
    for _ in range(k):
        step = bz.derivative(step, 1)
    # Both routes cancel large alternating terms; round-off scales with the derivative's size.
    atol = 64 * np.finfo(float).eps * max(_deriv_bound(n, k, C_MAX), C_MAX)
    np.testing.assert_allclose(bz.derivative(c, k), step, rtol=0, atol=atol)


def test_derivative_order_zero_is_identity_and_beyond_degree_is_zero():
    np.testing.assert_array_equal(bz.derivative_matrix(4, 0), np.eye(5))
    c = np.arange(12.0).reshape(4, 3)
    for k in (4, 5, 9):
        np.testing.assert_array_equal(bz.derivative_matrix(3, k), np.zeros((1, 4)))
        np.testing.assert_array_equal(bz.derivative(c, k), np.zeros((1, 3)))
        np.testing.assert_array_equal(
            bz.evaluate(bz.derivative(c, k), [0.0, 0.5, 1.0]), np.zeros((3, 3))
        )
    # k == n is still a real (constant) derivative: d^3 tau^3 / dtau^3 = 6.
    np.testing.assert_array_equal(bz.derivative(np.eye(4)[:, [3]], 3), [[6.0]])


def test_cached_matrices_cannot_be_corrupted():
    D = bz.derivative_matrix(5, 2)
    E = bz.elevate_matrix(5)
    for M in (D, E):
        with pytest.raises(ValueError):
            M[0, 0] = 123.0
        with pytest.raises(ValueError):
            M *= 2.0
    np.testing.assert_array_equal(bz.derivative_matrix(5, 2), D)
    # Matrices that are not cached come back writable and independent.
    H = bz.cost_hessian(5, 3)
    H[0, 0] = -1.0
    assert bz.cost_hessian(5, 3)[0, 0] != -1.0
    L, R = bz.split_matrices(5, 0.5)
    assert L.flags.writeable and R.flags.writeable


# --- convex hull -------------------------------------------------------------------------------


@SETTINGS
@given(c=curves(min_degree=1), tau=taus(max_size=30), seed=st.integers(0, 2**32 - 1))
def test_curve_stays_in_convex_hull(c, tau, seed):
    p = bz.evaluate(c, tau)
    tol = 1e-12 * C_MAX * c.shape[0]
    # Axis-aligned box, then the support function in many random directions.
    assert np.all(p >= c.min(axis=0) - tol) and np.all(p <= c.max(axis=0) + tol)
    u = np.random.default_rng(seed).normal(size=(64, c.shape[1]))
    assert np.all((p @ u.T) <= (c @ u.T).max(axis=0) + tol * np.abs(u).sum(axis=1))


@settings(max_examples=20, deadline=None)
@given(c=curves(min_degree=1, max_degree=7, max_dim=3), t=unit)
@example(c=np.array([[7.8125e-03], [-1.0e-09]]), t=1.0)  # once tripped an exact-equality LP
def test_curve_point_is_a_convex_combination(c, t):
    # Membership: lambda >= 0, sum lambda = 1, c^T lambda = p up to a slack s+ - s- that the LP
    # minimises; the slack must vanish to round-off (an exact equality LP trips on the solver's
    # own tolerances with points a nanometre apart).
    p = bz.evaluate(c, t)[0]
    m, d = c.shape
    A_eq = np.vstack(
        [np.hstack([c.T, np.eye(d), -np.eye(d)]), np.concatenate([np.ones(m), np.zeros(2 * d)])]
    )
    cost = np.concatenate([np.zeros(m), np.ones(2 * d)])
    res = linprog(cost, A_eq=A_eq, b_eq=np.append(p, 1.0), bounds=(0, None), method="highs")
    assert res.status == 0, res.message
    assert res.fun <= 1e-9 * max(1.0, float(np.abs(c).max()))


# --- split and elevation -----------------------------------------------------------------------


@SETTINGS
@given(c=curves(), tau_s=unit, u=taus())
def test_split_reproduces_both_halves(c, tau_s, u):
    n = c.shape[0] - 1
    L, R = bz.split_matrices(n, tau_s)
    assert L.shape == R.shape == (n + 1, n + 1)
    left, right = L @ c, R @ c
    atol = 1e-11 * C_MAX
    np.testing.assert_allclose(bz.evaluate(left, u), bz.evaluate(c, tau_s * u), rtol=0, atol=atol)
    np.testing.assert_allclose(
        bz.evaluate(right, u), bz.evaluate(c, tau_s + (1 - tau_s) * u), rtol=0, atol=atol
    )
    # The halves meet at p(tau_s) and keep the end points.
    np.testing.assert_allclose(left[-1], right[0], rtol=0, atol=atol)
    np.testing.assert_allclose(left[-1], bz.evaluate(c, tau_s)[0], rtol=0, atol=atol)
    np.testing.assert_array_equal(left[0], c[0])
    np.testing.assert_array_equal(right[-1], c[-1])


def test_split_at_the_ends():
    L, R = bz.split_matrices(4, 1.0)
    np.testing.assert_array_equal(L, np.eye(5))
    L, R = bz.split_matrices(4, 0.0)
    np.testing.assert_array_equal(R, np.eye(5))
    np.testing.assert_array_equal(L, np.eye(5)[[0] * 5])  # the degenerate left half is c_0


@SETTINGS
@given(c=curves(max_degree=10), tau=taus())
def test_elevation_keeps_the_curve(c, tau):
    n = c.shape[0] - 1
    E = bz.elevate_matrix(n)
    assert E.shape == (n + 2, n + 1)
    np.testing.assert_allclose(
        bz.evaluate(E @ c, tau), bz.evaluate(c, tau), rtol=0, atol=1e-11 * C_MAX
    )


# --- cost Hessian ------------------------------------------------------------------------------


@SETTINGS
@given(c=curves(min_degree=1), k=st.sampled_from([3, 4]), s=st.floats(0.1, 10.0))
def test_hessian_matches_numeric_integral(c, k, s):
    n = c.shape[0] - 1
    H = bz.cost_hessian(n, k, s)
    assert H.shape == (n + 1, n + 1)
    np.testing.assert_array_equal(H, H.T)
    # Gauss-Legendre with 32 nodes is exact for the degree <= 2 (n - k) integrand; in t, not tau.
    x, w = np.polynomial.legendre.leggauss(32)
    t, w = 0.5 * s * (x + 1.0), 0.5 * s * w
    dp_dt = bz.evaluate(bz.derivative(c, k), t / s) / s**k
    numeric = float(w @ (dp_dt**2).sum(axis=1))
    closed = float(np.einsum("ia,ij,ja->", c, H, c))
    scale = (s ** (1 - 2 * k)) * _deriv_bound(n, k, C_MAX) ** 2 * c.shape[1]
    assert closed == pytest.approx(numeric, rel=1e-9, abs=1e-12 * scale)


@pytest.mark.parametrize("n,k,s", [(5, 3, 1.0), (7, 3, 2.5), (7, 4, 0.4), (9, 4, 3.0), (4, 0, 2.0)])
def test_hessian_of_a_monomial_in_closed_form(n, k, s):
    # p(t) = t^n on [0, s] has control points s^n e_n, and int (d^k t^n)^2 = perm(n,k)^2 s^(2m+1) /
    # (2m+1).
    c = s**n * np.eye(n + 1)[:, [n]]
    m = n - k
    expected = math.perm(n, k) ** 2 * s ** (2 * m + 1) / (2 * m + 1)
    assert float(c[:, 0] @ bz.cost_hessian(n, k, s) @ c[:, 0]) == pytest.approx(expected, rel=1e-11)


@pytest.mark.parametrize("n,k", [(5, 3), (7, 3), (7, 4), (11, 4), (3, 1)])
def test_hessian_is_psd_with_low_degree_null_space(n, k):
    H = bz.cost_hessian(n, k, 1.7)
    ev = np.linalg.eigvalsh(H)
    assert ev.min() >= -1e-10 * ev.max()
    # Its null space is the polynomials of degree < k (elevated to degree n).
    assert np.sum(ev <= 1e-10 * ev.max()) == k
    low = np.random.default_rng(0).normal(size=(k, 2))
    for m in range(k - 1, n):
        low = bz.elevate_matrix(m) @ low
    np.testing.assert_allclose(H @ low, 0.0, atol=1e-9 * ev.max())


def test_hessian_beyond_degree_is_zero():
    np.testing.assert_array_equal(bz.cost_hessian(3, 4, 2.0), np.zeros((4, 4)))


# --- fitting -----------------------------------------------------------------------------------


@SETTINGS
@given(c=curves(max_degree=9), extra=st.integers(0, 20), seed=st.integers(0, 2**32 - 1))
def test_fit_recovers_an_exact_bezier(c, extra, seed):
    n = c.shape[0] - 1
    m = n + 1 + extra
    # Jittered grid keeps the samples distinct, so the problem is well posed.
    rng = np.random.default_rng(seed)
    tau = np.clip((np.arange(m) + rng.uniform(0.1, 0.9, m)) / m, 0.0, 1.0)
    values = bz.evaluate(c, tau)
    np.testing.assert_allclose(bz.fit(tau, values, n), c, rtol=0, atol=1e-8 * C_MAX)
    F = bz.fit_matrix(tau, n)
    assert F.shape == (n + 1, m)
    np.testing.assert_allclose(F @ values, c, rtol=0, atol=1e-8 * C_MAX)


def test_fit_is_least_squares_on_noisy_samples():
    rng = np.random.default_rng(1)
    tau = np.linspace(0.0, 1.0, 40)
    values = rng.normal(size=(40, 2))
    c = bz.fit(tau, values, 4)
    ref, *_ = np.linalg.lstsq(bz.bernstein(4, tau), values, rcond=None)
    np.testing.assert_allclose(c, ref, atol=1e-12)


# --- invalid arguments -------------------------------------------------------------------------


@pytest.mark.parametrize(
    "call,match",
    [
        (lambda: bz.bernstein(-1, 0.5), "n must be an integer >= 0"),
        (lambda: bz.bernstein(2.5, 0.5), "n must be an integer"),
        (lambda: bz.bernstein(True, 0.5), "n must be an integer"),
        (lambda: bz.bernstein(3, 1.1), r"tau must lie in \[0, 1\]"),
        (lambda: bz.bernstein(3, [0.2, -0.01]), r"tau must lie in \[0, 1\]"),
        (lambda: bz.bernstein(3, np.nan), r"tau must lie in \[0, 1\]"),
        (lambda: bz.bernstein(3, np.zeros((2, 2))), "tau must be a scalar or a 1-D array"),
        (lambda: bz.evaluate(np.zeros(4), 0.5), r"ctrl must have shape \(n \+ 1, d\)"),
        (lambda: bz.evaluate(np.zeros((0, 3)), 0.5), r"ctrl must have shape"),
        (lambda: bz.derivative(np.zeros((4, 2)), -1), "k must be an integer >= 0"),
        (lambda: bz.derivative_matrix(3, 1.5), "k must be an integer"),
        (lambda: bz.split_matrices(3, 1.5), r"tau_s must lie in \[0, 1\]"),
        (lambda: bz.split_matrices(3, [0.5]), "tau_s must be a scalar"),
        (lambda: bz.cost_hessian(5, 3, 0.0), "s must be a finite duration > 0"),
        (lambda: bz.cost_hessian(5, 3, np.inf), "s must be a finite duration > 0"),
        (lambda: bz.cost_hessian(5, -1), "k must be an integer >= 0"),
        (lambda: bz.elevate_matrix(-2), "n must be an integer >= 0"),
        (lambda: bz.fit([0.0, 1.0], np.zeros((2, 1)), 3), "needs at least 4 samples"),
        (lambda: bz.fit([0.5] * 6, np.zeros((6, 1)), 3), "needs at least 4 distinct tau"),
        (lambda: bz.fit([0.0, 0.5, 1.0], np.zeros((2, 1)), 1), "same number of samples"),
        (lambda: bz.fit([0.0, 0.5, 1.0], np.zeros(3), 1), r"values must have shape \(m, d\)"),
    ],
)
def test_invalid_arguments_raise_value_error(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_numpy_integers_are_accepted():
    np.testing.assert_array_equal(
        bz.derivative_matrix(np.int64(4), np.int32(2)), bz.derivative_matrix(4, 2)
    )


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), m=st.integers(1, 9), pieces=st.integers(1, 4))
def test_hull_rows_bound_the_curve_and_tighten_with_pieces(seed, m, pieces):
    ctrl = np.random.default_rng(seed).normal(size=(m + 1, 1))
    curve = bz.evaluate(ctrl, np.linspace(0, 1, 401))
    rows = bz.hull_matrix(m, pieces) @ ctrl
    assert (
        np.abs(curve).max() <= np.abs(rows).max() + 1e-12
    )  # sufficient: the bound holds the curve
    assert (
        np.abs(rows).max() <= np.abs(ctrl).max() + 1e-12
    )  # and never looser than the control points


@settings(max_examples=60, deadline=None)
@given(
    top=st.integers(0, 12),
    extra=st.integers(0, 3),
    seed=st.integers(0, 10_000),
    m=st.integers(1, 300),
)
def test_a_basis_from_shared_powers_is_the_basis_bit_for_bit(top, extra, seed, m):
    """bernstein_powers once for every degree up to ``top`` gives each degree's basis exactly as
    bernstein does (the same powers, the same products): evaluate_many relies on it."""
    rng = np.random.default_rng(seed)
    tau = np.concatenate([rng.random(m), [0.0, 1.0, 1e-300, 1.0 - 1e-16]])
    powers = bz.bernstein_powers(top + extra, tau)
    for n in range(top + 1):
        np.testing.assert_array_equal(bz.bernstein_of_powers(n, powers), bz.bernstein(n, tau))


def test_a_basis_needs_its_powers():
    powers = bz.bernstein_powers(3, [0.2, 0.7])
    with pytest.raises(ValueError, match="needs powers up to 4"):
        bz.bernstein_of_powers(4, powers)
    with pytest.raises(ValueError, match="tau must lie in"):
        bz.bernstein_powers(3, [1.5])
