"""End-effector QP (Sec. V-B): each constraint family binds in a case built for it; removing it
lets the solution violate it. Yaws off the axes are exact (READING-NOTES 4)."""

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner_core import bezier
from planner_core.ee_trajectory import EEQP, FAMILIES, EEProblem, fit_base, top_point
from planner_core.frames import yaw_matrix
from planner_core.params import PAPER_W_MAX, PAPER_W_MIN, Params
from planner_core.trajectory import PiecewiseBezier

P = Params()
W_MIN, W_MAX = np.array(PAPER_W_MIN), np.array(PAPER_W_MAX)
P_O = np.array([0.3, -0.2, 1.0])


def problem(
    p0_rel=(0.0, 0.0, 0.15),
    duration=1.0,
    yaw=0.0,
    base_shift=(0.0, 0.0, -0.08),
    v0=(0, 0, 0),
    n=P.ee_degree,
    early=False,
):
    """A reach to P_O from ``P_O + R p0_rel``; the base moves by ``base_shift`` (task frame) and
    ends at rest at p_Bf. In the task frame the EE starts at ``p0_rel + base_shift + w_centre``
    relative to the base (here 8 cm below the box top by default)."""
    R = yaw_matrix(yaw)
    p_Bf = P_O - 0.5 * R @ (W_MIN + W_MAX)
    start = p_Bf - R @ np.asarray(base_shift, float)
    ctrl = np.linspace(start, p_Bf, n + 1)
    # The base starts and ends at rest: three coinciding control points at each end.
    ctrl[:3], ctrl[-3:] = start, p_Bf
    if early:  # the base gets there in the first third of the reach
        ctrl[3:] = p_Bf
    p0 = P_O + R @ np.asarray(p0_rel, float)
    return EEProblem(
        0.0,
        duration,
        p0,
        np.asarray(v0, float),
        np.zeros(3),
        P_O.copy(),
        np.zeros(3),
        np.zeros(3),
        ctrl,
        0.0,
        yaw,
        P_O.copy(),
        True,
        W_MIN,
        W_MAX,
    )


def solve(prob, drop=None, params=P):
    fams = tuple(f for f in FAMILIES if f != drop)
    res, ctrl = EEQP(prob, params, fams).solve()
    assert res.ok, res.status
    return ctrl


def sample(ctrl, prob, order=0, m=801):
    tau = np.linspace(0, 1, m)
    c = bezier.derivative(ctrl, order) if order else ctrl
    return bezier.evaluate(c, tau) / prob.duration**order, tau


def rel_local(ctrl, prob):
    p, tau = sample(ctrl, prob)
    base = bezier.evaluate(prob.base_ctrl, tau)
    return (p - base) @ yaw_matrix(prob.yaw)  # rows: R^T (p_E - p_B)


def test_endpoints_hold():
    prob = problem()
    c = solve(prob)
    assert np.allclose(c[0], prob.p0) and np.allclose(c[-1], P_O)
    v, _ = sample(c, prob, 1)
    a, _ = sample(c, prob, 2)
    assert np.allclose(v[-1], 0, atol=1e-7) and np.allclose(a[-1], 0, atol=1e-6)
    free = solve(prob, drop="endpoints")
    assert np.linalg.norm(free[-1] - P_O) > 1e-3 or np.linalg.norm(free[0] - prob.p0) > 1e-3


def test_velocity_family_binds():
    # 0.29 m in 1 s: min jerk would peak at 0.54 m/s (geometry and acceleration set aside).
    prob = problem(p0_rel=(0.0, 0.0, 0.29), duration=1.0, base_shift=(0, 0, -0.2))
    fams = ("endpoints", "velocity")
    v = np.abs(sample(EEQP(prob, P, fams).solve()[1], prob, 1)[0]).max()
    v_free = np.abs(sample(EEQP(prob, P, ("endpoints",)).solve()[1], prob, 1)[0]).max()
    assert v <= P.ee_v_max + 1e-6 and v_free > P.ee_v_max + 0.02


def test_acceleration_family_binds():
    # 0.1 m from rest to rest in 0.5 s: min jerk would peak at 5.77 * 0.1 / 0.25 = 2.3 m/s^2; the
    # bound on the acceleration pieces keeps the true curve within 2 m/s^2.
    prob = problem(p0_rel=(0.0, 0.0, 0.1), duration=0.5, base_shift=(0, 0, 0))
    c = EEQP(prob, P, ("endpoints", "acceleration")).solve()[1]
    c_free = EEQP(prob, P, ("endpoints",)).solve()[1]
    assert np.abs(sample(c, prob, 2)[0]).max() <= P.ee_a_max + 1e-6
    assert np.abs(sample(c_free, prob, 2)[0]).max() > P.ee_a_max + 0.2


