"""Base trajectory QP (Sec. IV): each constraint family binds in a case built for it, and the
solution violates it once the family is removed."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner_core import base_trajectory as bt
from planner_core.base_trajectory import Cell, Leg, _LegQP, axis_limits, solve_leg, speed_profile
from planner_core.errors import PlanningError
from planner_core.frames import flatness_attitude
from planner_core.params import Params
from planner_core.polytope import Polytope
from planner_core.quality import rest_to_rest_bound

P = Params()


def box_cell(lo, hi, kind="moving"):
    poly = Polytope.box(np.asarray(lo, float), np.asarray(hi, float))
    return Cell(poly.A, poly.b, kind)


def straight_leg(length, duration, cells=None):
    a, b = np.array([0.0, 0.0, 1.0]), np.array([length, 0.0, 1.0])
    cells = cells or (box_cell([-1, -1, 0], [length + 1, 1, 2]),)
    return Leg(
        a, b, tuple(cells), np.array([a, b]), {i: duration / len(cells) for i in range(len(cells))}
    )


def leg_qp(leg, durations, params=P):
    K = len(leg.cells)
    return _LegQP(
        leg.p_start,
        leg.p_end,
        leg.cells,
        durations,
        np.full(K, params.base_v_max),
        np.full(K, params.base_a_max),
        leg.via,
        params,
    )


def solve(leg, relax=None):
    durations = np.array([leg.fixed_durations[i] for i in range(len(leg.cells))])
    qp = leg_qp(leg, durations)
    res = qp.solve(relax=relax)
    assert res.ok, res.status
    return qp.curve(res.x, 0.0, durations)


def dense(curve, order=0):
    t = np.linspace(curve.t_start, curve.t_end, 2001)
    return curve.evaluate(t, order)


def test_velocity_family_binds():
    cells = tuple(box_cell([-1, -1, 0], [3, 1, 2]) for _ in range(3))
    leg = straight_leg(2.0, 6.0, cells)  # min jerk would peak at 1.875 * 2 / 6 = 0.625 m/s
    assert np.abs(dense(solve(leg), 1)).max() <= P.base_v_max + 1e-6
    assert np.abs(dense(solve(leg, relax="velocity"), 1)).max() > P.base_v_max + 0.05


def test_acceleration_family_binds():
    cells = tuple(box_cell([-1, -1, 0], [1.3, 1, 2]) for _ in range(4))
    leg = straight_leg(0.3, 1.2, cells)  # min jerk would peak at 5.77 * 0.3 / 1.44 = 1.2 m/s^2
    assert np.abs(dense(solve(leg), 2)).max() <= P.base_a_max + 1e-6
    assert np.abs(dense(solve(leg, relax="acceleration"), 2)).max() > P.base_a_max + 0.05


def l_shaped_leg():
    a, m, b = np.array([0.0, 0.0, 1.0]), np.array([2.0, 0.0, 1.0]), np.array([2.0, 2.0, 1.0])
    cells = (
        box_cell([-0.3, -0.3, 0.7], [2.3, 0.3, 1.3]),
        box_cell([1.7, -0.3, 0.7], [2.3, 2.3, 1.3]),
    )
    return Leg(a, b, cells, np.array([a, m, b]), {0: 6.0, 1: 6.0})


def _outside(curve, leg):
    t = np.linspace(curve.t_start, curve.t_end, 2001)
    p = curve.evaluate(t)
    seg = curve.segment_of(t)
    worst = 0.0
    for k, cell in enumerate(leg.cells):
        m = seg == k
        worst = max(worst, float(np.max(p[m] @ cell.A.T - cell.b)))
    return worst


def test_corridor_family_binds():
    leg = l_shaped_leg()
    assert _outside(solve(leg), leg) <= 1e-6
    assert _outside(solve(leg, relax="corridor"), leg) > 0.05


def test_manipulation_family_binds():
    a, b = np.array([0.0, 0.0, 1.5]), np.array([1.0, 0.0, 1.0])
    # Unconstrained, min jerk is at z = 1.018 at the joint (t = 3 of 3.6 s): above the thin box.
    cells = (
        box_cell([-1, -1, 0], [3, 1, 2]),
        box_cell([0.9, -0.05, 0.99], [1.1, 0.05, 1.01], "manipulation"),
    )
    leg = Leg(a, b, cells, np.array([a, b]), {0: 3.0, 1: 0.6})
    assert _outside(solve(leg), leg) <= 1e-6
    assert _outside(solve(leg, relax="manipulation"), leg) > 1e-3


def test_continuity_and_rest_families_bind():
    leg = l_shaped_leg()
    c = solve(leg)
    t = c.knots[1]
    for order in (0, 1, 2):
        left = c.evaluate([t - 1e-9], order)[0]
        right = c.evaluate([t + 1e-9], order)[0]
        assert np.allclose(left, right, atol=1e-6)
    assert np.allclose(c.evaluate([0.0], 1), 0, atol=1e-9) and np.allclose(
        c.evaluate([c.t_end], 2), 0, atol=1e-9
    )
    broken = solve(leg, relax="continuity")
    jumps = [
        np.abs(broken.evaluate([t - 1e-9], o)[0] - broken.evaluate([t + 1e-9], o)[0]).max()
        for o in (0, 1, 2)
    ]
    assert max(jumps) > 1e-3
    free_ends = solve(leg, relax="endpoints")
    assert (
        np.linalg.norm(free_ends.evaluate([0.0])[0] - leg.p_start) > 1e-3
        or np.abs(free_ends.evaluate([0.0], 1)).max() > 1e-3
    )


def test_infeasible_leg_names_the_family():
    # Half a metre of corridor for 2 m of travel: the durations keep growing, then it fails.
    a, b = np.array([0.0, 0.0, 1.0]), np.array([2.0, 0.0, 1.0])
    cells = (
        box_cell([-0.1, -0.1, 0.9], [0.5, 0.1, 1.1]),
        box_cell([1.5, -0.1, 0.9], [2.1, 0.1, 1.1]),
    )
    leg = Leg(a, b, cells, np.array([a, [1.0, 0.0, 1.0], b]))
    with pytest.raises(PlanningError) as e:
        solve_leg(leg, P.model_copy(update={"time_retries": 1}), 0.0, "start -> end")
    assert e.value.failure.stage == "base_trajectory"
    assert "start -> end" in e.value.failure.reason and "corridor" in e.value.failure.reason


def test_speed_profile_of_a_straight_segment_is_the_time_optimal_bound():
    for d in (0.1, 0.25, 1.0, 3.0):
        prof = speed_profile(np.array([[0, 0, 0], [d, 0, 0.0]]), np.array([0.5]), np.array([1.0]))
        assert prof.t[-1] == pytest.approx(rest_to_rest_bound([0, 0, 0], [d, 0, 0], 0.5, 1.0))
        assert 0.0 <= prof.ramp_end[0] <= prof.brake_start[0] <= prof.t[-1]


@settings(max_examples=40, deadline=None)
@given(
    pts=st.lists(st.tuples(*[st.floats(-3, 3)] * 3), min_size=2, max_size=7),
    v=st.floats(0.1, 2.0),
    a=st.floats(0.1, 3.0),
)
def test_speed_profile_laws(pts, v, a):
    path = np.array(pts, float)
    vs, acc = axis_limits(path, np.full(len(path) - 1, v), np.full(len(path) - 1, a))
    prof = speed_profile(path, vs, acc)
    assert prof.w[0] == 0.0 and prof.w[-1] == 0.0
    assert np.all(np.diff(prof.t) >= 0)
    # Every vertex speed within both neighbours' caps, every change of speed reachable.
    L = np.linalg.norm(np.diff(path, axis=0), axis=1)
    assert np.all(prof.w[1:-1] <= np.minimum(vs[:-1], vs[1:]) + 1e-9)
    assert np.all(np.abs(np.diff(prof.w**2)) <= 2 * acc * L + 1e-9)
    # Flying it backwards takes as long.
    back = speed_profile(path[::-1], vs[::-1], acc[::-1])
    assert back.t[-1] == pytest.approx(prof.t[-1], rel=1e-9, abs=1e-12)
    # A straight leg is never faster than the rest-to-rest bound. With corners it can be: the
    # profile turns at the corner's speed (slowed, not stopped), a step of velocity no per-axis
    # limit allows (hypothesis found (0,0,3) -> (0,0,1) -> (0,1,0) at v 2, a 1: 3.434 s against
    # 3.464 s); the QP flies the true limits and grows the time where the profile was too short.
    if len(path) == 2:
        assert prof.t[-1] >= rest_to_rest_bound(path[0], path[-1], v, a) - 1e-9


HOPS = [(u, d) for u in ((1, 0, 0), (1, 1, 0)) for d in (0.5, 1.0, 3.0, 6.0)]


def _hop(u, d, params=P):
    u = np.asarray(u, float) / np.linalg.norm(u)
    a, b = np.array([0.0, 0.0, 2.0]), np.array([0.0, 0.0, 2.0]) + d * u
    room = Polytope.box(np.array([-10.0, -10, 0]), np.array([10.0, 10, 10]))
    leg = Leg(a, b, (Cell(room.A, room.b, "moving"),), np.array([a, b]))
    return leg, solve_leg(leg, params, 0.0, "hop")


@pytest.mark.parametrize("u,d", HOPS)
def test_a_hop_in_an_empty_room_flies_near_the_time_optimal_bound(u, d):
    leg, sol = _hop(u, d)
    bound = rest_to_rest_bound(leg.p_start, leg.p_end, P.base_v_max, P.base_a_max)
    ratio = sol.curve.t_end / bound
    print(f"hop {d} m along {u}: {sol.curve.t_end:.2f} s, bound {bound:.2f} s, ratio {ratio:.3f}")
    assert ratio <= 1.15
    # Exact limits: the true curve, not only its control points, stays within them.
    assert np.abs(dense(sol.curve, 1)).max() <= P.base_v_max + 1e-6
    assert np.abs(dense(sol.curve, 2)).max() <= P.base_a_max + 1e-6


def test_the_hull_pieces_are_what_lets_a_short_hop_come_near_the_bound(monkeypatch):
    _, tight = _hop((1, 1, 0), 0.5)
    monkeypatch.setattr(bt, "LIMIT_PIECES", 1)
    _, loose = _hop((1, 1, 0), 0.5)
    assert loose.curve.t_end > 1.04 * tight.curve.t_end


def test_a_too_short_duration_is_detected_and_repaired(monkeypatch):
    # Start the search at half the time-optimal bound: that QP is infeasible, the durations grow
    # until one is feasible, and the flight returned keeps every limit.
    monkeypatch.setattr(bt, "FIRST_SCALING", 0.5)
    leg, sol = _hop((1, 0, 0), 1.0)
    assert sol.retries >= 1 and sol.scaling >= 1.0
    bound = rest_to_rest_bound(leg.p_start, leg.p_end, P.base_v_max, P.base_a_max)
    assert sol.curve.t_end >= bound
    assert np.abs(dense(sol.curve, 1)).max() <= P.base_v_max + 1e-6
    assert np.abs(dense(sol.curve, 2)).max() <= P.base_a_max + 1e-6
    # And a QP at too short durations never returns a curve.
    assert not leg_qp(leg, np.array([0.9 * bound])).solve().ok


def test_speed_fraction_asks_for_gentler_flights():
    gentle = P.model_copy(update={"speed_fraction": 0.6})
    _, fast = _hop((1, 0, 0), 3.0)
    _, slow = _hop((1, 0, 0), 3.0, gentle)
    assert slow.curve.t_end > 1.4 * fast.curve.t_end
    assert np.abs(dense(slow.curve, 1)).max() <= 0.6 * P.base_v_max + 1e-6
    assert np.abs(dense(slow.curve, 2)).max() <= 0.6 * P.base_a_max + 1e-6


def _tube_leg():
    """A fast flight that ends in a short approach tube: braking hard in it would tilt the base."""
    a, h, b = np.array([0.0, 0.0, 2.0]), np.array([3.0, 0.0, 2.0]), np.array([3.3, 0.0, 2.0])
    room = Polytope.box(np.array([-1.0, -1, 1]), np.array([4.0, 1, 3]))
    tube = Polytope.box(np.array([2.95, -0.02, 1.98]), np.array([3.35, 0.02, 2.02]))
    cells = (Cell(room.A, room.b, "moving"), Cell(tube.A, tube.b, "approach", 0))
    return Leg(a, b, cells, np.array([a, h, b]), min_durations={1: 0.5}, via={1: h})


def _tilt_in_tube(sol):
    k = [i for i, c in enumerate(sol.cells) if c.kind == "approach"][0]
    t = np.linspace(sol.curve.knots[k], sol.curve.knots[k + 1], 400)
    acc = sol.curve.evaluate(t, 2)
    return np.degrees(np.arctan2(np.hypot(acc[:, 0], acc[:, 1]), acc[:, 2] + P.gravity)).max()


def test_the_base_keeps_the_workspace_tilt_where_the_arm_works(monkeypatch):
    loose = P.model_copy(update={"ee_a_max": 20.0, "ee_v_max": 5.0, "base_a_max": 3.0})
    assert _tilt_in_tube(solve_leg(_tube_leg(), loose, 0.0, "in")) <= loose.tilt_max_deg + 1e-6
    monkeypatch.setattr(bt, "tilt_limited_acceleration", lambda params: 1e3)
    assert _tilt_in_tube(solve_leg(_tube_leg(), loose, 0.0, "in")) > loose.tilt_max_deg + 0.5


def test_the_base_leaves_the_arm_a_share_of_its_limits_in_a_tube(monkeypatch):
    share = bt.TUBE_EE_SHARE

    def tube_speed(sol):
        k = [i for i, c in enumerate(sol.cells) if c.kind == "approach"][0]
        t = np.linspace(sol.curve.knots[k], sol.curve.knots[k + 1], 400)
        return np.abs(sol.curve.evaluate(t, 1)).max()

    assert tube_speed(solve_leg(_tube_leg(), P, 0.0, "in")) <= share * P.ee_v_max + 1e-6
    monkeypatch.setattr(bt, "TUBE_EE_SHARE", 10.0)
    assert tube_speed(solve_leg(_tube_leg(), P, 0.0, "in")) > share * P.ee_v_max + 0.01


def test_flatness_attitude_is_a_rotation_with_thrust_along_r3():
    rng = np.random.default_rng(0)
    acc = rng.normal(scale=2.0, size=(50, 3))
    yaw = rng.uniform(-np.pi, np.pi, 50)
    R = flatness_attitude(acc, yaw, 9.81)
    assert np.allclose(np.einsum("mji,mjk->mik", R, R), np.eye(3), atol=1e-12)
    assert np.allclose(np.linalg.det(R), 1.0)
    f = acc + [0, 0, 9.81]
    assert np.allclose(R[:, :, 2], f / np.linalg.norm(f, axis=1, keepdims=True))
    # The body x axis points along the yaw in the horizontal plane.
    assert np.all(np.einsum("mi,mi->m", R[:, :2, 0], np.stack([np.cos(yaw), np.sin(yaw)], 1)) > 0)
