"""The yaw profile: at each time the last row that has begun decides, each row a quintic turn or
a step; all orders from one search of the rows, bit for bit the row-by-row formula; and the
EE's flight states from it a column at a time, bit for bit the (m, 3) form."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from planner_core.base_trajectory import YawProfile, smoothstep5
from planner_core.ee_trajectory import ee_flight_states


def _row_by_row(pieces: np.ndarray, t: np.ndarray, order: int) -> np.ndarray:
    """The profile's formula applied a row at a time, later rows over earlier ones."""
    out = np.full(t.shape, pieces[0, 2] if order == 0 else 0.0)
    for t0, t1, p0, p1 in pieces:
        m = t >= t0
        if t1 <= t0:
            out[m] = p1 if order == 0 else 0.0
            continue
        d = t1 - t0
        x = np.clip((t[m] - t0) / d, 0.0, 1.0)
        if order == 0:
            out[m] = p0 + (p1 - p0) * smoothstep5(x)
        elif order == 1:
            out[m] = (p1 - p0) * 30 * x**2 * (1 - x) ** 2 / d
        else:
            out[m] = (p1 - p0) * 60 * x * (1 - x) * (1 - 2 * x) / d**2
    return out


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, float).view(np.int64)


@settings(max_examples=80, deadline=None)
@given(seed=st.integers(0, 10_000), rows=st.integers(1, 6), in_order=st.booleans())
def test_every_order_is_the_row_by_row_formula_bit_for_bit(seed, rows, in_order):
    rng = np.random.default_rng(seed)
    t0 = rng.uniform(0.0, 20.0, rows)
    t0 = np.sort(t0) if in_order else t0
    turn = rng.uniform(0.0, 3.0, rows) * (rng.random(rows) > 0.25)  # some steps
    pieces = np.stack([t0, t0 + turn, rng.uniform(-4, 4, rows), rng.uniform(-4, 4, rows)], 1)
    t = np.r_[rng.uniform(-2.0, 25.0, 200), pieces[:, :2].ravel(), np.nan]
    t = np.r_[t, np.nextafter(pieces[:, 0], -np.inf)]
    yaw = YawProfile(pieces)
    together = yaw.orders(t, (0, 1, 2))
    for order in range(3):
        want = _row_by_row(pieces, t, order)
        np.testing.assert_array_equal(_bits(yaw(t, order)), _bits(want))
        np.testing.assert_array_equal(_bits(together[order]), _bits(want))
        np.testing.assert_array_equal(_bits(yaw(t[:1], order)), _bits(want[:1]))


def test_before_every_row_the_first_yaw_holds_still():
    yaw = YawProfile(np.array([[1.0, 2.0, 0.5, 1.5], [4.0, 4.0, 1.5, -1.0]]))
    psi, dpsi, ddpsi = yaw.orders(np.array([0.0, 1.5, 3.0, 4.0, 9.0]))
    np.testing.assert_array_equal(psi, [0.5, 1.0, 1.5, -1.0, -1.0])
    assert dpsi[0] == ddpsi[0] == 0.0 and dpsi[1] == 30 / 16  # 30 x^2 (1 - x)^2 rise / d
    assert dpsi[3] == ddpsi[3] == 0.0  # a step


def _flight_rows(pB, vB, aB, psi, dpsi, ddpsi, p_top):
    """``ee_flight_states`` as (m, 3) rows against (m, 1) columns (the form before)."""
    c, s = np.cos(psi), np.sin(psi)
    ox, oy = c * p_top[0] - s * p_top[1], s * p_top[0] + c * p_top[1]
    o = np.stack([ox, oy, np.full_like(psi, p_top[2])], axis=1)
    perp = np.stack([-oy, ox, np.zeros_like(psi)], axis=1)
    flat = np.stack([ox, oy, np.zeros_like(psi)], axis=1)
    return (
        pB + o,
        vB + dpsi[:, None] * perp,
        aB + ddpsi[:, None] * perp - (dpsi**2)[:, None] * flat,
    )


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), m=st.integers(1, 300))
def test_flight_states_are_the_row_form_bit_for_bit(seed, m):
    rng = np.random.default_rng(seed)
    states = [rng.normal(size=(m, 3)) for _ in range(3)]
    for x in states:
        x[rng.random(m) < 0.2] = -0.0
    yaws = [rng.normal(size=m) * (rng.random(m) < 0.7) for _ in range(3)]
    p_top = rng.normal(size=3)
    got = ee_flight_states(*states, *yaws, p_top)
    for a, b in zip(got, _flight_rows(*states, *yaws, p_top)):
        np.testing.assert_array_equal(_bits(a), _bits(b))