def test_jerk_step_family_binds():
    # A fast 0.1 m reach: the jerk where it leaves the flight and where it meets the grip stays
    # within JERK_STEP of the neighbours' (here zero); without the family it is far larger.
    from planner_core.ee_trajectory import JERK_STEP

    prob = replace(
        problem(p0_rel=(0.0, 0.0, 0.1), duration=0.6, base_shift=(0, 0, 0)),
        j0=np.zeros(3),
        j1=np.zeros(3),
    )
    D3 = bezier.derivative_matrix(P.ee_degree, 3) / prob.duration**3
    fams = ("endpoints", "velocity", "acceleration")
    for c, ok in (
        (EEQP(prob, P, fams + ("jerk_step",)).solve()[1], True),
        (EEQP(prob, P, fams).solve()[1], False),
    ):
        ends = np.abs((D3 @ c)[[0, -1]]).max()
        assert (ends <= JERK_STEP + 1e-6) if ok else (ends > 2 * JERK_STEP)


@pytest.mark.parametrize("yaw_deg", [0.0, 37.0, -121.0])
def test_geometric_family_binds_for_any_yaw(yaw_deg):
    yaw = math.radians(yaw_deg)
    # The base slides 12 cm and drops 12 cm early in the reach while the EE starts at rest: a
    # plain min-jerk EE lags behind and leaves the box (limits loosened to isolate this family).
    prob = problem(
        p0_rel=(-0.1, 0.0, 0.2), duration=1.0, yaw=yaw, base_shift=(0.12, 0.0, -0.12), early=True
    )
    loose = P.model_copy(update={"ee_v_max": 50.0, "ee_a_max": 50.0})
    loc = rel_local(solve(prob, params=loose), prob)
    assert np.all(loc >= W_MIN - 1e-6) and np.all(loc <= W_MAX + 1e-6)
    loc_free = rel_local(solve(prob, "geometric", loose), prob)
    assert np.any(loc_free < W_MIN - 1e-3) or np.any(loc_free > W_MAX + 1e-3)


def in_cone_violation(ctrl, prob, params=P):
    p, tau = sample(ctrl, prob)
    loc = (p - P_O) @ yaw_matrix(prob.yaw)
    m = tau >= params.tau_C
    tg = math.tan(params.grasp_cone)
    return float(np.max(np.maximum(np.abs(loc[m, 0]), np.abs(loc[m, 1])) - tg * loc[m, 2]))


@pytest.mark.parametrize("yaw_deg", [0.0, 50.0])
def test_cone_family_binds(yaw_deg):
    # Starting low and to the side, the natural approach comes in sideways.
    prob = problem(
        p0_rel=(0.05, 0.0, 0.02), duration=1.0, yaw=math.radians(yaw_deg), base_shift=(0, 0, 0.0)
    )
    assert in_cone_violation(solve(prob), prob) <= 1e-6
    assert in_cone_violation(solve(prob, "cone"), prob) > 1e-3


def test_collision_term_pulls_towards_the_mirror_point():
    prob = problem()
    qp = EEQP(prob, P)
    _, c0 = qp.solve()
    mirror = P_O + np.array([0.0, 0.3, 0.1])
    qp.set_collision_terms([5.0], [mirror])
    _, c1 = qp.solve()
    mid = len(c0) // 2
    assert np.linalg.norm(c1[mid] - mirror) < np.linalg.norm(c0[mid] - mirror)


def test_fit_base_is_exact_for_a_bezier_of_that_degree():
    ctrl = np.random.default_rng(1).normal(size=(8, 3))
    base = PiecewiseBezier(np.array([2.0, 3.5]), ctrl[None])
    fit, err = fit_base(base, 2.0, 3.5, 7)
    assert err < 1e-12 and np.allclose(fit, ctrl)
    _, err_low = fit_base(base, 2.0, 3.5, 5)
    assert err_low > 1e-6


def test_top_point_is_inside_the_box():
    p = top_point(W_MIN, W_MAX)
    assert np.all(p >= W_MIN) and np.all(p <= W_MAX) and p[2] < W_MAX[2]


_vec = st.lists(st.floats(-20.0, 20.0), min_size=3, max_size=3)
_ang = st.one_of(st.just(0.0), st.just(-0.0), st.floats(-7.0, 7.0))


@settings(max_examples=200, deadline=None)
@given(_vec, _vec, _vec, _ang, _ang, _ang, st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3))
def test_one_flight_state_is_the_vectorised_one_bit_for_bit(pB, vB, aB, psi, dpsi, ddpsi, p_top):
    """``initial_condition`` reads one sample through ``_flight_state``; the plan's samples read
    thousands through ``ee_flight_states``: the two agree to the last bit (and sign of zero)."""
    from planner_core.ee_trajectory import _flight_state, ee_flight_states

    pB, vB, aB, top = (np.array(x, float) for x in (pB, vB, aB, p_top))
    many = ee_flight_states(
        pB[None], vB[None], aB[None], np.array([psi]), np.array([dpsi]), np.array([ddpsi]), top
    )
    one = _flight_state(pB, vB, aB, np.float64(psi), np.float64(dpsi), np.float64(ddpsi), top)
    for a, b in zip(many, one):
        assert np.array_equal(a[0], b) and np.array_equal(np.signbit(a[0]), np.signbit(b))
