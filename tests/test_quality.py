"""Flight quality: the time-optimal bound and the plan's ratio to it (planner_core/quality.py)."""

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner_core.pipeline import plan
from planner_core.quality import axis_bound, rest_to_rest_bound
from planner_core.scene import load_scene

SCENES = Path(__file__).resolve().parent.parent / "scenes"


def test_the_bound_for_a_3_m_hop_is_6_5_s():
    assert axis_bound(3.0, 0.5, 1.0) == pytest.approx(6.5)  # 3 / 0.5 + 0.5 / 1
    assert axis_bound(0.1, 0.5, 1.0) == pytest.approx(2.0 * math.sqrt(0.1))  # never reaches 0.5 m/s
    assert (
        axis_bound(-3.0, 0.5, 1.0) == axis_bound(3.0, 0.5, 1.0) and axis_bound(0.0, 0.5, 1.0) == 0.0
    )
    assert rest_to_rest_bound((0, 0, 0), (3.0, 1.0, 0.0), 0.5, 1.0) == pytest.approx(6.5)


@settings(max_examples=60, deadline=None)
@given(st.floats(0.0, 10.0), st.floats(0.1, 2.0), st.floats(0.1, 3.0))
def test_the_bound_is_continuous_and_grows_with_distance(d, v, a):
    """The two branches meet at d = v^2 / a, and a longer hop never takes less time."""
    assert axis_bound(d + 0.01, v, a) >= axis_bound(d, v, a)
    knee = v * v / a
    assert axis_bound(knee * (1 + 1e-9), v, a) == pytest.approx(
        axis_bound(knee * (1 - 1e-9), v, a), rel=1e-6
    )


def test_a_plan_reports_its_quality_and_no_leg_beats_the_bound():
    p = plan(load_scene(SCENES / "aerial_transport.json"))
    q = p.quality
    assert p.ok and q["bound_ratio"] >= 1.0 and len(q["legs"]) == len(p.manipulations) + 1
    for leg in q["legs"]:
        assert leg["duration_s"] >= leg["bound_s"] - 1e-9
        assert 0.0 < leg["peak_velocity_fraction"] <= 1.0 + 1e-6
        assert 0.0 < leg["peak_acceleration_fraction"] <= 1.0 + 1e-6
    grips = sum(m.t_grip for m in p.manipulations)
    assert q["flight_s"] == pytest.approx(p.duration - grips, abs=0.02)
    assert all(0.0 < a["peak_velocity_fraction"] <= 1.0 + 1e-6 for a in q["arm"])
    assert p.to_dict()["quality"]["bound_ratio"] == q["bound_ratio"]
    assert np.isfinite(q["bound_s"])


@settings(max_examples=60, deadline=None)
@given(d=st.floats(-3.0, 3.0), v0=st.floats(-0.5, 0.5))
def test_the_bound_from_a_moving_start(d, v0):
    from planner_core.quality import arm_bound, axis_bound, axis_bound_from

    v, a = 0.5, 2.0
    assert axis_bound_from(d, 0.0, v, a) == pytest.approx(
        axis_bound(d, v, a)
    )  # from rest: the rest-to-rest bound
    assert axis_bound_from(-d, -v0, v, a) == pytest.approx(
        axis_bound_from(d, v0, v, a)
    )  # mirror symmetry
    # Moving towards the target, with room to stop, never costs time; moving away costs at least
    # the braking.
    toward = abs(v0) if d >= 0 else -abs(v0)
    if abs(d) >= v0 * v0 / (2 * a):
        assert axis_bound_from(d, toward, v, a) <= axis_bound(d, v, a) + 1e-12
    assert axis_bound_from(d, -toward, v, a) >= abs(v0) / a - 1e-12
    # The arm's bound is the slowest axis: a motion along x alone is bounded by x alone.
    p, vel = np.array([0.0, 0.1, -0.2]), np.array([v0, 0.0, 0.0])
    assert arm_bound(p, vel, p + [d, 0.0, 0.0], v, a) == pytest.approx(axis_bound_from(d, v0, v, a))
