"""The arm's window search (``pipeline._clear_window``) made cheaper without changing what it finds:
the base read over a few segments, the retracted stretches of every window checked at once, the
windows in their order."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner_core import pipeline
from planner_core.base_trajectory import YawProfile
from planner_core.ee_trajectory import top_point
from planner_core.pipeline import plan
from planner_core.scene import load_scene
from planner_core.trajectory import PiecewiseBezier

SCENES = Path(__file__).resolve().parent.parent / "scenes"


@pytest.fixture(scope="module")
def example_1():
    return plan(load_scene(SCENES / "collision_avoidance.json"))


@settings(max_examples=60, deadline=None)
@given(
    st.integers(1, 30),
    st.integers(0, 2**31 - 1),
    st.floats(0.0, 1.0),
    st.floats(0.0, 1.0),
    st.booleans(),
)
def test_the_segments_near_a_span_give_the_curve_bit_for_bit(k, seed, a, b, at_knots):
    rng = np.random.default_rng(seed)
    knots = np.cumsum(np.r_[rng.uniform(0, 5), rng.uniform(0.05, 2.0, k)])
    curve = PiecewiseBezier(knots, rng.normal(size=(k, 8, 3)))
    t0, t1 = sorted(knots[0] + np.array([a, b]) * (knots[-1] - knots[0]))
    if at_knots:  # a tube begins and ends where the base's segments do
        t0, t1 = knots[np.searchsorted(knots, t0)], knots[np.searchsorted(knots, t1)]
    near = pipeline._segments_near(curve, t0, t1)
    assert len(near.ctrl) <= min(k, 2 + len(pipeline._window(curve, t0, t1)[0]))
    # the span, its ends and a rounding beyond them (a window's start computed as t_G - s)
    ts = np.r_[np.linspace(t0, t1, 97), np.nextafter(t0, -np.inf), np.nextafter(t1, np.inf)]
    ts = np.r_[ts, knots[(knots >= t0) & (knots <= t1)]]
    for order in range(4):
        assert np.array_equal(near.evaluate(ts, order), curve.evaluate(ts, order))


def test_the_retracted_stretches_checked_at_once_are_those_checked_one_by_one(example_1):
    p = example_1
    m = p.manipulations[0]
    obs = pipeline._arm_obstacles(p.scene, p.params, p.base, m)
    p_top = top_point(p.w_min, p.w_max)
    # the windows of the search: the shortest ones leave the retracted arm on the ledge
    spans = [(m.t_approach, m.t_G - s) for s in np.geomspace(0.45, 1.6, 9)]
    spans += [(m.t_G, m.t_G)]  # an empty stretch touches nothing
    one_by_one = [
        pipeline._retracted_clear(p.base, m.yaw, t0, t1, obs, p.params, p_top) for t0, t1 in spans
    ]
    assert True in one_by_one and False in one_by_one
    assert pipeline._retracted_clear_many(p.base, m.yaw, spans, obs, p.params, p_top) == one_by_one


def test_the_windows_grow_from_the_first_to_the_whole_tube(example_1, monkeypatch):
    p = example_1
    m = p.manipulations[0]
    obs = pipeline._arm_obstacles(p.scene, p.params, p.base, m)
    tube = pipeline._PhaseTube(
        True, m, p.base, None, obs, p.params, p.w_min, p.w_max, top_point(p.w_min, p.w_max),
        m.t_G + m.t_grip, longest=m.t_G - m.t_approach, sweep=-0.01, cone_most=1.0,
        cone_least=0.1,
    )  # fmt: skip
    monkeypatch.setattr(pipeline, "_shortest_window", lambda tube: 0.35)
    w = pipeline._candidate_windows(tube)
    assert w[0] == pytest.approx(pipeline.FIRST_WINDOW * 0.35)
    assert np.allclose(np.array(w[1:-1]) / w[:-2], pipeline.WINDOW_GROWTH)
    assert w[-1] == tube.longest and w[-2] < tube.longest


_piece = st.tuples(
    st.floats(0.0, 20.0), st.one_of(st.just(0.0), st.floats(0.05, 3.0)), st.floats(-3.0, 3.0)
)


@settings(max_examples=80, deadline=None)
@given(st.lists(_piece, min_size=1, max_size=4), st.floats(0.0, 25.0), st.floats(0.0, 3.0))
def test_a_steady_yaw_is_the_profile_bit_for_bit(pieces, t0, length):
    rows, psi = [], 0.0
    for start, turn, to in sorted(pieces):
        rows.append((start, start + turn, psi, to))
        psi = to
    yaw = YawProfile(np.array(rows))
    near = pipeline._yaw_near(yaw, t0)
    # the span, a rounding before it, and the ends and starts of pieces within it
    ts = np.r_[np.linspace(t0, t0 + length, 41), np.nextafter(t0, -np.inf)]
    edges = np.array(rows)[:, :2].ravel()
    ts = np.r_[ts, edges[(edges >= t0) & (edges <= t0 + length)]]
    for order in range(3):
        for t in (ts, ts[:1], ts[1:2]):
            assert np.array_equal(near(t, order), yaw(t, order))
            assert np.array_equal(np.signbit(near(t, order)), np.signbit(yaw(t, order)))
    # steady unless a piece turns at t0
    turning = any(a <= t0 < b for a, b, _, _ in rows)
    assert isinstance(near, pipeline._SteadyYaw) == (not turning)
