"""Piecewise Bezier trajectories: evaluating at any times (vectorised over segments) agrees with
evaluating each segment's own Bezier; derivatives are the tau-derivatives over the duration."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner_core import bezier
from planner_core.trajectory import PiecewiseBezier, evaluate_pieces


def _curve(seed: int, k: int, n: int) -> PiecewiseBezier:
    rng = np.random.default_rng(seed)
    knots = np.concatenate([[rng.uniform(-2, 2)], rng.uniform(0.05, 3.0, k)]).cumsum()
    return PiecewiseBezier(knots, rng.normal(size=(k, n + 1, 3)))


def _reference(curve: PiecewiseBezier, t: np.ndarray, order: int) -> np.ndarray:
    """Segment by segment, with the Bezier toolkit."""
    out = np.zeros((len(t), 3))
    seg = curve.segment_of(t)
    for j, (tj, k) in enumerate(zip(t, seg)):
        s = curve.knots[k + 1] - curve.knots[k]
        tau = np.clip((tj - curve.knots[k]) / s, 0.0, 1.0)
        c = bezier.derivative(curve.ctrl[k], order) if order else curve.ctrl[k]
        out[j] = bezier.evaluate(c, tau)[0] / s**order
    return out


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    k=st.integers(1, 6),
    n=st.integers(1, 9),
    order=st.integers(0, 4),
)
def test_evaluating_agrees_with_each_segment_on_its_own(seed, k, n, order):
    curve = _curve(seed, k, n)
    rng = np.random.default_rng(seed + 1)
    # inside, on every knot, and beyond both ends (clamped to the end segments)
    t = np.concatenate(
        [rng.uniform(curve.t_start, curve.t_end, 30), curve.knots, [curve.t_start - 1.0]]
    )
    got = curve.evaluate(t, order)
    assert got.shape == (len(t), 3)
    np.testing.assert_allclose(got, _reference(curve, t, order), rtol=1e-10, atol=1e-9)


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 10_000), k=st.integers(1, 5), n=st.integers(2, 8))
def test_evaluate_many_is_evaluate_per_order(seed, k, n):
    curve = _curve(seed, k, n)
    t = np.linspace(curve.t_start, curve.t_end, 57)
    orders = (0, 1, 2, n + 1)
    for r, got in zip(orders, curve.evaluate_many(t, orders)):
        np.testing.assert_array_equal(got, curve.evaluate(t, r))
    assert not curve.evaluate(t, n + 1).any()  # beyond the degree: zero


def test_a_scalar_time_gives_one_row():
    curve = _curve(3, 2, 5)
    assert curve.evaluate(curve.t_start + 0.01).shape == (1, 3)
    np.testing.assert_allclose(curve.evaluate(curve.t_start)[0], curve.ctrl[0, 0])
    np.testing.assert_allclose(curve.evaluate(curve.t_end)[0], curve.ctrl[-1, -1])


def test_knots_must_increase():
    with pytest.raises(ValueError, match="increase"):
        PiecewiseBezier(np.array([0.0, 1.0, 1.0]), np.zeros((2, 4, 3)))


def _reference_many(curve: PiecewiseBezier, t: np.ndarray, order: int) -> np.ndarray:
    """``evaluate_many`` as it was first written: a basis per order, the segments gathered."""
    n = curve.degree
    seg = curve.segment_of(t)
    tau = np.clip((t - curve.knots[seg]) / curve.durations[seg], 0.0, 1.0)
    if order > n:
        return np.zeros((len(t), 3))
    B = bezier.bernstein(n - order, tau)
    return np.einsum("mi,mid->md", B, curve._derivative_ctrl(order)[seg])


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    k=st.integers(1, 8),
    n=st.integers(0, 11),
    m=st.integers(1, 400),
    ordered=st.booleans(),
)
def test_evaluate_many_is_a_basis_per_order_bit_for_bit(seed, k, n, m, ordered):
    """The powers shared between the orders and the control points repeated over runs of
    samples (times in order) or gathered (any order) change no bit."""
    curve = _curve(seed, k, n)
    rng = np.random.default_rng(seed + 2)
    t = np.concatenate([rng.uniform(curve.t_start - 0.1, curve.t_end + 0.1, m), curve.knots])
    t = np.sort(t) if ordered else rng.permutation(t)
    orders = (0, 1, 2, 3, n + 1)
    for r, got in zip(orders, curve.evaluate_many(t, orders)):
        np.testing.assert_array_equal(got, _reference_many(curve, t, r))


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    count=st.integers(1, 5),
    n=st.integers(1, 10),
    mixed=st.booleans(),
)
def test_pieces_in_one_pass_are_each_curve_on_its_own_bit_for_bit(seed, count, n, mixed):
    rng = np.random.default_rng(seed)
    curves = [
        _curve(seed + i, int(rng.integers(1, 4)), n + (i if mixed else 0)) for i in range(count)
    ]
    owner = rng.integers(0, count, 300)
    t = np.array([rng.uniform(curves[i].t_start, curves[i].t_end) for i in owner])
    got = evaluate_pieces(curves, owner, t, (0, 1, 2, 12))
    for i, c in enumerate(curves):
        mine = owner == i
        for values, want in zip(got, c.evaluate_many(t[mine], (0, 1, 2, 12))):
            np.testing.assert_array_equal(values[mine], want)


def test_pieces_need_an_owner_per_time():
    curve = _curve(1, 2, 3)
    with pytest.raises(ValueError, match="as many owners"):
        evaluate_pieces([curve], np.array([0, 1]), np.array([0.0, 0.1]))
    with pytest.raises(ValueError, match="as many owners"):
        evaluate_pieces([curve], np.array([0]), np.array([0.0, 0.1]))


def test_derivative_control_points_are_made_once_per_curve_and_read_only():
    curve = _curve(3, 4, 7)
    first = curve._derivative_ctrl(2)
    assert curve._derivative_ctrl(2) is first  # cached: every evaluation reads them
    assert not first.flags.writeable
    D = bezier.derivative_matrix(7, 2)
    want = np.einsum("ij,kjd->kid", D, curve.ctrl) / (curve.durations**2)[:, None, None]
    np.testing.assert_array_equal(first, want)
    # a curve made of other control points makes its own
    other = PiecewiseBezier(curve.knots, curve.ctrl * 2.0)
    np.testing.assert_array_equal(other._derivative_ctrl(2), 2.0 * want)
    assert curve.shifted(1.0)._derivative_ctrl(2) is not first
