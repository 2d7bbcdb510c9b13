"""Planner parameters (planner_core.params): the paper's values (Sec. VI) as defaults, validation,
immutability, and the derived values (grasp cone in radians, reach time)."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from planner_core.params import PAPER_PARAMS, PAPER_W_MAX, PAPER_W_MIN, Params


def test_defaults_are_the_papers_values():
    p = Params()
    assert p.alpha == 3.0  # collision weight gain [1/m]
    assert p.r_S == 0.5  # robot sphere radius [m]
    assert p.l_C == 0.06  # open gripper size [m]
    assert p.l_S == 0.2  # local collision map margin [m]
    assert (p.base_v_max, p.base_a_max) == (0.5, 1.0)  # [m/s], [m/s^2]
    assert (p.ee_v_max, p.ee_a_max) == (0.5, 2.0)
    assert PAPER_PARAMS == p


def test_paper_workspace_constants():
    assert PAPER_W_MIN == (-0.06, -0.06, -0.60)
    assert PAPER_W_MAX == (0.06, 0.06, -0.40)
    assert Params(workspace="paper").workspace == "paper"
    assert Params().workspace == "arm"


def test_every_field_is_described():
    for name, f in Params.model_fields.items():
        assert f.description, name


INVALID = {
    "negative alpha": {"alpha": -1.0},
    "zero alpha": {"alpha": 0.0},
    "zero r_S": {"r_S": 0.0},
    "negative l_C": {"l_C": -0.01},
    "negative l_S": {"l_S": -0.2},
    "NaN base v": {"base_v_max": math.nan},
    "inf base a": {"base_a_max": math.inf},
    "negative ee v": {"ee_v_max": -0.5},
    "zero ee a": {"ee_a_max": 0.0},
    "zero t_grip": {"t_grip": 0.0},
    "tau_C = 1": {"tau_C": 1.0},
    "tau_C = 0": {"tau_C": 0.0},
    "grasp cone 90 deg": {"grasp_cone_deg": 90.0},
    "tilt 45 deg": {"tilt_max_deg": 45.0},
    "zero collision iterations": {"collision_max_iterations": 0},
    "fractional collision iterations": {"collision_max_iterations": 2.5},
    "coarse collision sampling": {"collision_sample_dt": 0.1},
    "sample dt above 10 ms": {"sample_dt": 0.02},
    "approach elevation above 90 deg": {"approach_elevation_deg": 95.0},
    "approach elevation NaN": {"approach_elevation_deg": math.nan},
    "rotor thickness 0": {"rotor_thickness": 0.0},
    "negative hover distance": {"hover_distance_max": -1.0},
    "negative base-helps candidates": {"base_helps_candidates": -1},
    "unknown workspace": {"workspace": "cad"},
    "unknown solver": {"base_qp_solver": "gurobi"},
    "base degree 4": {"base_degree": 4},
    "ee degree 4": {"ee_degree": 4},
    "ee degree 50": {"ee_degree": 50},
    "time growth 1": {"time_growth": 1.0},
    "negative retries": {"time_retries": -1},
    "speed fraction 0": {"speed_fraction": 0.0},
    "speed fraction above 1": {"speed_fraction": 1.5},
    "not a number": {"alpha": "fast"},
    "unknown field": {"beta": 1.0},
}


@pytest.mark.parametrize("kw", list(INVALID.values()), ids=list(INVALID))
def test_invalid_values_are_rejected(kw):
    with pytest.raises(ValidationError) as info:
        Params(**kw)
    assert info.value.errors()[0]["loc"][0] == next(iter(kw))


def test_valid_overrides_are_kept():
    p = Params(alpha=5.0, approach_elevation_deg=0.0, grasp_cone_deg=45.0, base_qp_solver="osqp")
    assert (p.alpha, p.approach_elevation, p.grasp_cone_deg, p.base_qp_solver) == (
        5.0,
        0.0,
        45.0,
        "osqp",
    )


def test_params_are_frozen():
    p = Params()
    with pytest.raises(ValidationError):
        p.alpha = 1.0
    assert p.alpha == 3.0
    q = p.model_copy(update={"alpha": 4.0})
    assert (p.alpha, q.alpha) == (3.0, 4.0)
    assert hash(Params()) == hash(p)  # frozen models are hashable: usable as cache keys


def test_grasp_cone_is_radians_of_degrees():
    assert Params().grasp_cone == pytest.approx(math.pi / 6)
    for deg in (0.5, 10.0, 45.0, 80.0):
        assert Params(grasp_cone_deg=deg).grasp_cone == pytest.approx(math.radians(deg))
    assert Params(tilt_max_deg=8.0).tilt_max == pytest.approx(math.radians(8.0))


def test_reach_time_lower_bound_is_the_papers():
    p = Params()
    lower = 2.0 * p.ee_v_max / p.ee_a_max
    assert lower == 0.5
    assert p.reach_time(0.0) == pytest.approx(lower)
    assert p.reach_time(-1.0) == pytest.approx(lower)  # a negative travel is treated as none
    assert (
        p.reach_time(0.1) > lower
    )  # a 0.1 m reach takes longer than the paper's bound (docs/deviations.md)


@settings(max_examples=60, deadline=None)
@given(
    a=st.floats(0.0, 5.0), b=st.floats(0.0, 5.0), v=st.floats(0.05, 3.0), acc=st.floats(0.1, 10.0)
)
def test_reach_time_grows_with_travel(a, b, v, acc):
    p = Params(ee_v_max=v, ee_a_max=acc)
    lo, hi = min(a, b), max(a, b)
    assert p.reach_time(lo) >= 2.0 * v / acc - 1e-12
    assert p.reach_time(lo) <= p.reach_time(hi)


def test_reach_time_strictly_grows_above_the_bound():
    p = Params()
    times = [p.reach_time(x) for x in (0.05, 0.1, 0.2, 0.4, 1.0)]
    assert all(t1 > t0 for t0, t1 in zip(times, times[1:]))


def test_the_old_time_alloc_fraction_still_means_the_same_gentleness():
    # Scene files written before speed_fraction existed keep planning as gently as they asked.
    assert Params.model_validate({"time_alloc_fraction": 0.6}).speed_fraction == 0.6
    assert Params().speed_fraction == 1.0


def test_the_old_and_the_new_name_together_are_refused():
    with pytest.raises(ValidationError) as info:
        Params.model_validate({"time_alloc_fraction": 0.6, "speed_fraction": 0.6})
    assert "old name of speed_fraction" in str(info.value)
